"""ControllerConfig.platform_wrench: the paper's deletion of w_p ("drop", (21)/(25)) against the
term of (13) kept ("keep": (24) tau' = w_b + J^{T+}_g w_p, (27) tau* = G w_b + J^{T+}_g w_p).

Properties (no tuned tolerance: each bound is rounding, n x unit roundoff times the condition
number of the nonsingular part of the homogenised J_inv, times the size of the wrenches):

- at an exact Type-2 configuration of the 6-UPS with a platform acceleration satisfying the
  criterion (9) t_s^T w_p = 0, the "keep" torque satisfies (11) J_inv^T tau = J_inv^T w_b + w_p,
  has zero overconstraint ((I - G) tau = 0) and is the exact minimum-norm solution (13); "drop"
  misses (11) by exactly -w_p (the platform's weight there);
- far from singularity (every g_i = 1) "keep" at sigma = 1 is the inverse dynamic model (6), and
  J^{T+}_g = J_inv^-T;
- w_p(u) = M_p u + c_p is the platform wrench (5) of the consistent acceleration, every robot;
- J^{T+}_g is bounded through the singularity (section 3.3);
- "drop" is the default, bit for bit; a bad value is refused; the CLI and reference files pass it.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import parallel_ctc as pc
from parallel_ctc.control import ControllerConfig, Reference, make_controller
from parallel_ctc.dynamics import inverse_dynamics, minimum_norm_torque, state_from_platform, wrenches
from parallel_ctc.errors import DescriptionError, InvalidInputError

from conftest import get_robot, random_closed_configs

UNIT = np.finfo(float).eps


def _law_kernel(robot, law, keep, sigma_fn=None):
    """The Python controller kernel of law (1: (24), 2: (27), 3: (27) + eta) with platform_wrench."""
    n = robot.n
    ref = (np.array([0.0, 1.0]),) + tuple(np.zeros((2, n)) for _ in range(5))
    params = dict(accept_residual=1e-3, tol=1e-9, bias_time=5e-3, band_scale=3.0)
    eta = np.linspace(-1.0, 1.0, n) * 50.0
    return robot.python_kernels.controller(law, np.full(n, 1600.0), np.full(n, 80.0), robot.eps, robot.alpha, eta,
                                           ref, params, sigma_fn, keep_platform=keep)


def _law_torque(robot, law, keep, q, v, a, xdd, sigma_fn=None):
    """tau of the law at the closed state (q, v) with u = the exact qdd_a of a (zero tracking error)."""
    ctl = _law_kernel(robot, law, keep, sigma_fn)
    kern = robot.python_kernels
    ws = kern.workspace()
    flags, delta = kern.analyze(ws, q, 0.0, False)[:2]
    q_a = q[robot.idx_qa]
    qd_a, qdd_a = v[robot.idx_a], a[robot.idx_a]
    status = ctl.law(ws, q, v, flags, delta, q_a, qd_a, q_a, qd_a, qdd_a, np.asarray(xdd, dtype=float))
    assert status == 0
    assert np.array_equal(ctl.u, qdd_a)
    return np.array(ctl.tau), ctl.sigma, ws, delta, ctl


@pytest.fixture(scope="module")
def gs():
    return pc.load_robot("gough_stewart", backend="python")


@pytest.fixture(scope="module")
def gs_type2(gs):
    """The 6-UPS at its Type-2 point (z = 0.7 m, yaw = 90 deg) moving along t_s."""
    d = gs.create_data()
    q = pc.inverse_geometry(gs, d, [0.0, 0.0, 0.7, 0.0, 0.0, math.pi / 2])
    kin = pc.analyze(gs, d, q)
    assert kin.singularity == "type2"
    return q, kin, 0.5 * kin.t_s


def _criterion_acceleration(robot, q, xd, t_s, direction):
    """xdd = c d with t_s^T w_p(xdd) = 0 (criterion (9)); w_p is affine in xdd, so its slope
    from two evaluations is exact up to rounding. direction None: d = M_x^T t_s (the minimum-norm
    correction, M_x the platform inertia seen through w_p)."""
    d = robot.create_data()

    def wp(xdd):
        v, a = state_from_platform(robot, d, q, xd, xdd)
        return wrenches(robot, d, q, v, a).w_p

    w0 = wp(np.zeros(robot.n))
    Mx = np.column_stack([wp(e) - w0 for e in np.eye(robot.n)])
    direction = Mx.T @ t_s if direction is None else np.asarray(direction, dtype=float)
    c = -(t_s @ w0) / (t_s @ Mx @ direction)
    return c * direction


@pytest.mark.parametrize("direction", [None, [0, 0, 0, 0, 0, 1.0]], ids=["along_Mx_t_s", "yaw_only"])
def test_keep_satisfies_11_at_the_type2_point_and_drop_misses_it_by_w_p(gs, gs_type2, direction):
    q, kin, xd = gs_type2
    d = gs.create_data()
    xdd = _criterion_acceleration(gs, q, xd, kin.t_s, direction)
    v, a = state_from_platform(gs, d, q, xd, xdd)
    w = wrenches(gs, d, q, v, a)
    scale = max(1.0, float(np.abs(w.w_b).max()), float(np.abs(w.w_p).max()))
    J = kin.J_inv
    assert abs(kin.t_s @ w.w_p) <= 1e2 * UNIT * scale  # the criterion (9) holds
    tau = {}
    for law in (1, 2, 3):
        for keep in (False, True):
            tau[law, keep], sig, ws, delta, _ = _law_torque(gs, law, keep, q, v, a, xdd)
            assert sig == 1.0
    G = ws.G
    s = np.linalg.svd(J, compute_uv=False)
    tol = 100 * gs.n * UNIT * (s[0] / s[-2]) * scale  # rounding in the nonsingular part of J_inv
    rhs = J.T @ w.w_b + w.w_p  # (11)
    for law in (1, 2, 3):
        np.testing.assert_allclose(J.T @ tau[law, True], rhs, rtol=0, atol=tol)
        np.testing.assert_allclose(J.T @ tau[law, False] - rhs, -w.w_p, rtol=0, atol=tol)
    # (27) keep: zero overconstraint, the exact minimum-norm solution (13); (27) + eta adds (I - G) eta
    np.testing.assert_allclose((np.eye(gs.n) - G) @ tau[2, True], 0.0, rtol=0, atol=tol)
    np.testing.assert_allclose(tau[2, True], minimum_norm_torque(gs, d, q, v, a), rtol=0, atol=tol)
    eta = _law_kernel(gs, 3, True).eta
    np.testing.assert_allclose(tau[3, True], tau[2, True] + (np.eye(gs.n) - G) @ eta, rtol=0, atol=tol)
    # the platform's weight is what drop loses: |w_p| is not small
    assert np.linalg.norm(w.w_p) > 1.0


def test_keep_far_from_singularity_is_the_inverse_dynamic_model_6(gs):
    """sigma forced to 1 far from singularity (every g_i = 1): (24) and (27) with the term kept are
    tau (6) = w_b + J_inv^-T w_p at the planned acceleration; without it they are w_b."""
    d = gs.create_data()
    rng = np.random.default_rng(3)
    one = lambda delta, eps, alpha: 1.0  # noqa: E731
    for q in random_closed_configs(gs, k=3, seed=5):
        kin = pc.analyze(gs, d, q)
        assert abs(kin.delta) >= gs.alpha * gs.eps
        xd, xdd = rng.standard_normal(gs.n) * 0.3, rng.standard_normal(gs.n)
        v, a = state_from_platform(gs, d, q, xd, xdd)
        tau6 = inverse_dynamics(gs, d, q, v, a)
        w_b = wrenches(gs, d, q, v, a).w_b
        scale = max(1.0, float(np.abs(tau6).max()))
        tol = 100 * gs.n * UNIT * np.linalg.cond(kin.J_inv) * scale
        for law in (1, 2):
            keep = _law_torque(gs, law, True, q, v, a, xdd, one)[0]
            drop = _law_torque(gs, law, False, q, v, a, xdd, one)[0]
            np.testing.assert_allclose(keep, tau6, rtol=0, atol=tol)
            np.testing.assert_allclose(drop, w_b, rtol=0, atol=tol)


@pytest.mark.parametrize("name", pc.builtin_robots())
def test_platform_rows_are_the_platform_wrench_and_pinv_is_J_inv_T_inverse_far(name):
    """w_p(u) = M_p u + c_p equals w_p of (5) at the consistent acceleration (u = qdd_a), and the
    SVD form of J^{T+}_g with every g_i = 1 is J_inv^-T (a direct solve), on every built-in robot."""
    robot = get_robot(name)
    kern = robot.python_kernels
    ws = kern.workspace()
    d = robot.create_data()
    rng = np.random.default_rng(8)
    for q in random_closed_configs(robot, k=2, seed=2):
        xd, xdd = rng.standard_normal(robot.n) * 0.2, rng.standard_normal(robot.n)
        v, a = state_from_platform(robot, d, q, xd, xdd)
        w = wrenches(robot, d, q, v, a)
        kern.analyze(ws, q, 0.0, False)
        kern.tree_terms(ws, q, v)
        kern.simplified_model(ws, xdd, True)
        u = a[robot.idx_a]
        scale = max(1.0, float(np.abs(w.w_p).max()), float(np.abs(w.w_b).max()))
        np.testing.assert_allclose(ws.Mp @ u + ws.cp, w.w_p, rtol=0, atol=1e3 * UNIT * scale)
        np.testing.assert_allclose(ws.Mq @ u + ws.cq, w.w_b, rtol=0, atol=1e3 * UNIT * scale)
        # the SVD path (delta = 0) with eps below every ratio s_i / s_max: all g_i = 1
        sv = np.array(ws.sv)
        eps = 0.5 * float(sv[-1] / sv[0]) / robot.alpha
        J = np.array(ws.J_inv)
        y = rng.standard_normal(robot.n)
        exact = np.linalg.solve(J.T, y)
        cond = float(sv[0] / sv[-1])
        np.testing.assert_allclose(kern.platform_pinv(ws, y, 0.0, eps, robot.alpha), exact, rtol=0,
                                   atol=100 * robot.n * UNIT * cond * max(1.0, float(np.abs(exact).max())))


def test_pinv_is_bounded_through_the_singularity(gs):
    """Along the yaw through the 6-UPS's Type-2 point, the homogenised J^{T+}_g has norm at most
    1 / (eps s_max) (g_i = 0 where s_i / s_max < eps), while J_inv^-T grows like 1 / s_min."""
    kern = gs.python_kernels
    ws = kern.workspace()
    d = gs.create_data()
    guess = gs.q_ref
    s_a, s_x_inv = kern.s_a, kern.s_x_inv
    for yaw in math.pi / 2 + np.array([-0.05, -1e-3, -1e-6, 0.0, 1e-6, 1e-3]):
        q = guess = pc.inverse_geometry(gs, d, [0.0, 0.0, 0.7, 0.0, 0.0, yaw], guess=guess)
        delta = kern.analyze(ws, q, 0.0, False)[1]
        # homogenised operator: S_a^-1 J^{T+}_g S_x (columns from unit platform wrenches)
        P = np.column_stack([kern.platform_pinv(ws, e / s_x_inv, delta, gs.eps, gs.alpha) / s_a
                             for e in np.eye(gs.n)])
        s = np.asarray(ws.sv)
        assert np.linalg.norm(P, 2) <= (1.0 + 1e-9) / (gs.eps * s[0])
        assert np.all(np.isfinite(P))
        if abs(yaw - math.pi / 2) <= 1e-3:  # there the unattenuated J_inv^-T exceeds that bound tenfold
            assert 1.0 / s[-1] > 10.0 / (gs.eps * s[0])


# ------------------------------------------------------------------------------ configuration
@pytest.mark.slow
def test_drop_is_the_default_bit_for_bit_and_keep_differs_in_the_band():
    """The paper's five-bar run in open loop (the planned measurements) with the default config,
    an explicit "drop" and "keep": default and drop give the same torques bit for bit on both
    backends; keep differs from them in the switching band (0 < sigma < 1) and not outside it."""
    from parallel_ctc.planning import paper_trajectory

    for backend in ("python", "auto"):
        robot = pc.load_robot("fivebar", backend=backend)
        plan = paper_trajectory(robot, duration=0.8)
        js = plan.sample(np.arange(0.0, 0.8 + 1e-9, 1e-3))
        ref = Reference.from_joint_trajectory(js)
        cfgs = {"default": ControllerConfig.critically_damped(2, 40.0),
                "drop": ControllerConfig.critically_damped(2, 40.0, platform_wrench="drop"),
                "keep": ControllerConfig.critically_damped(2, 40.0, platform_wrench="keep")}
        ctls = {k: make_controller("overconstraint_free", robot, ref, c, q0=js.q[0]) for k, c in cfgs.items()}
        band = 0
        for k in range(0, len(js.time), 2):
            t = float(js.time[k])
            tau = {name: c.step(t, js.q_a[k], js.qd_a[k]) for name, c in ctls.items()}
            np.testing.assert_array_equal(tau["default"], tau["drop"])
            sig = ctls["keep"].last["sigma"]
            if 0.0 < sig < 1.0:
                band += 1
                assert not np.array_equal(tau["keep"], tau["drop"])
            elif sig == 0.0:
                np.testing.assert_array_equal(tau["keep"], tau["drop"])
            # (at sigma = 1 on this symmetric crossing w_p lies along t_s, where g = 0: the kept
            # term J^{T+}_g w_p vanishes and keep = drop there)
        assert band >= 8


@pytest.mark.parametrize("bad", ["Keep", "", "exact", None, True, 1])
def test_bad_platform_wrench_is_refused(bad):
    with pytest.raises(InvalidInputError, match=r"platform_wrench.*'drop', 'keep'"):
        ControllerConfig(kp=(1.0, 1.0), kv=(1.0, 1.0), platform_wrench=bad)


def test_ctc_ignores_platform_wrench():
    from parallel_ctc.planning import paper_trajectory

    robot = pc.load_robot("fivebar", backend="python")
    js = paper_trajectory(robot, duration=0.8).sample(np.arange(0.0, 0.8 + 1e-9, 1e-3))
    ref = Reference.from_joint_trajectory(js)
    a, b = (make_controller("ctc", robot, ref, ControllerConfig.critically_damped(2, 40.0, platform_wrench=p),
                            q0=js.q[0]) for p in ("drop", "keep"))
    for k in range(0, 250, 10):
        t = float(js.time[k])
        np.testing.assert_array_equal(a.step(t, js.q_a[k], js.qd_a[k]), b.step(t, js.q_a[k], js.qd_a[k]))


def test_reference_file_control_platform_wrench(tmp_path, monkeypatch):
    """The reference file's control.platform_wrench reaches ReferenceCrossing and the controllers'
    config; a bad value is a DescriptionError naming the key."""
    from parallel_ctc import experiments
    from parallel_ctc.description import load as description

    robot = get_robot("gough_stewart")  # before robots_dir is redirected below (the copy holds no URDF)
    ref = experiments.load_reference("gough_stewart")
    assert ref.platform_wrench == "keep"  # robots/gough_stewart/reference.yaml: the platform's weight is kept
    src = description.robots_dir() / "gough_stewart"
    root = tmp_path / "robots"
    (root / "gough_stewart").mkdir(parents=True)
    for f in ("reference.yaml", "crossing.yaml"):
        (root / "gough_stewart" / f).write_text((src / f).read_text())
    monkeypatch.setattr(experiments, "robots_dir", lambda: root)  # where load_reference looks it up
    path = root / "gough_stewart" / "reference.yaml"
    text = path.read_text()
    assert "  platform_wrench: keep" in text
    path.write_text(text.replace("  platform_wrench: keep", "  platform_wrench: drop"))
    ref = experiments.load_reference("gough_stewart")
    assert ref.platform_wrench == "drop"
    assert experiments.reference_config(robot, ref).platform_wrench == "drop"
    path.write_text(text.replace("  platform_wrench: keep", "  platform_wrench: exact"))
    with pytest.raises(DescriptionError, match=r"control.platform_wrench.*'drop', 'keep'"):
        experiments.load_reference("gough_stewart")


@pytest.mark.slow
def test_cli_simulate_platform_wrench_reaches_the_controller(tmp_path, capsys):
    from parallel_ctc.cli import main

    out = tmp_path / "run"
    assert main(["simulate", "fivebar", "--controller", "multi_model", "--paper", "--platform-wrench", "keep",
                 "--json", "--out", str(out)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["run"]["crossed"] is True
    meta = json.loads((out / "multi_model.json").read_text())["meta"]
    assert meta["controller_config"]["platform_wrench"] == "keep"
    assert main(["simulate", "fivebar", "--controller", "multi_model", "--paper", "--platform-wrench", "exact"]) == 2
    assert "--platform-wrench: invalid choice: 'exact'" in capsys.readouterr().err


@pytest.mark.slow
def test_campaign_passes_platform_wrench_to_every_run(monkeypatch):
    """run_campaign(platform_wrench=...) reaches the controllers of its runs (InlineEngine); a bad
    value is refused before anything runs; the CLI's --platform-wrench is the same argument."""
    from parallel_ctc import campaign
    from parallel_ctc.campaign import run as campaign_run  # where run_one looks make_controller up
    from parallel_ctc.cli import main

    seen = []
    real = campaign_run.make_controller

    def spy(name, robot, reference, config, q0=None):
        seen.append((name, config.platform_wrench))
        return real(name, robot, reference, config, q0)

    monkeypatch.setattr(campaign_run, "make_controller", spy)
    res = campaign.run_campaign("fivebar", controllers=["multi_model", "overconstraint_free"], runs=1, seed=0,
                                engine=campaign.InlineEngine(), progress=False, platform_wrench="keep")
    assert sorted(seen) == [("multi_model", "keep"), ("overconstraint_free", "keep")]
    assert all(r["failure"] is None for r in res.runs)
    with pytest.raises(InvalidInputError, match=r"platform_wrench.*'drop', 'keep'"):
        campaign.run_campaign("fivebar", runs=1, engine=campaign.InlineEngine(), progress=False, platform_wrench="Keep")
    seen.clear()
    monkeypatch.setattr(campaign, "DaskEngine", lambda **kw: campaign.InlineEngine())
    assert main(["campaign", "fivebar", "--controllers", "multi_model", "--runs", "1", "--platform-wrench", "keep",
                 "--json", "--quiet"]) == 0
    assert seen == [("multi_model", "keep")]


# ------------------------------------------------------------------------------ the "auto" default
def _rest_reference(robot, q, n=5):
    """A reference holding the closed configuration q (nq,) at rest for 0.1 s."""
    x = robot.platform_coordinates(q)
    z = np.zeros((n, robot.n))
    return Reference(np.linspace(0.0, 0.1, n), np.tile(robot.actuated(q), (n, 1)), z, z, np.tile(x, (n, 1)), z, z)


def test_auto_keeps_the_platform_wrench_where_gravity_loads_the_platform():
    """platform_weight is w_p (5) at rest: zero on the horizontal planar robots (gravity normal to
    their plane), the platform's weight along z on the spatial ones. "auto" (the default) resolves to
    drop on the first and keep on the second; a planar robot turned into a vertical plane keeps."""
    from parallel_ctc.control import PLATFORM_WRENCH, auto_platform_wrench, platform_weight

    assert ControllerConfig(kp=(1.0,), kv=(1.0,)).platform_wrench == "auto" and "auto" in PLATFORM_WRENCH
    for name, want in (("fivebar", "drop"), ("3rrr", "drop"), ("gough_stewart", "keep"), ("delta", "keep")):
        robot = pc.load_robot(name, backend="python")
        w_p = platform_weight(robot)
        weight = 9.81 * sum(i.mass for i in robot.model.inertias)
        if want == "drop":
            assert np.max(np.abs(w_p)) < 1e-12 * weight, (name, w_p)
        else:  # the z translation (index 2) carries the weight, 0 < w_p_z <= the whole tree's weight
            assert 0.0 < w_p[2] <= weight, (name, w_p)
        assert auto_platform_wrench(robot) == want
        cfg = ControllerConfig.critically_damped(robot.n, 40.0)
        ctrl = make_controller("overconstraint_free", robot, _rest_reference(robot, robot.q_ref), cfg, q0=robot.q_ref)
        assert ctrl.platform_wrench == want and cfg.platform_wrench == "auto"
        assert make_controller("ctc", robot, _rest_reference(robot, robot.q_ref), cfg).platform_wrench == "drop"
    vertical = pc.load_robot("fivebar", backend="python")
    vertical.model.gravity.linear = np.array([0.0, -9.81, 0.0])  # the DexTAR's plane made vertical
    # the DexTAR's platform is the point mass m_R = 0.51 kg (eq. 28): w_p holds it up against gravity
    np.testing.assert_allclose(platform_weight(vertical), [0.0, 0.51 * 9.81], atol=1e-12)
    assert auto_platform_wrench(vertical) == "keep"


@pytest.mark.parametrize("backend", ["python", "auto"])
def test_auto_is_keep_bit_for_bit_under_gravity_and_drop_without(backend):
    """Inside the switching band of the 6-UPS's yaw crossing the default config commands exactly the
    torques of an explicit "keep" (and not those of "drop": the platform's 207 N weight is kept);
    on the five-bar it commands exactly those of "drop" (the paper's law)."""
    robot = pc.load_robot("gough_stewart", backend=backend)
    d = robot.create_data()
    q = pc.inverse_geometry(robot, d, [0.0, 0.0, 0.7, 0.0, 0.0, math.pi / 2 - 0.01])  # |delta| < eps
    ref = _rest_reference(robot, q)
    tau = {}
    for pw in ("auto", "drop", "keep"):
        cfg = ControllerConfig.critically_damped(6, 40.0, **({} if pw == "auto" else {"platform_wrench": pw}))
        ctrl = make_controller("overconstraint_free", robot, ref, cfg, q0=q)
        tau[pw] = ctrl.step(0.0, robot.actuated(q), np.zeros(6))
        assert ctrl.last["sigma"] > 0.0
    np.testing.assert_array_equal(tau["auto"], tau["keep"])
    assert np.max(np.abs(tau["keep"] - tau["drop"])) > 1.0  # N: a share of the weight
    five = pc.load_robot("fivebar", backend=backend)
    q5 = pc.inverse_geometry(five, five.create_data(), [0.0, 0.09])  # inside the band (|delta| < alpha eps)
    ref5 = _rest_reference(five, q5)
    t5 = {pw: make_controller("overconstraint_free", five, ref5, ControllerConfig.critically_damped(
        2, 40.0, **({} if pw == "auto" else {"platform_wrench": pw})), q0=q5).step(0.0, five.actuated(q5), np.zeros(2))
        for pw in ("auto", "drop")}
    np.testing.assert_array_equal(t5["auto"], t5["drop"])
