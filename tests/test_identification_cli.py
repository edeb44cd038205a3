"""``parallel-ctc identify``: the report, the identified model every command loads, and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

import parallel_ctc as pc
from parallel_ctc.cli import main
from parallel_ctc.identification import plan_excitation
from parallel_ctc.identification.regressor import parameter_set
from parallel_ctc.identification.simulated import simulated_log, true_plant_config, true_robot
from parallel_ctc.logs import write_log

from conftest import get_robot


def run_cli(capsys, argv):
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def one_line(rc, err, needles):
    assert rc == 2, (rc, err)
    assert "Traceback" not in err and err.count("\n") == 1, err
    for needle in needles:
        assert needle in err, (needle, err)


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """(identification log, validation log, true robot) of a simulated five-bar (+-30 %, 16-bit encoders)."""
    robot = get_robot("fivebar")
    cfg = true_plant_config(robot, seed=0)
    d = tmp_path_factory.mktemp("ident_logs")
    paths = []
    for seed in (0, 1):
        ex = plan_excitation(robot, duration=4.0, period=1.0, max_evaluations=30, seed=seed)
        log, res = simulated_log(robot, ex.plan.sample(np.arange(0.0, 4.0 + 1e-9, 1e-3)), cfg, seed=seed)
        assert res.failure is None
        paths.append(write_log(d / f"fivebar_{seed}.csv", log.t, log.q, joints=log.joints, tau=log.tau, robot=robot))
    return paths[0], paths[1], true_robot(robot, cfg)


def test_identify_writes_a_model_every_command_loads(capsys, logs, tmp_path):
    ident_log, valid_log, truth = logs
    out = tmp_path / "out"
    rc, text, err = run_cli(capsys, ["identify", "fivebar", "--log", ident_log, "--validate", valid_log, "--out", out])
    assert rc == 0, err
    for needle in ("7 base parameters", "zz:proximal_1", "%sigma", "condition number", "residual torque RMS: q1",
                   "validation RMS: q1"):
        assert needle in text
    names = sorted(p.name for p in out.iterdir())
    assert names == ["fivebar_identified.urdf", "fivebar_identified.yaml", "identification.json", "identification.png"]
    report = json.loads((out / "identification.json").read_text())
    row = {r["name"]: r for r in report["base_parameters"]}
    true_zz = parameter_set(truth).nominal[parameter_set(truth).index("zz:proximal_1")]
    assert row["zz:proximal_1"]["unit"] == "kg m^2"
    assert row["zz:proximal_1"]["value"] == pytest.approx(true_zz, rel=0.02)
    assert report["residual_rms"]["q1"]["unit"] == "N m"
    assert report["validation"]["relative_rms_moving"]["q2"]["value"] < 5.0, report["validation"]
    assert report["validation"]["relative_rms"]["q2"]["value"] >= report["validation"]["relative_rms_moving"]["q2"]["value"]
    robot = pc.load_robot(out / "fivebar_identified.yaml")
    assert robot.model.inertias[robot.joint_id("q1")].inertia[2, 2] == pytest.approx(row["zz:proximal_1"]["value"], rel=1e-9)
    rc, text, err = run_cli(capsys, ["check", out / "fivebar_identified.yaml"])
    assert rc == 0 and "fivebar_identified" in text, err
    rc, text, err = run_cli(capsys, ["dynamics", out / "fivebar_identified.yaml", "--platform", 0.0, 0.15,
                                     "--platform-velocity", 0.1, 0.0, "--platform-acceleration", 1.0, 0.0, "--json"])
    assert rc == 0, err


def test_identify_json_has_units_and_the_consistent_estimate(capsys, logs):
    pytest.importorskip("cvxpy")
    ident_log, _, _ = logs
    rc, text, err = run_cli(capsys, ["identify", "fivebar", "--log", ident_log, "--json", "--consistent",
                                     "--friction", "coulomb"])
    assert rc == 0, err
    d = json.loads(text)
    assert d["consistent"] is True and d["inconsistent_bodies"] == []
    assert [r["name"] for r in d["base_parameters"]] == ["zz:proximal_1", "zz:proximal_2", "m:platform", "fs:q1", "fs:q2"]
    assert all(r["value"] > 0 for r in d["base_parameters"])
    assert d["filter"]["cutoff"]["unit"] == "Hz" and d["noise_sigma"]["q1"]["unit"] == "N m"


def _write_csv(path, header, rows):
    path.write_text(header + "\n" + "\n".join(",".join(str(x) for x in r) for r in rows) + "\n")
    return path


def test_bad_logs_are_one_line_and_write_nothing(capsys, tmp_path):
    out = tmp_path / "out"
    qa = get_robot("fivebar").actuated(get_robot("fivebar").q_ref)
    t = np.arange(0.0, 2.0, 1e-3)
    rows = [[x, qa[0], qa[1], 0.1, 0.1] for x in t]
    header = "t [s],q:q1 [rad],q:q2 [rad],tau:q1 [N m],tau:q2 [N m]"
    nan = rows[:5] + [[0.005, "nan", qa[1], 0.1, 0.1]] + rows[6:]
    cases = [
        (_write_csv(tmp_path / "nan.csv", header, nan), ["nan.csv", "q:q1", "finite"]),
        (_write_csv(tmp_path / "notau.csv", "t,q:q1,q:q2", [r[:3] for r in rows]), ["no tau: columns"]),
        (_write_csv(tmp_path / "dup.csv", header, rows[:3] + [rows[2]] + rows[4:]), ["time", "repeats"]),
        (_write_csv(tmp_path / "unknown.csv", header.replace("q:q2", "q:elbow"), rows), ["elbow"]),
        (_write_csv(tmp_path / "units.csv", header.replace("q:q1 [rad]", "q:q1 [m]"), rows), ["joint 'q1'", "units"]),
        # a robot at rest: nothing is excited, and the message names what
        (_write_csv(tmp_path / "still.csv", header, rows), ["does not excite", "zz:proximal_1", "fs:q2"]),
        (_write_csv(tmp_path / "short.csv", header, rows[:100]), ["too short"]),
    ]
    for path, needles in cases:
        rc, _, err = run_cli(capsys, ["identify", "fivebar", "--log", path, "--out", out])
        one_line(rc, err, needles)
        assert not out.exists(), path
    rc, _, err = run_cli(capsys, ["identify", "fivebar", "--log", tmp_path / "still.csv", "--friction", "dry"])
    one_line(rc, err, ["--friction", "coulomb, viscous"])


def test_consistent_without_cvxpy_names_the_install(capsys, logs, monkeypatch):
    import sys

    ident_log, _, _ = logs
    monkeypatch.setitem(sys.modules, "cvxpy", None)  # import cvxpy raises ImportError
    rc, _, err = run_cli(capsys, ["identify", "fivebar", "--log", ident_log, "--consistent"])
    one_line(rc, err, ["needs cvxpy", 'pip install "parallel_ctc[identify]"'])


def test_essential_and_consistent_together_are_refused(capsys, logs, tmp_path):
    ident_log, _, _ = logs
    rc, _, err = run_cli(capsys, ["identify", "fivebar", "--log", ident_log, "--essential", 10, "--consistent",
                                  "--out", tmp_path / "o"])
    one_line(rc, err, ["--essential or --consistent"])
    assert not (tmp_path / "o").exists()


def test_essential_fixes_the_viscous_terms_of_a_plant_without_them(capsys, logs):
    ident_log, _, _ = logs
    rc, text, err = run_cli(capsys, ["identify", "fivebar", "--log", ident_log, "--essential", 10, "--json"])
    assert rc == 0, err
    d = json.loads(text)
    assert set(d["fixed_not_essential"]) <= {"fv:q1", "fv:q2"} and d["fixed_not_essential"]
    fixed = [r for r in d["base_parameters"] if not r["identified"]]
    assert all(r["value"] == r["nominal"] == 0.0 and r["rel_std_percent"] is None for r in fixed)


@pytest.mark.slow
def test_demo_runs_its_controllers_on_the_identified_model(capsys, logs, tmp_path):
    """`demo fivebar --model FILE`: the controllers compute with the identified description, the
    plant is the built-in five-bar; a description of another mechanism is refused before any run."""
    ident_log, _, _ = logs
    out = tmp_path / "out"
    rc, _, err = run_cli(capsys, ["identify", "fivebar", "--log", ident_log, "--out", out])
    assert rc == 0, err
    rc, text, err = run_cli(capsys, ["demo", "fivebar", "--model", out / "fivebar_identified.yaml", "--json"])
    assert rc == 0, err
    runs = {r["controller"]: r for r in json.loads(text)["runs"]}
    assert runs["overconstraint_free"]["crossed"] and runs["overconstraint_free"]["returned"], runs
    rc, _, err = run_cli(capsys, ["demo", "fivebar", "--model", "3rrr"])
    one_line(rc, err, ["does not describe robot 'fivebar'", "actuated joints"])


def test_a_model_equal_to_the_robot_changes_nothing():
    """paper_experiment(model=robot) is the run without a model, bit for bit (the model is only
    the controllers' robot)."""
    from parallel_ctc.experiments import paper_experiment

    robot = get_robot("fivebar")
    a = paper_experiment(robot, controllers=["overconstraint_free"], duration=0.8)[2]["overconstraint_free"]
    b = paper_experiment(robot, controllers=["overconstraint_free"], duration=0.8,
                         model=pc.load_robot("fivebar"))[2]["overconstraint_free"]
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau_applied, b.tau_applied)
