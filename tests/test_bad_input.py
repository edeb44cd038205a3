"""The bad-input suite: every bad input gives a documented outcome, never a traceback.

CLI cases assert the exit status (2 bad input, 3 ``simulate`` run failed, docs/cli.md),
that stderr is exactly one line without "Traceback", and that it names the problem.
API cases assert the exception type (a :mod:`parallel_ctc.errors` class) and the message.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import parallel_ctc as pc
from parallel_ctc.cli import main
from parallel_ctc.control import ControllerConfig, Reference, make_controller
from parallel_ctc.dynamics import general_model, projector_G, sigma_function, state_from_platform
from parallel_ctc.errors import ClosureError, InvalidInputError, ParallelCtcError, RobotNotFoundError
from parallel_ctc.experiments import PAPER_TARGETS, overconstraint_study, paper_experiment
from parallel_ctc.planning import paper_trajectory, plan_crossing
from parallel_ctc.simulation import PlantConfig, simulate

from conftest import paper_plan

ROBOTS = Path(__file__).resolve().parents[1] / "robots" / "urdf"
P0 = ["0", "0.15"]


def run_cli(capsys, argv):
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def assert_one_line_error(rc, err, code, needles):
    assert rc == code, (rc, err)
    assert "Traceback" not in err, err
    assert err.count("\n") == 1 and err.endswith("\n"), f"not one line: {err!r}"
    for needle in needles:
        assert needle in err, (needle, err)


# ------------------------------------------------------------------------------ CLI arguments
KIN = ["kinematics", "fivebar", "--platform"]
DYN = ["dynamics", "fivebar", "--platform", *P0, "--platform-velocity", "0", "0", "--platform-acceleration", "0", "0"]
SIM = ["simulate", "fivebar", "--controller", "overconstraint_free", "--paper"]

CLI_CASES = [
    # kinematics / poses
    (KIN + ["nan", "0.1"], ["--platform", "'nan' is not finite"]),
    (KIN + ["inf", "0.1"], ["--platform", "'inf' is not finite"]),
    (KIN + ["-inf", "0.1"], ["--platform", "'-inf' is not finite"]),
    (KIN + ["1e300", "0"], ["--platform", "outside [-1e+06, 1e+06]"]),
    (KIN + ["abc", "0"], ["--platform", "'abc' is not a number"]),
    (KIN + ["0"], ["platform coordinates x needs 2 values"]),
    (KIN + ["0", "0.15", "0.1"], ["platform coordinates x needs 2 values"]),
    (KIN + ["5", "5"], ["did not converge", "out of the workspace"]),
    (KIN + [*P0, "--working-mode", "2", "1"], ["--working-mode", "outside [-1, 1]"]),
    (KIN + [*P0, "--working-mode", "0.5", "1"], ["--working-mode", "'0.5' is not an integer"]),
    (KIN + [*P0, "--bogus"], ["unrecognized arguments: --bogus"]),
    (["kinematics", "fivebar"], ["the following arguments are required: --platform"]),
    (["kinematics", "no_such_robot", "--platform", *P0], ["no_such_robot"]),
    (["kinematics", "x" * 5000, "--platform", *P0], ["cannot be used"]),
    (["bogus_command"], ["invalid choice: 'bogus_command'"]),
    # modes
    (["modes", "fivebar", "--actuated", "nan", "1"], ["--actuated", "'nan' is not finite"]),
    (["modes", "fivebar", "--actuated", "1"], ["actuated coordinates q_a needs 2 values"]),
    (["modes", "fivebar", "--actuated", "1.6", "1.5", "--seeds", "0"], ["--seeds", "outside [1, 100000]"]),
    (["modes", "fivebar", "--actuated", "1.6", "1.5", "--seeds", "1.5"], ["--seeds", "'1.5' is not an integer"]),
    (["modes", "fivebar", "--actuated", "1.6", "1.5", "--seeds", "-3"], ["--seeds", "outside [1, 100000]"]),
    (["modes", "fivebar", "--actuated", "1.6", "1.5", "--seeds", "1e9"], ["--seeds", "not an integer"]),
    # dynamics
    (DYN + ["--eps", "0"], ["--eps", "outside (0, 1]"]),
    (DYN + ["--eps", "-0.1"], ["--eps", "outside (0, 1]"]),
    (DYN + ["--eps", "2"], ["--eps", "outside (0, 1]"]),
    (DYN + ["--eps", "nan"], ["--eps", "not finite"]),
    (DYN + ["--alpha", "1"], ["--alpha", "outside (1, 1e+06]"]),
    (DYN + ["--alpha", "0.5"], ["--alpha", "outside (1, 1e+06]"]),
    (DYN + ["--alpha", "inf"], ["--alpha", "not finite"]),
    (["dynamics", "fivebar", "--platform", *P0, "--platform-velocity", "0", "0", "0", "--platform-acceleration", "0", "0"],
     ["platform velocity xd needs 2 values"]),
    (["dynamics", "fivebar", "--platform", *P0, "--platform-velocity", "0", "0", "--platform-acceleration", "nan", "0"],
     ["--platform-acceleration", "not finite"]),
    (["dynamics", "fivebar", "--platform", *P0, "--platform-velocity", "1e7", "0", "--platform-acceleration", "0", "0"],
     ["--platform-velocity", "outside"]),
    # demo
    (["demo", "fivebar", "--duration", "nan"], ["--duration", "not finite"]),
    (["demo", "fivebar", "--duration", "0"], ["--duration", "outside [0.1, 600]"]),
    (["demo", "fivebar", "--duration", "-1e-3"], ["--duration", "outside [0.1, 600]"]),
    (["demo", "fivebar", "--duration", "1e4"], ["--duration", "outside [0.1, 600]"]),
    (["demo", "fivebar", "--plant-friction", "-0.1"], ["--plant-friction", "outside [0, 10]"]),
    (["demo", "fivebar", "--pin-radius", "0"], ["--pin-radius", "outside (0, 1]"]),
    (["demo", "fivebar", "--closure-stiffness", "-5"], ["--closure-stiffness", "outside (0, 1e+12]"]),
    (["demo", "fivebar", "--closure-damping", "-1"], ["--closure-damping", "outside [0, 1e+09]"]),
    (["demo", "3rrr"], ["invalid choice: '3rrr'"]),
    # simulate
    (SIM + ["--omega", "0"], ["--omega", "outside (0, 10000]"]),
    (SIM + ["--omega", "nan"], ["--omega", "not finite"]),
    (SIM + ["--omega", "-40"], ["--omega", "outside (0, 10000]"]),
    (SIM + ["--inertia-scale", "0"], ["--inertia-scale", "outside (0, 100]"]),
    (SIM + ["--friction-scale", "-1"], ["--friction-scale", "outside [0, 100]"]),
    (SIM + ["--eta", "nan", "1"], ["--eta", "not finite"]),
    (SIM + ["--eta", "1"], ["--eta needs 2 values"]),
    (SIM + ["--duration", "1e4"], ["--duration", "outside [0.1, 600]"]),
    (["simulate", "fivebar", "--controller", "bogus", "--paper"], ["--controller", "invalid choice: 'bogus'"]),
    (["simulate", "fivebar", "--controller", "ctc"], ["one of the arguments --trajectory --paper is required"]),
    (["simulate", "fivebar", "--controller", "ctc", "--paper", "--trajectory", "t.yaml"], ["not allowed with argument"]),
    (["simulate", "3rrr", "--controller", "ctc", "--paper"], ["the paper's trajectory is for the five-bar"]),
    # study
    (["study", "overconstraint", "--durations", "0"], ["--durations", "outside [0.1, 600]"]),
    (["study", "overconstraint", "--frictions", "-1"], ["--frictions", "outside [0, 10]"]),
    (["study", "overconstraint", "--stiffnesses", "-1"], ["--stiffnesses", "outside [0, 1e+12]"]),
    (["study", "overconstraint", "--damping-ratio", "nan"], ["--damping-ratio", "not finite"]),
    (["study", "overconstraint", "--eta-scales", "inf"], ["--eta-scales", "not finite"]),
    (["study", "bogus"], ["invalid choice: 'bogus'"]),
    # view (before meshcat is needed: argument errors)
    (["view", "fivebar", "--timeout", "0"], ["--timeout", "outside (0, 1e+07]"]),
    (["view", "fivebar", "--timeout", "nan"], ["--timeout", "not finite"]),
    (["view", "fivebar", "--platform", "nan", "0"], ["--platform", "not finite"]),
    # check
    (["check", "no_such_robot"], ["unknown robot 'no_such_robot'"]),
    (["check", "/nonexistent/dir/robot.yaml"], ["/nonexistent/dir/robot.yaml"]),
]


@pytest.mark.parametrize("argv, needles", CLI_CASES, ids=[" ".join(c[0])[:60] for c in CLI_CASES])
def test_cli_bad_argument(capsys, argv, needles):
    rc, _, err = run_cli(capsys, argv)
    assert_one_line_error(rc, err, 2, needles)


def test_negative_numbers_in_scientific_notation_parse(capsys):
    rc, out, err = run_cli(capsys, KIN + ["-1e-3", "0.15", "--json"])
    assert rc == 0 and err == ""
    import json

    assert json.loads(out)["platform"] == pytest.approx([-1e-3, 0.15], abs=1e-12)
    rc, out, _ = run_cli(capsys, KIN + ["-.5E-3", "1.5e-1"])
    assert rc == 0 and "-0.0005" in out


def test_help_shows_defaults(capsys):
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "(default: 40)" in out and "(default: 1.05)" in out and "(default: 0.005)" in out


# ------------------------------------------------------------------------------ trajectory files
GOOD_WP = "  - {t: 0.0, x: [0.0, 0.15]}\n  - {t: 1.0, x: [0.0, 0.12]}\n"

TRAJ_CASES = [
    ("- 1\n- 2\n", ["needs a mapping with a 'waypoints' list"]),
    ("criterion: auto\n", ["needs a mapping with a 'waypoints' list"]),
    ("", ["needs a mapping with a 'waypoints' list"]),
    ("waypoints:\n" + GOOD_WP + "speed: 3\n", ["unknown key 'speed'", "valid keys: criterion, waypoints"]),
    ("waypoints: 3\n", ["'waypoints' must be a list of at least 2 waypoints"]),
    ("waypoints:\n  - {t: 0.0, x: [0, 0.15]}\n", ["at least 2 waypoints"]),
    ("waypoints:\n" + "".join(f"  - {{t: {k}, x: [0, 0.15]}}\n" for k in range(201)), ["201 waypoints, more than the 200"]),
    ("waypoints: [1, 2]\n", ["waypoint #1 must be a mapping"]),
    ("waypoints:\n  - {t: 0.0, x: [0, 0.15]}\n  - {t: 1.0, x: [0, 0.1], knd: cross}\n",
     ["waypoint #2: unknown key 'knd'", "valid keys: t, x, kind"]),
    ("waypoints:\n  - {x: [0, 0.15]}\n  - {t: 1.0, x: [0, 0.1]}\n", ["waypoint #1 has no 't'"]),
    ("waypoints:\n  - {t: 0.0, x: [0, 0.15]}\n  - {t: 1.0}\n", ["waypoint #2 has no 'x'"]),
    ("waypoints:\n  - {t: abc, x: [0, 0.15]}\n  - {t: 1.0, x: [0, 0.1]}\n", ["waypoint #1: t = 'abc'", "a real number"]),
    ("waypoints:\n  - {t: .nan, x: [0, 0.15]}\n  - {t: 1.0, x: [0, 0.1]}\n", ["t = nan", "finite"]),
    ("waypoints:\n  - {t: -1, x: [0, 0.15]}\n  - {t: 1.0, x: [0, 0.1]}\n", ["t = -1 s is negative"]),
    ("waypoints:\n  - {t: 0, x: [0, 0.15]}\n  - {t: 1e4, x: [0, 0.1]}\n", ["t = 10000 s is beyond the 600 s accepted"]),
    ("waypoints:\n  - {t: 0, x: [0, 0.15]}\n  - {t: 1, x: [0, 0.1]}\n  - {t: 1, x: [0, 0.15]}\n",
     ["waypoint #3: t = 1 s does not increase"]),
    ("waypoints:\n  - {t: 0, x: [0, 0.15, 0]}\n  - {t: 1, x: [0, 0.1]}\n", ["waypoint #1: x", "expected 2 values (got 3)"]),
    ("waypoints:\n  - {t: 0, x: [a, b]}\n  - {t: 1, x: [0, 0.1]}\n", ["waypoint #1: x", "a vector of numbers"]),
    ("waypoints:\n  - {t: 0, x: [.inf, 0]}\n  - {t: 1, x: [0, 0.1]}\n", ["waypoint #1: x", "finite values"]),
    ("waypoints:\n  - {t: 0, x: [1e7, 0]}\n  - {t: 1, x: [0, 0.1]}\n", ["x has a coordinate beyond 1e6"]),
    ("waypoints:\n  - {t: 0, x: [0, 0.15], kind: bogus}\n  - {t: 1, x: [0, 0.1]}\n", ["kind = 'bogus'; valid: rest, cross"]),
    ("waypoints:\n  - {t: 0, x: [0, 0.15], kind: cross}\n  - {t: 1, x: [0, 0.1]}\n",
     ["first and last waypoints must be 'rest'"]),
    ("criterion: fastest\nwaypoints:\n" + GOOD_WP, ["criterion = 'fastest'; valid: auto, acceleration, wrench"]),
    ("waypoints:\n" + GOOD_WP + "waypoints:\n" + GOOD_WP, ["duplicate key 'waypoints'"]),
    ("p: &p [0, 0.15]\nwaypoints:\n  - {t: 0, x: *p}\n  - {t: 1, x: [0, 0.1]}\n", ["aliases"]),
    ("waypoints: [\n", ["malformed YAML"]),
    ("waypoints: !!python/object/apply:os.system [ls]\n", ["malformed YAML"]),
]


@pytest.mark.parametrize("text, needles", TRAJ_CASES, ids=[f"traj{k}" for k in range(len(TRAJ_CASES))])
def test_cli_bad_trajectory_file(tmp_path, capsys, text, needles):
    f = tmp_path / "traj.yaml"
    f.write_text(text, encoding="utf-8")
    rc, _, err = run_cli(capsys, ["simulate", "fivebar", "--controller", "ctc", "--trajectory", f])
    assert_one_line_error(rc, err, 2, ["trajectory file", *needles])


@pytest.mark.parametrize("content, needle", [
    (b"waypoints: \xff\xfe\n", "is not UTF-8 text"),
    (b"\x00\x01\x02binary", "is a binary file"),
    (b"#" * 1_000_001, "more than the 1000000 bytes accepted"),
], ids=["latin1", "binary", "too-large"])
def test_cli_trajectory_file_bytes(tmp_path, capsys, content, needle):
    f = tmp_path / "traj.yaml"
    f.write_bytes(content)
    rc, _, err = run_cli(capsys, ["simulate", "fivebar", "--controller", "ctc", "--trajectory", f])
    assert_one_line_error(rc, err, 2, [needle])


def test_cli_trajectory_is_a_folder_or_missing(tmp_path, capsys):
    rc, _, err = run_cli(capsys, ["simulate", "fivebar", "--controller", "ctc", "--trajectory", tmp_path])
    assert_one_line_error(rc, err, 2, ["is not a regular file"])
    rc, _, err = run_cli(capsys, ["simulate", "fivebar", "--controller", "ctc", "--trajectory", tmp_path / "no.yaml"])
    assert_one_line_error(rc, err, 2, ["does not exist"])


# ------------------------------------------------------------------------------ outputs
def test_out_is_a_file_is_refused_before_any_simulation(tmp_path, capsys, monkeypatch):
    import parallel_ctc.simulation as sim

    def no_run(*a, **k):  # the check must come first: a simulation here is a failure of the test
        raise AssertionError("simulation started before the output path was checked")

    monkeypatch.setattr(sim, "simulate", no_run)
    f = tmp_path / "file.txt"
    f.write_text("keep me")
    for argv in (SIM + ["--out", f], ["demo", "fivebar", "--out", f]):
        rc, _, err = run_cli(capsys, argv)
        assert_one_line_error(rc, err, 2, ["--out", "exists and is not a folder"])
    rc, _, err = run_cli(capsys, SIM + ["--out", f / "sub"])
    assert_one_line_error(rc, err, 2, ["is a file, so no folder can be created under it"])
    assert f.read_text() == "keep me"


@pytest.mark.slow
def test_a_failure_while_writing_outputs_leaves_the_old_files(tmp_path, capsys, monkeypatch):
    import parallel_ctc.viz.plots as plots

    out = tmp_path / "out"
    out.mkdir()
    (out / "overconstraint_free.png").write_bytes(b"old png")
    (out / "overconstraint_free.json").write_text("old json")

    def disk_full(*a, **k):  # after the run's .png/.npz/.json were produced in the staging folder
        raise OSError(28, "No space left on device", str(out / "workspace.png"))

    monkeypatch.setattr(plots, "plot_workspace", disk_full)
    rc, _, err = run_cli(capsys, SIM + ["--out", out])
    assert_one_line_error(rc, err, 2, ["No space left on device"])
    assert (out / "overconstraint_free.png").read_bytes() == b"old png"
    assert (out / "overconstraint_free.json").read_text() == "old json"
    assert sorted(f.name for f in out.iterdir()) == ["overconstraint_free.json", "overconstraint_free.png"]


def test_html_path_is_checked(tmp_path, capsys):
    pytest.importorskip("meshcat")
    rc, _, err = run_cli(capsys, ["view", "fivebar", "--html", tmp_path])
    assert_one_line_error(rc, err, 2, ["--html", "is a folder; give a file name"])
    f = tmp_path / "f"
    f.write_text("x")
    rc, _, err = run_cli(capsys, ["view", "fivebar", "--html", f / "page.html"])
    assert_one_line_error(rc, err, 2, ["--html folder", "exists and is not a folder"])


STL = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.01 0 0\nvertex 0 0.01 0\nendloop\nendfacet\nendsolid t\n"


def _robot_with_mesh(tmp_path, mesh_path: Path) -> Path:
    folder = tmp_path / "robot"
    folder.mkdir(exist_ok=True)
    (folder / "fivebar.yaml").write_text((ROBOTS / "fivebar.yaml").read_text())
    urdf = (ROBOTS / "fivebar.urdf").read_text()
    box = '<geometry><box size="0.158 0.02 0.01"/></geometry>'
    assert box in urdf
    (folder / "fivebar.urdf").write_text(urdf.replace(box, f'<geometry><mesh filename="{mesh_path}"/></geometry>', 1))
    return folder / "fivebar.yaml"


def test_meshes_outside_the_description_folder_are_refused(tmp_path, capsys):
    pytest.importorskip("meshcat")
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "secret.stl").write_text(STL)
    yaml_path = _robot_with_mesh(tmp_path, outside / "secret.stl")
    page = tmp_path / "page.html"
    rc, _, err = run_cli(capsys, ["view", yaml_path, "--html", page])
    assert_one_line_error(rc, err, 2, ["secret.stl", "outside the description's folder", "--allow-external-meshes"])
    assert not page.exists()
    # the explicit flag reads it
    rc, out, err = run_cli(capsys, ["view", yaml_path, "--html", page, "--allow-external-meshes"])
    assert rc == 0 and page.is_file() and f"wrote {page}" in out
    # a symbolic link inside the folder that points outside is outside too
    (tmp_path / "robot" / "link.stl").symlink_to(outside / "secret.stl")
    yaml_path = _robot_with_mesh(tmp_path, tmp_path / "robot" / "link.stl")
    rc, _, err = run_cli(capsys, ["view", yaml_path, "--html", page])
    assert_one_line_error(rc, err, 2, ["link.stl", "outside the description's folder"])


def test_simulate_out_refuses_an_external_mesh_before_the_run(tmp_path, capsys, monkeypatch):
    import parallel_ctc.simulation as sim

    monkeypatch.setattr(sim, "simulate", lambda *a, **k: pytest.fail("simulation started before the mesh check"))
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "secret.stl").write_text(STL)
    yaml_path = _robot_with_mesh(tmp_path, outside / "secret.stl")
    rc, _, err = run_cli(capsys, ["simulate", yaml_path, "--controller", "ctc", "--paper", "--out", tmp_path / "out"])
    assert_one_line_error(rc, err, 2, ["secret.stl", "--allow-external-meshes"])
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_a_mesh_inside_the_description_folder_is_read(tmp_path, capsys):
    pytest.importorskip("meshcat")
    (tmp_path / "robot").mkdir()
    (tmp_path / "robot" / "base.stl").write_text(STL)
    yaml_path = _robot_with_mesh(tmp_path, tmp_path / "robot" / "base.stl")
    page = tmp_path / "p.html"
    rc, out, err = run_cli(capsys, ["view", yaml_path, "--html", page])
    assert rc == 0, err
    assert page.is_file() and not list(tmp_path.glob(".p.html.*"))  # no temporary file left


# ------------------------------------------------------------------------------ run outcomes
@pytest.mark.slow
def test_simulate_exit_status_3_when_the_run_is_blocked(capsys):
    # load-dependent joint friction mu r = 5 mm blocks (27) at the paper's 0.8 s (docs/experiments.md)
    rc, out, err = run_cli(capsys, ["simulate", "fivebar", "--controller", "overconstraint_free", "--paper", "--json",
                                    "--plant-friction", "0.5", "--pin-radius", "0.01"])
    import json

    doc = json.loads(out)
    assert doc["run"]["assembly_modes"] != doc["run"]["desired_assembly_modes"] and doc["exit_status"] == 3
    assert_one_line_error(rc, err, 3, ["run failed", "differ from the planned [-1, 1, -1]"])


def test_run_status_codes():
    from parallel_ctc.cli.runs import run_status

    ok = {"failure": None, "assembly_modes": [-1, 1, -1], "desired_assembly_modes": [-1, 1, -1]}
    assert run_status(ok) == 0
    assert run_status(ok | {"failure": "plant failed at t=0.3 s"}) == 3
    assert run_status(ok | {"assembly_modes": [-1]}) == 3  # blocked: did not follow the planned sequence


def test_unexpected_exceptions_are_one_line(capsys, monkeypatch):
    import parallel_ctc.cli as cli

    def boom(args):
        raise np.linalg.LinAlgError("Singular matrix\nsecond line")

    def interrupt(args):
        raise KeyboardInterrupt

    def oserr(args):
        raise OSError(28, "No space left on device", "/some/file")

    def unicode_err(args):
        b"\xff".decode("utf-8")

    for fn, code, needle in ((boom, 1, "internal error: LinAlgError: Singular matrix second line"),
                             (interrupt, 130, "interrupted"), (oserr, 2, "cannot use '/some/file': No space left"),
                             (unicode_err, 2, "not valid UTF-8")):
        monkeypatch.setitem(cli.COMMANDS, "check", (cli.COMMANDS["check"][0], fn, "x"))
        rc, _, err = run_cli(capsys, ["check", "fivebar"])
        assert_one_line_error(rc, err, code, [needle])


# ------------------------------------------------------------------------------ descriptions (through the CLI)
DESC_CASES = [
    ("name: x\nname: y\n", ["duplicate key"]),
    ("a: &a 1\nb: *a\n", ["anchors"]),
    ("{{", ["YAML"]),
]


@pytest.mark.parametrize("text, needles", DESC_CASES, ids=["duplicate", "alias", "malformed"])
def test_cli_bad_description_yaml(tmp_path, capsys, text, needles):
    f = tmp_path / "robot.yaml"
    f.write_text(text)
    rc, _, err = run_cli(capsys, ["check", f])
    assert_one_line_error(rc, err, 2, needles)


def test_cli_description_nested_typo_and_encoding(tmp_path, capsys):
    src = (ROBOTS / "fivebar.yaml").read_text()
    (tmp_path / "fivebar.urdf").write_text((ROBOTS / "fivebar.urdf").read_text())
    f = tmp_path / "fivebar.yaml"
    f.write_text(src.replace("    kind: point", "    knd: point", 1))
    rc, _, err = run_cli(capsys, ["check", f])
    assert_one_line_error(rc, err, 2, ["knd"])
    f.write_bytes(src.encode("utf-8").replace(b"fivebar", b"five\xe9bar", 1))
    rc, _, err = run_cli(capsys, ["check", f])
    assert_one_line_error(rc, err, 2, ["UTF-8"])
    f.write_text(src.replace("actuator_limits: [8, 8]", "actuator_limits: [0, 8]"))
    rc, _, err = run_cli(capsys, ["check", f])
    assert_one_line_error(rc, err, 2, ["actuator_limits"])


# ------------------------------------------------------------------------------ Python API
@pytest.fixture(scope="module")
def five():
    return pc.load_robot("fivebar")


def cc(**kw):
    base = dict(kp=(1600.0, 1600.0), kv=(80.0, 80.0))
    return lambda: ControllerConfig(**(base | kw))


def plant(**kw):
    return lambda: PlantConfig(**kw)


API_CASES = [
    # ControllerConfig
    ("kp nan", cc(kp=(math.nan, 1.0)), InvalidInputError, ["kp", "finite"]),
    ("kp negative", cc(kp=(-1.0, 1.0)), InvalidInputError, ["kp", "> 0"]),
    ("kp empty", cc(kp=()), InvalidInputError, ["kp is empty"]),
    ("kp text", cc(kp="ab"), InvalidInputError, ["kp", "a vector of numbers"]),
    ("kv length", cc(kv=(1.0,)), InvalidInputError, ["kv", "2 values (got 1)"]),
    ("kv zero", cc(kv=(0.0, 1.0)), InvalidInputError, ["kv", "> 0"]),
    ("eps zero", cc(eps=0.0), InvalidInputError, ["eps = 0.0", "(0, 1]"]),
    ("eps nan", cc(eps=math.nan), InvalidInputError, ["eps = nan", "finite"]),
    ("eps >1", cc(eps=2.0), InvalidInputError, ["eps = 2.0"]),
    ("eps text", cc(eps="0.03"), InvalidInputError, ["eps = '0.03'", "a real number"]),
    ("alpha 1", cc(alpha=1.0), InvalidInputError, ["alpha = 1.0", "(1, 1e+06]"]),
    ("alpha nan", cc(alpha=math.nan), InvalidInputError, ["alpha = nan"]),
    ("eta nan", cc(eta=(math.nan, 0.0)), InvalidInputError, ["eta", "finite"]),
    ("eta length", cc(eta=(1.0, 2.0, 3.0)), InvalidInputError, ["eta", "2 values (got 3)"]),
    ("torque_limit 0", cc(torque_limit=(0.0, 8.0)), InvalidInputError, ["torque_limit", "> 0"]),
    ("torque_limit -", cc(torque_limit=(-8.0, 8.0)), InvalidInputError, ["torque_limit", "> 0"]),
    ("sigma", cc(sigma=3), InvalidInputError, ["sigma must be a function"]),
    ("omega 0", lambda: ControllerConfig.critically_damped(2, 0.0), InvalidInputError, ["omega = 0.0"]),
    ("omega nan", lambda: ControllerConfig.critically_damped(2, math.nan), InvalidInputError, ["omega = nan"]),
    ("omega text", lambda: ControllerConfig.critically_damped(2, "40"), InvalidInputError, ["omega = '40'"]),
    ("n 0", lambda: ControllerConfig.critically_damped(0), InvalidInputError, ["n = 0"]),
    ("n float", lambda: ControllerConfig.critically_damped(2.5), InvalidInputError, ["n = 2.5", "an integer"]),
    # PlantConfig
    ("dt 0", plant(dt=0.0), InvalidInputError, ["dt = 0.0"]),
    ("dt nan", plant(dt=math.nan), InvalidInputError, ["dt = nan", "finite"]),
    ("dt big", plant(dt=1.0), InvalidInputError, ["dt = 1.0", "[1e-07, 0.01]"]),
    ("period multiple", plant(control_period=1.5e-4), InvalidInputError, ["control_period", "whole multiple of dt"]),
    ("period < dt", plant(dt=1e-3, control_period=1e-4), InvalidInputError, ["whole multiple of dt"]),
    ("period inf", plant(control_period=math.inf), InvalidInputError, ["control_period = inf"]),
    ("plant torque 0", plant(torque_limit=(0.0, 8.0)), InvalidInputError, ["torque_limit", "> 0"]),
    ("plant torque nan", plant(torque_limit=(math.nan, 8.0)), InvalidInputError, ["torque_limit", "finite"]),
    ("inertia_scale 0", plant(inertia_scale=0.0), InvalidInputError, ["inertia_scale = 0.0"]),
    ("friction_scale nan", plant(friction_scale=math.nan), InvalidInputError, ["friction_scale = nan"]),
    ("friction_scale -", plant(friction_scale=-0.5), InvalidInputError, ["friction_scale = -0.5", "[0, 100]"]),
    ("armature -", plant(armature=-1.0), InvalidInputError, ["armature = -1.0"]),
    ("baumgarte len", plant(baumgarte=(1.0,)), InvalidInputError, ["baumgarte", "2 values (got 1)"]),
    ("baumgarte -", plant(baumgarte=(-1.0, 2.0)), InvalidInputError, ["baumgarte", ">= 0"]),
    ("passive_friction -", plant(passive_friction=-0.1), InvalidInputError, ["passive_friction = -0.1"]),
    ("pin_radius 0", plant(pin_radius=0.0), InvalidInputError, ["pin_radius = 0.0"]),
    ("coulomb_velocity 0", plant(coulomb_velocity=0.0), InvalidInputError, ["coulomb_velocity = 0.0"]),
    ("stiffness -", plant(closure_stiffness=-1.0), InvalidInputError, ["closure_stiffness = -1.0"]),
    ("stiffness nan", plant(closure_stiffness=math.nan), InvalidInputError, ["closure_stiffness = nan"]),
    ("damping -", plant(closure_damping=-1.0), InvalidInputError, ["closure_damping = -1.0"]),
    ("encoder 0", plant(encoder_resolution=0.0), InvalidInputError, ["encoder_resolution = 0.0"]),
    ("noise -", plant(encoder_noise=-1e-5), InvalidInputError, ["encoder_noise = -1e-05"]),
    ("noise nan", plant(encoder_noise=math.nan), InvalidInputError, ["encoder_noise = nan"]),
    ("seed -", plant(seed=-1), InvalidInputError, ["seed = -1"]),
    ("seed float", plant(seed=1.5), InvalidInputError, ["seed = 1.5", "an integer"]),
    ("seed bool", plant(seed=True), InvalidInputError, ["seed = True", "an integer"]),
]


@pytest.mark.parametrize("label, fn, exc, needles", API_CASES, ids=[c[0] for c in API_CASES])
def test_api_config_bad_input(label, fn, exc, needles):
    with pytest.raises(exc) as info:
        fn()
    for needle in needles:
        assert needle in str(info.value), (needle, str(info.value))
    assert len(str(info.value)) < 400


def _plan(five, wps, **kw):
    return lambda: plan_crossing(five, wps, **kw)


P = [0.0, 0.15]
MODEL_CASES = [
    ("no waypoints", lambda r: plan_crossing(r, []), InvalidInputError, ["waypoints: 0 given", "2 to 200"]),
    ("one waypoint", lambda r: plan_crossing(r, [(0, P, "rest")]), InvalidInputError, ["waypoints: 1 given"]),
    ("not a list", lambda r: plan_crossing(r, 5), InvalidInputError, ["waypoints must be a list"]),
    ("waypoint not tuple", lambda r: plan_crossing(r, [(0, P, "rest"), 3]), InvalidInputError, ["waypoint #2 must be"]),
    ("t nan", lambda r: plan_crossing(r, [(math.nan, P, "rest"), (1, P, "rest")]), InvalidInputError, ["waypoint #1 t = nan"]),
    ("t decreasing", lambda r: plan_crossing(r, [(1, P, "rest"), (0.5, P, "rest")]), InvalidInputError,
     ["times must increase strictly"]),
    ("t huge", lambda r: plan_crossing(r, [(0, P, "rest"), (1e4, P, "rest")]), InvalidInputError,
     ["longest trajectory accepted: 600 s"]),
    ("x size", lambda r: plan_crossing(r, [(0, [0.0], "rest"), (1, P, "rest")]), InvalidInputError,
     ["waypoint #1 x", "2 values (got 1)"]),
    ("x nan", lambda r: plan_crossing(r, [(0, [math.nan, 0.1], "rest"), (1, P, "rest")]), InvalidInputError,
     ["waypoint #1 x", "finite"]),
    ("kind", lambda r: plan_crossing(r, [(0, P, "stop"), (1, P, "rest")]), InvalidInputError, ["kind must be 'rest' or 'cross'"]),
    ("criterion", lambda r: plan_crossing(r, [(0, P, "rest"), (1, P, "rest")], criterion="x" * 1000), InvalidInputError,
     ["criterion must be", "...(truncated)"]),
    ("objective", lambda r: plan_crossing(r, [(0, P, "rest"), (1, P, "rest")], objective="max"),
     InvalidInputError, ["objective must be one of jerk, snap"]),
    ("paper duration nan", lambda r: paper_trajectory(r, duration=math.nan), InvalidInputError, ["duration = nan"]),
    ("paper duration 0", lambda r: paper_trajectory(r, duration=0.0), InvalidInputError, ["duration = 0.0"]),
    ("paper duration big", lambda r: paper_trajectory(r, duration=1e4), InvalidInputError, ["duration = 10000.0"]),
    ("paper dwell", lambda r: paper_trajectory(r, dwell=-1.0), InvalidInputError, ["dwell = -1.0"]),
    ("paper 3rrr", lambda r: paper_trajectory(pc.load_robot("3rrr")), InvalidInputError, ["for the five-bar"]),
    ("analyze nan", lambda r: pc.analyze(r, r.create_data(), np.full(r.model.nq, np.nan)), InvalidInputError,
     ["configuration q", "finite"]),
    ("analyze huge", lambda r: pc.analyze(r, r.create_data(), r.q_ref * 1e300), InvalidInputError, ["configuration q"]),
    ("analyze text", lambda r: pc.analyze(r, r.create_data(), "abc"), InvalidInputError, ["a vector of numbers"]),
    ("analyze short", lambda r: pc.analyze(r, r.create_data(), np.zeros(3)), InvalidInputError, ["nq=6 entries"]),
    ("residual short", lambda r: pc.closure_residual(r, r.create_data(), r.q_ref[:2]), InvalidInputError, ["nq=6"]),
    ("jacobian nan", lambda r: pc.closure_jacobian(r, r.create_data(), np.full(6, np.inf)), InvalidInputError, ["finite"]),
    ("igm text", lambda r: pc.inverse_geometry(r, r.create_data(), "ab"), InvalidInputError, ["must be 2 numbers"]),
    ("igm nan", lambda r: pc.inverse_geometry(r, r.create_data(), [math.nan, 0.1]), InvalidInputError, ["must be finite"]),
    ("igm ragged", lambda r: pc.inverse_geometry(r, r.create_data(), [[0.0], [0.1, 0.2]]), InvalidInputError,
     ["must be 2 numbers"]),
    ("fgm nan", lambda r: pc.forward_geometry(r, r.create_data(), [math.nan, 1.0]), InvalidInputError, ["must be finite"]),
    ("modes seeds -", lambda r: pc.assembly_modes(r, None, [1.6, 1.5], n_seeds=-3), InvalidInputError, ["n_seeds = -3"]),
    ("modes seeds float", lambda r: pc.assembly_modes(r, None, [1.6, 1.5], n_seeds=2.5), InvalidInputError, ["n_seeds = 2.5"]),
    ("modes seed text", lambda r: pc.working_modes(r, None, P, seed="x"), InvalidInputError, ["seed = 'x'"]),
    ("unreachable", lambda r: pc.inverse_geometry(r, r.create_data(), [5.0, 5.0]), ClosureError, ["did not converge"]),
    ("general v short", lambda r: general_model(r, r.create_data(), r.q_ref, v=np.zeros(2)), InvalidInputError,
     ["velocity v must have nv=6"]),
    ("G eps nan", lambda r: projector_G(r, pc.analyze(r, r.create_data(), r.q_ref), math.nan, 4.0), InvalidInputError,
     ["need eps > 0 and alpha > 1"]),
    ("controller name", lambda r: make_controller("pid", r, None, None), InvalidInputError, ["unknown controller 'pid'"]),
    ("simulate duration nan", lambda r: simulate(r, _ctrl(r), _js(r), duration=math.nan), InvalidInputError,
     ["duration = nan"]),
    ("simulate duration 1e9", lambda r: simulate(r, _ctrl(r), _js(r), duration=1e9), InvalidInputError,
     ["duration = 1000000000.0", "[0, 600]"]),
    ("simulate config", lambda r: simulate(r, _ctrl(r), _js(r), config="fast"), InvalidInputError,
     ["config must be a PlantConfig"]),
    ("simulate reference", lambda r: simulate(r, _ctrl(r), "plan"), InvalidInputError,
     ["plan_or_reference must be a JointTrajectory"]),
    ("simulate controller", lambda r: simulate(r, "ctc", _js(r)), InvalidInputError, ["controller must be a Controller"]),
    ("simulate one sample", lambda r: simulate(r, _ctrl(r), paper_plan()[0].sample(np.array([0.0]))), InvalidInputError,
     ["1 time sample(s)", "at least two"]),  # was an IndexError
    ("controller one sample", lambda r: make_controller("ctc", r, Reference.from_joint_trajectory(
        paper_plan()[0].sample(np.array([0.1]))), ControllerConfig.critically_damped(2)), InvalidInputError,
     ["reference: 1 time sample(s)", "at least two"]),
    ("controller reference", lambda r: make_controller("ctc", r, None, ControllerConfig.critically_damped(2)),
     InvalidInputError, ["reference must be a Reference"]),
    ("controller config", lambda r: make_controller("ctc", r, Reference.from_joint_trajectory(_js(r)), None),
     InvalidInputError, ["config must be a ControllerConfig"]),
    ("controller n", lambda r: make_controller("ctc", r, Reference.from_joint_trajectory(_js(r)),
                                               ControllerConfig.critically_damped(3)), InvalidInputError,
     ["kp and kv need 2 values each"]),
    ("controller step nan", lambda r: _ctrl(r).step(0.0, np.array([np.nan, 1.0]), np.zeros(2)), InvalidInputError,
     ["non-finite measurement"]),
    ("study durations", lambda r: overconstraint_study(r, durations=[math.nan]), InvalidInputError, ["durations", "finite"]),
    ("study empty", lambda r: overconstraint_study(r, durations=[]), InvalidInputError, ["durations is empty"]),
    ("study frictions", lambda r: overconstraint_study(r, frictions=[-1]), InvalidInputError, ["frictions = -1.0"]),
    ("study stiffnesses", lambda r: overconstraint_study(r, stiffnesses=[-1]), InvalidInputError, ["stiffnesses = -1.0"]),
    ("study damping", lambda r: overconstraint_study(r, damping_ratio=-1), InvalidInputError, ["damping_ratio = -1"]),
    ("study signs", lambda r: overconstraint_study(r, eta_signs=[2]), InvalidInputError, ["eta_signs = 2.0"]),
    ("study eta scales", lambda r: overconstraint_study(r, eta_scales=[math.inf]), InvalidInputError, ["eta_scales"]),
    ("study text", lambda r: overconstraint_study(r, durations="0.8"), InvalidInputError, ["a vector of numbers"]),
    ("targets duration", lambda r: PAPER_TARGETS(math.nan), InvalidInputError, ["duration = nan"]),
    ("experiment controller", lambda r: paper_experiment(r, controllers=["pid"]), InvalidInputError,
     ["unknown controller 'pid'"]),
    ("fgm huge", lambda r: pc.forward_geometry(r, r.create_data(), [1e200, 0.0]), InvalidInputError,
     ["actuated coordinates q_a", "exceeds 1e+12"]),
    ("platform velocity huge", lambda r: state_from_platform(r, r.create_data(), r.q_ref, [1e200, 0.0], [0.0, 0.0]),
     InvalidInputError, ["platform velocity xd", "exceeds 1e+12"]),
    ("general qd huge", lambda r: general_model(r, r.create_data(), r.q_ref, qd_a=[1e200, 0.0]), InvalidInputError,
     ["actuated velocity qd_a", "exceeds 1e+12"]),  # was blamed on a "Type-2 singularity"
    ("sigma nan", lambda r: sigma_function(math.nan, 0.03, 4.0), InvalidInputError, ["|delta| is NaN"]),
    ("load int", lambda r: pc.load_robot(3), InvalidInputError, ["name_or_path must be a robot name or a path"]),
    ("load none", lambda r: pc.load_robot(None), InvalidInputError, ["got NoneType"]),
    ("load long", lambda r: pc.load_robot("y" * 10000), RobotNotFoundError, ["cannot be used", "(10000 chars)"]),
    ("load unknown", lambda r: pc.load_robot("fivebars"), RobotNotFoundError, ["unknown robot 'fivebars'"]),
    ("load empty", lambda r: pc.load_robot(""), InvalidInputError, ["robot name is empty", "fivebar, gough_stewart",
                                                                   "path of a closure .yaml"]),
    ("load blank", lambda r: pc.load_robot("  \t"), InvalidInputError, ["robot name is empty", "3rrr"]),
]


_JS = {}


def _js(robot):
    if "js" not in _JS:
        _JS["js"] = paper_plan()[0].sample(np.arange(0.0, 0.05, 1e-3))  # planning.paper_trajectory(robot)
    return _JS["js"]


def _ctrl(robot):
    js = _js(robot)
    return make_controller("ctc", robot, Reference.from_joint_trajectory(js), ControllerConfig.critically_damped(2), q0=js.q[0])


@pytest.mark.parametrize("label, fn, exc, needles", MODEL_CASES, ids=[c[0] for c in MODEL_CASES])
def test_api_bad_input(five, label, fn, exc, needles):
    with pytest.raises(exc) as info:
        fn(five)
    assert isinstance(info.value, ParallelCtcError)
    for needle in needles:
        assert needle in str(info.value), (needle, str(info.value))
    assert len(str(info.value)) < 600


def test_scientific_notation_in_yaml_files_is_a_number(tmp_path, capsys):
    # PyYAML (YAML 1.1) reads 3e-2 as the string '3e-2'; the description and trajectory readers read a number
    (tmp_path / "fivebar.urdf").write_text((ROBOTS / "fivebar.urdf").read_text())
    src = (ROBOTS / "fivebar.yaml").read_text()
    assert "  eps: 0.03" in src
    (tmp_path / "fivebar.yaml").write_text(src.replace("  eps: 0.03", "  eps: 3e-2"))
    assert pc.load_robot(tmp_path / "fivebar.yaml").eps == 0.03
    from parallel_ctc._yaml import load_yaml_file

    f = tmp_path / "t.yaml"
    f.write_text("a: 1e4\nb: -2.5E-3\nc: '1e4'\nd: 1e\n")
    assert load_yaml_file(f) == {"a": 1e4, "b": -2.5e-3, "c": "1e4", "d": "1e"}

