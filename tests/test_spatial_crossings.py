"""The spatial reference crossings (robots/gough_stewart/reference.yaml, robots/delta/reference.yaml):
the planned crossings are the planned ones, the criterion (9) vanishes there, the plan stays in its
corridor, and the overconstraint-free law (27) crosses once and returns in closed loop.

The plan is checked independently of the planner's own report where it can be: the sign changes of
delta on the sampled plan (1 ms), t_s^T w_p at each crossing recomputed from the sampled states, and
the corridor from the sampled platform coordinates against the polyline of the waypoints.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from parallel_ctc import load_robot
from parallel_ctc.experiments import load_reference, reference_experiment, reference_robots

from conftest import reference_case

ROBOTS = ("gough_stewart", "delta")


@functools.lru_cache(maxsize=None)
def _closed_loop(name):
    """The overconstraint-free law (27) on the reference crossing, the reference file's plant."""
    robot, ref, plan, js = reference_case(name)
    _, _, res = reference_experiment(robot, ref, controllers=["overconstraint_free"], plan=plan, reference=js)
    r = res["overconstraint_free"]
    return r, r.summary(r.meta["targets"])


#: the 6-UPS plan takes tens of seconds (built once per session, conftest.reference_case)
CASES = [pytest.param("gough_stewart", marks=pytest.mark.slow), "delta"]


@pytest.fixture(params=CASES)
def case(request):
    return reference_case(request.param)


def test_the_spatial_robots_ship_a_reference_crossing():
    assert set(ROBOTS) <= set(reference_robots())
    for name in ROBOTS:
        ref = load_reference(name)
        robot = load_robot(name)
        assert ref.robot == name and len(ref.eta) == robot.n and len(ref.torque_limit) == robot.n
        # the plant saturates at the robot's own actuator limits
        assert np.allclose(ref.plant.torque_limit, robot.actuator_limits)
        assert [w[2] for w in ref.waypoints][0] == "rest" and [w[2] for w in ref.waypoints][-1] == "rest"


def test_plan_crosses_the_locus_exactly_at_its_cross_waypoints(case):
    robot, ref, plan, js = case
    n_cross = sum(kind == "cross" for _, _, kind in ref.waypoints)
    assert n_cross >= 1
    # delta's sign along the 1 ms samples: one change per 'cross' waypoint, each next to it
    s = np.sign(js.delta)
    flips = np.flatnonzero(s[1:] * s[:-1] < 0)
    assert len(flips) == n_cross, (len(flips), n_cross)
    t_flip = js.time[flips]
    assert np.allclose(t_flip, plan.crossing_times, atol=2 * ref.control_period), (t_flip, plan.crossing_times)
    assert plan.info["locus_crossings"] == n_cross
    # the rest waypoints are held off the locus
    for t, x, kind in ref.waypoints:
        if kind == "rest":
            k = int(np.argmin(np.abs(js.time - t)))
            assert abs(js.delta[k]) >= robot.eps and np.allclose(js.x[k], plan.trajectory.evaluate(t, 0)[0])


def test_criterion_vanishes_at_the_crossings(case):
    robot, ref, plan, js = case
    crit = np.asarray(plan.info["criterion_at_crossings"])
    tol = np.asarray(plan.info["criterion_tolerance"])
    assert crit.shape == tol.shape == (len(plan.crossing_times), 3)
    assert np.all(np.abs(crit) <= tol), (crit, tol)
    # independently: t_s^T w_p on the sampled plan is ~0 at the crossing sample while the wrench itself is not
    for t in plan.crossing_times:
        k = int(np.argmin(np.abs(js.time - t)))
        scale = float(np.max(np.abs(js.criterion))) + 1e-300
        if scale > 1e-6:  # the criterion is not identically zero along the path
            assert abs(js.criterion[k]) <= 1e-3 * scale, (t, js.criterion[k], scale)
        # and bounded around it: the crossing is not a pole of the general model
        win = np.abs(js.time - t) <= 0.02
        assert np.all(np.isfinite(js.criterion[win]))


def test_plan_stays_in_its_corridor(case):
    robot, ref, plan, js = case
    L = float(robot.characteristic_length)
    scale = np.where(np.asarray(robot.platform_is_rotation, dtype=bool), L, 1.0)
    wps = plan.waypoints
    width = float(plan.info["corridor"])
    for k in range(len(wps) - 1):
        a, b = scale * np.asarray(wps[k].x), scale * np.asarray(wps[k + 1].x)
        seg = b - a
        length = float(np.linalg.norm(seg))
        inside = (js.time >= wps[k].t) & (js.time <= wps[k + 1].t)
        P = scale * js.x[inside] - a
        if length == 0.0:  # a hold between two rest waypoints at one point: the platform stays there
            assert np.abs(P).max() <= 1e-9, (k, np.abs(P).max())
            continue
        along = P @ seg / length
        across = np.linalg.norm(P - np.outer(along / length, seg), axis=1)
        tol = 1e-6 * length + 1e-9
        assert along.min() >= -tol and along.max() <= length + tol, (k, along.min(), along.max(), length)
        assert across.max() <= width * length + tol, (k, across.max(), width * length)
    assert plan.info["corridor_deviation"]["excess"] <= plan.info["corridor_deviation"]["tolerance"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS)
def test_overconstraint_free_control_crosses_once_as_planned(name):
    robot, ref, plan, js = reference_case(name)
    r, s = _closed_loop(name)
    n_cross = len(plan.crossing_times)
    assert s["failure"] is None
    assert len(s["desired_assembly_modes"]) == n_cross + 1
    # the plant goes through the planned assembly modes: its delta changes sign once per planned crossing
    assert s["followed_plan"] and s["plant_crossed"] and s["assembly_modes"] == s["desired_assembly_modes"], s
    d = np.sign(r.delta[r.delta != 0])
    assert int(np.sum(d[1:] != d[:-1])) == n_cross


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS)
def test_overconstraint_free_control_crosses_and_returns(name):
    r, s = _closed_loop(name)
    assert s["crossed"] and s["returned"], s
    assert s["estimator_mode_mismatch_steps"] == 0
    assert all(s["reached_targets"]) and s["final_error_m"] <= 2e-3
    if name == "delta":
        assert s["saturated_steps"] == 0
    # the 6-UPS saturates briefly on leaving the switching band (docs/experiments.md): the platform drifts along
    # t_s inside it, where the part of (6) the simplified model omits is up to ~0.25 of the limits on this plan


@pytest.mark.slow
def test_six_ups_plan_needs_no_more_than_its_actuators():
    """The exact efforts of the 6-UPS reference plan, recomputed from the 1 ms samples with (6) written as
    w_b - B^T A^-T w_p, stay within the 2000 N limits away from the crossing instant; the least-jerk plan
    did not (it slows down next to the locus with the criterion unmet), hence the crossing-speed search;
    the motion does not back off from the locus and keeps about half its crossing speed where the
    simplified model takes over."""
    from parallel_ctc.dynamics import wrenches
    from parallel_ctc.planning import BAND_SPEED, CROSSING_WINDOW

    robot, ref, plan, js = reference_case("gough_stewart")
    search = plan.info["crossing_speed_search"]
    assert search["tried"][0]["factor"] == 1.0 and search["tried"][0]["effort_ratio"] > 10.0
    assert search["factor"] > 1.0
    d = robot.create_data()
    tc = plan.crossing_times[0]
    window = CROSSING_WINDOW * min(tc - plan.trajectory.times[0], plan.trajectory.times[2] - tc)
    lim = np.asarray(robot.actuator_limits)
    worst = 0.0
    for k in np.flatnonzero(np.abs(js.time - tc) > window):
        w = wrenches(robot, d, js.q[k], js.v[k], js.a[k])
        tau = w.w_b - w.kin.B.T @ np.linalg.solve(w.kin.A.T, w.w_p)
        worst = max(worst, float(np.max(np.abs(tau) / lim)))
    assert worst <= 1.0, worst
    # monotonic progress in yaw on both segments of the crossing, and at least BAND_SPEED of the crossing
    # speed while |delta| < alpha eps
    # (the yaw coordinate's rate, from the spline; the progress rows hold at samples 3.9 ms apart, so between
    # them a rate of -1e-3 of the crossing speed is tolerated)
    yawd = plan.trajectory.evaluate(js.time, 1)[:, 1, 5]
    v_c = float(plan.trajectory.evaluate(tc, 1)[1, 5])
    seg = (js.time > 0) & (js.time < plan.trajectory.times[2])
    assert yawd[seg].min() >= -1e-3 * v_c, yawd[seg].min()
    # where the simplified model dominates (sigma >= 0.9) the motion keeps about BAND_SPEED of its crossing speed
    # (the rows hold over (band length) / (crossing speed) around the crossing; 0.9 of it is asserted)
    from parallel_ctc.dynamics import sigma_function

    sig = np.array([sigma_function(dl, robot.eps, robot.alpha) for dl in js.delta])
    band = sig >= 0.9
    assert band.sum() > 10 and yawd[band].min() >= 0.9 * BAND_SPEED * v_c, (yawd[band].min(), v_c)


@pytest.mark.slow
def test_six_ups_keeping_the_platform_wrench_tracks_closer_than_the_paper_models():
    """(27) with platform_wrench='keep' (the reference's) against the paper's (21)/(25) ('drop'), which
    leave out the platform's ~206 N weight in the band: both cross and return on this plan; keep tracks
    closer (docs/experiments.md)."""
    from parallel_ctc.control import ControllerConfig

    robot, ref, plan, js = reference_case("gough_stewart")
    r_keep, s_keep = _closed_loop("gough_stewart")
    cfg = ControllerConfig.critically_damped(robot.n, ref.omega, eta=tuple(ref.eta), torque_limit=tuple(ref.torque_limit),
                                             platform_wrench="drop")
    _, _, res = reference_experiment(robot, ref, controllers=["overconstraint_free"], plan=plan, reference=js, config=cfg)
    r = res["overconstraint_free"]
    s_drop = r.summary(r.meta["targets"])
    assert s_drop["crossed"] and s_drop["returned"], s_drop
    assert s_keep["max_error_m"] < s_drop["max_error_m"], (s_keep["max_error_m"], s_drop["max_error_m"])


@pytest.mark.slow
def test_demo_delta_cli_json_and_units(tmp_path, capsys):
    import json

    from parallel_ctc.cli import main

    assert main(["demo", "delta", "--json", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["robot"] == "delta" and out["duration"] == pytest.approx(load_reference("delta").duration)
    assert [r["controller"] for r in out["runs"]] == ["ctc", "multi_model", "overconstraint_free", "overconstraint_eta"]
    assert out["locus_crossings"] == len(out["crossings"]) == 2
    for r in out["runs"]:
        assert r["max_error_unit"] == "rad" and r["effort_unit"] == "N m"  # revolute arms
        assert r["desired_assembly_modes"] == [1, -1, 1] and r["mode_mismatch_steps"] >= 0
    files = {f.split("/")[-1] for f in out["files"]}
    assert {"crossing.html", "workspace.png", "overconstraint_free.png", "ctc.npz"} <= files


def test_reference_file_errors_name_the_file_and_the_key(tmp_path, monkeypatch):
    import shutil

    import parallel_ctc.description.load as description
    import parallel_ctc.experiments as experiments
    from parallel_ctc.errors import DescriptionError, InvalidInputError

    with pytest.raises(InvalidInputError, match="robot '3rrr' has no reference crossing; robots with one: delta"):
        load_reference("3rrr")
    with pytest.raises(InvalidInputError, match="paper_experiment"):
        load_reference("fivebar")
    root = tmp_path / "robots"
    shutil.copytree(description.robots_dir() / "delta", root / "delta")
    monkeypatch.setattr(experiments, "robots_dir", lambda: root)  # where load_reference looks it up
    ref = root / "delta" / "reference.yaml"
    text = ref.read_text()
    ref.write_text(text.replace("  omega: 40", "  omgea: 40"))
    with pytest.raises(DescriptionError, match=r"reference file 'delta/reference.yaml': control: unknown key 'omgea'"):
        load_reference("delta")
    ref.write_text(text.replace("torque_limit: [10, 10, 10]", "torque_limit: [10, 10]"))
    with pytest.raises(DescriptionError, match="control.eta"):
        load_reference("delta")
    ref.write_text(text.replace("waive_limits: [position]", "waive_limits: [effort]"))
    with pytest.raises(DescriptionError, match="waive_limits must be a list of position"):
        load_reference("delta")
    ref.write_text(text.replace("trajectory: crossing.yaml", "trajectory: ../x.yaml"))
    with pytest.raises(DescriptionError, match="trajectory must name a .yaml trajectory file beside it"):
        load_reference("delta")
