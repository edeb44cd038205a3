"""The crossing planner: platform rates, the Type-2 point search, the planner's checks of its
input waypoints and of its output (boundary conditions, criterion, corridor, limits)."""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import parallel_ctc as pc
from parallel_ctc.errors import InvalidInputError, PlanningError
from parallel_ctc.planning import (
    UnplannedCrossingWarning,
    check_path_crossings,
    find_singularity_on_line,
    plan_crossing,
    platform_rates,
)
from parallel_ctc.splines import knot_vector


Y_S = math.sqrt(0.09**2 - 0.031**2)  # the five-bar's Type-2 point on the y axis (m)


@pytest.fixture(scope="module")
def fivebar():
    return pc.load_robot("fivebar")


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


@pytest.mark.slow  # the 6-UPS plan (six_ups_plan) takes over a minute on 2 cores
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


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow  # six_ups_plan
def test_exact_effort_is_the_inverse_dynamics_of_the_plan(six_ups_plan):
    """The planner's efforts are those of (6) away from the crossing (identity: J_inv^T tau = J_inv^T w_b +
    w_p, eq. 11) and (13) at it: the minimum-norm exact solution, which meets (11) because the criterion holds."""
    from parallel_ctc.dynamics import wrenches
    from parallel_ctc.planning.trajectory import _exact_effort

    gs, plan = six_ups_plan
    d = gs.create_data()
    js = plan.sample([0.1, 0.25, 0.3], d)
    for k, at in enumerate((False, False, True)):
        w = wrenches(gs, d, js.q[k], js.v[k], js.a[k])
        tau = _exact_effort(w, at)
        J = w.kin.J_inv
        res = J.T @ tau - (J.T @ w.w_b + w.w_p)
        assert np.linalg.norm(res) <= 1e-6 * np.linalg.norm(w.w_p), (k, res)


# ------------------------------------------------------------------------------ planner
def test_planner_boundary_conditions_and_c4(paper):
    plan, _ = paper
    tr = plan.trajectory
    for w in plan.waypoints:
        left = tr.evaluate(w.t - 1e-9, order=4)
        right = tr.evaluate(w.t + 1e-9, order=4)
        assert np.all(np.abs(left - right) <= 1e-4 * np.array([1, 1, 10, 1e3, 1e5])[:, None]), (w, left - right)
        np.testing.assert_allclose(tr.evaluate(w.t, 0)[0], w.x, atol=1e-12)
        # zero to round-off on the scale of each derivative (m/s^k; the snap of this plan reaches ~1e5 m/s^4)
        atol = 1e-9 * np.array([1.0, 1e2, 1e4, 1e6])[:, None]
        if w.kind == "rest":
            assert np.all(np.abs(tr.evaluate(w.t, 4)[1:]) <= atol), (w, tr.evaluate(w.t, 4)[1:])
        else:  # crossing: xdd, jerk, snap zero (w_p = m_R xdd and its two derivatives)
            assert np.all(np.abs(tr.evaluate(w.t, 4)[2:]) <= atol[1:]), (w, tr.evaluate(w.t, 4)[2:])
            assert abs(w.x[1] - Y_S) < 1e-9  # snapped onto the exact Type-2 point
    assert plan.crossing_times == [0.3, 0.5]
    # the path stays between Pf and P0 (no overshoot to the workspace boundary)
    X = tr.evaluate(np.linspace(0, 0.8, 2001), 0)[:, 0]
    assert X[:, 1].max() <= 0.15 + 1e-9 and X[:, 1].min() >= 0.02 - 1e-9
    assert np.max(np.abs(X[:, 0])) < 1e-12


def test_planner_criterion_and_derivatives_vanish_at_crossings(fivebar, paper):
    plan, js = paper
    scale = np.array([1.0, 1e2, 1e4]) * 0.51 * plan.info["peak_acceleration"]  # N, N/s, N/s^2
    for t in plan.crossing_times:
        phi = plan.criterion_at(t)
        assert np.all(np.abs(phi) < 1e-6 * scale), phi
    # the criterion along the plan is m_R ydd (t_s along y): nonzero away from the crossings
    i = np.argmin(np.abs(js.time - 0.25))
    assert abs(js.criterion[i]) > 1.0


def test_planned_actuated_trajectory_is_consistent(fivebar, paper):
    _, js = paper
    d = fivebar.create_data()
    for k in range(0, len(js.time), 37):
        q = pc.forward_geometry(fivebar, d, js.q_a[k], js.q[k])
        np.testing.assert_allclose(fivebar.platform_coordinates(q), js.x[k], atol=1e-10)
    # qd_a is the time derivative of q_a, qdd_a that of qd_a (central differences, 1 ms)
    dt = js.time[1] - js.time[0]
    np.testing.assert_allclose((js.q_a[2:] - js.q_a[:-2]) / (2 * dt), js.qd_a[1:-1], atol=2e-3 * np.abs(js.qd_a).max())
    np.testing.assert_allclose((js.qd_a[2:] - js.qd_a[:-2]) / (2 * dt), js.qdd_a[1:-1], atol=2e-2 * np.abs(js.qdd_a).max())
    # smooth and bounded through the singularity, and the assembly mode flips twice
    assert np.all(np.isfinite(js.qdd_a)) and np.abs(js.qdd_a).max() < 1e4
    assert [s for s in _rle(np.sign(js.delta))] == [-1, 1, -1]


def _rle(seq):
    out = []
    for s in seq:
        if s != 0 and (not out or out[-1] != s):
            out.append(int(s))
    return out


def test_planner_rejects_bad_waypoints(fivebar):
    with pytest.raises(InvalidInputError, match="starts and ends at rest"):
        plan_crossing(fivebar, [(0, [0, 0.15], "cross"), (1, [0, 0.02], "rest")])
    with pytest.raises(InvalidInputError, match="kind"):
        plan_crossing(fivebar, [(0, [0, 0.15], "rest"), (1, [0, 0.02], "stop")])
    with pytest.raises(InvalidInputError, match="increase"):
        plan_crossing(fivebar, [(0, [0, 0.15], "rest"), (0, [0, 0.02], "rest")])


def test_criterion_along_matches_the_sampled_plan(fivebar, paper):
    from parallel_ctc.dynamics import criterion_along

    _, js = paper
    sl = slice(280, 320, 3)
    crit = criterion_along(fivebar, fivebar.create_data(), js.q[sl], js.v[sl], js.a[sl])
    np.testing.assert_allclose(crit, js.criterion[sl], atol=1e-12)
    # with the point-mass platform the criterion is m_R ydd (t_s = (0, 1))
    np.testing.assert_allclose(crit, 0.51 * js.xdd[sl, 1], atol=1e-9)
    with pytest.raises(InvalidInputError, match="same number"):
        criterion_along(fivebar, fivebar.create_data(), js.q[:3], js.v[:2], js.a[:3])


# ------------------------------------------------------------------ planner
def test_cross_snapped_beyond_its_neighbour_is_refused(fivebar):
    # the nearest Type-2 point to (0, 0.095) along the y axis is y_s = 0.08449 m, beyond the next rest point y = 0.09
    wps = [(0.0, [0, 0.15], "rest"), (0.3, [0, 0.095], "cross"), (0.6, [0, 0.09], "rest")]
    with pytest.raises(InvalidInputError) as e:
        plan_crossing(fivebar, wps)
    msg = str(e.value)
    assert "waypoint #2 (cross" in msg and "not between its neighbours" in msg and "beyond #3" in msg
    assert "0.0844926" in msg  # the snapped point is named


def test_rest_point_on_the_locus_is_refused(fivebar):
    for y in (Y_S, Y_S + 1e-4):  # on it, and within eps of it
        with pytest.raises(InvalidInputError) as e:
            plan_crossing(fivebar, [(0.0, [0, 0.15], "rest"), (0.5, [0, 0.13], "rest"), (1.0, [0, y], "rest")])
        msg = str(e.value)
        assert "waypoint #3 (rest" in msg and "on the Type-2 locus" in msg and "eps = 0.03" in msg


def test_unplanned_crossing_is_an_error_or_a_warning(fivebar):
    wps = [(0.0, [0, 0.15], "rest"), (0.5, [0, 0.02], "rest")]  # straight through y_s, no 'cross'
    with pytest.raises(InvalidInputError) as e:
        plan_crossing(fivebar, wps)
    msg = str(e.value)
    assert "segment #1 (waypoint #1 at t = 0 s -> #2 at t = 0.5 s) crosses the Type-2 locus" in msg
    # the crossing is located: the rest-to-rest polynomial is symmetric, so it passes y_s near 0.25 s
    t_c = float(re.search(r"near t = ([0-9.]+) s", msg).group(1))
    assert abs(t_c - 0.25) < 0.02
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        plan = plan_crossing(fivebar, wps, allow_unplanned_crossings=True)
    assert [w.category for w in rec] == [UnplannedCrossingWarning]
    assert plan.crossing_times == []


def test_planned_paths_keep_delta_sign_inside_segments(paper):
    plan, _ = paper  # planning.paper_trajectory of the five-bar
    times, dl = check_path_crossings(plan)
    flips = times[np.flatnonzero(np.sign(dl[:-1]) != np.sign(dl[1:]))]
    # delta changes sign only at the two crossing waypoints (0.3 s and 0.5 s)
    for tf in flips:
        assert min(abs(tf - 0.3), abs(tf - 0.5)) < 0.01, flips
    assert len(plan.info["crossing_points"]) == 2
    assert abs(plan.info["crossing_points"][0][1] - Y_S) < 1e-9


def test_cross_waypoint_that_only_touches_is_refused(fivebar):
    # going to y_s and back: the snapped point is between the neighbours but the path does not cross
    wps = [(0.0, [0, 0.15], "rest"), (0.3, [0, 0.0845], "cross"), (0.6, [0, 0.1499], "rest")]
    with pytest.raises(InvalidInputError, match=r"waypoint #2 .*(touches the Type-2 locus|not between)"):
        plan_crossing(fivebar, wps)


def test_unreachable_rest_waypoint_is_named_before_any_crossing_logic(fivebar):
    # (0, 0.5) m is beyond the DexTAR's reach (links 0.09 m, tip at most 0.18 m from a motor axis): the
    # problem is the rest point, not the snapped crossing point (which lies before #1 on this line)
    for wps, k in (([(0.0, [0, 0.15], "rest"), (0.3, [0, 0.084], "cross"), (0.6, [0, 0.5], "rest")], 3),
                   ([(0.0, [0, 0.5], "rest"), (0.3, [0, 0.084], "cross"), (0.6, [0, 0.02], "rest")], 1)):
        with pytest.raises(PlanningError) as e:
            plan_crossing(fivebar, wps)
        msg = str(e.value)
        assert f"waypoint #{k} (rest" in msg and "[0, 0.5] (m, m)" in msg and "out of reach" in msg, msg
        assert "outside the robot's workspace" in msg and "not between" not in msg, msg
        assert e.value.limit == "workspace"


def test_absent_position_limits_are_not_planned_against():
    """A <limit effort velocity/> without lower/upper reads as [0, 0] in Pinocchio: no limit, so
    a rest-to-rest plan of the limit-free five-bar is accepted (it was refused against 0 rad with
    an excess of ~1e300 %). A real limit at 0 is still checked, its excess a share of the range."""
    wps = [(0.0, [0.0, 0.15], "rest"), (0.5, [0.02, 0.12], "rest")]
    free = pc.load_robot(Path(__file__).resolve().parent / "data" / "kin" / "fivebar_nolimits.yaml")
    lim = pc.plan_crossing(free, wps).info["limits"]["position"]
    assert lim["bound"] is None and lim["excess"] == 0.0 and lim["peak"] > 1.6  # q1 reaches 1.67 rad
    f = pc.load_robot("fivebar")
    m = pin.Model(f.model)
    i = f.model.joints[f.joint_id("q1")].idx_q
    m.lowerPositionLimit[i], m.upperPositionLimit[i] = 0.0, 1.6
    with pytest.raises(pc.PlanningError, match=r"against 1\.6 rad \(over by 0\.0[0-9]+ rad, [0-9] % of the joint's range\)"):
        pc.plan_crossing(f.with_model(m), wps)


@pytest.mark.slow
def test_a_plan_is_bit_identical_across_processes_whatever_the_hash_seed(tmp_path):
    """The paper plan sampled on the control grid in fresh processes with other hash seeds (and
    environments of other sizes, which move the heap): the same bytes. It differed in the last
    digits between processes (2606.36900309428 against 2606.369003094296)."""
    import hashlib
    import os
    import subprocess
    import sys

    code = ("import hashlib, numpy as np, parallel_ctc as pc\n"
            "r = pc.load_robot('fivebar', backend='python')\n"
            "js = pc.paper_trajectory(r).sample(np.arange(0, 0.8 + 1e-9, 1e-3))\n"
            "print(hashlib.sha256(b''.join(np.ascontiguousarray(a).tobytes() for a in (js.q, js.v, js.a))).hexdigest())\n")
    digests = set()
    for seed, pad in (("1", 0), ("2", 3000), ("12345", 777)):
        env = {**os.environ, "PYTHONHASHSEED": seed, "PCTC_TEST_PAD": "x" * pad}
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
        assert out.returncode == 0, out.stderr
        digests.add(out.stdout.strip())
    assert len(digests) == 1, digests


@pytest.mark.slow
def test_a_long_list_of_rest_waypoints_is_planned():
    """200 rest waypoints over 180 s (a valid path: every point reachable, far from the locus)
    was refused once the unknowns hit the dense programme's cap ("the equality conditions put
    the trajectory outside its corridor"); the sparse programme keeps its knots per interval."""
    from parallel_ctc.planning import programme

    robot = pc.load_robot("fivebar")
    n, T = 200, 180.0
    wps = [(0.0, [0.0, 0.15], "rest")] + [
        (k * T / (n - 1), [0.02 * math.sin(k), 0.15 + 0.01 * math.cos(k)], "rest") for k in range(1, n)]
    plan = pc.plan_crossing(robot, wps)
    assert len(plan.crossing_times) == 0
    js = plan.sample(np.array([w[0] for w in wps]))
    np.testing.assert_allclose(js.x, np.array([w[1] for w in wps]), atol=1e-7)  # every rest point held
    assert 2 * programme.KNOTS_PER_INTERVAL * (n - 1) <= programme.MAX_UNKNOWNS
