"""Parity of the native kernels (C++ on Pinocchio's API) with the Python kernels, the reference.

Every kernel of the interface (parallel_ctc.hotpath) is run on both backends with the same inputs,
on every built-in robot and the loadable test fixtures (planar, spatial, weld closures with
rotation rows, SVD null spaces, an Euler-angle platform, a robot without passive joints), at
random closed configurations, open ones, and near the five-bar's Type-2 and Type-1 singularities.

Tolerance. ``RTOL = 1e-12`` relative to the size of each quantity (max-norm of the Python array,
at least 1): both backends run the same algorithms on the same Pinocchio library, and differ only
by the order of the floating-point operations in the small dense products and factorisations
(Eigen against numpy/LAPACK), a few ulps of the largest entry. Stated exceptions, each justified
where it is used:

- near a Type-2 singularity, quantities that grow like 1/|delta| (J_inv, the general model) are
  compared relative to their size, and delta itself absolutely (it lies in [-1, 1]);
- robots whose left null space N comes from an SVD (no closed form): N is an orthonormal basis
  defined up to an orthogonal factor T (kinematics notes), LAPACK and Eigen pick different ones;
  N^T N, J_inv, delta, t_s, the singular values and every dynamic quantity are invariant and
  compared as above, A and B after the alignment T = N_native N_python^T;
- t_s is compared relative to the gap between the two smallest singular values of J_h (it is
  arbitrary within a double singular value, e.g. at the 3-RRR's symmetric reference pose);
- Newton solves stop below their tolerance on both sides in the same iteration; the solutions
  are compared to 1e-12 relative (the last step is a full Newton step, below the tolerance);
- whole closed-loop runs: see test_closed_loop_paper_experiment.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pinocchio as pin
import pytest

import parallel_ctc as pc
from parallel_ctc.hotpath import codes
from parallel_ctc.hotpath.python import PythonKernels
from parallel_ctc.hotpath.spec import build_spec

from conftest import DATA, get_robot, random_closed_configs, require_native

RTOL = 1e-12

FIXTURES = ["ok_fivebar.yaml", "gepetto_fivebar.yaml", "virtual_platform_fivebar.yaml", "cad/rod_fivebar.yaml",
            "cad/spherical_fivebar.yaml", "cad/weld_fivebar.yaml", "cad/turned_weld_fivebar.yaml",
            "kin/3rrr_nolimits.yaml", "kin/foot5.yaml", "kin/gs_euler.yaml"]
ROBOT_IDS = pc.builtin_robots() + FIXTURES



_ROBOTS: dict = {}


def _robot(name):
    if name not in _ROBOTS:
        _ROBOTS[name] = get_robot(name) if name in pc.builtin_robots() else pc.load_robot(DATA / name)
    return _ROBOTS[name]


@pytest.fixture(scope="module", params=ROBOT_IDS)
def pair(request):
    """(robot, python kernels, native kernels) of one robot."""
    factory = require_native()
    robot = _robot(request.param)
    spec = build_spec(robot)
    return robot, PythonKernels(spec), factory(spec)


def close(a, b, rtol=RTOL, what=""):
    """max|a - b| <= rtol * max(1, max|b|)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, f"{what}: shapes {a.shape} != {b.shape}"
    if b.size == 0:
        return
    scale = max(1.0, float(np.max(np.abs(b))))
    err = float(np.max(np.abs(a - b)))
    assert err <= rtol * scale, f"{what}: max diff {err:.3e} > {rtol:g} x {scale:.3e}"


def _states(robot, k=3):
    """Closed configurations: the reference and random ones near it."""
    return [robot.q_ref] + random_closed_configs(robot, k=k, seed=1)[:k]


def _uses_svd_null_space(robot):
    return build_spec(robot).kd_blocks is None


def _compare_analysis(robot, wp, wn, op, on, rtol=RTOL, delta_atol=None):
    assert on[0] == op[0], f"flags native {on[0]} != python {op[0]}"
    assert on[2] == op[2], "rank_loss"
    if delta_atol is None:
        close(on[1], op[1], rtol, "delta")
    else:
        assert abs(on[1] - op[1]) <= delta_atol, f"delta {on[1]} vs {op[1]}"
    for k, name in ((3, "beta"), (4, "cond_A"), (5, "cond_B"), (6, "cond_J")):
        if math.isinf(op[k]) or op[k] > 1e12:
            assert math.isinf(on[k]) or on[k] > 1e11, name
        else:
            close(on[k], op[k], max(rtol, 1e-12) * max(1.0, op[k]), name)
    for name in ("Ka", "Kd", "Kx"):
        close(getattr(wn, name), getattr(wp, name), rtol, name)
    if _uses_svd_null_space(robot):
        close(wn.N.T @ wn.N, wp.N.T @ wp.N, rtol, "N^T N")
        T = wn.N @ wp.N.T
        close(wn.A, T @ wp.A, rtol, "A (aligned)")
        close(wn.B, T @ wp.B, rtol, "B (aligned)")
    else:
        close(wn.N, wp.N, rtol, "N")
        close(wn.A, wp.A, rtol, "A")
        close(wn.B, wp.B, rtol, "B")
    if op[0] & codes.TYPE1:
        close(wn.t_1, wp.t_1, max(rtol, 1e-9), "t_1 (the lost actuated direction)")
    if not op[0] & codes.TYPE1_EXACT:
        close(wn.J_inv, wp.J_inv, rtol, "J_inv")
        close(wn.sv, wp.sv, rtol, "singular values of J_h")
    if not op[0] & (codes.TYPE2 | codes.COORDINATES | codes.TYPE1_EXACT):
        # t_s, the right singular vector of J_h's smallest singular value, is determined only up to
        # the gap to the next one (Wedin): a symmetric pose (the 3-RRR's reference) has a double
        # smallest value and any unit vector of that plane is a valid t_s
        s = np.asarray(wp.sv)
        gap = float(s[-2] - s[-1]) if len(s) > 1 else float(s[0])
        close(wn.t_s, wp.t_s, max(rtol, 1e-12) * float(s[0]) / max(gap, 1e-300), "t_s")


# ------------------------------------------------------------------ closure
def test_closure_residual_and_jacobian(pair):
    robot, P, Nk = pair
    wp, wn = P.workspace(), Nk.workspace()
    rng = np.random.default_rng(0)
    for q in _states(robot):
        # closed and open configurations (the residual and K are exact off the closure too)
        for qq in (q, pin.integrate(robot.model, q, 0.05 * rng.standard_normal(robot.model.nv))):
            for jac in (False, True):
                rp, rn = P.closure(wp, qq, jac), Nk.closure(wn, qq, jac)
                close(rn, rp, RTOL, "max residual")
                close(wn.phi, wp.phi, RTOL, "phi")
                if jac:
                    close(wn.K, wp.K, RTOL, "K")


@pytest.mark.parametrize("free", [0, 1, 2, 3])
def test_solve_closure_fgm_igm(pair, free):
    """FGM (free 0) and IGM (free 1) by Newton from a perturbed guess, and the non-square solves
    (free 2: passive only, free 3: all coordinates; least squares, minimum norm): same status,
    iterations and solution."""
    robot, P, Nk = pair
    wp, wn = P.workspace(), Nk.workspace()
    rng = np.random.default_rng(3 + free)
    model = robot.model
    for q in _states(robot):
        dv = 0.02 * rng.standard_normal(model.nv)
        if free == 0:
            dv[robot.idx_a] = 0.0  # FGM: q_a fixed
        elif free == 1:
            dv[robot.idx_x] = 0.0  # IGM: the platform fixed
        elif free == 2:
            dv[robot.idx_a] = dv[robot.idx_x] = 0.0  # only the passive joints moved
        guess = pin.integrate(model, q, dv)
        for jac in (False, True):
            sp = P.solve_closure(wp, guess, free, 1e-11, 60, 0.5, jac)
            sn = Nk.solve_closure(wn, guess, free, 1e-11, 60, 0.5, jac)
            assert sn[0] == sp[0] and sn[1] == sp[1], f"status/iterations native {sn} python {sp}"
            assert sn[2] < 1e-11 if sp[0] == 0 else True
            close(wn.q, wp.q, RTOL, "solution q")
            if jac and sp[0] == 0:
                close(wn.K, wp.K, RTOL, "K at the solution")


def test_solve_closure_not_converged_and_least_squares(pair):
    """Few iterations (status 1, the same iterate) and the Levenberg-Marquardt fallback."""
    robot, P, Nk = pair
    wp, wn = P.workspace(), Nk.workspace()
    rng = np.random.default_rng(5)
    q = robot.q_ref
    dv = 0.05 * rng.standard_normal(robot.model.nv)
    dv[robot.idx_a] = 0.0
    guess = pin.integrate(robot.model, q, dv)
    sp = P.solve_closure(wp, guess, 0, 1e-11, 2, 0.5, False)
    sn = Nk.solve_closure(wn, guess, 0, 1e-11, 2, 0.5, False)
    assert sp[0] == sn[0] == codes.NOT_CONVERGED
    close(sn[2], sp[2], 1e-10, "residual after 2 iterations")
    close(wn.q, wp.q, 1e-10, "iterate after 2 iterations")
    # actuated positions moved off the closure: the closest configuration
    guess2 = guess.copy()
    guess2[robot.idx_qa] += 1e-3
    rp = P.least_squares_closure(wp, guess2, 0)
    rn = Nk.least_squares_closure(wn, guess2, 0)
    close(rn, rp, 1e-9, "least-squares residual")
    close(wn.q, wp.q, 1e-9, "least-squares solution")


# ------------------------------------------------------------------ analyze
def test_analyze_random_states(pair):
    robot, P, Nk = pair
    wp, wn = P.workspace(), Nk.workspace()
    for q in _states(robot):
        op = P.analyze(wp, q, 1e-6, False)
        on = Nk.analyze(wn, q, 1e-6, False)
        _compare_analysis(robot, wp, wn, op, on)
        assert on[7] == pytest.approx(op[7], rel=1e-9, abs=1e-15)
        # K given (use_K) and no closure check
        P.closure(wp, q, True)
        Nk.closure(wn, q, True)
        _compare_analysis(robot, wp, wn, P.analyze(wp, q, 0.0, True), Nk.analyze(wn, q, 0.0, True))


def test_analyze_open_configuration_flag(pair):
    robot, P, Nk = pair
    wp, wn = P.workspace(), Nk.workspace()
    q = pin.integrate(robot.model, robot.q_ref, np.full(robot.model.nv, 1e-3))
    op, on = P.analyze(wp, q, 1e-6, False), Nk.analyze(wn, q, 1e-6, False)
    assert op[0] == on[0] == codes.OPEN
    close(on[7], op[7], 1e-12, "closure error")


def _fivebar_near(robot, x, data=None):
    data = data or robot.create_data()
    return pc.inverse_geometry(robot, data, x)


X_T2 = 0.0844926032  # the five-bar's Type-2 point (0, X_T2) m (robots/fivebar/reference.yaml)


@pytest.mark.parametrize("offset", [3e-2, 1e-2, 3e-3, 1e-4, 1e-6, 1e-8])
def test_analyze_near_type2_fivebar(offset):
    """Approaching the Type-2 point: flags (none / near_type2) and delta agree; J_inv ~ 1/delta
    agrees relative to its size; delta absolutely to 1e-13 (both use the same closed form)."""
    factory = require_native()
    robot = get_robot("fivebar")
    spec = build_spec(robot)
    P, Nk = PythonKernels(spec), factory(spec)
    wp, wn = P.workspace(), Nk.workspace()
    for sgn in (1, -1):
        q = _fivebar_near(robot, [0.0, X_T2 + sgn * offset])
        op, on = P.analyze(wp, q, 1e-6, False), Nk.analyze(wn, q, 1e-6, False)
        _compare_analysis(robot, wp, wn, op, on, rtol=1e-11, delta_atol=1e-13)


def test_analyze_near_type1_fivebar():
    """Approaching the workspace boundary (a stretched leg, beta ~ sqrt(distance)): beta, the
    type1 status and the quantities that grow like 1/beta agree (relative to their size)."""
    factory = require_native()
    robot = get_robot("fivebar")
    spec = build_spec(robot)
    P, Nk = PythonKernels(spec), factory(spec)
    wp, wn = P.workspace(), Nk.workspace()
    data = robot.create_data()
    lo, hi = 0.15, 0.5  # bisection for the boundary on the axis x = 0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        try:
            pc.inverse_geometry(robot, data, [0.0, mid])
            lo = mid
        except pc.ClosureError:
            hi = mid
    seen = set()
    for dy in (1e-3, 1e-5, 1e-7, 3e-8, 1e-8, 1e-9):
        q = pc.inverse_geometry(robot, data, [0.0, lo - dy])
        op, on = P.analyze(wp, q, 1e-6, False), Nk.analyze(wn, q, 1e-6, False)
        _compare_analysis(robot, wp, wn, op, on, rtol=1e-10, delta_atol=1e-12)
        seen.add(bool(op[0] & codes.TYPE1))
    assert seen == {False, True}, "the Type-1 status was not reached on both sides of TYPE1_TOL"


def test_analyze_given_basis(pair):
    """analyze with a caller's basis N (non-orthonormal path)."""
    robot, P, Nk = pair
    wp, wn = P.workspace(), Nk.workspace()
    q = robot.q_ref
    P.analyze(wp, q, 0.0, False)
    T = np.eye(robot.n) + 0.3 * np.ones((robot.n, robot.n)) / robot.n
    N = np.ascontiguousarray(T @ wp.N)
    op = P.analyze(wp, q, 0.0, False, N=N)
    on = Nk.analyze(wn, q, 0.0, False, N)
    assert on[0] == op[0]
    close(on[1], op[1], RTOL, "delta")
    close(on[3], op[3], 1e-11, "beta")
    close(wn.A, wp.A, RTOL, "A")
    close(wn.J_inv, wp.J_inv, RTOL, "J_inv")


# ------------------------------------------------------------------ dynamics
def _closed_velocity(robot, P, wp, q, rng):
    """An admissible tree velocity at q (v = W qd_a from the Python general model)."""
    P.analyze(wp, q, 0.0, False)
    P.tree_terms(wp, q, np.zeros(robot.model.nv))
    assert P.general_model(wp, None) == 0
    return wp.W @ rng.standard_normal(robot.n)


def test_models_tau_and_G(pair):
    """tree terms, the general model (17), the simplified model (21), G and tau (6)."""
    robot, P, Nk = pair
    wp, wn = P.workspace(), Nk.workspace()
    rng = np.random.default_rng(11)
    for q in _states(robot):
        v = _closed_velocity(robot, P, wp, q, rng)
        a = rng.standard_normal(robot.model.nv)
        xdd = rng.standard_normal(robot.n)
        op, on = P.analyze(wp, q, 0.0, False), Nk.analyze(wn, q, 0.0, False)
        _compare_analysis(robot, wp, wn, op, on)
        P.tree_terms(wp, q, v)
        Nk.tree_terms(wn, q, v)
        for name in ("gamma", "Mt", "h"):
            close(getattr(wn, name), getattr(wp, name), RTOL, name)
        assert Nk.general_model(wn, v) == P.general_model(wp, v) == 0
        for name in ("W", "a0", "M", "c"):
            close(getattr(wn, name), getattr(wp, name), RTOL, name)
        P.simplified_model(wp, xdd)
        Nk.simplified_model(wn, xdd)
        close(wn.Mq, wp.Mq, RTOL, "M_q")
        close(wn.cq, wp.cq, RTOL, "c_q")
        assert Nk.inverse_dynamics(wn, q, v, a) == P.inverse_dynamics(wp, q, v, a)
        for name in ("f", "lam", "w_b", "w_p", "tau"):
            close(getattr(wn, name), getattr(wp, name), RTOL, name)
        # G at the robot's delta and in the attenuation band (section 3.3)
        for d in (op.delta, 0.5 * robot.eps, 2.0 * robot.eps, 1e-9):
            gp = P.projector_G(wp, d, robot.eps, robot.alpha)
            gn = Nk.projector_G(wn, d, robot.eps, robot.alpha)
            assert gn == gp
            close(wn.G, wp.G, RTOL, "G")


def test_models_platform_wrench(pair):
    """The platform rows of the simplified model (w_p(u) = M_p u + c_p) and the attenuated
    pseudo-inverse J^{T+}_g of platform_wrench="keep" (eq. 13, section 3.3): far (J_inv^-T), in the
    band and at the singular end of it, with G's SVD reused and recomputed."""
    robot, P, Nk = pair
    wp, wn = P.workspace(), Nk.workspace()
    rng = np.random.default_rng(12)
    for q in _states(robot, k=2):
        v = _closed_velocity(robot, P, wp, q, rng)
        xdd = rng.standard_normal(robot.n)
        op = P.analyze(wp, q, 0.0, False)
        Nk.analyze(wn, q, 0.0, False)
        P.tree_terms(wp, q, v)
        Nk.tree_terms(wn, q, v)
        P.simplified_model(wp, xdd, True)
        Nk.simplified_model(wn, xdd, True)
        for name in ("Mq", "cq", "Mp", "cp"):
            close(getattr(wn, name), getattr(wp, name), RTOL, name)
        y = wp.Mp @ rng.standard_normal(robot.n) + wp.cp
        for d in (op.delta, 0.5 * robot.eps, 2.0 * robot.eps, 1e-9):
            for reuse in (False, True):
                assert P.projector_G(wp, d, robot.eps, robot.alpha) == Nk.projector_G(wn, d, robot.eps, robot.alpha)
                jp = P.platform_pinv(wp, y, d, robot.eps, robot.alpha, reuse)
                jn = Nk.platform_pinv(wn, y, d, robot.eps, robot.alpha, reuse)
                close(jn, jp, RTOL, f"J^T+_g w_p at delta={d:g} (reuse {reuse})")


def test_models_near_type2_fivebar():
    """The simplified model and G through the Type-2 band of the five-bar (finite there)."""
    factory = require_native()
    robot = get_robot("fivebar")
    spec = build_spec(robot)
    P, Nk = PythonKernels(spec), factory(spec)
    wp, wn = P.workspace(), Nk.workspace()
    rng = np.random.default_rng(2)
    for off in (1e-2, 1e-3, 1e-5):
        q = _fivebar_near(robot, [0.0, X_T2 + off])
        v = rng.standard_normal(robot.model.nv) * 0.1
        op, on = P.analyze(wp, q, 0.0, False), Nk.analyze(wn, q, 0.0, False)
        P.tree_terms(wp, q, v)
        Nk.tree_terms(wn, q, v)
        P.simplified_model(wp, np.zeros(2))
        Nk.simplified_model(wn, np.zeros(2))
        close(wn.Mq, wp.Mq, RTOL, "M_q")
        close(wn.cq, wp.cq, RTOL, "c_q")
        assert P.projector_G(wp, op.delta, robot.eps, robot.alpha) == Nk.projector_G(wn, on.delta, robot.eps, robot.alpha)
        close(wn.G, wp.G, 1e-11, "G")
        assert Nk.general_model(wn, v) == P.general_model(wp, v)
        close(wn.M, wp.M, 1e-10, "M (grows like 1/delta^2)")


# ------------------------------------------------------------------ estimator and controller
def _paper(robot_name="fivebar", duration=0.8):
    from parallel_ctc.control import Reference
    from parallel_ctc.experiments import DEMO_PLANT, demo_config
    from parallel_ctc.planning import paper_trajectory

    robot = get_robot(robot_name)
    plan = paper_trajectory(robot, duration=duration)
    js = plan.sample(np.arange(0.0, plan.trajectory.times[-1] + 1e-9, DEMO_PLANT.control_period))
    return robot, js, demo_config(robot), DEMO_PLANT, Reference.from_joint_trajectory(js)


def _controller(kern, law, js, cfg, robot, keep=False):
    ref = (js.time, js.q_a, js.qd_a, js.qdd_a, js.xd, js.xdd)
    params = dict(accept_residual=1e-3, tol=1e-9, bias_time=5e-3, band_scale=3.0)
    ctl = kern.controller(law, np.array(cfg.kp), np.array(cfg.kv), robot.eps, robot.alpha,
                          np.array(cfg.eta or (0.0,) * robot.n), ref, params, keep_platform=keep)
    ctl.reset(js.q[0])
    return ctl


@pytest.mark.parametrize("keep", [False, True], ids=["drop", "keep"])
@pytest.mark.parametrize("law", [1, 2, 3])
def test_controller_step_open_loop_through_crossing(law, keep):
    """The controller step with its estimator fed the planned measurements along the crossing
    (the estimator's dead reckoning, the band, both models and G; platform_wrench drop and keep):
    torques and estimates agree."""
    factory = require_native()
    robot, js, cfg, _, _ = _paper()
    spec = build_spec(robot)
    cp, cn = (_controller(PythonKernels(spec), law, js, cfg, robot, keep),
              _controller(factory(spec), law, js, cfg, robot, keep))
    assert cp.keep_platform == cn.keep_platform == keep
    worst = 0.0
    for k in range(0, len(js.time), 3):
        t = float(js.time[k])
        q_a = js.q_a[k] + 1e-4 * math.sin(40 * t)
        qd_a = js.qd_a[k]
        sp, sn = cp.step(t, q_a, qd_a), cn.step(t, q_a, qd_a)
        assert sn == sp, f"status at t={t}: native {sn} python {sp}"
        close(cn.tau, cp.tau, 1e-10, f"tau at t={t}")
        close(cn.sigma, cp.sigma, 1e-10, "sigma")
        close(cn.estimator.q, cp.estimator.q, 1e-10, "estimated q")
        close(cn.estimator.q_track, cp.estimator.q_track, 1e-10, "tracked q")
        assert cn.estimator.assembly_mode == cp.estimator.assembly_mode
        worst = max(worst, float(np.max(np.abs(cn.tau - cp.tau))))


@pytest.mark.parametrize("name", pc.builtin_robots())
def test_controller_keep_parity_builtin(name):
    """platform_wrench="keep" on every built-in robot: the controller step (estimate + law) at closed
    configurations near the reference, with a wide switching band (eps = 0.45, alpha = 2: sigma > 0
    and some g_i < 1 there) so that (24)/(27) + J^{T+}_g w_p and G are exercised away from the
    robots' own crossings; a constant reference with a nonzero planned platform acceleration."""
    factory = require_native()
    robot = get_robot(name)
    spec = build_spec(robot)
    n = robot.n
    rng = np.random.default_rng(4)
    q0 = robot.q_ref
    T = np.array([0.0, 1.0])
    rep = lambda x: np.tile(np.asarray(x, dtype=float), (2, 1))  # noqa: E731
    ref = (T, rep(q0[robot.idx_qa]), rep(np.zeros(n)), rep(0.3 * rng.standard_normal(n)), rep(np.zeros(n)),
           rep(rng.standard_normal(n)))
    params = dict(accept_residual=1e-3, tol=1e-9, bias_time=5e-3, band_scale=3.0)
    seen = set()
    for law in (1, 2, 3):
        for q in _states(robot, k=2):
            ctls = [k.controller(law, np.full(n, 1600.0), np.full(n, 80.0), 0.45, 2.0, np.linspace(-1, 1, n), ref,
                                 params, keep_platform=True) for k in (PythonKernels(spec), factory(spec))]
            for c in ctls:
                c.reset(q)
            qd_a = 0.01 * rng.standard_normal(n)
            q_a = q[robot.idx_qa]
            sp, sn = (c.step(0.0, q_a, qd_a) for c in ctls)
            assert sn == sp, f"status native {sn} python {sp}"
            if sp:
                continue
            cp, cn = ctls
            close(cn.sigma, cp.sigma, 1e-10, "sigma")
            close(cn.tau, cp.tau, 1e-10, f"tau ({name}, law {law})")
            seen.add(cp.sigma > 0)
    assert True in seen  # the simplified model (and its platform term) was used


def test_estimator_parity_gough_stewart():
    """The estimator on the 6-DoF robot along a random closed motion."""
    factory = require_native()
    robot = get_robot("gough_stewart")
    spec = build_spec(robot)
    P, Nk = PythonKernels(spec), factory(spec)
    params = dict(accept_residual=1e-3, tol=1e-9, bias_time=5e-3, band_scale=3.0)
    ep, en = (k.estimator(robot.eps, robot.alpha, True, **params) for k in (P, Nk))
    qs = random_closed_configs(robot, k=4, seed=7)
    ep.reset(qs[0])
    en.reset(qs[0])
    for i, q in enumerate(qs[1:] + qs[:1]):
        q_a = q[robot.idx_qa]
        qd_a = np.full(robot.n, 0.01)
        xd = np.zeros(robot.n)
        rp, rn = ep.estimate(q_a, qd_a, xd, 0.001 * (i + 1)), en.estimate(q_a, qd_a, xd, 0.001 * (i + 1))
        assert rp[0] == rn[0] and rp[2] == rn[2]
        close(en.q, ep.q, 1e-10, "q")
        close(en.v, ep.v, 1e-10, "v")
        close(en.v_track, ep.v_track, 1e-10, "v_track")


# ------------------------------------------------------------------ plant
def _plant_pair(robot, P, Nk, config):
    """The same plant (perturbed model, constraints) on both backends."""
    from parallel_ctc.simulation import Plant

    pub = Plant(robot, config, q0=robot.q_ref)
    kw = dict(dt=config.dt, nsub=pub.nsub, coulomb_velocity=config.coulomb_velocity,
              passive_friction=config.passive_friction, pin_radius=config.pin_radius,
              closure_stiffness=config.closure_stiffness, closure_damping=config.closure_damping,
              lam_rows=pub._lam_rows, leg_passive=pub._leg_passive)
    pp = P.plant(pin.Model(pub.model), pub.cms, pub.cds, **kw)
    pn = Nk.plant(pin.Model(pub.model), pub.cms, pub.cds, **kw)
    return pp, pn


@pytest.mark.parametrize("variant", ["rigid", "passive_friction", "elastic"])
@pytest.mark.parametrize("name", ["fivebar", "3rrr", "gough_stewart", "delta"])
def test_plant_periods(name, variant):
    """Ten control periods under constant torques: states and closure forces agree."""
    from parallel_ctc.simulation import PlantConfig

    factory = require_native()
    robot = get_robot(name)
    spec = build_spec(robot)
    P, Nk = PythonKernels(spec), factory(spec)
    extra = {"rigid": {}, "passive_friction": {"passive_friction": 0.3, "pin_radius": 0.01},
             "elastic": {"closure_stiffness": 1e5, "closure_damping": 50.0}}[variant]
    try:
        pp, pn = _plant_pair(robot, P, Nk, PlantConfig(**extra))
    except pc.DescriptionError as exc:  # a robot the rigid plant cannot simulate
        pytest.skip(str(exc))
    rng = np.random.default_rng(4)
    pp.reset(robot.q_ref)
    pn.reset(robot.q_ref)
    tau = 0.2 * rng.standard_normal(robot.n)
    for k in range(10):
        assert pn.period(tau) == pp.period(tau) == 0
        close(pn.q, pp.q, 1e-10, f"q after period {k}")
        close(pn.v, pp.v, 1e-9, f"v after period {k}")
        close(pn.lam, pp.lam, 1e-8, f"lambda after period {k}")
        close(pn.max_residual, pp.max_residual, 1e-9)


# ------------------------------------------------------------------ whole closed loop
def _kernel_plant(kern, robot, js, plant_cfg):
    """The plant kernel of ``kern`` set up as simulation.Plant does, reset at the plan's start."""
    from parallel_ctc.simulation import Plant

    pub = Plant(robot, plant_cfg, q0=js.q[0])
    kw = dict(dt=plant_cfg.dt, nsub=pub.nsub, coulomb_velocity=plant_cfg.coulomb_velocity,
              passive_friction=plant_cfg.passive_friction, pin_radius=plant_cfg.pin_radius,
              closure_stiffness=plant_cfg.closure_stiffness, closure_damping=plant_cfg.closure_damping,
              lam_rows=pub._lam_rows, leg_passive=pub._leg_passive)
    pl = kern.plant(pin.Model(pub.model), pub.cms, pub.cds, **kw)
    pl.reset(js.q[0])
    return pl


def _closed_loop(kern, robot, js, cfg, plant_cfg, law, keep=False):
    """The simulate loop on kernels: measure, controller step, saturation, plant period."""
    pl = _kernel_plant(kern, robot, js, plant_cfg)
    ctl = _controller(kern, law, js, cfg, robot, keep)
    lim = np.asarray(plant_cfg.torque_limit)
    Q, TAU, SIG = [], [], []
    status = 0
    for k in range(len(js.time)):
        t = k * plant_cfg.control_period
        q_a, qd_a = pl.q[robot.idx_qa].copy(), pl.v[robot.idx_a].copy()
        status = ctl.step(t, q_a, qd_a)
        if status:
            break
        tau = np.clip(ctl.tau, -lim, lim)
        Q.append(pl.q.copy())
        TAU.append(ctl.tau.copy())
        SIG.append(ctl.sigma)
        assert pl.period(tau) == 0
    return np.array(Q), np.array(TAU), np.array(SIG), status


@pytest.mark.slow
@pytest.mark.parametrize("law", [0, 1, 2, 3])
def test_closed_loop_paper_experiment(law):
    """The paper's 0.8 s crossing experiment on both backends, each law: the same outcome (same
    status, same number of periods; (27) and (27) + eta cross the Type-2 point and come back)
    and the same trajectories: configurations within 1e-9 (m, rad), sigma within 1e-9, commanded
    torques within 1e-6 relative to their size. Measured: 2e-11 rad; torques 5e-9 N m for the
    multi-model laws, 1e-7 relative for the CTC (20), whose commanded torque grows like
    1/delta to 5e4 N m at the singularity and amplifies the rounding differences of the
    estimate there (the plant saturates it at 8 N m either way)."""
    factory = require_native()
    robot, js, cfg, plant_cfg, _ = _paper()
    spec = build_spec(robot)
    Qp, Tp, Sp, sp = _closed_loop(PythonKernels(spec), robot, js, cfg, plant_cfg, law)
    Qn, Tn, Sn, sn = _closed_loop(factory(spec), robot, js, cfg, plant_cfg, law)
    assert sn == sp and len(Qn) == len(Qp), f"outcome native {sn} at {len(Qn)} python {sp} at {len(Qp)}"
    assert np.max(np.abs(Qn - Qp)) <= 1e-9
    assert np.max(np.abs(Tn - Tp) / np.maximum(1.0, np.abs(Tp))) <= 1e-6
    assert np.max(np.abs(Sn - Sp)) <= 1e-9
    if law:
        # the crossing happened: the platform went through the Type-2 point and back
        x = Qn[:, robot.idx_qx]
        assert x[:, 1].min() < X_T2 < x[:, 1].max()


@pytest.mark.slow
@pytest.mark.parametrize("law, keep", [(0, False), (2, False), (2, True)])
def test_run_periods_is_the_loop_in_cpp(law, keep):
    """kern.run_periods (the whole loop in C++) gives exactly the native step-by-step loop (same
    operations: bit for bit) and the Python loop within the closed-loop tolerances above."""
    factory = require_native()
    robot, js, cfg, plant_cfg, _ = _paper()
    spec = build_spec(robot)
    Nk = factory(spec)
    Qs, Ts, Ss, ss = _closed_loop(Nk, robot, js, cfg, plant_cfg, law, keep)
    Qp, Tp, _, sp = _closed_loop(PythonKernels(spec), robot, js, cfg, plant_cfg, law, keep)
    pl = _kernel_plant(Nk, robot, js, plant_cfg)
    ctl = _controller(Nk, law, js, cfg, robot, keep)
    N = len(js.time)
    logs, k, status = [], 0, (0, 0)
    while k < N:  # in chunks, as a caller reporting progress would
        rows, cs, ps, log = Nk.run_periods(ctl, pl, plant_cfg.control_period, k, min(k + 100, N),
                                           plant_cfg.torque_limit, last_is_final=min(k + 100, N) == N)
        logs.append({key: np.array(val) for key, val in log.items()})
        k += rows
        if cs or ps:
            status = (cs, ps)
            break
    Q = np.concatenate([g["q"] for g in logs])
    T = np.concatenate([g["tau_c"] for g in logs])
    S = np.concatenate([g["sigma"] for g in logs])
    assert status == (ss, 0) and len(Q) == len(Qs) == len(Qp)
    np.testing.assert_array_equal(Q, Qs)
    np.testing.assert_array_equal(T, Ts)
    np.testing.assert_array_equal(S, Ss)
    assert np.max(np.abs(Q - Qp)) <= 1e-9
    assert np.max(np.abs(T - Tp) / np.maximum(1.0, np.abs(Tp))) <= 1e-6
    tau_a = np.concatenate([g["tau_a"] for g in logs])
    lim = np.asarray(plant_cfg.torque_limit)
    np.testing.assert_array_equal(tau_a, np.clip(T, -lim, lim))
    np.testing.assert_array_equal(np.concatenate([g["sat"] for g in logs]).astype(bool), np.any(np.abs(T) > lim, axis=1))


@pytest.mark.parametrize("law, keep", [(0, False), (2, False), (2, True)])
def test_python_run_periods_is_the_step_loop(law, keep):
    """PythonKernels.run_periods, the reference of the C++ loop, gives bit for bit the step-by-step
    loop on the Python kernels (measure, step, clip, period), in chunks as in one call; the log
    rows are the step's (tau_a the clipped tau_c, sat where |tau_c| > limit, q_est the estimate)."""
    robot, js, cfg, plant_cfg, _ = _paper()
    kern = PythonKernels(build_spec(robot))
    Qs, Ts, Ss, ss = _closed_loop(kern, robot, js, cfg, plant_cfg, law, keep)
    N = len(js.time)
    for chunk in (100, N):
        pl = _kernel_plant(kern, robot, js, plant_cfg)
        ctl = _controller(kern, law, js, cfg, robot, keep)
        logs, k, status = [], 0, (0, 0)
        while k < N:
            out = kern.run_periods(ctl, pl, plant_cfg.control_period, k, min(k + chunk, N),
                                   plant_cfg.torque_limit, last_is_final=min(k + chunk, N) == N)
            logs.append(out.log)
            k += out.rows
            if out.controller_status or out.plant_status:
                status = (out.controller_status, out.plant_status)
                break
        log = {key: np.concatenate([g[key] for g in logs]) for key in logs[0]}
        assert status == (ss, 0) and len(log["q"]) == len(Qs)
        np.testing.assert_array_equal(log["q"], Qs)
        np.testing.assert_array_equal(log["tau_c"], Ts)
        np.testing.assert_array_equal(log["sigma"], Ss)
        lim = np.asarray(plant_cfg.torque_limit)
        np.testing.assert_array_equal(log["tau_a"], np.clip(Ts, -lim, lim))
        np.testing.assert_array_equal(log["sat"].astype(bool), np.any(np.abs(Ts) > lim, axis=1))
        assert np.all(np.isfinite(log["q_est"])) and log["q_est"].shape == log["q"].shape


def _rss_bytes():
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs /proc (Linux)")
def test_no_memory_growth_over_many_periods():
    """The C++ controller step and plant period allocate nothing that outlives a call: the resident
    memory does not grow over 6000 periods after a warm-up (a leak of 400 bytes per period would
    show as 2.4 MB)."""
    factory = require_native()
    robot, js, cfg, plant_cfg, _ = _paper()
    Nk = factory(build_spec(robot))
    pl = _kernel_plant(Nk, robot, js, plant_cfg)
    ctl = _controller(Nk, 2, js, cfg, robot)
    N = len(js.time)

    def runs(k):
        for _ in range(k):
            ctl.reset(js.q[0])
            pl.reset(js.q[0])
            rows, cs, ps, _ = Nk.run_periods(ctl, pl, plant_cfg.control_period, 0, N, plant_cfg.torque_limit)
            assert rows == N and cs == ps == 0

    runs(2)
    before = _rss_bytes()
    runs(max(1, 6000 // N))
    growth = _rss_bytes() - before
    assert growth < 2_400_000, f"resident memory grew by {growth / 1e6:.2f} MB"
