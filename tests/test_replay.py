"""Replay of recorded runs through the platform estimator (parallel_ctc.replay, parallel_ctc.streaming).

The reference is the simulation itself: a run of the paper's five-bar plan written as a log (the
file a lab's loop writes: t, q_a, qd_a, tau) and replayed must give back the plant's platform path,
its assembly-mode sequence and its crossing instants. Tolerances, and why:

- outside the estimator's band (``confident``) the replayed pose is the forward geometric model of
  the logged q_a, so it equals the plant's to the FGM's closure tolerance (1e-9 m) with exact
  encoders, and to a few quanta times ||J_inv^-1|| with 16-bit ones;
- inside the band the encoders do not determine the platform along t_s (the two assembly modes
  meet), the pose is dead-reckoned and the mode switches when the prediction crosses: the crossing
  instants are within CROSSING_TOL = 2 ms (two control periods) of the plant's, both inside the
  interval the replay reports as dead-reckoned, and the pose within a few mm (the distance of the
  two FGM branches one or two samples from the fold).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import parallel_ctc as pc
from conftest import get_robot, paper_plan
from parallel_ctc.cli import main
from parallel_ctc.dynamics import transition
from parallel_ctc.errors import ClosureError, InvalidInputError
from parallel_ctc.geometry import closure_residual, inverse_geometry
from parallel_ctc.replay import replay_log
from parallel_ctc.streaming import StreamingEstimator
from parallel_ctc.viz.plots import crossing_times

#: the replayed crossing instants against the plant's (s): two control periods (see the module docstring)
CROSSING_TOL = 2e-3
#: 16-bit encoders: 2 pi / 2^16 rad
QUANTUM_16 = 2 * math.pi / 2**16


def _simulate(resolution=None):
    robot = get_robot("fivebar")
    _, js = paper_plan()
    ctrl = pc.make_controller("overconstraint_free", robot, pc.Reference.from_joint_trajectory(js),
                              pc.ControllerConfig.critically_damped(robot.n, omega=40.0))
    return pc.simulate(robot, ctrl, js, config=pc.PlantConfig(encoder_resolution=resolution))


@pytest.fixture(scope="module")
def exact_run():
    from parallel_ctc.logs import log_from_result

    res = _simulate()
    return res, log_from_result(get_robot("fivebar"), res)


@pytest.fixture(scope="module")
def quantised_run():
    from parallel_ctc.logs import log_from_result

    res = _simulate(QUANTUM_16)
    return res, log_from_result(get_robot("fivebar"), res)


def _check_against_simulation(rep, res, confident_tol, band_tol):
    assert rep.mode_sequence() == res.summary()["assembly_modes"] == [-1, 1, -1]
    sim_t = crossing_times(res.time, res.delta)  # where the plant's true delta changes sign
    rep_t = [c["t"] for c in rep.crossings()]
    assert len(rep_t) == len(sim_t) == 2
    assert np.max(np.abs(np.array(rep_t) - sim_t)) < CROSSING_TOL, (rep_t, sim_t)
    assert [(c["from"], c["to"]) for c in rep.crossings()] == [(-1, 1), (1, -1)]
    # the true crossing lies in an interval where the estimator said it was dead-reckoning, and so does
    # the replayed one: the encoders bracket what they cannot see
    for ts, tr in zip(sim_t, rep_t):
        assert any(iv["start"] <= ts <= iv["end"] and iv["start"] <= tr <= iv["end"] for iv in rep.lost_confidence())
    err = np.max(np.abs(rep.platform - res.platform), axis=1)
    assert rep.confident.mean() > 0.8  # the band is a small part of the run
    assert err[rep.confident].max() < confident_tol
    assert err.max() < band_tol
    # the replayed mode is the plant's wherever the estimator is confident
    assert np.array_equal(rep.assembly_mode[rep.confident], res.assembly_mode[rep.confident])


@pytest.mark.parametrize("velocity", ["log", "difference"])
def test_replay_gives_back_the_simulated_run(exact_run, velocity):
    res, log = exact_run
    rep = replay_log(get_robot("fivebar"), log, velocity=velocity)
    assert rep.meta["velocity_source"] == ("log qd" if velocity == "log" else "backward difference of q")
    _check_against_simulation(rep, res, confident_tol=1e-7, band_tol=5e-3)


def test_replay_with_quantised_encoders(quantised_run):
    res, log = quantised_run
    rep = replay_log(get_robot("fivebar"), log)
    assert np.all(np.abs(log.q / QUANTUM_16 - np.round(log.q / QUANTUM_16)) < 1e-6)  # the log is quantised
    # a quantum of q_a moves the FGM pose by about ||J_inv^-1|| quantum (~1e-5 m here) outside the band
    _check_against_simulation(rep, res, confident_tol=1e-4, band_tol=5e-3)


def test_replay_of_the_plan_kinematics_gives_the_planned_path():
    # the plan's own actuated positions (no plant, no controller): the replay must return its platform path
    robot = get_robot("fivebar")
    _, js = paper_plan()
    rep = replay_log(robot, js.time, js.q_a)
    planned = [int(m) for m in np.sign(js.delta)]
    assert rep.mode_sequence() == pc.SimulationResult.mode_sequence(None, planned) == [-1, 1, -1]
    err = np.max(np.abs(rep.platform - js.x), axis=1)
    assert err[rep.confident].max() < 1e-7
    plan_t = crossing_times(js.time, js.delta)
    assert np.max(np.abs(np.array([c["t"] for c in rep.crossings()]) - plan_t)) < CROSSING_TOL


def test_streaming_updates_equal_the_batch_replay(quantised_run):
    robot = get_robot("fivebar")
    _, log = quantised_run
    rep = replay_log(robot, log)
    est = StreamingEstimator(robot)
    rows = [est.update(t, q, qd) for t, q, qd in zip(log.t, log.q, log.qd)]
    assert np.array_equal(np.array([e.platform for e in rows]), rep.platform)
    assert np.array_equal(np.array([e.q for e in rows]), rep.q)
    for key in ("delta", "sigma", "residual", "observed", "assembly_mode", "confident"):
        assert np.array_equal(np.array([getattr(e, key) for e in rows]), getattr(rep, key)), key
    # causal: a replay of the first half is the first half of the whole replay
    half = replay_log(robot, log.t[:400], log.q[:400], qd=log.qd[:400])
    assert np.array_equal(half.platform, rep.platform[:400]) and np.array_equal(half.delta, rep.delta[:400])
    # reset starts again from the first sample
    est.reset()
    again = est.update(log.t[0], log.q[0], log.qd[0])
    assert np.array_equal(again.q, rep.q[0])


def test_an_estimate_is_the_fgm_with_its_analysis(exact_run):
    # far from the singularity the estimate is a closed configuration with the measured q_a, and its
    # delta, sigma and assembly mode are those of an independent analysis of that configuration
    robot = get_robot("fivebar")
    data = robot.create_data()
    _, log = exact_run
    est = StreamingEstimator(robot)
    for k, (t, q_a) in enumerate(zip(log.t, log.q)):
        e = est.update(t, q_a)
        if k % 50 == 0 and e.confident:
            assert np.max(np.abs(closure_residual(robot, data, e.q))) < 1e-9
            assert np.allclose(e.q[robot.idx_qa], q_a, atol=0, rtol=0)
            rep = pc.analyze(robot, data, e.q)
            assert e.delta == pytest.approx(rep.delta, abs=1e-12)
            assert e.assembly_mode == rep.assembly_mode
            assert e.sigma == pytest.approx(1.0 - transition(abs(rep.delta), robot.eps, robot.alpha), abs=1e-12)
            assert np.array_equal(e.platform, robot.platform_coordinates(e.q))


def test_the_first_sample_takes_the_asked_assembly_mode(exact_run):
    robot = get_robot("fivebar")
    _, log = exact_run
    for mode in (1, -1):
        e = StreamingEstimator(robot, assembly_mode=mode).update(log.t[0], log.q[0])
        assert e.assembly_mode == mode
    q0 = inverse_geometry(robot, robot.create_data(), [0.0, 0.15])
    e = StreamingEstimator(robot, q0=q0).update(0.0, q0[robot.idx_qa])
    assert np.allclose(e.platform, [0.0, 0.15], atol=1e-9)


def test_a_spatial_robot_replays_its_poses():
    # the 6-UPS (free-flyer platform: m and rad) along a small motion from its reference pose
    robot = get_robot("gough_stewart")
    data = robot.create_data()
    x0 = robot.platform_coordinates(robot.q_ref)
    t = np.arange(0.0, 0.05, 1e-3)
    X = x0 + np.outer(np.sin(2 * np.pi * t / 0.05), [0.01, -0.005, 0.004, 0.02, -0.01, 0.03])
    q_prev, Q = robot.q_ref, []
    for x in X:
        q_prev = inverse_geometry(robot, data, x, q_prev)
        Q.append(robot.actuated(q_prev))
    rep = replay_log(robot, t, np.array(Q))
    assert rep.units()["platform"] == ["m", "m", "m", "rad", "rad", "rad"]
    assert np.all(rep.confident)
    assert np.max(np.abs(rep.platform - X)) < 1e-8
    assert rep.mode_sequence() == [rep.assembly_mode[0]] and rep.crossings() == []


# ------------------------------------------------------------------ bad input (API)
def test_bad_samples_are_refused_with_their_row(exact_run):
    robot = get_robot("fivebar")
    _, log = exact_run
    t, q = log.t.copy(), log.q.copy()
    q[7, 1] = np.nan
    with pytest.raises(InvalidInputError, match=r"q_a\[7, 1\] \(t = 0.007 s, joint 'q2'\) is nan"):
        replay_log(robot, t, q)
    t2 = log.t.copy()
    t2[5] = t2[4]
    with pytest.raises(InvalidInputError, match="sample 5: time 0.004 s does not come after 0.004 s"):
        replay_log(robot, t2, log.q)
    with pytest.raises(InvalidInputError, match=r"q_a has shape \(801, 3\), expected \(801, 2\)"):
        replay_log(robot, log.t, np.zeros((801, 3)))
    with pytest.raises(InvalidInputError, match="velocity 'log' asks for the log's qd"):
        replay_log(robot, log.t, log.q, velocity="log")
    with pytest.raises(InvalidInputError, match="velocity = 'measured'"):
        replay_log(robot, log, velocity="measured")


def test_streaming_refuses_time_going_back_and_keeps_its_state(exact_run):
    robot = get_robot("fivebar")
    _, log = exact_run
    est = StreamingEstimator(robot)
    first = est.update(log.t[0], log.q[0])
    est.update(log.t[1], log.q[1])
    with pytest.raises(InvalidInputError, match="time t = 0.001 s is not after the previous sample's 0.001 s"):
        est.update(log.t[1], log.q[1])
    with pytest.raises(InvalidInputError, match="q_a"):
        est.update(log.t[2], [np.inf, 0.0])
    assert est.last.t == log.t[1]  # the refused samples changed nothing
    with pytest.raises(InvalidInputError, match="assembly_mode = 2"):
        StreamingEstimator(robot, assembly_mode=2)
    assert first.confident


def test_encoders_that_do_not_fit_the_robot_stop_the_replay_at_their_sample(exact_run):
    robot = get_robot("fivebar")
    _, log = exact_run
    q = log.q.copy()
    q[400:] += [1.0, -1.0]  # a jump of 1 rad on each motor: no closed configuration near the prediction
    with pytest.raises(ClosureError, match=r"replay: sample 400: at t = 0.4 s: the measured actuated positions"):
        replay_log(robot, log.t, q)


# ------------------------------------------------------------------ the command
def test_replay_command_json(tmp_path, capsys, exact_run):
    _, log = exact_run
    path = log.write(tmp_path / "run.csv")
    assert main(["replay", "fivebar", "--log", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["summary"]["assembly_modes"] == [-1, 1, -1]
    assert [set(c) for c in out["summary"]["crossings"]] == [{"t", "index", "from", "to"}] * 2
    assert len(out["samples"]) == log.n_samples
    assert {"t", "platform", "delta", "assembly_mode", "sigma", "residual", "observed", "confident"} == set(out["samples"][0])
    assert out["units"]["t"] == "s" and out["units"]["platform"] == ["m", "m"] and out["units"]["residual"] == "m"
    assert out["summary"]["units"]["crossings.t"] == "s"
    assert [s["t"] for s in out["samples"]] == log.t.tolist()
    assert out["files"] == []


def test_replay_command_outputs(tmp_path, capsys, quantised_run):
    _, log = quantised_run
    path = log.write(tmp_path / "run.npz")
    out_dir = tmp_path / "out"
    assert main(["replay", "fivebar", "--log", str(path), "--out", str(out_dir)]) == 0
    text = capsys.readouterr().out
    assert "assembly modes: [-1, 1, -1]" in text and "crossing 2 at t = 0.49" in text and "lost confidence" in text
    assert sorted(f.name for f in out_dir.iterdir()) == ["delta.png", "path.png", "replay.csv", "summary.json"]
    table = np.loadtxt(out_dir / "replay.csv", delimiter=",", skiprows=1)
    assert table.shape == (log.n_samples, 9)
    assert (out_dir / "replay.csv").read_text().splitlines()[0].startswith("t [s],platform:")
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["summary"]["assembly_modes"] == [-1, 1, -1]


def _csv(path, rows, header="t [s],q:q1 [rad],q:q2 [rad]"):
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


@pytest.mark.parametrize("case,expected", [
    ("unknown_joint", "names no actuated joint"),
    ("units", "is in m"),
    ("ragged", "has 2 values for 3 columns"),
    ("nan", "every sample must be finite"),
    ("backwards", "time must increase strictly"),
    ("unreachable", "from any closed configuration"),
])
def test_replay_command_bad_input(tmp_path, capsys, exact_run, case, expected):
    _, log = exact_run
    rows = np.column_stack([log.t, log.q])[:50].tolist()
    header = "t [s],q:q1 [rad],q:q2 [rad]"
    if case == "unknown_joint":
        header = "t [s],q:q1 [rad],q:motor9 [rad]"
    elif case == "units":
        header = "t [s],q:q1 [m],q:q2 [rad]"
    elif case == "ragged":
        rows[10] = rows[10][:2]
    elif case == "nan":
        rows[10][1] = float("nan")
    elif case == "backwards":
        rows[10][0] = rows[8][0]
    elif case == "unreachable":
        for r in rows[20:]:
            r[1] += 1.0
    path = _csv(tmp_path / "bad.csv", rows, header)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    (out_dir / "replay.csv").write_text("old")
    assert main(["replay", "fivebar", "--log", str(path), "--out", str(out_dir)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("parallel-ctc replay: error:") and expected in err[0], err
    assert sorted(f.name for f in out_dir.iterdir()) == ["replay.csv"]  # nothing written, the old file kept
    assert (out_dir / "replay.csv").read_text() == "old"


def _kinematic_run(name, amplitude, duration=0.05):
    """(robot, t, q_a, x): a small smooth platform motion from the reference pose, closed by the IGM."""
    robot = get_robot(name)
    data = robot.create_data()
    x0 = robot.platform_coordinates(robot.q_ref)
    t = np.arange(0.0, duration, 1e-3)
    X = x0 + np.outer(np.sin(2 * np.pi * t / duration), amplitude)
    q_prev, Q = robot.q_ref, []
    for x in X:
        q_prev = inverse_geometry(robot, data, x, q_prev)
        Q.append(robot.actuated(q_prev))
    return robot, t, np.array(Q), X


def test_the_path_plot_shows_the_locus_crossings_and_lost_confidence(exact_run):
    _, log = exact_run
    fivebar = get_robot("fivebar")
    rep = replay_log(fivebar, log)
    labels = rep.plot_path(fivebar).axes[0].get_legend_handles_labels()[1]
    assert {"Type-2 locus", "crossing", "estimator lost confidence", "assembly mode +1", "assembly mode -1"} <= set(labels)
    labels = rep.plot_delta().axes[0].get_legend_handles_labels()[1]
    assert {"crossing", "estimator lost confidence", "delta (estimated)"} <= set(labels)


def test_plots_of_a_planar_robot_with_an_angle_and_of_a_spatial_one(tmp_path):
    from parallel_ctc.viz.locus import _cached_locus  # the plot's own (memoised) locus

    for name, amp in (("3rrr", [0.01, -0.01, 0.05]), ("gough_stewart", [0.01, 0.0, 0.0, 0.0, 0.0, 0.02])):
        robot, t, q, X = _kinematic_run(name, amp)
        rep = replay_log(robot, t, q)
        assert np.max(np.abs(rep.platform - X)) < 1e-8
        rot = [bool(r) for r in robot.platform_is_rotation]
        assert rep.units()["platform"] == ["rad" if r else "m" for r in rot]
        fig = rep.plot_path(robot, tmp_path / f"{name}_path.png")
        labels = fig.axes[0].get_legend_handles_labels()[1]
        # a planar robot's locus is that of the slice through its first pose (the 3-RRR's at theta = 0 has
        # none in its box); a spatial robot's path is drawn without one
        has_locus = name == "3rrr" and bool(_cached_locus(robot, X[0], 61))
        assert ("Type-2 locus" in labels) == has_locus and "crossing" not in labels, labels
        rep.plot_delta(tmp_path / f"{name}_delta.png")
        assert (tmp_path / f"{name}_path.png").stat().st_size > 0 and (tmp_path / f"{name}_delta.png").stat().st_size > 0


def test_replay_command_refuses_an_npz_log_of_unequal_lengths(tmp_path, capsys, exact_run):
    _, log = exact_run
    bad = tmp_path / "bad.npz"
    np.savez(bad, t=log.t, **{"q:q1": log.q[:, 0], "q:q2": log.q[:-1, 1]})
    assert main(["replay", "fivebar", "--log", str(bad), "--json"]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "different lengths" in err[0] and captured.out == ""
