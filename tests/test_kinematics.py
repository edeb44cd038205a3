"""Kinematics against the closed forms of the literature, and known Type-2 singular poses.

Conventions: ``A xd + B qd_a = 0`` and ``J_inv = -B^-1 A`` (eq. 3) so that ``qd_a = J_inv xd``;
E is the 90-degree rotation of the plane.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

import parallel_ctc as pc
from conftest import E, frame_xy, load_generator, random_closed_configs, rot2

# ------------------------------------------------------------------------------ five-bar
L_5, A_5 = 0.090, 0.118  # DexTAR, paper section 4.1
Y_S = math.sqrt(L_5**2 - (L_5 - A_5 / 2) ** 2)  # Type-2 point on the y axis


def fivebar_closed_form(q_a, C):
    """J_inv of the five-bar from the motor angles (from the x axis) and the point C."""
    A = [np.array([-A_5 / 2, 0.0]), np.array([A_5 / 2, 0.0])]
    Bp = [A[i] + L_5 * np.array([math.cos(q_a[i]), math.sin(q_a[i])]) for i in range(2)]
    Am = np.array([C - Bp[i] for i in range(2)])
    Bm = np.diag([-(C - Bp[i]) @ E @ (Bp[i] - A[i]) for i in range(2)])
    return -np.linalg.solve(Bm, Am), Am, Bm


def test_fivebar_type2_point_found_by_the_search_matches_the_urdf_closed_form(fivebar):
    # (H5) the dimensions read from the URDF's joint placements, not from this file
    model = fivebar.model
    half_a = [abs(model.jointPlacements[model.getJointId(j)].translation[0]) for j in ("q1", "q2")]
    l1 = [np.linalg.norm(model.jointPlacements[model.getJointId(j)].translation) for j in ("d1", "d2")]
    l2 = [np.linalg.norm(model.frames[model.getFrameId(f)].placement.translation) for f in ("tip_1", "tip_2")]
    assert half_a[0] == pytest.approx(half_a[1]) and l1[0] == pytest.approx(l2[0]) and l1 == pytest.approx(l2)
    a, l = 2 * half_a[0], l1[0]
    # distal links collinear and horizontal at the singular pose: (l - a/2)^2 + y^2 = l^2
    y_closed = math.sqrt(l**2 - (l - a / 2) ** 2)
    data = fivebar.create_data()
    from parallel_ctc.planning import find_singularity_on_line

    x_s = find_singularity_on_line(fivebar, data, [0.0, 0.08], [0.0, 1.0])
    assert x_s[0] == pytest.approx(0.0, abs=1e-9)
    assert x_s[1] == pytest.approx(y_closed, abs=1e-7)
    assert y_closed == pytest.approx(Y_S, abs=1e-12)  # the URDF has the paper's dimensions
    rep = pc.analyze(fivebar, data, pc.inverse_geometry(fivebar, data, x_s))
    assert rep.singularity == "type2"


def test_fivebar_J_inv_equals_closed_form(fivebar):
    data = fivebar.create_data()
    for q in random_closed_configs(fivebar, 6, seed=10) + [fivebar.q_ref]:
        rep = pc.analyze(fivebar, data, q)
        C = fivebar.platform_coordinates(q)
        J, Am, Bm = fivebar_closed_form(fivebar.actuated(q), C)
        assert_allclose(rep.J_inv, J, rtol=1e-10, atol=1e-12)
        # the frame placements give the same points as the angles
        assert_allclose(frame_xy(fivebar, data, q, "platform"), C, atol=1e-12)
        assert_allclose(frame_xy(fivebar, data, q, "distal_1"),
                        [-A_5 / 2 + L_5 * math.cos(q[fivebar.idx_qa[0]]), L_5 * math.sin(q[fivebar.idx_qa[0]])], atol=1e-12)
        # A and B themselves are the closed forms up to the row scaling of N
        T = rep.A @ np.linalg.inv(Am)
        assert_allclose(T, np.diag(np.diag(T)), atol=1e-9 * np.abs(T).max())
        assert_allclose(rep.B, np.diag(np.diag(T)) @ Bm, atol=1e-12)


def test_fivebar_type2_point_on_the_y_axis(fivebar):
    data = fivebar.create_data()
    q = pc.inverse_geometry(fivebar, data, [0.0, Y_S])
    rep = pc.analyze(fivebar, data, q)
    assert rep.singularity == "type2"
    assert rep.type2 and not rep.type1 and not rep.leg
    assert rep.rank_loss == 1
    assert abs(rep.delta) < 1e-9
    assert_allclose(rep.t_s, [0.0, 1.0], atol=1e-9)
    assert_allclose(rep.A @ rep.t_s, 0.0, atol=1e-12)
    # the distal links are aligned there: B_1, C, B_2 on the line y = Y_S
    assert_allclose(frame_xy(fivebar, data, q, "distal_1"), [-L_5, Y_S], atol=1e-9)
    assert_allclose(frame_xy(fivebar, data, q, "distal_2"), [L_5, Y_S], atol=1e-9)


def test_fivebar_delta_changes_sign_across_the_type2_point(fivebar):
    data = fivebar.create_data()
    ys = np.linspace(0.15, 0.02, 27)
    qs = pc.continuation(fivebar, None, np.column_stack([np.zeros_like(ys), ys]), fivebar.q_ref, kind="igm")
    deltas = np.array([pc.analyze(fivebar, data, q).delta for q in qs])
    assert np.all(deltas[ys > Y_S + 1e-3] < 0) and np.all(deltas[ys < Y_S - 1e-3] > 0)
    # near the singularity |delta| is proportional to the distance to it
    d1 = pc.analyze(fivebar, data, pc.inverse_geometry(fivebar, data, [0, Y_S + 1e-4])).delta
    d2 = pc.analyze(fivebar, data, pc.inverse_geometry(fivebar, data, [0, Y_S + 2e-4])).delta
    assert d2 / d1 == pytest.approx(2.0, rel=0.01)


@pytest.mark.parametrize("dy", [1e-7, 1e-9, -1e-8])
def test_fivebar_delta_is_accurate_very_near_the_type2_point(fivebar, dy):
    """|delta| = sigma_min / sigma_max of J_h to full relative precision even at 1e-9 m from
    the singularity (a 2x2 formula sqrt(tr/2 - disc) would leave an absolute error of
    sqrt(eps) ~ 1e-8 on it)."""
    data = fivebar.create_data()
    q = pc.inverse_geometry(fivebar, data, [0.0, Y_S + dy])
    rep = pc.analyze(fivebar, data, q)
    J, _, _ = fivebar_closed_form(fivebar.actuated(q), fivebar.platform_coordinates(q))
    s = np.linalg.svd(L_5 * J, compute_uv=False)
    assert abs(rep.delta) == pytest.approx(s[-1] / s[0], rel=1e-5)
    assert abs(rep.delta) > 0 and np.sign(rep.delta) == (-1 if dy > 0 else 1)


def test_fivebar_delta_is_dimensionless(fivebar):
    """Scaling the robot (lengths and characteristic length) leaves delta unchanged."""
    data = fivebar.create_data()
    rep = pc.analyze(fivebar, data, fivebar.q_ref)
    J, _, _ = fivebar_closed_form(fivebar.actuated(fivebar.q_ref), fivebar.platform_coordinates(fivebar.q_ref))
    J_h = L_5 * J  # revolute rates as L qd: dimensionless
    s = np.linalg.svd(J_h, compute_uv=False)
    assert abs(rep.delta) == pytest.approx(s[-1] / s[0], rel=1e-10)
    assert np.sign(rep.delta) == np.sign(np.linalg.det(J))


# ------------------------------------------------------------------------------ 3-RRR
R_3, r_3, L1_3, L2_3 = 0.25, 0.06, 0.15, 0.15
ANG_3 = [math.pi / 2 + 2 * math.pi * k / 3 for k in range(3)]
A_3 = [R_3 * np.array([math.cos(t), math.sin(t)]) for t in ANG_3]
c_3 = [r_3 * np.array([math.cos(t), math.sin(t)]) for t in ANG_3]


def rrr_closed_form(q_a, x):
    """J_inv of the 3-RRR: A rows [(C_i - B_i)^T, (C_i - B_i)^T E (C_i - P)], B_ii = -(C_i - B_i)^T E (B_i - A_i)."""
    P = np.asarray(x[:2])
    Rz = rot2(x[2])
    Am, Bd = [], []
    for i in range(3):
        B = A_3[i] + L1_3 * np.array([math.cos(q_a[i]), math.sin(q_a[i])])
        C = P + Rz @ c_3[i]
        Am.append(np.r_[C - B, (C - B) @ E @ (C - P)])
        Bd.append(-(C - B) @ E @ (B - A_3[i]))
    return -np.linalg.solve(np.diag(Bd), np.array(Am))


def test_rrr_J_inv_equals_closed_form(rrr):
    data = rrr.create_data()
    for q in random_closed_configs(rrr, 6, seed=11) + [rrr.q_ref]:
        rep = pc.analyze(rrr, data, q)
        x = rrr.platform_coordinates(q)
        assert_allclose(rep.J_inv, rrr_closed_form(rrr.actuated(q), x), rtol=1e-10, atol=1e-12)
        for i in range(3):
            assert_allclose(frame_xy(rrr, data, q, f"platform_c{i + 1}"), x[:2] + rot2(x[2]) @ c_3[i], atol=1e-12)


def rrr_singular_theta():
    """Rotation where every distal link points at the platform centre: |B_i - A_i| = l1
    with B_i = (r + l2) u(angle_i + theta), i.e. R^2 + (r + l2)^2 - 2 R (r + l2) cos(theta) = l1^2."""
    return math.acos((R_3**2 + (r_3 + L2_3) ** 2 - L1_3**2) / (2 * R_3 * (r_3 + L2_3)))


def test_rrr_known_type2_pose(rrr):
    th = rrr_singular_theta()
    assert math.degrees(th) == pytest.approx(36.78, abs=0.01)
    data = rrr.create_data()
    # +theta is the sign where the reference working mode has the distal links radial
    q = pc.inverse_geometry(rrr, data, [0.0, 0.0, th], working_mode=pc.working_mode(rrr, data, rrr.q_ref))
    for i in range(3):
        B = frame_xy(rrr, data, q, f"distal_{i + 1}")
        assert_allclose(B, (r_3 + L2_3) * np.array([math.cos(ANG_3[i] + th), math.sin(ANG_3[i] + th)]), atol=1e-9)
    rep = pc.analyze(rrr, data, q)
    assert rep.singularity == "type2"
    assert rep.rank_loss == 1
    assert abs(rep.delta) < 1e-9
    assert_allclose(rep.t_s, [0.0, 0.0, 1.0], atol=1e-9)
    # the opposite rotation, same working mode, is regular
    q2 = pc.inverse_geometry(rrr, data, [0.0, 0.0, -th], working_mode=pc.working_mode(rrr, data, rrr.q_ref))
    assert pc.analyze(rrr, data, q2).singularity == "none"


def test_rrr_delta_changes_sign_across_the_singular_rotation(rrr):
    data = rrr.create_data()
    th = rrr_singular_theta()
    path = np.column_stack([np.zeros(21), np.zeros(21), np.linspace(0.0, th + 0.2, 21)])
    qs = pc.continuation(rrr, None, path, rrr.q_ref, kind="igm")
    d = np.array([pc.analyze(rrr, data, q).delta for q in qs])
    before, after = path[:, 2] < th - 1e-3, path[:, 2] > th + 1e-3
    assert np.all(np.sign(d[before]) == np.sign(d[0])) and np.all(np.sign(d[after]) == -np.sign(d[0]))


# ------------------------------------------------------------------------------ Gough-Stewart
def gs_closed_form(robot, x):
    """J_inv of the 6-UPS in Pinocchio's local free-flyer velocity.

    Literature form: for the WORLD twist (v_O, omega) of the platform (v_O the velocity of
    the platform origin, omega the angular velocity, both in world axes), row i is
    [u_i^T, ((R b_i) x u_i)^T] with u_i the unit leg vector and b_i the platform joint in
    the platform frame. Pinocchio's free-flyer velocity is LOCAL, (R^T v_O, R^T omega), so
    the matrix in our coordinates is the world one right-multiplied by blockdiag(R, R).
    """
    a, b = load_generator().gs_points()
    p, R = np.asarray(x[:3]), pin.rpy.rpyToMatrix(*x[3:])
    rows, lengths = [], []
    for i in range(6):
        d = p + R @ b[i] - a[i]
        u = d / np.linalg.norm(d)
        rows.append(np.r_[u, np.cross(R @ b[i], u)])
        lengths.append(np.linalg.norm(d))
    Z = np.zeros((3, 3))
    return np.array(rows) @ np.block([[R, Z], [Z, R]]), np.array(lengths)


def test_gough_stewart_J_inv_equals_closed_form(gough):
    data = gough.create_data()
    for q in random_closed_configs(gough, 5, seed=12) + [gough.q_ref]:
        rep = pc.analyze(gough, data, q)
        J, lengths = gs_closed_form(gough, gough.platform_coordinates(q))
        assert_allclose(gough.actuated(q), lengths, atol=1e-10)
        assert_allclose(rep.J_inv, J, rtol=1e-9, atol=1e-10)


def test_gough_stewart_type2_rotation_about_the_vertical(gough):
    """At fixed height, det J_inv changes sign along yaw: bracket it and check Type 2 there."""
    data = gough.create_data()
    z = gough.platform_coordinates(gough.q_ref)[2]
    path = [[0, 0, z, 0, 0, y] for y in np.linspace(0.0, 1.8, 19)]
    qs = pc.continuation(gough, None, path, gough.q_ref, kind="igm")
    d = np.array([pc.analyze(gough, data, q).delta for q in qs])
    k = int(np.flatnonzero(np.sign(d[1:]) != np.sign(d[:-1]))[0])
    guess = {"q": qs[k]}

    def delta(yaw):
        q = pc.inverse_geometry(gough, data, [0, 0, z, 0, 0, yaw], guess=guess["q"])
        guess["q"] = q
        return pc.analyze(gough, data, q).delta

    yaw_s = brentq(delta, path[k][5], path[k + 1][5], xtol=1e-14, rtol=1e-14)
    # the classic singularity of the symmetric (semi-regular hexagon) layout: yaw = 90 deg
    assert yaw_s == pytest.approx(math.pi / 2, abs=1e-9)
    q = pc.inverse_geometry(gough, data, [0, 0, z, 0, 0, yaw_s], guess=qs[k])
    rep = pc.analyze(gough, data, q)
    assert rep.singularity == "type2"
    assert rep.rank_loss >= 1
    # independent check: the closed-form J_inv is singular there too
    J, _ = gs_closed_form(gough, [0, 0, z, 0, 0, yaw_s])
    s = np.linalg.svd(J, compute_uv=False)
    assert s[-1] / s[0] < 1e-8
    assert_allclose(rep.J_inv @ rep.t_s, 0.0, atol=1e-8 * np.abs(rep.J_inv).max())
    # symmetric design: the singular direction is a screw about the vertical axis with a
    # zero horizontal translation and zero tilt rates
    assert_allclose(rep.t_s[[0, 1, 3, 4]], 0.0, atol=1e-6)


# ------------------------------------------------------------------------------ generic
def test_analyze_rejects_a_wrong_shape(fivebar):
    with pytest.raises(pc.InvalidInputError, match=r"nq=6 entries, got shape \(3,\)"):
        pc.analyze(fivebar, fivebar.create_data(), np.zeros(3))


# ------------------------------------------------------------------------------ closure check
KIN_DATA = __import__("pathlib").Path(__file__).parent / "data" / "kin"


def _homogenised_residual(robot, data, q):
    """Largest closure residual with rotation rows times L (m), from closure_residual (independent path)."""
    phi = pc.closure_residual(robot, data, q)
    scale = np.ones(robot.nc)
    for c, rows in zip(robot.closures, robot.closure_rows):
        for k, row in zip(rows, c.rows):
            if row >= 3:
                scale[k] = robot.characteristic_length
    return float(np.max(np.abs(phi) * scale))


@pytest.mark.parametrize("name", pc.builtin_robots() + ["foot5"])
def test_analyze_refuses_an_open_configuration_at_the_stated_tolerance(name):
    """A q off the closure by a perturbation of its passive coordinates: refused with the residual,
    the tolerance and the fix; accepted just above its own residual, refused just below it."""
    from parallel_ctc.errors import ClosureError
    from parallel_ctc.geometry import CLOSURE_TOL

    r = pc.load_robot(KIN_DATA / "foot5.yaml") if name == "foot5" else pc.load_robot(name)
    d = r.create_data()
    q = r.q_ref.copy()
    assert _homogenised_residual(r, d, q) <= CLOSURE_TOL * r.characteristic_length  # the reference is closed
    pc.analyze(r, d, q)
    dv = np.zeros(r.model.nv)
    dv[r.idx_d if r.m else r.idx_x] = 1e-3
    qp = pin.integrate(r.model, q, dv)
    res = _homogenised_residual(r, d, qp)
    L = r.characteristic_length
    assert res > CLOSURE_TOL * L
    with pytest.raises(ClosureError) as exc:
        pc.analyze(r, d, qp)
    msg = str(exc.value)
    assert f"closure residual {res:.2e} m" in msg and f"tolerance {CLOSURE_TOL * L:.1e} m" in msg
    assert "forward_geometry" in msg and "inverse_geometry" in msg and "closure_tol=None" in msg
    # the threshold is exactly closure_tol * L on the homogenised residual
    pc.analyze(r, d, qp, closure_tol=1.001 * res / L)
    with pytest.raises(ClosureError):
        pc.analyze(r, d, qp, closure_tol=0.999 * res / L)
    # with K given the residual is checked too (its own forward kinematics), unless told not to
    K = pc.geometry.closure_jacobian(r, d, qp)
    with pytest.raises(ClosureError):
        pc.analyze(r, d, qp, K=K)
    rep = pc.analyze(r, d, qp, K=K, closure_tol=None)
    assert_allclose(rep.K_a, K[:, r.idx_a])


def test_closure_tol_is_checked(fivebar):
    from parallel_ctc.errors import InvalidInputError

    d = fivebar.create_data()
    for bad in ("abc", -1.0, 0.0, math.nan, math.inf):
        with pytest.raises(InvalidInputError, match="closure_tol"):
            pc.analyze(fivebar, d, fivebar.q_ref, closure_tol=bad)


def test_models_refuse_an_open_configuration_unless_given_the_report_or_told(fivebar):
    from parallel_ctc import dynamics as dy
    from parallel_ctc.errors import ClosureError

    d = fivebar.create_data()
    q = fivebar.q_ref
    v, a = dy.state_from_platform(fivebar, d, q, [0.1, -0.05], [0.3, 0.2])
    dv = np.zeros(fivebar.model.nv)
    dv[fivebar.idx_d] = 1e-4
    qp = pin.integrate(fivebar.model, q, dv)
    calls = [
        lambda **kw: dy.wrenches(fivebar, d, qp, v, a, **kw),
        lambda **kw: dy.inverse_dynamics(fivebar, d, qp, v, a, **kw),
        lambda **kw: dy.general_model(fivebar, d, qp, v=v, **kw),
        lambda **kw: dy.simplified_model(fivebar, d, qp, v, a[fivebar.idx_x], **kw),
        lambda **kw: dy.criterion(fivebar, d, qp, v, a, **kw),
        lambda **kw: dy.minimum_norm_torque(fivebar, d, qp, v, a, **kw),
        lambda **kw: dy.state_from_platform(fivebar, d, qp, [0.1, -0.05], [0.3, 0.2], **kw),
        lambda **kw: dy.state_from_actuated(fivebar, d, qp, [0.1, -0.05], [0.3, 0.2], **kw),
    ]
    for call in calls:
        with pytest.raises(ClosureError, match="not closed"):
            call()
        call(closure_tol=None)  # open on purpose: evaluated
    kin = pc.analyze(fivebar, d, qp, closure_tol=None)
    tau = dy.inverse_dynamics(fivebar, d, qp, v, a, kin=kin)  # the report vouches for q
    assert np.all(np.isfinite(tau))


def test_fast_report_equals_the_dataclass_and_left_null_space_float_path(fivebar, rrr):
    """The hot-path report has the same fields as KinematicsReport(...); the float left null
    space of planar point closures is the closed form (perpendicular of each leg's K_d column)."""
    import dataclasses

    from parallel_ctc.kinematics import left_null_space

    d = fivebar.create_data()
    rep = pc.analyze(fivebar, d, fivebar.q_ref)
    ref = pc.KinematicsReport(**{f.name: getattr(rep, f.name) for f in dataclasses.fields(rep)})
    assert type(rep) is pc.KinematicsReport and rep.__dict__.keys() == ref.__dict__.keys()
    with pytest.raises(dataclasses.FrozenInstanceError):
        rep.delta = 0.0
    for r in (fivebar, rrr):
        dd = r.create_data()
        for q in random_closed_configs(r, 3, seed=5):
            K = pc.geometry.closure_jacobian(r, dd, q)
            Kd = K[:, r.idx_d]
            N, leg = left_null_space(r, Kd)
            assert not leg
            assert_allclose(N @ Kd, 0.0, atol=1e-15)
            assert_allclose(N @ N.T, np.eye(r.n), atol=1e-15)
            U = np.linalg.svd(Kd)[0][:, r.m:]  # same row space as the SVD basis
            assert_allclose(N @ U @ U.T, N, atol=1e-13)


# ------------------------------------------------------------------------------ near_type2
def test_rounded_type2_point_is_near_type2_and_the_exact_one_type2(fivebar):
    """(0, 0.084493) m, the documented point rounded to 6 digits (delta ~ -4e-6): near_type2;
    the exact point sqrt(0.09^2 - 0.031^2): type2; the status follows |delta| < eps exactly."""
    d = fivebar.create_data()
    rep = pc.analyze(fivebar, d, pc.inverse_geometry(fivebar, d, [0.0, 0.084493]))
    assert rep.singularity == "near_type2" and rep.near_type2 and not rep.type2 and rep.rank_loss == 0
    assert 1e-6 < abs(rep.delta) < 1e-5
    assert "near a Type-2 singularity" in rep.hint and f"eps = {fivebar.eps:g}" in rep.hint
    assert rep.as_dict()["near_type2"] is True and rep.as_dict()["singularity"] == "near_type2"
    exact = pc.analyze(fivebar, d, pc.inverse_geometry(fivebar, d, [0.0, Y_S], tol=1e-14))
    assert exact.singularity == "type2" and not exact.near_type2
    # a sweep across the band edge |delta| = eps
    seen = set()
    for y in np.linspace(0.080, 0.0844, 45):  # delta from 0.05 down to 0.0005 (eps = 0.03)
        rep = pc.analyze(fivebar, d, pc.inverse_geometry(fivebar, d, [0.0, y]))
        want = "near_type2" if abs(rep.delta) < fivebar.eps else "none"
        assert rep.singularity == want and rep.near_type2 == (want == "near_type2"), (y, rep.delta)
        seen.add(want)
    assert seen == {"none", "near_type2"}
    far = pc.analyze(fivebar, d, fivebar.q_ref)
    assert far.singularity == "none" and not far.near_type2 and far.hint == ""


# ------------------------------------------------------------------------------ working modes
def test_working_mode_ignores_joints_that_move_both_closure_frames(fivebar):
    """A body hanging from leg 1's proximal link (a CAD export's tree) closes on tip_1: q1 moves both
    frames, so its column of the loop is w x (p1 - p2) ~ 1e-18 at the closed pose and the 2x2 block
    [q1, d1] is singular by structure. That closure gets no label (its determinant is rounding
    noise); the other legs keep theirs; a 1-row version is labelled by d1 alone."""
    import types

    from parallel_ctc.description import Closure
    from parallel_ctc.geometry import working_mode

    model = fivebar.model.copy()
    d = model.createData()
    q = fivebar.q_ref
    pin.framesForwardKinematics(model, d, q)
    q1 = model.getJointId("q1")
    tip = model.getFrameId("tip_1")
    # a frame on the proximal link placed at tip_1 in the reference pose
    placement = d.oMi[q1].actInv(d.oMf[tip])
    hang = model.addFrame(pin.Frame("hang", q1, model.frames[tip].parentFrame, placement, pin.FrameType.OP_FRAME))
    d = model.createData()
    pin.computeJointJacobians(model, d, q)
    pin.updateFramePlacements(model, d)
    assert np.linalg.norm(d.oMf[tip].translation - d.oMf[hang].translation) < 1e-15  # closed
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def rows(f1, f2, keep):
        return (pin.getFrameJacobian(model, d, f1, LWA) - pin.getFrameJacobian(model, d, f2, LWA))[list(keep)]

    real = fivebar.closures[1]
    K = np.vstack([rows(tip, hang, (0, 1)), rows(real.frame1_id, real.frame2_id, real.rows)])
    leg1 = fivebar.closures[0].leg_joints  # (q1, d1)
    assert abs(np.linalg.det(K[np.ix_([0, 1], leg1)])) < 1e-15  # the degenerate block
    fake = Closure("hang", "tip_1", "hang", "point", (0, 1), tip, hang, leg1)
    robot = types.SimpleNamespace(model=model, closures=[fake, real], closure_rows=[np.array([0, 1]), np.array([2, 3])])
    assert working_mode(robot, None, q, K=K) == (working_mode(fivebar, fivebar.create_data(), q)[1],)
    # one row only: the block is d1's column alone, labelled by its sign
    fake1 = Closure("hang", "tip_1", "hang", "point", (1,), tip, hang, leg1)
    robot1 = types.SimpleNamespace(model=model, closures=[fake1, real], closure_rows=[np.array([0]), np.array([1, 2])])
    K1 = K[[1, 2, 3]]
    d1 = leg1[1]
    assert working_mode(robot1, None, q, K=K1) == (int(np.sign(K1[0, d1])), working_mode(robot, None, q, K=K)[0])
    # the built-ins keep their labels (no joint there moves both frames of a closure)
    for name in pc.builtin_robots():
        r = pc.load_robot(name)
        rd = r.create_data()
        Kr = pc.geometry.closure_jacobian(r, rd, r.q_ref)
        expected = tuple(int(np.sign(np.linalg.det(Kr[np.ix_(rw, c.leg_joints)])))
                         for c, rw in zip(r.closures, r.closure_rows) if len(c.leg_joints) == len(rw))
        assert working_mode(r, rd, r.q_ref) == expected
