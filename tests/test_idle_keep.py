"""idle: keep against an independent computation on the unlocked tree (tests/data/idle/, its generate.py).

The fixtures' idle motions carry inertia (welded end bodies turning about the cut axis, a rod
with a moment of inertia about its own axis, six rods of a six-DoF leg). With ``idle: keep``
nothing is locked and the package's inverse dynamics must satisfy the equations of motion of
the unlocked mechanism written here from plain Pinocchio (crba, rnea, RigidConstraintModel
Jacobians): ``M a + h - S tau`` in the range of the closure Jacobian's transpose, and, where
M is invertible (the six-DoF leg), Pinocchio's constrained forward dynamics fed the package's
tau returns the package's accelerations. With ``idle: lock`` the loader measures the inertia
and forces along each motion and warns with the figures; the lock's torques differ from the
exact ones by amounts reported here against the measured inertia.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

import parallel_ctc as pc
from parallel_ctc.description.idle import FORCE_RTOL, INERTIA_RTOL, IdleMotionWarning
from parallel_ctc.dynamics import general_model, inverse_dynamics, simplified_model, state_from_platform, wrenches
from parallel_ctc.kinematics import idle_directions

DATA = Path(__file__).resolve().parent / "data" / "idle"
NAMES = ("weld_inertia_fivebar", "rod_leg", "rod_hexa")
_CACHE: dict = {}


def load(name: str, policy: str) -> pc.ParallelRobot:
    """The fixture with ``idle: lock`` or ``idle: keep`` (Python backend), cached; its YAML is written
    with the policy into a temporary folder (the URDF path made absolute)."""
    key = (name, policy)
    if key not in _CACHE:
        text = (DATA / f"{name}.yaml").read_text().replace(f"urdf: {name}.urdf", f"urdf: {DATA / name}.urdf")
        folder = Path(tempfile.mkdtemp(prefix="idle_keep_"))
        (folder / f"{name}.yaml").write_text(text + f"idle: {policy}\n")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdleMotionWarning)
            _CACHE[key] = pc.load_robot(folder / f"{name}.yaml", backend="python")
    return _CACHE[key]


def poses(robot):
    """Closed configurations: the reference and two nearby platform poses (IGM from the reference)."""
    data = robot.create_data()
    x0 = robot.platform_coordinates(robot.q_ref)
    steps = [np.zeros(robot.n), np.full(robot.n, 0.01), np.linspace(0.01, -0.01, robot.n)]
    return [pc.inverse_geometry(robot, data, x0 + s, guess=robot.q_ref) for s in steps]


# ------------------------------------------------------------------------ the independent equations of motion
def constraint_models(robot, model):
    """Pinocchio constraint models of the robot's closures on the unlocked tree (all rows: 3 or 6)."""
    cms = []
    for c in robot.closures:
        f1, f2 = model.frames[c.frame1_id], model.frames[c.frame2_id]
        kind = pin.ContactType.CONTACT_6D if c.kind == "frame" else pin.ContactType.CONTACT_3D
        cms.append(pin.RigidConstraintModel(kind, model, f1.parentJoint, f1.placement, f2.parentJoint, f2.placement,
                                            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED))
    return cms


def motion_residual(robot, q, v, a, tau):
    """(|M a + h - S tau - K^T lambda|_min, |M a + h - S tau|, |K a + Kdot v|) on the unlocked tree,
    from plain Pinocchio: lambda by least squares, the closure acceleration from the constraint data."""
    model = robot.model
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.rnea(model, data, q, v, np.zeros(model.nv))
    cms = constraint_models(robot, model)
    pin.computeJointJacobians(model, data, q)
    Ks = []
    for cm in cms:
        cd = cm.createData()
        cm.calc(model, data, cd)
        Ks.append(pin.getConstraintJacobian(model, data, cm, cd))
    K = np.vstack(Ks)
    St = np.zeros(model.nv)
    St[robot.idx_a] = tau
    res = M @ a + h - St
    lam = np.linalg.lstsq(K.T, res, rcond=1e-12)[0]
    # closure acceleration: classical accelerations of the closure frames (LOCAL_WORLD_ALIGNED)
    pin.forwardKinematics(model, data, q, v, a)
    acc = []
    for c in robot.closures:
        a1 = pin.getFrameClassicalAcceleration(model, data, c.frame1_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        a2 = pin.getFrameClassicalAcceleration(model, data, c.frame2_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        acc.append((a1.linear - a2.linear) if c.kind == "point" else (a1 - a2).vector[list(c.rows)])
    return (float(np.abs(res - K.T @ lam).max()), float(np.abs(res).max()),
            float(np.abs(np.concatenate(acc)).max()))


def random_state(robot, data, q, rng, idle_rate=0.0):
    scale = np.where(robot.platform_is_rotation, 1.0, robot.characteristic_length)
    xd, xdd = rng.uniform(-1, 1, robot.n) * scale, 10 * rng.uniform(-1, 1, robot.n) * scale
    Z = idle_directions(robot, data, q)
    v_idle = Z @ np.full(Z.shape[1], idle_rate)
    v, a = state_from_platform(robot, data, q, xd, xdd, v_idle=v_idle)
    return xd, xdd, v, a


@pytest.mark.parametrize("name", NAMES)
def test_keep_satisfies_the_unlocked_equations_of_motion(name):
    r = load(name, "keep")
    assert all(m.kept for m in r.idle_motions) and r.nc == r.m + r.n - len(r.idle_motions)
    data = r.create_data()
    rng = np.random.default_rng(11)
    for q in poses(r):
        for rate in (0.0, 3.0):  # at rest along the idle motions, and spinning
            _, _, v, a = random_state(r, data, q, rng, rate)
            tau = inverse_dynamics(r, data, q, v, a)
            off, size, closure = motion_residual(r, q, v, a, tau)
            assert size > 1e-3  # real forces, not a vacuous zero
            assert off < 1e-10 * size, (off, size)
            assert closure < 1e-9


def test_keep_agrees_with_pinocchio_constrained_forward_dynamics():
    """The six-DoF leg has an invertible M: Pinocchio's constraintDynamics, fed the package's tau on
    the unlocked tree, returns the package's accelerations (idle ones included)."""
    r = load("rod_hexa", "keep")
    model = r.model
    pdata = model.createData()
    cms = constraint_models(r, model)
    cds = [cm.createData() for cm in cms]
    pin.initConstraintDynamics(model, pdata, cms, cds)
    prox = pin.ProximalSettings(1e-14, 1e-12, 100)
    data = r.create_data()
    rng = np.random.default_rng(5)
    for q in poses(r):
        _, _, v, a = random_state(r, data, q, rng, 2.0)
        tau = inverse_dynamics(r, data, q, v, a)
        tau_full = np.zeros(model.nv)
        tau_full[r.idx_a] = tau
        ddq = pin.constraintDynamics(model, pdata, q, v, tau_full, cms, cds, prox)
        assert_allclose(ddq, a, atol=1e-7 * np.abs(a).max())


@pytest.mark.parametrize("name", NAMES)
def test_keep_general_and_simplified_models_are_consistent(name):
    r = load(name, "keep")
    data = r.create_data()
    rng = np.random.default_rng(2)
    q = poses(r)[1]
    _, xdd, v, a = random_state(r, data, q, rng, 1.0)
    tau = inverse_dynamics(r, data, q, v, a)
    gm = general_model(r, data, q, v=v)
    assert_allclose(gm.torque(a[r.idx_a]), tau, rtol=1e-9, atol=1e-12)
    sm = simplified_model(r, data, q, v, xdd)  # (21) at the plan's platform acceleration: w_b
    assert_allclose(sm.torque(a[r.idx_a]), wrenches(r, data, q, v, a).w_b, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_keep_kinematics_equal_the_locked_ones(name):
    """First-order kinematics do not depend on the idle motions: J_inv and delta of keep and lock agree."""
    k, lk = load(name, "keep"), load(name, "lock")
    dk, dl = k.create_data(), lk.create_data()
    for qk in poses(k)[:2]:
        x = k.platform_coordinates(qk)
        ql = pc.inverse_geometry(lk, dl, x, guess=lk.q_ref)
        rk, rl = pc.analyze(k, dk, qk), pc.analyze(lk, dl, ql)
        assert rk.singularity == rl.singularity == "none"
        assert_allclose(rk.J_inv, rl.J_inv, rtol=1e-8, atol=1e-9)
        assert_allclose(rk.delta, rl.delta, atol=1e-9)


# ------------------------------------------------------------------------ lock: measured, warned, compared
def test_the_loader_measures_the_welded_inertia_in_closed_form():
    """Both end bodies turn with the unit motion (e1, e2) = (1, 1) / sqrt 2 at 1 / sqrt 2 rad/s each:
    z^T M z = (I_1 + I_2) / 2 with I_1 = 2e-3, I_2 = 1e-3 kg m^2 (generate.py)."""
    (m,) = load("weld_inertia_fivebar", "lock").idle_motions
    assert_allclose(m.inertia, 1.5e-3, rtol=1e-12)
    assert m.relative_inertia > INERTIA_RTOL and not m.negligible and not m.kept
    assert m.force_fraction > FORCE_RTOL


def test_lock_warns_with_the_figures():
    with pytest.warns(IdleMotionWarning) as info:
        pc.load_robot(DATA / "weld_inertia_fivebar.yaml")
    msg = str(info[0].message)
    assert "[e1, e2] locked at e1" in msg and "z^T M z = 0.0015 kg m^2" in msg and "idle: keep" in msg
    assert "% of the passive joint forces" in msg


def test_thin_rods_are_negligible_and_load_without_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdleMotionWarning)
        warnings.simplefilter("ignore", UserWarning)  # its missing rod meshes
        r = pc.load_robot(Path(__file__).resolve().parent / "data" / "cad" / "rod_fivebar.yaml")
    assert all(m.negligible and m.inertia == 0.0 for m in r.idle_motions)


@pytest.mark.parametrize("name", NAMES)
def test_lock_against_keep_torques_and_the_measured_inertia(name, capsys):
    """The lock's tau for one platform motion, against the exact (keep) one: it differs where the
    idle motion carries inertia or force (printed with the measured figures: run with -s), and the
    lock's tau does not satisfy the unlocked equations of motion at the keep state."""
    k, lk = load(name, "keep"), load(name, "lock")
    dk, dl = k.create_data(), lk.create_data()
    rng = np.random.default_rng(7)
    qk = poses(k)[1]
    xd, xdd, v, a = random_state(k, dk, qk, rng)
    tau_keep = inverse_dynamics(k, dk, qk, v, a)
    ql = pc.inverse_geometry(lk, dl, k.platform_coordinates(qk), guess=lk.q_ref)
    vl, al = state_from_platform(lk, dl, ql, xd, xdd)
    tau_lock = inverse_dynamics(lk, dl, ql, vl, al)
    rel = float(np.abs(tau_lock - tau_keep).max() / np.abs(tau_keep).max())
    off, size, _ = motion_residual(k, qk, v, a, tau_lock)
    figures = "; ".join(m.figures() for m in lk.idle_motions)
    with capsys.disabled():
        print(f"\n{name}: |tau_lock - tau_keep| / |tau_keep| = {rel:.3e}; lock residual {off / size:.2e}; {figures}")
    worst = max(m.relative_inertia for m in lk.idle_motions)
    assert worst > INERTIA_RTOL  # every fixture's motions carry inertia
    assert rel > 1e-7 and off > 1e-8 * size  # so the lock is measurably not exact


# ------------------------------------------------------------------------ the lock never makes up a leg singularity
def test_the_lock_is_chosen_away_from_a_made_up_leg_singularity():
    """rod_leg's spin has its largest part on a_x at the reference, a part that vanishes as the elbow
    opens (about 1e-3 at (-0.05, 0.05) m): locking a_x there leaves K_d nearly rank deficient. The
    loader locks c_x (constant part 0.5) and the locked robot is regular there."""
    k, lk = load("rod_leg", "keep"), load("rod_leg", "lock")
    assert [m.locked_joint for m in lk.idle_motions] == ["c_x", "c_z"]
    assert min(m.lock_margin for m in lk.idle_motions) >= 0.49
    dk = k.create_data()
    q = pc.inverse_geometry(k, dk, [-0.05, 0.05], guess=k.q_ref)
    Kd = pc.closure_jacobian(k, dk, q)[:, k.idx_d]
    names = list(k.passive_joints_v)

    def ratio(locked):
        s = np.linalg.svd(np.delete(Kd, [names.index(j) for j in locked], axis=1), compute_uv=False)
        return s[-1] / s[0]

    s_full = np.linalg.svd(Kd, compute_uv=False)
    assert s_full[-3] / s_full[0] > 1e-2  # the unlocked mechanism: rank m - 2 only (two idle motions), no leg singularity
    assert ratio(["a_x", "c_z"]) < 2e-3  # the largest-at-reference lock: nearly a leg singularity
    assert ratio(["c_x", "c_z"]) > 1e-2
    dl = lk.create_data()
    ql = pc.inverse_geometry(lk, dl, [-0.05, 0.05], guess=lk.q_ref)
    assert pc.analyze(lk, dl, ql).singularity == "none"


# ------------------------------------------------------------------------ backends and reports
def test_native_backend_refuses_keep_naming_the_python_backend():
    r = load("weld_inertia_fivebar", "keep")
    with pytest.raises(pc.InvalidInputError, match=r"idle: keep.*--backend python"):
        r.create_data(backend="native")
    assert r.create_data(backend="auto").kernels.backend == "python"


def test_v_idle_must_lie_along_the_idle_motions():
    r = load("weld_inertia_fivebar", "keep")
    data = r.create_data()
    bad = np.zeros(r.model.nv)
    bad[r.idx_a[0]] = 1.0
    with pytest.raises(pc.InvalidInputError, match="v_idle must be a tree velocity along the idle motions"):
        state_from_platform(r, data, r.q_ref, np.zeros(2), np.zeros(2), v_idle=bad)


def test_summary_names_the_kept_motions():
    r = load("weld_inertia_fivebar", "keep")
    assert "idle motion of [e1, e2]: kept (z^T M z = 0.0015 kg m^2" in r.summary()


def test_fixtures_are_what_the_generator_writes():
    import importlib.util

    spec = importlib.util.spec_from_file_location("idle_generate", DATA / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    for name, text in gen.FILES.items():
        assert (DATA / name).read_text() == text, f"{name} differs from tests/data/idle/generate.py's output"


# ------------------------------------------------------------------------ simulation
def _crossing_run(robot):
    """A planned 0.6 s crossing of the five-bar's Type-2 line under (27), planned on ``robot`` itself."""
    waypoints = [(0.0, [0.0, 0.15], "rest"), (0.4, [0.0, 0.085], "cross"), (0.6, [0.0, 0.02], "rest")]
    js = pc.plan_crossing(robot, waypoints, criterion="wrench").sample(np.arange(0.0, 0.6 + 1e-9, 1e-3))
    ctrl = pc.make_controller("overconstraint_free", robot, pc.Reference.from_joint_trajectory(js),
                              pc.ControllerConfig.critically_damped(robot.n, omega=40.0))
    return pc.simulate(robot, ctrl, js, config=pc.PlantConfig())


def load_cad(name: str, policy: str) -> pc.ParallelRobot:
    key = ("cad", name, policy)
    if key not in _CACHE:
        cad = Path(__file__).resolve().parent / "data" / "cad"
        folder = Path(tempfile.mkdtemp(prefix="idle_keep_"))
        (folder / name).write_text((cad / name).read_text() + f"idle: {policy}\nurdf: {cad / name.replace('.yaml', '.urdf')}\n")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # the rods' missing meshes
            _CACHE[key] = pc.load_robot(folder / name, backend="python")
    return _CACHE[key]


def test_a_kept_massless_spin_simulates_as_the_locked_robot():
    """The rod five-bar's spins carry no inertia: kept (held at zero rate by the plant) or locked, the
    closed-loop crossing is the same run (actuated angles and torques to 1e-9)."""
    runs = [_crossing_run(load_cad("rod_fivebar.yaml", p)) for p in ("lock", "keep")]
    for res in runs:
        s = res.summary()
        assert s["crossed"] and s["assembly_modes"] == [-1, 1], s
    assert_allclose(runs[1].q_a, runs[0].q_a, atol=1e-9)
    assert_allclose(runs[1].tau_applied, runs[0].tau_applied, atol=1e-7)


def test_kept_inertia_changes_the_closed_loop_run():
    """The welded five-bar with inertia on its end bodies: the kept and the locked robots are
    different plants; both cross, with different torques (the lock's a wrong model of the robot)."""
    runs = [_crossing_run(load("weld_inertia_fivebar", p)) for p in ("lock", "keep")]
    for res in runs:
        assert res.summary()["crossed"]
    peak = [float(np.abs(res.tau_applied).max()) for res in runs]
    assert abs(peak[0] - peak[1]) > 0.1 * peak[1], peak


def test_a_lock_with_a_small_margin_is_warned(monkeypatch):
    """rod_leg's best locks keep 0.5 and 0.71 of their motions; with the threshold raised above 0.5
    the loader names the first motion, its best joint and its margin."""
    import parallel_ctc.description.idle as idle

    monkeypatch.setattr(idle, "LOCK_MARGIN_TOL", 0.6)
    with pytest.warns(IdleMotionWarning, match=r"\(best c_x: 0\.5\) keeps a part above 0\.6 .* leg singularity"), \
            pytest.warns(IdleMotionWarning, match="not negligible"):  # rod_leg's lock is also measured (its own test)
        pc.load_robot(DATA / "rod_leg.yaml")


def test_a_leg_singularity_made_up_by_the_lock_is_checked_against_the_unlocked_mechanism():
    """rod_elbow_fivebar: the spin's part on the locked a_x is cos(elbow + 45 deg) up to a factor, zero
    on a curve of the workspace. At a pose on it (found by bisection on the unlocked tree's idle
    direction) K_d of the locked tree is singular, the mechanism's is not: analyze reports the
    mechanism's status and J_inv (those of idle: keep) with a hint, not 'leg'."""
    k, lk = load("rod_elbow_fivebar", "keep"), load("rod_elbow_fivebar", "lock")
    assert [m.locked_joint for m in lk.idle_motions] == ["a_x"]
    dk, dl = k.create_data(), lk.create_data()
    names = list(k.passive_joints_v)

    def part(x):  # the spin's a_x rate over its a_y rate, on the unlocked tree
        q = pc.inverse_geometry(k, dk, x, guess=k.q_ref)
        _, _, Vt = np.linalg.svd(pc.closure_jacobian(k, dk, q)[:, k.idx_d])
        return Vt[-1, names.index("a_x")] / Vt[-1, names.index("a_y")]

    a, b = np.array([0.03, 0.08]), np.array([0.05, 0.08])
    assert part(a) * part(b) < 0
    for _ in range(60):
        mid = 0.5 * (a + b)
        a, b = (mid, b) if part(mid) * part(a) > 0 else (a, mid)
    x = 0.5 * (a + b)
    ql = pc.inverse_geometry(lk, dl, x, guess=lk.q_ref)
    rep = pc.analyze(lk, dl, ql)
    s = np.linalg.svd(rep.K_d, compute_uv=False)
    assert s[-1] < 1e-9 * s[0]  # the locked tree: a leg singularity
    s_full = np.linalg.svd(pc.closure_jacobian(k, dk, pc.inverse_geometry(k, dk, x, guess=k.q_ref))[:, k.idx_d],
                           compute_uv=False)
    assert s_full[-2] > 1e-2 * s_full[0]  # the mechanism: rank m - 1 (its idle spin), not singular
    assert rep.singularity == "none" and not rep.leg
    assert "the locked tree is leg-singular here but the mechanism is not" in rep.hint and "idle: keep" in rep.hint
    rk = pc.analyze(k, dk, pc.inverse_geometry(k, dk, x, guess=k.q_ref))
    assert_allclose(rep.J_inv, rk.J_inv, rtol=1e-8, atol=1e-9)


def test_v_idle_is_refused_where_no_idle_motion_is_kept():
    r = load("weld_inertia_fivebar", "lock")
    with pytest.raises(pc.InvalidInputError, match="keeps no idle motion"):
        state_from_platform(r, r.create_data(), r.q_ref, np.zeros(2), np.zeros(2), v_idle=np.zeros(r.model.nv))
