"""Tests of parallel_ctc.dynamics: w_b, w_p, (6), (17), (21), (9), (12), (13), G.

Every check compares against something computed another way: the DexTAR's closed-form
model (28)/(29) written here from the paper's parameters, Pinocchio's constrained
forward dynamics, the energy balance, or finite differences.

Notes on Pinocchio (see docs/dynamic-models.md):

- ``pin.constraintDynamics`` returns NaN when the tree mass matrix is singular, which
  the identified five-bar's massless distal links make it. For that robot the forward
  dynamics runs on a COPY of the model with a tiny armature (1e-9 and 2e-9 kg m^2) on
  the zero-inertia joints, and the two results are extrapolated linearly to zero
  armature (Richardson): the armature's own effect is linear in it (5.8e-6 rad/s^2 at
  1e-9), the extrapolated result matches to ~1e-9.
- ``constraintDynamics`` ignores the model's joint friction: it is fed ``tau - friction(v)``.
- Planar loops keep a redundant z row: proximal settings with mu > 0 are needed.
"""

from __future__ import annotations

import math
import types

import numpy as np
import pinocchio as pin
import pytest

from parallel_ctc import analyze, builtin_robots, forward_geometry, inverse_geometry, load_robot
from parallel_ctc import dynamics as dy
from parallel_ctc.errors import InvalidInputError, SingularityError
from parallel_ctc.geometry import closure_jacobian, closure_residual

# ---------------------------------------------------------------- the paper's DexTAR (section 4.1)
L_LINK = 0.09  # l_i (m)
A_BASE = 0.118  # a (m)
ZZ = np.array([0.0137, 0.0145])  # zz_1R, zz_2R (kg m^2)
FS = np.array([0.30, 0.37])  # fs_1, fs_2 (N m)
M_R = 0.51  # m_R (kg)
Y_SING = math.sqrt(L_LINK**2 - (L_LINK - A_BASE / 2) ** 2)  # Type-2 point on the y axis, 0.0844926 m
E_ROT = np.array([[0.0, -1.0], [1.0, 0.0]])  # rotation by +90 degrees in the plane
PROX = (1e-12, 1e-10, 50)  # ProximalSettings(accuracy, mu, max_iter)
ROBOTS = list(builtin_robots())  # every built-in robot, also one added later
TIGHT = 1e-14  # closure tolerance (m) of the test states, so that comparisons at 1e-11 are meaningful


def fivebar_closed_form(q_a, x, qd_a):
    """Closed-form J_inv, b' (eq. 16) and model (29) of the DexTAR, independent of Pinocchio.

    B_i = A_i + l (cos q_i, sin q_i); the closure |C - B_i|^2 = l^2 differentiated once
    gives A xd + B qd = 0 with A rows (C - B_i)^T and B_ii = -(C - B_i)^T E (B_i - A_i);
    differentiated twice it gives A xdd + B qdd = b with
    b_i = -|xd - Bd_i|^2 - qd_i^2 (C - B_i)^T (B_i - A_i).
    """
    base = np.array([[-A_BASE / 2, 0.0], [A_BASE / 2, 0.0]])
    C = np.asarray(x, dtype=float)
    Bp = base + L_LINK * np.column_stack([np.cos(q_a), np.sin(q_a)])
    A = C[None, :] - Bp
    Bm = np.diag([-(C - Bp[i]) @ E_ROT @ (Bp[i] - base[i]) for i in range(2)])
    J_inv = -np.linalg.solve(Bm, A)
    xd = np.linalg.solve(J_inv, qd_a)
    Bd = np.array([qd_a[i] * E_ROT @ (Bp[i] - base[i]) for i in range(2)])
    b = np.array([-np.sum((xd - Bd[i]) ** 2) - qd_a[i] ** 2 * (C - Bp[i]) @ (Bp[i] - base[i]) for i in range(2)])
    b_prime = np.linalg.solve(A, b)
    Jmt = np.linalg.inv(J_inv).T
    M = np.diag(ZZ) + Jmt @ (M_R * np.eye(2)) @ Jmt.T
    c = FS * np.sign(qd_a) + Jmt @ (M_R * b_prime)
    return types.SimpleNamespace(J_inv=J_inv, xd=xd, b_prime=b_prime, M=M, c=c, B_pts=Bp)


def fivebar_fgm_closed_form(q_a, elbow_ref):
    """Platform C of the five-bar for actuated angles q_a: intersection of the circles (B_i, l).

    ``elbow_ref`` picks the branch: the solution closest to it.
    """
    base = np.array([[-A_BASE / 2, 0.0], [A_BASE / 2, 0.0]])
    B1, B2 = base + L_LINK * np.column_stack([np.cos(q_a), np.sin(q_a)])
    mid, d = 0.5 * (B1 + B2), np.linalg.norm(B2 - B1)
    h = math.sqrt(L_LINK**2 - (d / 2) ** 2)
    nrm = E_ROT @ ((B2 - B1) / d)
    sols = [mid + h * nrm, mid - h * nrm]
    return min(sols, key=lambda s: np.linalg.norm(s - elbow_ref))


# ---------------------------------------------------------------- fixtures and helpers
@pytest.fixture(scope="module")
def robots():
    return {name: load_robot(name) for name in ROBOTS}


def massive_fivebar():
    """A fresh five-bar whose distal links carry mass (so f_d != 0 and the projection matters)."""
    r = load_robot("fivebar")
    model = pin.Model(r.model)
    for k, name in enumerate(("d1", "d2")):
        jid = model.getJointId(name)
        model.inertias[jid] = pin.Inertia(0.08 + 0.02 * k, np.array([0.045, 0.003, 0.0]), np.diag([1e-6, 6e-5, 6.2e-5]))
    return r.with_model(model)  # a new robot: its kernels (a native copy of the model among them) see the new inertias


def frictionless(name):
    r = load_robot(name)
    r.model.friction = np.zeros(r.model.nv)
    r.model.damping = np.zeros(r.model.nv)
    assert not np.any(r.model.friction)
    return r


def random_platform(robot, rng):
    """Platform coordinates near the reference pose, well away from singularities."""
    x0 = robot.platform_coordinates(robot.q_ref)
    if robot.name == "fivebar":
        return np.array([rng.uniform(-0.03, 0.03), rng.uniform(0.115, 0.15)])
    if robot.name == "3rrr":
        return x0 + np.concatenate([rng.uniform(-0.02, 0.02, 2), rng.uniform(-0.15, 0.15, 1)])
    if robot.name == "delta":
        return x0 + rng.uniform(-0.05, 0.05, 3)
    return x0 + np.concatenate([rng.uniform(-0.05, 0.05, 3), rng.uniform(-0.1, 0.1, 3)])


def random_state(robot, data, rng, *, acc=1.0):
    """A random closed state (q, v, a) away from singularities."""
    for _ in range(20):
        q = inverse_geometry(robot, data, random_platform(robot, rng), tol=TIGHT)
        kin = analyze(robot, data, q)
        if abs(kin.delta) > 2 * robot.alpha * robot.eps:
            v, a = dy.state_from_platform(robot, data, q, 0.3 * rng.standard_normal(robot.n), acc * rng.standard_normal(robot.n))
            return q, v, a
    raise AssertionError("no regular random state found")  # pragma: no cover


def singular_fivebar_q(robot, data):
    q = inverse_geometry(robot, data, [0.0, Y_SING])
    assert analyze(robot, data, q).singularity == "type2"
    return q


def platform_path(robot, q0, t, rng_dirs):
    """A smooth platform motion through q0 (t = 0): configuration q(t) (platform part), xd, xdd.

    Non-free-flyer: each platform coordinate follows amp_i sin(w_i t + p_i) - amp_i sin(p_i).
    Free-flyer: a screw motion q0 * exp(s(t) xi), local twist s' xi, acceleration s'' xi.
    """
    amp, w, ph, xi = rng_dirs
    dv = np.zeros(robot.model.nv)
    if robot.free_flyer:
        s, sd, sdd = amp[0] * math.sin(w[0] * t + ph[0]) - amp[0] * math.sin(ph[0]), amp[0] * w[0] * math.cos(w[0] * t + ph[0]), -amp[0] * w[0] ** 2 * math.sin(w[0] * t + ph[0])
        dv[robot.idx_x] = s * xi
        xd, xdd = sd * xi, sdd * xi
    else:
        dv[robot.idx_x] = amp * np.sin(w * t + ph) - amp * np.sin(ph)
        xd, xdd = amp * w * np.cos(w * t + ph), -amp * w**2 * np.sin(w * t + ph)
    return pin.integrate(robot.model, q0, dv), xd, xdd


def path_params(robot, rng):
    n = robot.n
    amp = 0.01 * np.ones(n)
    if robot.name == "3rrr":
        amp[2] = 0.1
    xi = rng.standard_normal(6) * np.array([0.05, 0.05, 0.05, 0.1, 0.1, 0.1]) if robot.free_flyer else None
    return amp, rng.uniform(2.0, 6.0, n), rng.uniform(0, 2 * np.pi, n), xi


def closed_on_path(robot, data, q_plat, guess):
    return inverse_geometry(robot, data, robot.platform_coordinates(q_plat), guess, tol=TIGHT)


def forward_accelerations(model, robot, q, v, tau):
    """Pinocchio's constrained forward dynamics on `model` (a copy with the closures), tau on q_a."""
    cms, cds = dy.pinocchio_constraints(robot, model)
    md = model.createData()
    pin.initConstraintDynamics(model, md, cms, cds)
    u = np.zeros(model.nv)
    u[robot.idx_a] = tau
    u -= dy.friction_forces(robot, v)  # constraintDynamics has no joint friction
    ddq = pin.constraintDynamics(model, md, q, v, u, cms, cds, pin.ProximalSettings(*PROX))
    return ddq.copy()


def plant_accelerations(robot, q, v, tau):
    """Forward dynamics; zero-inertia joints get an armature on copies, extrapolated to zero."""
    Mt = pin.crba(robot.model, robot.model.createData(), q)
    zero = np.diag(Mt) < 1e-12
    if not np.any(zero):
        return forward_accelerations(robot.model.copy(), robot, q, v, tau)
    out = []
    for arm in (1e-9, 2e-9):
        m = robot.model.copy()
        a = np.zeros(m.nv)
        a[zero] = arm
        m.armature = a
        out.append(forward_accelerations(m, robot, q, v, tau))
    return 2 * out[0] - out[1]


def kinetic_energy(robot, pin_data, q, v):
    """0.5 v^T M_t v with the full (symmetrised) tree mass matrix."""
    Mt = pin.crba(robot.model, pin_data, q)
    return 0.5 * v @ (np.triu(Mt) + np.triu(Mt, 1).T) @ v


def derivative(fun, t, h=1e-4):
    """d fun / dt by Richardson-extrapolated central differences (error O(h^4))."""
    d1 = (fun(t + h) - fun(t - h)) / (2 * h)
    d2 = (fun(t + 2 * h) - fun(t - 2 * h)) / (4 * h)
    return (4 * d1 - d2) / 3


def close(a, b, rtol, scale=None):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    s = max(np.max(np.abs(b)), 1e-300) if scale is None else scale
    err = np.max(np.abs(a - b)) / s
    assert err <= rtol, f"relative error {err:.3e} > {rtol:.1e}\n{a}\n{b}"


# ================================================================ five-bar: eq. (28)/(29)
def test_fivebar_urdf_carries_the_identified_parameters(robots):
    m = robots["fivebar"].model
    assert [m.names[i] for i in range(1, m.njoints)] == ["q1", "d1", "q2", "d2", "x", "y"]
    assert m.inertias[m.getJointId("q1")].inertia[2, 2] == pytest.approx(ZZ[0])
    assert m.inertias[m.getJointId("q2")].inertia[2, 2] == pytest.approx(ZZ[1])
    assert m.inertias[m.getJointId("y")].mass == pytest.approx(M_R)
    assert m.friction[robots["fivebar"].idx_a] == pytest.approx(FS)


def test_fivebar_general_model_equals_eq29(robots):
    r = robots["fivebar"]
    d = r.create_data()
    rng = np.random.default_rng(1)
    for _ in range(25):
        q, _, _ = random_state(r, d, rng)
        qd = rng.uniform(-3, 3, 2)
        gm = dy.general_model(r, d, q, qd)
        ref = fivebar_closed_form(r.actuated(q), r.platform_coordinates(q), qd)
        close(gm.kin.J_inv, ref.J_inv, 1e-11)
        close(gm.v[r.idx_x], ref.xd, 1e-11)
        close(gm.b_prime, ref.b_prime, 1e-9)
        close(gm.M, ref.M, 1e-11)
        close(gm.c, ref.c, 1e-10)
        # and tau = M qdd + c is the torque (6) of the same state
        qdd = rng.uniform(-20, 20, 2)
        v, a = dy.state_from_actuated(r, d, q, qd, qdd)
        close(gm.torque(qdd), dy.inverse_dynamics(r, d, q, v, a), 1e-10)


def test_fivebar_closed_form_b_prime_by_finite_difference():
    """The hand-derived b' of the helper is the derivative of xd along a motion at constant qd."""
    rng = np.random.default_rng(2)
    for _ in range(5):
        x0 = np.array([rng.uniform(-0.03, 0.03), rng.uniform(0.12, 0.15)])
        r = load_robot("fivebar")
        q = inverse_geometry(r, r.create_data(), x0, tol=TIGHT)
        q_a, qd = r.actuated(q), rng.uniform(-2, 2, 2)
        h = 1e-5

        def xd_at(t):
            qa_t = q_a + t * qd
            C = fivebar_fgm_closed_form(qa_t, x0)
            return fivebar_closed_form(qa_t, C, qd).xd

        close(fivebar_fgm_closed_form(q_a, x0), x0, 1e-12)
        fd = (xd_at(h) - xd_at(-h)) / (2 * h)
        close(fivebar_closed_form(q_a, x0, qd).b_prime, fd, 1e-6)


def test_fivebar_wrenches_are_eq28_terms(robots):
    """w_b = M_q qdd + c_q and w_p = m_R xdd exactly (eqs. 14, 15, 28; massless distal links)."""
    r = robots["fivebar"]
    d = r.create_data()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, v, a = random_state(r, d, rng, acc=5.0)
        w = dy.wrenches(r, d, q, v, a)
        assert np.all(w.f[r.idx_d] == 0.0)  # the distal links are massless and frictionless
        np.testing.assert_allclose(w.w_b, ZZ * a[r.idx_a] + FS * np.sign(v[r.idx_a]), rtol=0, atol=1e-14)
        np.testing.assert_allclose(w.w_p, M_R * a[r.idx_x], rtol=0, atol=1e-14)
        sm = dy.simplified_model(r, d, q, v, a[r.idx_x])
        np.testing.assert_allclose(sm.M_q, np.diag(ZZ), rtol=0, atol=1e-15)
        np.testing.assert_allclose(sm.c_q, FS * np.sign(v[r.idx_a]), rtol=0, atol=1e-15)


# ================================================================ round trip through the plant
@pytest.mark.parametrize("name", ROBOTS + ["fivebar_massive"])
def test_inverse_forward_round_trip(robots, name):
    r = massive_fivebar() if name == "fivebar_massive" else robots[name]
    d = r.create_data()
    rng = np.random.default_rng(4)
    if name == "gough_stewart":
        assert np.linalg.norm(r.model.gravity.linear) == pytest.approx(9.81)
    for _ in range(4):
        q, v, a = random_state(r, d, rng)
        tau = dy.inverse_dynamics(r, d, q, v, a)
        ddq = plant_accelerations(r, q, v, tau)
        close(ddq, a, 1e-8)
        # a wrong torque does not come back with the same accelerations
        ddq_bad = plant_accelerations(r, q, v, tau + 1e-3 * np.max(np.abs(tau)))
        assert np.max(np.abs(ddq_bad - a)) > 1e-5 * np.max(np.abs(a))


def test_massive_distal_links_use_the_projection():
    """With massive distal links f_d != 0: w_b is no longer M_q qdd + c_q of eq. (28),
    the simplified model still equals w_b of the state, and tau (6) = W^T f."""
    r = massive_fivebar()
    d = r.create_data()
    rng = np.random.default_rng(5)
    q, v, a = random_state(r, d, rng, acc=5.0)
    w = dy.wrenches(r, d, q, v, a)
    assert np.max(np.abs(w.f[r.idx_d])) > 1e-3
    np.testing.assert_allclose(w.kin.K_d.T @ w.lambda_d, w.f[r.idx_d], atol=1e-13)
    assert np.max(np.abs(w.w_b - (ZZ * a[r.idx_a] + FS * np.sign(v[r.idx_a])))) > 1e-3
    sm = dy.simplified_model(r, d, q, v, a[r.idx_x])
    close(sm.torque(a[r.idx_a]), w.w_b, 1e-12)
    gm = dy.general_model(r, d, q, v=v)
    close(dy.inverse_dynamics(r, d, q, v, a), gm.W.T @ w.f, 1e-12)


# ================================================================ identities of (6) and (17)
@pytest.mark.parametrize("name", ROBOTS + ["fivebar_massive"])
def test_tau_equals_W_transpose_f_and_M_is_spd(robots, name):
    r = massive_fivebar() if name == "fivebar_massive" else robots[name]
    d = r.create_data()
    rng = np.random.default_rng(6)
    for _ in range(4):
        q, v, a = random_state(r, d, rng)
        gm = dy.general_model(r, d, q, v=v)
        K = closure_jacobian(r, d, q)
        np.testing.assert_allclose(K @ gm.W, 0.0, atol=1e-12)
        np.testing.assert_allclose(gm.W[r.idx_a], np.eye(r.n), atol=0)
        np.testing.assert_allclose(K @ gm.a0, -dy.closure_drift(r, d, q, v), atol=1e-10 * (1 + np.max(np.abs(gm.a0))))
        f = dy.tree_forces(r, d, q, v, a)
        tau = dy.inverse_dynamics(r, d, q, v, a)
        close(tau, gm.W.T @ f, 1e-11)
        close(gm.torque(a[r.idx_a]), tau, 1e-10)
        # M built column by column from (6) (not from W^T M_t W): symmetric and equal to M
        qd = v[r.idx_a]
        c6 = dy.inverse_dynamics(r, d, q, *dy.state_from_actuated(r, d, q, qd, np.zeros(r.n)))
        cols = [dy.inverse_dynamics(r, d, q, *dy.state_from_actuated(r, d, q, qd, e)) - c6 for e in np.eye(r.n)]
        M6 = np.column_stack(cols)
        close(M6, M6.T, 1e-9)
        close(gm.M, M6, 1e-9)
        close(gm.c, c6, 1e-9)
        assert np.min(np.linalg.eigvalsh(gm.M)) > 0


def _state_on_path(r, d, q0, params, t, guess):
    """Closed (q, v, a) at time t of the smooth platform path used by the energy tests."""
    qp, xd, xdd = platform_path(r, q0, t, params)
    q = closed_on_path(r, d, qp, guess)
    v, a = dy.state_from_platform(r, d, q, xd, xdd)
    return q, v, a


@pytest.mark.parametrize("name", ROBOTS)
def test_energy_balance(name):
    """Frictionless: d/dt (0.5 v^T M_t v + V) = tau . qd_a along a smooth motion (central difference)."""
    r = frictionless(name)
    d = r.create_data()
    md = r.model.createData()
    rng = np.random.default_rng(7)
    q0, _, _ = random_state(r, d, rng)
    params = path_params(r, rng)

    def energy(t, guess):
        q, v, a = _state_on_path(r, d, q0, params, t, guess)
        return kinetic_energy(r, md, q, v) + pin.computePotentialEnergy(r.model, md, q), q, v, a

    for t in (0.0, 0.13, 0.31):
        _, q, v, a = energy(t, q0)
        tau = dy.inverse_dynamics(r, d, q, v, a)
        power = tau @ v[r.idx_a]
        dE = derivative(lambda s: energy(s, q)[0], t)
        scale = np.sum(np.abs(tau * v[r.idx_a]))
        assert abs(dE - power) <= 1e-7 * scale, (dE, power)
        if name == "gough_stewart":  # gravity does work here: a kinetic-only balance would fail
            dV = derivative(lambda s: pin.computePotentialEnergy(r.model, md, energy(s, q)[1]), t)
            assert abs(dV) > 1e-2 * scale


def test_energy_with_coulomb_friction_dissipation(robots):
    """Identified five-bar: d/dt T = tau . qd - fs . |qd| (the actuated Coulomb friction dissipates)."""
    r = robots["fivebar"]
    d = r.create_data()
    md = r.model.createData()
    rng = np.random.default_rng(8)
    q0, _, _ = random_state(r, d, rng)
    params = path_params(r, rng)

    def kinetic(t, guess):
        q, v, a = _state_on_path(r, d, q0, params, t, guess)
        return kinetic_energy(r, md, q, v), q, v, a

    _, q, v, a = kinetic(0.05, q0)
    qd = v[r.idx_a]
    tau = dy.inverse_dynamics(r, d, q, v, a)
    power = tau @ qd - FS @ np.abs(qd)
    dT = derivative(lambda s: kinetic(s, q)[0], 0.05)
    assert abs(dT - power) <= 1e-7 * np.sum(np.abs(tau * qd))
    assert abs(dT - tau @ qd) > 0.1 * np.sum(np.abs(tau * qd))  # the friction term matters


# ================================================================ at the exact Type-2 singularity
def test_simplified_model_finite_and_general_model_undefined_at_type2(robots):
    for r in (robots["fivebar"], massive_fivebar()):
        d = r.create_data()
        q = singular_fivebar_q(r, d)
        v, a = dy.state_from_platform(r, d, q, [0.2, 0.0], [0.0, 0.0])
        sm = dy.simplified_model(r, d, q, v, np.zeros(2))
        assert np.all(np.isfinite(sm.M_q)) and np.all(np.isfinite(sm.c_q))
        assert np.max(np.abs(sm.M_q)) < 1.0 and np.max(np.abs(sm.c_q)) < 10.0
        w = dy.wrenches(r, d, q, v, a)
        close(sm.torque(a[r.idx_a]), w.w_b, 1e-12)
        if r.model.inertias[r.model.getJointId("d1")].mass == 0:
            np.testing.assert_allclose(sm.M_q, np.diag(ZZ), atol=1e-15)
        with pytest.raises(SingularityError, match=r"inverse dynamic model \(6\) is undefined at a Type-2"):
            dy.inverse_dynamics(r, d, q, v, a)
        with pytest.raises(SingularityError, match=r"general model \(17\) is undefined"):
            dy.general_model(r, d, q, v[r.idx_a])
        with pytest.raises(SingularityError, match=r"from the actuators \(Type-2 singularity\).*condition number"):
            dy.state_from_actuated(r, d, q, v[r.idx_a], a[r.idx_a])
    # 1e-8 m away the actuated-side state is defined again (|delta| ~ 1e-7)
    q = inverse_geometry(r, d, [0.0, Y_SING + 1e-8], tol=TIGHT)
    assert analyze(r, d, q).singularity == "near_type2"  # defined, but within eps of the locus
    v, _ = dy.state_from_actuated(r, d, q, [1.0, 0.5], [0.0, 0.0])
    assert np.all(np.isfinite(v))


def test_simplified_model_smooth_through_the_singularity(robots):
    """M_q, c_q along y through the Type-2 point with the massive variant: bounded increments."""
    r = massive_fivebar()
    d = r.create_data()
    q = inverse_geometry(r, d, [0.0, Y_SING - 0.01])
    prev = None
    steps = []
    for y in np.linspace(Y_SING - 0.01, Y_SING + 0.01, 201):
        q = inverse_geometry(r, d, [0.0, y], q)
        v, _ = dy.state_from_platform(r, d, q, [0.1, 0.05], [0.0, 0.0])
        sm = dy.simplified_model(r, d, q, v, np.zeros(2))
        cur = np.concatenate([sm.M_q.ravel(), sm.c_q])
        assert np.all(np.isfinite(cur))
        if prev is not None:
            steps.append(np.max(np.abs(cur - prev)))
        prev = cur
    assert max(steps) < 5 * np.median(steps) + 1e-12


# ================================================================ G, section 3.3
def _path_through_singularity(r, d, n):
    out = []
    q = inverse_geometry(r, d, [0.0, Y_SING - 0.03])
    for y in np.linspace(Y_SING - 0.03, Y_SING + 0.03, n):
        q = inverse_geometry(r, d, [0.0, y], q)
        out.append(analyze(r, d, q))
    return out


def test_G_identity_far_projector_near(robots):
    r = robots["fivebar"]
    d = r.create_data()
    kins = _path_through_singularity(r, d, 241)
    n_far = n_near = n_mid = 0
    for kin in kins:
        G = dy.projector_G(r, kin)
        if abs(kin.delta) >= r.alpha * r.eps:
            assert np.array_equal(G, np.eye(2))
            n_far += 1
        elif abs(kin.delta) < r.eps:
            n_near += 1
            np.testing.assert_allclose(G @ G, G, atol=1e-12)
            np.testing.assert_allclose(G, G.T, atol=1e-15)
            assert np.linalg.matrix_rank(G, tol=1e-9) == 1
            # the removed torque direction is the one of the uncontrollable motion: J_inv t_s
            if kin.delta != 0:
                u = kin.J_inv @ kin.t_s
                np.testing.assert_allclose(G @ (u / np.linalg.norm(u)), 0.0, atol=1e-12)
        else:  # transition band: G = I - (1 - g) u u^T, eigenvalues g(|delta|) and 1
            n_mid += 1
            np.testing.assert_allclose(G, G.T, atol=1e-15)
            g = dy.transition(abs(kin.delta), r.eps, r.alpha)
            np.testing.assert_allclose(np.linalg.eigvalsh(G), sorted([g, 1.0]), atol=1e-12)
    assert n_far > 20 and n_near > 20 and n_mid > 20
    # the robot's defaults come from its YAML: a larger eps makes a far point near
    kin = kins[0]
    assert abs(kin.delta) >= r.alpha * r.eps
    assert np.linalg.matrix_rank(dy.projector_G(r, kin, eps=abs(kin.delta) * 1.1, alpha=2.0), tol=1e-9) == 1


def test_G_at_singularity_removes_no_platform_force(robots):
    r = robots["fivebar"]
    d = r.create_data()
    kin = analyze(r, d, singular_fivebar_q(r, d))
    G = dy.projector_G(r, kin)
    Jt = kin.J_inv.T
    np.testing.assert_allclose(Jt @ (np.eye(2) - G), 0.0, atol=1e-12 * np.max(np.abs(Jt)))
    np.testing.assert_allclose(G, np.linalg.pinv(Jt, rcond=1e-9) @ Jt, atol=1e-12)
    assert np.linalg.norm(np.eye(2) - G) > 0.5  # (I - G) is not zero: there is an overconstraint direction


def test_G_continuous_through_singularity(robots):
    """Increments of G shrink with the sampling step (a jump would not); bounded absolutely."""
    r = robots["fivebar"]
    d = r.create_data()

    def max_step(n):
        Gs = [dy.projector_G(r, k) for k in _path_through_singularity(r, d, n)]
        return max(np.max(np.abs(b - a)) for a, b in zip(Gs, Gs[1:]))

    coarse, fine = max_step(151), max_step(1501)
    assert coarse < 0.1  # 0.051 measured with 151 samples over 6 cm
    assert fine < 0.2 * coarse  # ~0.1 for a Lipschitz path, ~1 for a discontinuity


def test_G_rank_loss_two_handled_like_one(robots):
    """A 3-DoF inverse Jacobian with two vanishing singular values: G is the rank-1 projector."""
    r = robots["3rrr"]
    rng = np.random.default_rng(9)
    U, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    V, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    J = U @ np.diag([1.0, 0.0, 0.0]) @ V.T
    G = dy.projector_G(r, types.SimpleNamespace(J_inv=J))
    np.testing.assert_allclose(G, np.linalg.pinv(J.T) @ J.T, atol=1e-12)
    assert np.linalg.matrix_rank(G, tol=1e-9) == 1
    # far from any singularity: identity
    kin = analyze(r, r.create_data(), r.q_ref)
    assert np.array_equal(dy.projector_G(r, kin), np.eye(3))
    with pytest.raises(SingularityError, match="Type-1"):
        dy.projector_G(r, types.SimpleNamespace(J_inv=None))


def test_transition_function():
    eps, alpha = 0.03, 4.0
    ds = np.linspace(0.0, 1.5 * alpha * eps, 20001)
    g = np.array([dy.transition(x, eps, alpha) for x in ds])
    assert np.all(g[ds < eps] == 0.0) and np.all(g[ds >= alpha * eps] == 1.0)
    assert dy.transition(eps, eps, alpha) == 0.0 and dy.transition(alpha * eps, eps, alpha) == 1.0
    assert dy.transition(0.5 * (1 + alpha) * eps, eps, alpha) == pytest.approx(0.5, abs=1e-15)
    assert np.all(np.diff(g) >= 0.0)
    t = (ds - eps) / ((alpha - 1) * eps)
    inside = (t > 0.05) & (t < 0.95)  # closer to the ends the increments are below float resolution
    assert np.all(np.diff(g[inside]) > 0.0)  # strictly increasing in between
    # C1: the derivative (finite differences) is continuous, 0 at both ends of the transition
    dg = np.diff(g) / np.diff(ds)
    assert np.max(np.abs(np.diff(dg))) < 0.01 * np.max(dg)
    assert dy.transition(eps * (1 + 1e-3), eps, alpha) < 1e-100
    # C-infinity flatness at the ends: faster than any power (a cubic smoothstep would fail)
    for k in range(1, 6):
        assert dy.smooth_step(0.01) / 0.01**k < 1e-30 and (1 - dy.smooth_step(0.99)) / 0.01**k < 1e-30
    assert dy.sigma_function(-0.5 * eps, eps, alpha) == 1.0 and dy.sigma_function(-alpha * eps, eps, alpha) == 0.0
    for bad in ((0.0, 4.0), (-1.0, 4.0), (0.03, 1.0)):
        with pytest.raises(InvalidInputError, match="need eps > 0 and alpha > 1"):
            dy.transition(0.1, *bad)


# ================================================================ (12), (13) and the criterion (9)
@pytest.mark.parametrize("name", ROBOTS)
def test_minimum_norm_torque_equals_tau_away_from_singularity(robots, name):
    r = robots[name]
    d = r.create_data()
    rng = np.random.default_rng(10)
    for _ in range(3):
        q, v, a = random_state(r, d, rng)
        tau = dy.inverse_dynamics(r, d, q, v, a)
        close(dy.minimum_norm_torque(r, d, q, v, a), tau, 1e-10)
        close(dy.torque_family(r, d, q, v, a, rng.standard_normal(r.n)), tau, 1e-10)


@pytest.mark.parametrize("massive", [False, True])
def test_minimum_norm_torque_exact_at_singularity(robots, massive):
    r = massive_fivebar() if massive else robots["fivebar"]
    d = r.create_data()
    q = singular_fivebar_q(r, d)
    xd = [0.2, 0.0]
    if not massive:  # DexTAR model: w_p = m_R xdd, so xdd = 0 satisfies the criterion (9)
        xdd = np.zeros(2)
    else:  # massive distal links add to w_p: plan the y acceleration (along t_s) that zeroes (9)
        crit = [dy.criterion(r, d, q, *dy.state_from_platform(r, d, q, xd, [0.0, y])) for y in (0.0, 1.0)]
        assert abs(crit[0]) > 1e-3  # xdd = 0 is NOT enough with massive distal links
        xdd = np.array([0.0, -crit[0] / (crit[1] - crit[0])])
    v, a = dy.state_from_platform(r, d, q, xd, xdd)
    w = dy.wrenches(r, d, q, v, a)
    Jt = w.kin.J_inv.T
    assert abs(dy.criterion(r, d, q, v, a)) < 1e-12
    tau_s = dy.minimum_norm_torque(r, d, q, v, a)
    rhs = Jt @ w.w_b + w.w_p
    close(Jt @ tau_s, rhs, 1e-10, scale=np.max(np.abs(Jt)) * np.max(np.abs(w.w_b)))  # eq. (11)
    # the plant fed tau* moves with the commanded accelerations
    close(plant_accelerations(r, q, v, tau_s), a, 1e-7, scale=np.max(np.abs(a)))
    rng = np.random.default_rng(11)
    for _ in range(3):
        eta = rng.uniform(-2, 2, 2)
        tau_f = dy.torque_family(r, d, q, v, a, eta)  # eq. (12)
        close(Jt @ tau_f, rhs, 1e-10, scale=np.max(np.abs(Jt)) * np.max(np.abs(w.w_b)))
        assert np.linalg.norm(tau_f - tau_s) > 0.1 * np.linalg.norm(eta - dy.projector_G(r, w.kin) @ eta)
        assert np.linalg.norm(tau_f) >= np.linalg.norm(tau_s) - 1e-12  # (13) has minimum norm
        # the overconstraint goes into internal forces: same accelerations
        close(plant_accelerations(r, q, v, tau_f), a, 1e-7, scale=np.max(np.abs(a)))


def test_criterion_at_the_singularity(robots):
    r = robots["fivebar"]
    d = r.create_data()
    q = singular_fivebar_q(r, d)
    kin = analyze(r, d, q)
    np.testing.assert_allclose(np.abs(kin.t_s), [0.0, 1.0], atol=1e-12)  # uncontrollable motion along y
    for xdd, expected in (([0.0, 0.0], 0.0), ([1.5, 0.0], 0.0), ([0.0, 2.0], 2.0 * M_R), ([1.0, -1.0], -M_R)):
        v, a = dy.state_from_platform(r, d, q, [0.2, 0.1], xdd)
        crit = dy.criterion(r, d, q, v, a)
        assert crit * np.sign(kin.t_s[1]) == pytest.approx(expected, abs=1e-12)
    # where the criterion fails, (13) is not an exact solution of (11)
    v, a = dy.state_from_platform(r, d, q, [0.2, 0.1], [0.0, 2.0])
    w = dy.wrenches(r, d, q, v, a)
    Jt = kin.J_inv.T
    residual = Jt @ dy.minimum_norm_torque(r, d, q, v, a) - (Jt @ w.w_b + w.w_p)
    assert np.linalg.norm(residual) == pytest.approx(2.0 * M_R, rel=1e-9)


# ================================================================ finite differences of the derivatives
@pytest.mark.parametrize("name", ROBOTS)
def test_closure_drift_against_finite_difference(robots, name):
    r = robots[name]
    d = r.create_data()
    rng = np.random.default_rng(12)
    for _ in range(3):
        q, _, _ = random_state(r, d, rng)
        v = rng.standard_normal(r.model.nv)  # any tree velocity, not only admissible ones
        h = 1e-6
        Kp = closure_jacobian(r, d, pin.integrate(r.model, q, h * v))
        Km = closure_jacobian(r, d, pin.integrate(r.model, q, -h * v))
        fd = (Kp - Km) @ v / (2 * h)
        gamma = dy.closure_drift(r, d, q, v)
        close(gamma, fd, 1e-7)
        # and the second difference of the residual itself
        h = 1e-4
        fd2 = (closure_residual(r, d, pin.integrate(r.model, q, h * v)) - 2 * closure_residual(r, d, q)
               + closure_residual(r, d, pin.integrate(r.model, q, -h * v))) / h**2
        close(gamma, fd2, 1e-5)


@pytest.mark.parametrize("name", ROBOTS)
def test_b_prime_against_finite_difference(robots, name):
    """b' of (16) is xdd at qdd_a = 0: the derivative of xd along a motion at constant qd_a."""
    r = robots[name]
    d = r.create_data()
    rng = np.random.default_rng(13)
    for _ in range(2):
        q, v, _ = random_state(r, d, rng)
        qd = v[r.idx_a]
        gm = dy.general_model(r, d, q, qd)

        def xd_at(t):
            qt = forward_geometry(r, d, r.actuated(q) + t * qd, q)
            return dy.state_from_actuated(r, d, qt, qd, np.zeros(r.n))[0][r.idx_x]

        h = 1e-4
        fd = (xd_at(h) - xd_at(-h)) / (2 * h)
        close(gm.b_prime, fd, 1e-6, scale=np.max(np.abs(gm.b_prime)) + np.max(np.abs(qd)))


@pytest.mark.parametrize("name", ROBOTS)
def test_state_accelerations_against_finite_difference(robots, name):
    """The accelerations of state_from_platform / state_from_actuated are d/dt of their velocities."""
    r = robots[name]
    d = r.create_data()
    rng = np.random.default_rng(14)
    q0, _, _ = random_state(r, d, rng)
    params = path_params(r, rng)
    h = 1e-5

    def state(t, guess):
        qp, xd, xdd = platform_path(r, q0, t, params)
        q = closed_on_path(r, d, qp, guess)
        return (q, *dy.state_from_platform(r, d, q, xd, xdd))

    for t in (0.0, 0.2):
        q, v, a = state(t, q0)
        fd = (state(t + h, q)[1] - state(t - h, q)[1]) / (2 * h)
        close(a, fd, 1e-5, scale=np.max(np.abs(a)) + np.max(np.abs(v)))
        # actuated side: the same motion, described by q_a(t)
        qa = lambda s: r.actuated(state(s, q)[0])
        qd_a = v[r.idx_a]
        qdd_a = a[r.idx_a]
        v2, a2 = dy.state_from_actuated(r, d, q, qd_a, qdd_a)
        close(v2, v, 1e-10)
        close(a2, a, 1e-9)
        close((qa(t + h) - qa(t - h)) / (2 * h), qd_a, 1e-6, scale=np.max(np.abs(v)))


# ================================================================ input validation
def test_bad_inputs_are_reported(robots):
    r = robots["fivebar"]
    d = r.create_data()
    q = r.q_ref.copy()
    with pytest.raises(InvalidInputError, match="platform velocity xd needs 2 values, got 3"):
        dy.state_from_platform(r, d, q, [0, 0, 0], [0, 0])
    with pytest.raises(InvalidInputError, match="must be finite"):
        dy.state_from_platform(r, d, q, [0, np.nan], [0, 0])
    v, a = dy.state_from_platform(r, d, q, [0.1, 0], [0, 0])
    with pytest.raises(InvalidInputError, match="overconstraint eta needs 2 values"):
        dy.torque_family(r, d, q, v, a, [1.0])
    q_in = q.copy()
    dy.general_model(r, d, q_in, [1.0, 2.0])
    assert np.array_equal(q_in, q)


def test_type1_is_reported_by_the_torque_solutions(robots):
    """Both elbows stretched (proximal and distal links aligned): Type-1, J_inv does not exist."""
    r = robots["fivebar"]
    d = r.create_data()
    A1, A2 = np.array([-A_BASE / 2, 0.0]), np.array([A_BASE / 2, 0.0])
    C = A1 + 2 * L_LINK * np.array([math.cos(1.2), math.sin(1.2)])  # leg 1 stretched
    # leg 2: elbow B2 on the circles (A2, l) and (C, l), the one on the outer side
    mid, dist = 0.5 * (A2 + C), np.linalg.norm(C - A2)
    B2 = mid - math.sqrt(L_LINK**2 - (dist / 2) ** 2) * (E_ROT @ ((C - A2) / dist))
    q2 = math.atan2(*(B2 - A2)[::-1])
    d2 = math.atan2(*(C - B2)[::-1]) - q2
    q1 = r.set_platform(r.set_actuated(r.q_ref, [1.2, q2]), C)
    q1[r.idx_qd] = [0.0, d2]
    assert np.max(np.abs(closure_residual(r, d, q1))) < 1e-12
    kin = analyze(r, d, q1)
    assert kin.type1 and kin.J_inv is None
    v = np.zeros(r.model.nv)
    for fn in (dy.minimum_norm_torque, lambda *a, kin=None: dy.torque_family(*a, np.zeros(2), kin=kin)):
        with pytest.raises(SingularityError, match="Type-1"):
            fn(r, d, q1, v, v, kin=kin)
    with pytest.raises(SingularityError, match="Type-1"):
        dy.projector_G(r, kin)


# ---------------------------------------------------------------- bad state input
def _dyn_calls(r, d, q, nv, bad_v, bad_a):
    """Every public dynamics entry taking a tree state, with the velocity or acceleration replaced."""
    z = np.zeros(nv)
    return {
        "inverse_dynamics": lambda: dy.inverse_dynamics(r, d, q, bad_v, z),
        "wrenches": lambda: dy.wrenches(r, d, q, bad_v, z),
        "wrenches a": lambda: dy.wrenches(r, d, q, z, bad_a),
        "tree_forces": lambda: dy.tree_forces(r, d, q, bad_v, z),
        "tree_terms": lambda: dy.tree_terms(r, d, q, bad_v),
        "closure_drift": lambda: dy.closure_drift(r, d, q, bad_v),
        "friction_forces": lambda: dy.friction_forces(r, bad_v),
        "criterion": lambda: dy.criterion(r, d, q, z, bad_a),
        "minimum_norm_torque": lambda: dy.minimum_norm_torque(r, d, q, bad_v, z),
        "torque_family": lambda: dy.torque_family(r, d, q, z, bad_a, np.zeros(r.n)),
        "simplified_model": lambda: dy.simplified_model(r, d, q, bad_v),
        "general_model": lambda: dy.general_model(r, d, q, v=bad_v),
    }


@pytest.mark.parametrize("kind", ["nan", "inf", "short", "long"])
def test_bad_velocity_or_acceleration_is_an_invalid_input_naming_it(kind):
    """A non-finite state is not a singularity, and a wrong length is not Pinocchio's business: each
    public entry raises InvalidInputError naming the argument (and nv = 6 against the size given)."""
    r = load_robot("fivebar")
    d, q, nv = r.create_data(), r.q_ref, r.model.nv
    bad = {"nan": np.full(nv, np.nan), "inf": np.r_[np.inf, np.zeros(nv - 1)], "short": np.zeros(nv - 1),
           "long": np.zeros(nv + 2)}[kind]
    for name, call in _dyn_calls(r, d, q, nv, bad, bad).items():
        with pytest.raises(InvalidInputError) as e:
            call()
        msg = str(e.value)
        assert not isinstance(e.value, SingularityError)
        assert "velocity v" in msg or "acceleration a" in msg, (name, msg)
        if kind in ("short", "long"):
            assert "nv=6" in msg and f"got {len(bad)}" in msg, (name, msg)
        else:
            assert "finite" in msg, (name, msg)


def test_bad_configuration_with_a_report_and_nan_step_are_invalid_input():
    r = load_robot("fivebar")
    d = r.create_data()
    kin = analyze(r, d, r.q_ref)
    with pytest.raises(InvalidInputError, match="configuration q"):
        dy.simplified_model(r, d, np.full(r.model.nq, np.nan), np.zeros(r.model.nv), kin=kin)
    with pytest.raises(InvalidInputError, match="t is NaN"):
        dy.smooth_step(math.nan)
    assert dy.smooth_step(math.inf) == 1.0 and dy.smooth_step(-math.inf) == 0.0
