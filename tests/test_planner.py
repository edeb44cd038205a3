"""The crossing planner (issue 12): splines, the quadratic programme, and the planner's checks of its output."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import parallel_ctc as pc
from parallel_ctc.errors import PlanningError
from parallel_ctc.planning import find_singularity_on_line, plan_crossing, platform_rates
from parallel_ctc.splines import DEGREE, basis, cost_matrix, knot_vector, solve_qp

Y_S = math.sqrt(0.09**2 - 0.031**2)  # the five-bar's Type-2 point on the y axis (m)


def test_basis_derivatives_and_cost_matrix_are_exact():
    kn = knot_vector([0.0, 0.3, 0.5], [5, 3], centred=[1])
    assert not np.any(np.isclose(kn, 0.3))  # the centred waypoint sits inside a knot interval
    nb = len(kn) - DEGREE - 1
    c = np.random.default_rng(0).normal(size=nb)
    t = np.linspace(0.01, 0.49, 7)
    h = 1e-5
    for d in range(1, 4):  # derivative rows against central differences of the order below
        fd = (basis(kn, t + h, d - 1) - basis(kn, t - h, d - 1)) @ c / (2 * h)
        np.testing.assert_allclose(basis(kn, t, d) @ c, fd, rtol=1e-5, atol=1e-5 * np.abs(fd).max())
    # c^T Q c = integral of the squared jerk (dense midpoint rule)
    tt = np.linspace(0, 0.5, 400001)
    jerk = basis(kn, 0.5 * (tt[1:] + tt[:-1]), 3) @ c
    assert c @ cost_matrix(kn, 3) @ c == pytest.approx(float(np.sum(jerk**2) * (tt[1] - tt[0])), rel=1e-6)


def test_qp_matches_the_closed_form_projection_and_reports_infeasibility():
    # projection of z0 onto {sum z = 1, 0 <= z <= 1}: z = clip(z0 - nu, 0, 1) with nu set by the sum
    z0 = np.array([0.9, 0.4, -0.3, 0.2])
    z = solve_qp(np.eye(4), -z0, np.ones((1, 4)), [1.0], np.eye(4), np.zeros(4), np.ones(4))
    nu = (0.9 + 0.4 + 0.2 - 1.0) / 3  # (0.9 - nu) + (0.4 - nu) + (0.2 - nu) = 1, the third clipped at 0
    np.testing.assert_allclose(z, np.clip(z0 - nu, 0, 1), atol=1e-9)
    with pytest.raises(PlanningError) as e:  # sum z = 5 with every z <= 1: 0.25 beyond the box at best
        solve_qp(np.eye(4), -z0, np.ones((1, 4)), [5.0], np.eye(4), np.zeros(4), np.ones(4))
    assert e.value.limit == "corridor" and e.value.value == pytest.approx(0.25, abs=1e-6)


def test_free_flyer_rates_are_the_local_twist():
    gs = pc.load_robot("gough_stewart")
    x = np.array([0.01, -0.02, 0.7, 0.1, -0.05, 1.3])
    xd = np.array([0.2, 0.1, -0.3, 0.5, 0.4, -0.7])
    xdd = np.array([1.0, -2.0, 0.5, 3.0, -1.0, 2.0])
    q = lambda t: gs.set_platform(gs.neutral(), x + xd * t + 0.5 * xdd * t**2)  # noqa: E731
    h = 1e-6
    idx = slice(gs.model.joints[gs.platform_joint_ids[0]].idx_q, None)
    v_fd = lambda t: pin.difference(gs.model, q(t - h), q(t + h))[gs.idx_x] / (2 * h)  # noqa: E731
    v, a = platform_rates(gs, x, xd, xdd)
    np.testing.assert_allclose(v, v_fd(0.0), atol=1e-7)
    np.testing.assert_allclose(a, (v_fd(1e-4) - v_fd(-1e-4)) / 2e-4, atol=1e-5)
    assert idx.start is not None


def test_singular_point_is_found_when_samples_are_out_of_reach():
    five = pc.load_robot("fivebar")
    d = five.create_data()
    # samples from y = 0.0 to 0.18 m: beyond y_max = 0.170 m the five-bar cannot close
    x = find_singularity_on_line(five, d, [0.0, 0.09], [0.0, 1.0], span=0.09,
                                 q_guess=pc.inverse_geometry(five, d, [0.0, 0.09]))
    assert abs(x[1] - Y_S) < 1e-9 and x[0] == 0.0


@pytest.fixture(scope="module")
def six_ups_plan():
    gs = pc.load_robot("gough_stewart")
    wps = [(0.0, [0, 0, 0.7, 0, 0, 1.2], "rest"), (0.3, [0, 0, 0.7, 0, 0, 1.5708], "cross"),
           (0.6, [0, 0, 0.7, 0, 0, 1.9], "rest")]
    return gs, plan_crossing(gs, wps)


def test_six_ups_yaw_crossing_is_planned_once_inside_its_corridor(six_ups_plan):
    gs, plan = six_ups_plan
    assert plan.criterion_mode == "wrench"  # gravity along t_s: c_x != 0
    assert plan.info["locus_crossings"] == 1
    tt = np.linspace(0, 0.6, 6001)
    X = plan.trajectory.evaluate(tt, 2)
    assert X[:, 0, 5].min() >= 1.2 - 1e-9 and X[:, 0, 5].max() <= 1.9 + 1e-9  # never wanders beyond its ends
    js = plan.sample(tt[::20])
    s = np.sign(js.delta)
    assert int(np.sum(s[1:] != s[:-1])) == 1
    # criterion and its two derivatives at the crossing, recomputed with another step, below the tolerance
    phi = plan.criterion_at(0.3, h=2e-4)
    assert np.all(np.abs(phi) <= np.asarray(plan.info["criterion_tolerance"][0])), phi
    # the free-fall condition along t_s: the yaw acceleration at the crossing is about 38 rad/s^2 (gravity)
    assert 30.0 < plan.trajectory.evaluate(0.3, 2)[2, 5] < 45.0
    assert plan.info["limits"]["effort"]["peak"] < 2000.0


def test_limits_are_checked_and_named():
    from parallel_ctc.planning import paper_trajectory

    five = pc.load_robot("fivebar")
    # the paper's path in 0.5 s instead of 0.8: about 9.8 N m planned on q2, beyond the 8 N m
    with pytest.raises(PlanningError) as e:
        paper_trajectory(five, duration=0.5, check_limits=True)
    assert e.value.limit == "actuator limit" and e.value.bound in (8.0, -8.0)
    assert abs(e.value.value) > 8.0 and "over by" in str(e.value) and "'q" in str(e.value)


def test_graded_knots_only_add_knots_near_a_crossing():
    # a 1.5 s interval on each side of a crossing (spacing 1.5/32 = 47 ms > 20 ms): refined within 0.2 s
    T, per = [0.0, 1.5, 3.0, 3.5], [32, 32, 16]
    plain = np.unique(knot_vector(T, per, centred=[1]))
    fine = np.unique(knot_vector(T, per, centred=[1], fine=[(1, 0.2, 0.02)]))
    # knots added, none removed, except the two around the crossing, which the centring replaces (it sits in
    # the middle of one knot interval) whatever the spacing
    around = np.argsort(np.abs(plain - 1.5))[:2]
    assert set(np.round(np.delete(plain, around), 12)) <= set(np.round(fine, 12))
    inner = fine[(fine > 1.5 - 0.2 + 1e-9) & (fine < 1.5 + 0.2 - 1e-9)]
    # at most 0.02 s apart, except the two halves either side of the crossing (it sits mid-interval: 1.5 x)
    gaps = np.diff(inner)
    assert gaps.max() <= 1.5 * 0.02 + 1e-12 and np.sum(gaps > 0.02 + 1e-12) <= 2
    away = fine[(fine > 1.72) & (fine <= 3.0)]
    assert np.allclose(np.diff(away), 1.5 / 32)  # unchanged away from it
    # intervals already finer than the spacing (the five-bar's paper path) are left exactly as they were
    T5, per5 = [0.0, 0.6, 0.8, 1.0, 1.6], [32, 32, 32, 32]
    a = knot_vector(T5, per5, centred=[1, 3])
    b = knot_vector(T5, per5, centred=[1, 3], fine=[(1, 0.2, 0.02), (3, 0.2, 0.02)])
    assert np.array_equal(a, b)


def test_check_limits_names_and_waivers():
    from parallel_ctc.errors import InvalidInputError
    from parallel_ctc.planning import paper_trajectory

    five = pc.load_robot("fivebar")
    for bad, shown in ((["torque"], "unknown limit 'torque'"), (["effort", 3], "unknown limit 3"),
                       (math.nan, "check_limits: nan"), (None, "check_limits: None")):
        with pytest.raises(InvalidInputError, match=shown):
            paper_trajectory(five, duration=0.5, check_limits=bad)
    # the 0.5 s path exceeds only the actuator limit: waived, it plans and reports it
    plan = paper_trajectory(five, duration=0.5, check_limits=["position", "velocity"])
    assert set(plan.info["waived_limits"]) == {"effort"}
    assert plan.info["waived_limits"]["effort"]["excess"] > 0
    with pytest.raises(PlanningError) as e:
        paper_trajectory(five, duration=0.5, check_limits=["effort"])
    assert e.value.limit == "actuator limit"
    # crossing faster makes it worse there (the efforts are the motion's, not the locus's): the search stops
    assert "up to x1.25 tried" in str(e.value)


def test_exact_effort_is_the_inverse_dynamics_of_the_plan(six_ups_plan):
    """The planner's efforts are those of (6) away from the crossing (identity: J_inv^T tau = J_inv^T w_b +
    w_p, eq. 11) and (13) at it: the minimum-norm exact solution, which meets (11) because the criterion holds."""
    from parallel_ctc.dynamics import wrenches
    from parallel_ctc.planning import _exact_effort

    gs, plan = six_ups_plan
    d = gs.create_data()
    js = plan.sample([0.1, 0.25, 0.3], d)
    for k, at in enumerate((False, False, True)):
        w = wrenches(gs, d, js.q[k], js.v[k], js.a[k])
        tau = _exact_effort(w, at)
        J = w.kin.J_inv
        res = J.T @ tau - (J.T @ w.w_b + w.w_p)
        assert np.linalg.norm(res) <= 1e-6 * np.linalg.norm(w.w_p), (k, res)
