"""Run logs (parallel_ctc.logs, docs/logs.md): exact round trips, the robot's order and units,
and every malformed log refused with the file, the column and the row named."""

from __future__ import annotations

import json

import numpy as np
import pytest

import parallel_ctc as pc
from parallel_ctc.cli import main
from parallel_ctc.errors import InvalidInputError, LogFormatError
from parallel_ctc.logs import log_from_result, read_log, write_log

from conftest import synthetic_result


@pytest.fixture(scope="module")
def fivebar():
    return pc.load_robot("fivebar", backend="python")


@pytest.fixture(scope="module")
def stewart():
    return pc.load_robot("gough_stewart", backend="python")


def _samples(n_joints, n=50, seed=0):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, n))  # irregular periods, as a real loop's jitter gives
    return t, rng.normal(size=(n, n_joints)), rng.normal(size=(n, n_joints)) * 1e3, rng.normal(size=(n, n_joints))


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_round_trip_is_exact(tmp_path, fivebar, suffix):
    t, q, tau, qd = _samples(2)
    q[3, 0] = np.nextafter(1.0, 2.0)  # the last bit survives the text format
    path = write_log(tmp_path / f"run{suffix}", t, q, joints=fivebar.actuated_joints, tau=tau, qd=qd, robot=fivebar)
    log = read_log(path, fivebar, require=("q", "tau"))
    assert log.joints == fivebar.actuated_joints
    for a, b in ((log.t, t), (log.q, q), (log.tau, tau), (log.qd, qd)):
        assert np.array_equal(a, b)
    assert log.units == {"t": "s", "q:q1": "rad", "q:q2": "rad", "tau:q1": "N m", "tau:q2": "N m",
                         "qd:q1": "rad/s", "qd:q2": "rad/s"}
    assert log.period == pytest.approx(np.median(np.diff(t)))


def test_columns_are_put_in_the_robot_order_and_units_default_to_si(tmp_path, fivebar):
    t, q, tau, _ = _samples(2)
    lines = ["# a lab's logger, columns in its own order, no units", "tau:q2,q:q2,t,q:q1,tau:q1"]
    lines += [",".join(repr(float(v)) for v in (tau[i, 1], q[i, 1], t[i], q[i, 0], tau[i, 0])) for i in range(len(t))]
    (tmp_path / "run.csv").write_text("\n".join(lines) + "\n")
    log = read_log(tmp_path / "run.csv", fivebar)
    assert np.array_equal(log.q, q) and np.array_equal(log.tau, tau) and log.qd is None
    assert log.units["q:q1"] == "rad" and log.units["tau:q2"] == "N m"


def test_prismatic_joints_carry_metres_and_newtons(tmp_path, stewart):
    t, q, tau, _ = _samples(stewart.n)
    path = write_log(tmp_path / "run.csv", t, q, joints=stewart.actuated_joints, tau=tau, robot=stewart)
    header = path.read_text().splitlines()[0]
    assert all(f"q:{j} [m]" in header and f"tau:{j} [N]" in header for j in stewart.actuated_joints)
    assert np.array_equal(read_log(path, stewart).tau, tau)
    # the same numbers labelled as revolute: refused against the prismatic robot, naming the column
    path.write_text(path.read_text().replace("[m]", "[rad]").replace("[N]", "[N m]"))
    with pytest.raises(LogFormatError, match=rf"q:{stewart.actuated_joints[0]} is in rad.*prismatic") as e:
        read_log(path, stewart)
    assert e.value.column == f"q:{stewart.actuated_joints[0]}"


def _csv(tmp_path, text, name="bad.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("text, match", [
    ("t,q:q1,q:q2\n0,1,2\n0.001,nan,2\n", r"line 3, column 'q:q1' is nan"),
    ("t,q:q1,q:q2\n0,1,2\n0.001,1,inf\n", r"column 'q:q2' is inf"),
    ("t,q:q1,q:q2\n0,1,2\n0,1,2\n", r"line 3: time 0 s repeats"),
    ("t,q:q1,q:q2\n0,1,2\n0.002,1,2\n0.001,1,2\n", r"line 4: time 0.001 s goes back from 0.002 s"),
    ("t,q:q1\n0,1\n0.001,1\n", r"no column q:q2"),
    ("t,q:q1,q:q2,q:q9\n0,1,2,3\n0.001,1,2,3\n", r"q:q9 names no actuated joint of robot 'fivebar'"),
    ("t,q:q1,q:q2,speed\n0,1,2,3\n0.001,1,2,3\n", r"column 4 'speed' is not a log column"),
    ("t,q:q1,q:q2,q:q1\n0,1,2,3\n0.001,1,2,3\n", r"column 'q:q1' appears twice"),
    ("t,q:q1,q:q2,tau:q1\n0,1,2,3\n0.001,1,2,3\n", r"tau: columns do not cover the same joints"),
    ("t,q:q1 [deg],q:q2\n0,1,2\n0.001,1,2\n", r"q:q1 is in 'deg'; q columns are in rad or m"),
    ("t [ms],q:q1,q:q2\n0,1,2\n1,1,2\n", r"time must be in s"),
    ("t,q:q1 [rad],tau:q1 [N],q:q2,tau:q2\n0,1,2,3,4\n0.001,1,2,3,4\n", r"mix revolute and prismatic units"),
    ("q:q1,q:q2\n1,2\n1,2\n", r"no column t"),
    ("t,q:q1,q:q2\n0,1,2\n", r"1 sample\(s\); a log needs at least 2"),
    ("t,q:q1,q:q2\n0,1,2\n0.001,1,two\n", r"line 3, column 'q:q2': 'two' is not a number"),
    ("t,q:q1,q:q2\n0,1,2\n0.001,1\n", r"line 3 has 2 values for 3 columns"),
    ("# only a comment\n", r"is empty"),
])
def test_malformed_csv_is_refused_naming_the_place(tmp_path, fivebar, text, match):
    with pytest.raises(LogFormatError, match=match) as e:
        read_log(_csv(tmp_path, text), fivebar)
    assert "bad.csv" in str(e.value) and "\n" not in str(e.value)
    assert isinstance(e.value, InvalidInputError)


def test_torques_required_for_identification(tmp_path, fivebar):
    p = _csv(tmp_path, "t,q:q1,q:q2\n0,1,2\n0.001,1,2\n")
    assert read_log(p, fivebar).tau is None
    with pytest.raises(LogFormatError, match=r"no tau: columns"):
        read_log(p, fivebar, require=("q", "tau"))


def test_malformed_npz_is_refused(tmp_path, fivebar):
    good = {"t": np.array([0.0, 1e-3]), "q:q1": np.zeros(2), "q:q2": np.zeros(2)}
    np.savez(tmp_path / "short.npz", **(good | {"q:q2": np.zeros(3)}))
    with pytest.raises(LogFormatError, match="different lengths"):
        read_log(tmp_path / "short.npz", fivebar)
    np.savez(tmp_path / "units.npz", **good, units=np.array(json.dumps({"q:q1": "m"})))
    with pytest.raises(LogFormatError, match=r"q:q1 is in m, but 'q1' is a revolute joint"):
        read_log(tmp_path / "units.npz", fivebar)
    np.savez(tmp_path / "nan.npz", **(good | {"q:q1": np.array([0.0, np.nan])}))
    with pytest.raises(LogFormatError, match=r"sample 1, column 'q:q1' is nan"):
        read_log(tmp_path / "nan.npz", fivebar)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(LogFormatError, match="not a readable .npz"):
        read_log(tmp_path / "junk.npz", fivebar)
    with pytest.raises(LogFormatError, match="unknown log format '.txt'"):
        read_log(tmp_path / "run.txt", fivebar)
    with pytest.raises(LogFormatError, match="does not exist"):
        read_log(tmp_path / "absent.csv", fivebar)


def test_write_refuses_what_read_would_refuse(tmp_path, fivebar):
    t, q, _, _ = _samples(2)
    t[5] = t[4]
    with pytest.raises(LogFormatError, match="nothing written"):
        write_log(tmp_path / "run.csv", t, q, joints=fivebar.actuated_joints)
    with pytest.raises(LogFormatError, match=r"shape \(50, 3\)"):
        write_log(tmp_path / "run.csv", np.arange(50.0), np.zeros((50, 3)), joints=fivebar.actuated_joints)
    assert not (tmp_path / "run.csv").exists()


@pytest.mark.slow
def test_simulate_writes_the_log_of_its_run(tmp_path, fivebar, capsys):
    """`simulate --log` writes the measured positions and applied torques, which read back as the run."""
    assert main(["simulate", "fivebar", "--paper", "--controller", "overconstraint_free", "--backend", "python",
                 "--log", str(tmp_path / "run.npz"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert str(tmp_path / "run.npz") in out["files"]
    log = read_log(tmp_path / "run.npz", fivebar, require=("q", "tau"))
    plan = pc.paper_trajectory(fivebar)
    js = plan.sample(np.arange(0.0, plan.trajectory.times[-1] + 1e-9, 1e-3))
    assert log.n_samples == len(js.time) and log.t[-1] == pytest.approx(0.8)
    assert np.abs(log.q - js.q_a).max() < 0.02  # the run tracks the plan (max error ~5e-3 rad)
    assert np.abs(log.tau).max() <= 8.0 + 1e-12  # the applied torques, saturated at the DexTAR's 8 N m


def test_log_from_result_is_the_results_arrays(fivebar):
    rng = np.random.default_rng(1)
    r = synthetic_result(2, [False, False], rng.normal(size=(20, 2)), tau_c=rng.normal(size=(20, 2)), limit=[0.5, 0.5])
    r.q_a = rng.normal(size=(20, 2))
    log = log_from_result(fivebar, r)
    assert np.array_equal(log.q, r.q_a) and np.array_equal(log.tau, r.tau_applied) and np.array_equal(log.t, r.time)
    assert log.columns()[:3] == ["t", "q:q1", "q:q2"]


def test_simulate_refuses_a_log_name_before_running(tmp_path, capsys):
    assert main(["simulate", "fivebar", "--paper", "--controller", "overconstraint_free",
                 "--log", str(tmp_path / "run.txt")]) == 2
    assert "a run log is a .csv or .npz file" in capsys.readouterr().err


@pytest.mark.parametrize("flag, argv, example", [
    ("--log", ["simulate", "fivebar", "--paper", "--controller", "ctc"], "run.csv"),
    ("--sdf", ["export", "fivebar"], "robot.sdf"),
    ("--mjcf", ["export", "fivebar"], "robot.xml"),
])
def test_a_folder_given_for_a_file_suggests_a_file_of_that_kind(tmp_path, capsys, flag, argv, example):
    """The one line names the flag and suggests a file name of the flag's own kind (it suggested
    robot.html for every flag)."""
    assert main(argv + [flag, str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{flag} '{tmp_path}' is a folder" in err and err.endswith(example)
