"""Type-1 and coordinate singularities: closed-form boundary poses, statuses, models and controllers.

Type 1: the proximity beta = sigma_min(B_n) (kinematics.type1_proximity) is
checked against the closed form of RR legs (sin of the angle at the leg tip between the
distal link and the line to the motor axis) and of UPS legs (1), and the status at the
five-bar's and the 3-RRR's stretched and folded legs. Coordinate singularities:
Euler-angle platform coordinates at gimbal lock are reported as ``coordinates``, never
``type2``, while a genuine Type-2 singularity on the same robot stays ``type2``.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

import parallel_ctc as pc
from parallel_ctc import dynamics as dy
from parallel_ctc.errors import SingularityError
from parallel_ctc.kinematics import TYPE1_TOL
from conftest import DATA, frame_xy, get_robot, random_closed_configs

KIN = DATA / "kin"
L5 = 0.090  # five-bar link length (m)
A5 = 0.118  # five-bar distance between the motor axes (m)
BASE5 = [np.array([-A5 / 2, 0.0]), np.array([A5 / 2, 0.0])]


def _rr_leg(A, C, l1, l2, elbow_sign):
    """Closed-form IGM of an RR leg from A to C: (actuated angle, elbow angle), elbow sign kept."""
    D = np.asarray(C, dtype=float) - A
    dist = float(np.linalg.norm(D))
    c = (dist * dist - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    d = math.acos(max(-1.0, min(1.0, c))) * (1.0 if elbow_sign >= 0 else -1.0)
    q = math.atan2(D[1], D[0]) - math.atan2(l2 * math.sin(d), l1 + l2 * math.cos(d))
    return q, d


def fivebar_config(robot, C, elbows=None, angles=None):
    """Exact closed configuration of the five-bar with its end-effector at C (m).

    ``elbows``: the sign of each elbow angle (default: the reference's); ``angles``:
    per leg, an exact (q, d) that overrides the closed form (a folded leg, C = A_i).
    """
    q = np.array(robot.q_ref)
    for i in range(2):
        s = np.sign(robot.q_ref[robot.idx_qd[i]]) if elbows is None else elbows[i]
        qi, di = _rr_leg(BASE5[i], C, L5, L5, s) if angles is None or angles[i] is None else angles[i]
        q[robot.idx_qa[i]], q[robot.idx_qd[i]] = qi, di
    q[robot.idx_qx] = C
    return q


def rr_leg_sines(robot, data, q, bases, elbow_frames, tip_points):
    """|sin| of the angle at each leg tip C_i between C_i - B_i and C_i - A_i (closed form of B_n)."""
    out = []
    for A, fe, C in zip(bases, elbow_frames, tip_points):
        B = frame_xy(robot, data, q, fe)
        u, w = C - B, C - A
        out.append(abs(u[0] * w[1] - u[1] * w[0]) / (np.linalg.norm(u) * np.linalg.norm(w)))
    return np.array(out)


# ================================================================ five-bar
def test_fivebar_beta_equals_the_closed_form_at_random_poses(fivebar):
    d = fivebar.create_data()
    for q in [fivebar.q_ref] + random_closed_configs(fivebar, 4, seed=31):
        rep = pc.analyze(fivebar, d, q)
        C = q[fivebar.idx_qx]
        s = rr_leg_sines(fivebar, d, q, BASE5, ["distal_1", "distal_2"], [C, C])
        assert rep.beta == pytest.approx(s.min(), rel=1e-9)
        assert rep.singularity == "none" and rep.t_1 is None


@pytest.mark.parametrize("leg", [0, 1])
def test_fivebar_stretched_leg_is_type1_with_the_lost_actuator(fivebar, leg):
    """|C - A_i| = l1 + l2: B_ii = 0, the lost direction is actuator i alone."""
    d = fivebar.create_data()
    phi = 1.2 if leg == 0 else 2.1
    C = BASE5[leg] + 2 * L5 * np.array([math.cos(phi), math.sin(phi)])
    q = fivebar_config(fivebar, C)
    assert np.abs(pc.closure_residual(fivebar, d, q)).max() < 1e-12
    rep = pc.analyze(fivebar, d, q)
    assert rep.singularity == "type1" and rep.type1 and not rep.type2
    assert rep.beta < 1e-7
    e = np.zeros(2)
    e[leg] = 1.0
    assert_allclose(rep.t_1, e, atol=1e-6)
    assert "Type-1" in rep.hint
    assert rep.as_dict()["singularity"] == "type1" and rep.as_dict()["t_1"] == pytest.approx(e.tolist(), abs=1e-6)
    # slightly inside the workspace: regular again, beta as the closed form says
    C_in = BASE5[leg] + (2 * L5 - 1e-3) * np.array([math.cos(phi), math.sin(phi)])
    q_in = fivebar_config(fivebar, C_in)
    rep_in = pc.analyze(fivebar, d, q_in)
    s = rr_leg_sines(fivebar, d, q_in, BASE5, ["distal_1", "distal_2"], [C_in, C_in])
    assert rep_in.singularity == "none" and rep_in.beta == pytest.approx(s.min(), rel=1e-9) and rep_in.beta > TYPE1_TOL


def test_fivebar_both_legs_stretched_is_type1_although_cond_B_is_one(fivebar):
    """The issue's cond(B) = 1 pose: both B_ii vanish together, so a ratio of B's singular values
    cannot see it; the normalised B_n can."""
    d = fivebar.create_data()
    C = np.array([0.0, math.sqrt((2 * L5) ** 2 - (A5 / 2) ** 2)])
    # the IGM converges at this double root only to ~sqrt(tol): the situation of the issue
    q = pc.inverse_geometry(fivebar, d, C)
    rep = pc.analyze(fivebar, d, q)
    assert rep.cond_B == pytest.approx(1.0, abs=1e-3)
    assert rep.singularity == "type1" and rep.beta < TYPE1_TOL
    # ||B t_1|| = beta / ||V_min / D|| <= beta max_j ||K_a[:, j]||
    assert np.linalg.norm(rep.B @ rep.t_1) <= 1.0001 * rep.beta * np.linalg.norm(rep.K_a, axis=0).max()


def test_fivebar_folded_leg_is_type1(fivebar):
    """l1 = l2: |C - A_1| = |l1 - l2| = 0, the end-effector on the motor axis; actuator 1 moves nothing."""
    d = fivebar.create_data()
    C = BASE5[0].copy()
    q = fivebar_config(fivebar, C, angles=[(0.8, math.pi), None])
    assert np.abs(pc.closure_residual(fivebar, d, q)).max() < 1e-12
    rep = pc.analyze(fivebar, d, q)
    assert rep.singularity == "type1" and rep.beta < 1e-12
    assert_allclose(rep.t_1, [1.0, 0.0], atol=1e-9)


def test_fivebar_models_and_controllers_stop_at_type1(fivebar):
    """The general model (17), (6) and a controller raise SingularityError instead of 1e13 N m."""
    from parallel_ctc.control import ControllerConfig, Reference, make_controller

    d = fivebar.create_data()
    C = BASE5[0] + 2 * L5 * np.array([math.cos(1.2), math.sin(1.2)])
    q = pc.inverse_geometry(fivebar, d, C)  # the double-root accuracy of a user's IGM call
    rep = pc.analyze(fivebar, d, q)
    assert rep.singularity == "type1"
    with pytest.raises(SingularityError, match="Type-1"):
        dy.general_model(fivebar, d, q, np.zeros(2))
    v, a = np.zeros(fivebar.model.nv), np.zeros(fivebar.model.nv)
    with pytest.raises(SingularityError, match="Type-1"):
        dy.inverse_dynamics(fivebar, d, q, v, a)
    n = 5
    T = np.linspace(0.0, 0.1, n)
    qa = np.tile(q[fivebar.idx_qa], (n, 1))
    x = np.tile(C, (n, 1))
    z = np.zeros((n, 2))
    ref = Reference(T, qa, z, z, x, z, z)
    ctrl = make_controller("multi_model", fivebar, ref, ControllerConfig.critically_damped(2, 40.0))
    ctrl.estimator.reset(q)
    with pytest.raises(SingularityError, match="Type-1.*t_1"):
        ctrl.step(0.0, q[fivebar.idx_qa], np.zeros(2))


# ================================================================ 3-RRR
RRR_R, RRR_r, RRR_l = 0.25, 0.06, 0.15


def _rrr_points(x):
    """Base joints A_i and platform joints C_i (world, m) of the 3-RRR at platform pose x = (x, y, theta)."""
    A, C = [], []
    for i in range(3):
        ang = math.pi / 2 + 2 * math.pi * i / 3
        A.append(RRR_R * np.array([math.cos(ang), math.sin(ang)]))
        C.append(np.asarray(x[:2]) + RRR_r * np.array([math.cos(ang + x[2]), math.sin(ang + x[2])]))
    return A, C


def rrr_config(robot, x, exact=None):
    """Exact closed configuration of the 3-RRR at x, elbows as the reference; ``exact`` overrides legs."""
    q = robot.set_platform(np.array(robot.q_ref), x)
    A, C = _rrr_points(x)
    for i in range(3):
        s = np.sign(robot.q_ref[robot.idx_qd[i]])
        qi, di = _rr_leg(A[i], C[i], RRR_l, RRR_l, s) if exact is None or exact[i] is None else exact[i]
        q[robot.idx_qa[i]], q[robot.idx_qd[i]] = qi, di
    return q


def test_3rrr_beta_equals_the_closed_form(rrr):
    d = rrr.create_data()
    for q in [rrr.q_ref] + random_closed_configs(rrr, 4, seed=32):
        x = rrr.platform_coordinates(q)
        A, C = _rrr_points(x)
        assert_allclose(np.array([frame_xy(rrr, d, q, f"tip_{i + 1}") for i in range(3)]), C, atol=1e-9)
        s = rr_leg_sines(rrr, d, q, A, [f"distal_{i + 1}" for i in range(3)], C)
        rep = pc.analyze(rrr, d, q)
        assert rep.beta == pytest.approx(s.min(), rel=1e-8)
        assert rep.singularity == "none"


def test_3rrr_stretched_and_folded_distal_links_are_type1(rrr):
    d = rrr.create_data()
    # stretched leg 1: C_1 = (0, -0.05) is l1 + l2 = 0.30 m below A_1 = (0, 0.25)
    x = np.array([0.0, RRR_R - 2 * RRR_l - RRR_r, 0.0])
    q = rrr_config(rrr, x)
    assert np.abs(pc.closure_residual(rrr, d, q)).max() < 1e-12
    rep = pc.analyze(rrr, d, q)
    assert rep.singularity == "type1" and rep.beta < 1e-7
    assert_allclose(rep.t_1, [1.0, 0.0, 0.0], atol=1e-6)
    # stretched leg 2, towards the centre: C_2 = A_2 + 0.3 (cos 30, sin 30)
    A, _ = _rrr_points([0.0, 0.0, 0.0])
    ang = math.pi / 2 + 2 * math.pi / 3
    C2 = A[1] + 2 * RRR_l * np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)])
    x2 = np.concatenate([C2 - RRR_r * np.array([math.cos(ang), math.sin(ang)]), [0.0]])
    q2 = rrr_config(rrr, x2)
    assert np.abs(pc.closure_residual(rrr, d, q2)).max() < 1e-12
    rep = pc.analyze(rrr, d, q2)
    assert rep.singularity == "type1" and rep.beta < 1e-7
    assert_allclose(rep.t_1, [0.0, 1.0, 0.0], atol=1e-6)


def test_3rrr_folded_distal_links_are_out_of_reach(rrr):
    """Folded (C_i = A_i, |l1 - l2| = 0) is unreachable on this 3-RRR: C_j is within r sqrt(3)
    of C_i = A_i while A_j is R sqrt(3) away, so |C_j - A_j| >= (R - r) sqrt(3) = 0.329 m > l1 + l2."""
    assert (RRR_R - RRR_r) * math.sqrt(3) > 2 * RRR_l
    d = rrr.create_data()
    with pytest.raises(pc.ClosureError):
        pc.inverse_geometry(rrr, d, [0.0, RRR_R - RRR_r, 0.0])


# ================================================================ Gough-Stewart
def test_gough_stewart_has_no_type1_at_nonzero_leg_lengths(gough):
    """A UPS leg: N's row is the leg direction u and K_a's column is u, so B_n = I (beta = 1)
    at every configuration with nonzero leg lengths; the only Type-1 of a prismatic leg is at
    zero length, where the universal joint's columns of K_d vanish too (a leg singularity)."""
    d = gough.create_data()
    for q in [gough.q_ref] + random_closed_configs(gough, 4, seed=33):
        rep = pc.analyze(gough, d, q)
        assert rep.beta == pytest.approx(1.0, abs=1e-12)
        assert_allclose(np.abs(rep.B), np.eye(6), atol=1e-12)
        assert rep.singularity == "none"
    # zero length of leg 1: the leg tip is the base joint, the platform joint b_1 put there
    q = np.array(gough.q_ref)
    q[gough.model.joints[gough.joint_id("rho1")].idx_q] = 0.0
    pin.framesForwardKinematics(gough.model, d.pin_data, q)
    tip = d.pin_data.oMf[gough.model.getFrameId("rod_1")].translation.copy()
    b1 = d.pin_data.oMf[gough.model.getFrameId("platform_b1")].translation.copy()
    x = gough.platform_coordinates(q)
    x[:3] += tip - b1
    q0 = gough.set_platform(q, x)
    qz = pc.inverse_geometry(gough, d, x, guess=q0)
    assert np.abs(pc.closure_residual(gough, d, qz)).max() < 1e-10
    assert abs(qz[gough.model.joints[gough.joint_id("rho1")].idx_q]) < 1e-9
    rep = pc.analyze(gough, d, qz)
    assert rep.leg and rep.singularity == "leg"


# ================================================================ coordinate singularities
def test_euler_gimbal_lock_is_a_coordinate_singularity_not_type2():
    """gs_euler (rx-rz-ry) at rz = +-pi/2 with the platform tilted: A is singular, the locked
    mechanism is rigid (the built-in with the same pose is regular), so ``coordinates``."""
    r = pc.load_robot(KIN / "gs_euler.yaml")
    g = get_robot("gough_stewart")
    d, dg = r.create_data(), g.create_data()
    for x in ([0.0, 0.0, 0.7, 0.4, math.pi / 2, 0.0], [0.05, 0.02, 0.75, 0.3, -math.pi / 2, 0.2]):
        q = pc.inverse_geometry(r, d, x)
        rep = pc.analyze(r, d, q)
        assert rep.singularity == "coordinates" and rep.coordinates and not rep.type2
        assert rep.rank_loss == 1 and abs(rep.delta) < 1e-12
        assert "coordinates" in rep.hint and "not a Type-2" in rep.hint
        # the same platform pose on the built-in (free-flyer coordinates): regular
        pin.framesForwardKinematics(r.model, d.pin_data, q)
        M = d.pin_data.oMf[r.model.getFrameId("platform")]
        qg = pc.inverse_geometry(g, dg, np.concatenate([M.translation, pin.rpy.matrixToRpy(M.rotation)]))
        rep_g = pc.analyze(g, dg, qg)  # |delta| ~ 4e-3 and 9e-3: within eps = 0.01 of the built-in, so
        # "near_type2" (a 90 deg twist of a Gough-Stewart platform is close to its Type-2 locus), but no rank loss
        assert rep_g.singularity in ("none", "near_type2") and rep_g.rank_loss == 0 and not rep_g.coordinates
        assert abs(rep_g.delta) > 1e-3
        # the general model refuses it with the coordinate message, not a Type-2 one
        with pytest.raises(SingularityError, match="coordinate singularity"):
            dy.general_model(r, d, q, np.zeros(6))
    # 0.1 rad from gimbal lock: no rank loss, but |delta| ~ 5e-3 < eps = 0.02 because of the angles
    # (coordinate_weakness ~ 0.29 < 0.5), so "near_coordinates", not "near_type2"; 0.3 rad away: regular
    q = pc.inverse_geometry(r, d, [0.0, 0.0, 0.7, 0.4, math.pi / 2 - 0.1, 0.0])
    rep = pc.analyze(r, d, q)
    assert rep.singularity == "near_coordinates" and rep.rank_loss == 0 and not rep.near_type2
    assert abs(rep.delta) < r.eps and "coordinate singularity" in rep.hint and "gimbal lock" in rep.hint
    q = pc.inverse_geometry(r, d, [0.0, 0.0, 0.7, 0.4, math.pi / 2 - 0.3, 0.0])
    rep = pc.analyze(r, d, q)
    assert rep.singularity == "none" and abs(rep.delta) > r.eps and rep.hint == ""


def test_genuine_type2_stays_type2_with_euler_coordinates():
    """Yaw = 90 deg untilted is the 6-UPS's Type-2 singularity (and a gimbal lock of rx-rz-ry
    at once): a locked motion moves the legs, so ``type2``."""
    r = pc.load_robot(KIN / "gs_euler.yaml")
    d = r.create_data()
    q = pc.inverse_geometry(r, d, [0.0, 0.0, 0.7, 0.0, math.pi / 2, 0.0])
    rep = pc.analyze(r, d, q)
    assert rep.singularity == "type2" and not rep.coordinates
    g = get_robot("gough_stewart")
    dg = g.create_data()
    assert pc.analyze(g, dg, pc.inverse_geometry(g, dg, [0.0, 0.0, 0.7, 0.0, 0.0, math.pi / 2])).singularity == "type2"


def test_partial_rotation_set_gimbal_lock_is_a_coordinate_singularity():
    """foot5: the tool axis along +y (rz = pi/2): ry only spins the virtual platform about its free axis."""
    r = pc.load_robot(KIN / "foot5.yaml")
    d = r.create_data()
    x = r.platform_coordinates(r.q_ref)
    x[4] = math.pi / 2
    q = pc.inverse_geometry(r, d, x)
    rep = pc.analyze(r, d, q)
    assert rep.singularity == "coordinates" and not rep.type2
    x[4] = math.pi / 2 - 0.05  # |delta| ~ 8e-3 < eps: near the coordinate singularity
    assert pc.analyze(r, d, pc.inverse_geometry(r, d, x)).singularity == "near_coordinates"
    x[4] = math.pi / 2 - 0.2  # |delta| ~ 0.05 > eps
    assert pc.analyze(r, d, pc.inverse_geometry(r, d, x)).singularity == "none"


# ================================================================ report
def test_report_keeps_its_fields_and_adds_the_new_ones(fivebar):
    d = fivebar.create_data()
    rep = pc.analyze(fivebar, d, fivebar.q_ref)
    out = rep.as_dict()
    assert {"A", "B", "J_inv", "delta", "t_s", "rank_loss", "singularity", "cond_A", "cond_B", "cond_J"} <= set(out)
    assert out["beta"] == pytest.approx(rep.beta) and 0.0 < rep.beta <= 1.0
    assert out["t_1"] is None and out["coordinates"] is False and out["hint"] == ""
    # constructing a report the old way (without the new fields) still works
    old = pc.KinematicsReport(
        q=rep.q, K_a=rep.K_a, K_d=rep.K_d, K_x=rep.K_x, N=rep.N, A=rep.A, B=rep.B, J_inv=rep.J_inv,
        delta=rep.delta, t_s=rep.t_s, rank_loss=0, singularity="none", type1=False, type2=False, leg=False,
        cond_A=rep.cond_A, cond_B=rep.cond_B, cond_J=rep.cond_J, singular_values=rep.singular_values,
    )
    assert old.beta == 1.0 and old.t_1 is None and not old.coordinates


def test_beta_is_invariant_to_the_actuator_units():
    """A prismatic and a revolute actuator: beta does not change when the closure rows or one
    actuator's column are rescaled (column normalisation), unlike cond(B)."""
    from parallel_ctc.kinematics import type1_proximity

    r = get_robot("3rrr")
    d = r.create_data()
    rep = pc.analyze(r, d, random_closed_configs(r, 1, seed=34)[0])
    Ka = rep.K_a * np.array([1.0, 1000.0, 0.001])[None, :]
    beta, _, _ = type1_proximity(r, Ka, rep.K_d, rep.N)
    assert beta == pytest.approx(rep.beta, rel=1e-12)
    assert np.linalg.cond(rep.N @ Ka) > 1e3 * rep.cond_B


def test_controller_stops_at_a_coordinate_singularity_without_switching_models():
    """A controller at gimbal lock raises the coordinate-singularity error (no model switch)."""
    from parallel_ctc.control import ControllerConfig, Reference, make_controller

    r = pc.load_robot(KIN / "gs_euler.yaml")
    d = r.create_data()
    x = np.array([0.0, 0.0, 0.7, 0.4, math.pi / 2, 0.0])
    q = pc.inverse_geometry(r, d, x)
    n = 5
    z = np.zeros((n, 6))
    ref = Reference(np.linspace(0.0, 0.1, n), np.tile(r.actuated(q), (n, 1)), z, z, np.tile(x, (n, 1)), z, z)
    for name in ("ctc", "multi_model", "overconstraint_free"):
        ctrl = make_controller(name, r, ref, ControllerConfig.critically_damped(6, 40.0))
        ctrl.estimator.reset(q)
        with pytest.raises(SingularityError, match="coordinate singularity.*not a Type-2"):
            ctrl.step(0.0, r.actuated(q), np.zeros(6))
    # a regular pose of the same robot: the controller runs
    x2 = x.copy()
    x2[4] = 0.3
    q2 = pc.inverse_geometry(r, d, x2)
    ref2 = Reference(np.linspace(0.0, 0.1, n), np.tile(r.actuated(q2), (n, 1)), z, z, np.tile(x2, (n, 1)), z, z)
    ctrl = make_controller("multi_model", r, ref2, ControllerConfig.critically_damped(6, 40.0))
    ctrl.estimator.reset(q2)
    tau = ctrl.step(0.0, r.actuated(q2), np.zeros(6))
    assert np.all(np.isfinite(tau)) and ctrl.last["sigma"] == 0.0


def test_controller_stops_near_gimbal_lock_but_switches_near_a_genuine_type2():
    """In the switching band: near gimbal lock (tilted, rz = pi/2 - 0.1) the weak direction is a
    self-motion of the angles, so the controller stops; near the 6-UPS's Type-2 (untilted,
    same rz) the legs move along it, and the multi-model law switches as designed."""
    from parallel_ctc.control import ControllerConfig, Reference, make_controller
    from parallel_ctc.kinematics import COORDINATE_WEAKNESS_TOL, coordinate_weakness

    r = pc.load_robot(KIN / "gs_euler.yaml")
    d = r.create_data()
    n = 5
    z = np.zeros((n, 6))
    out = {}
    for label, x in (("gimbal", [0.0, 0.0, 0.7, 0.4, math.pi / 2 - 0.1, 0.0]),
                     ("type2", [0.0, 0.0, 0.7, 0.0, math.pi / 2 - 0.1, 0.0])):
        x = np.array(x)
        q = pc.inverse_geometry(r, d, x)
        kin = pc.analyze(r, d, q)
        ctrl = make_controller("multi_model", r, Reference(np.linspace(0.0, 0.1, n), np.tile(r.actuated(q), (n, 1)),
                                                           z, z, np.tile(x, (n, 1)), z, z),
                               ControllerConfig.critically_damped(6, 40.0))
        # both in the band |delta| < eps: the report tells them apart as the controller does
        assert kin.singularity == {"gimbal": "near_coordinates", "type2": "near_type2"}[label]
        assert abs(kin.delta) < ctrl.eps
        out[label] = coordinate_weakness(r, d, kin)
        ctrl.estimator.reset(q)
        if label == "gimbal":
            with pytest.raises(SingularityError, match="near a coordinate singularity"):
                ctrl.step(0.0, r.actuated(q), np.zeros(6))
        else:
            tau = ctrl.step(0.0, r.actuated(q), np.zeros(6))
            assert np.all(np.isfinite(tau)) and ctrl.last["sigma"] > 0.0
    assert out["gimbal"] < COORDINATE_WEAKNESS_TOL < out["type2"]


def test_rigid_plant_refuses_a_partial_rotation_set_but_not_a_planar_frame_closure():
    from parallel_ctc.errors import DescriptionError

    r = pc.load_robot(KIN / "foot5.yaml")
    with pytest.raises(DescriptionError, match=r"partial rotation set.*rigid plant is not available"):
        dy.pinocchio_constraints(r)
    # a full weld and a planar frame closure (dropped rows identically zero) are accepted
    cms, _ = dy.pinocchio_constraints(pc.load_robot(KIN / "gs_euler.yaml"))
    assert len(cms) == 7
    cms, _ = dy.pinocchio_constraints(pc.load_robot(DATA / "cad" / "weld_fivebar.yaml"))  # rows [x, y, rz]
    assert len(cms) == 2
