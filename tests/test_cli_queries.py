"""CLI: parallel-ctc check | kinematics | modes (in-process with capsys, and one subprocess)."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from conftest import DATA
from parallel_ctc.cli import main

Y_S = math.sqrt(0.09**2 - (0.09 - 0.059) ** 2)
KIN_KEYS = {"q", "actuated", "platform", "A", "B", "J_inv", "delta", "t_s", "singularity"}


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("name", ["fivebar", "3rrr", "gough_stewart"])
def test_check(capsys, name):
    code, out, err = run(capsys, "check", name)
    assert code == 0, err
    assert f"robot {name}" in out and "mobility" in out and "closure residual" in out


def test_check_json(capsys):
    code, out, _ = run(capsys, "check", "fivebar", "--json")
    d = json.loads(out)
    assert code == 0 and d["dof"] == 2 and d["mobility"] == 2
    assert d["actuated_joints"] == ["q1", "q2"] and d["closure_residual"] < 1e-10
    assert_allclose(d["platform"], [0.0, 0.15], atol=1e-12)


def test_kinematics_json_keys(capsys):
    code, out, _ = run(capsys, "kinematics", "fivebar", "--platform", "0", "0.15", "--json")
    d = json.loads(out)
    assert code == 0 and KIN_KEYS <= set(d)
    assert d["singularity"] == "none" and d["delta"] < 0
    assert np.array(d["J_inv"]).shape == (2, 2) and len(d["q"]) == 6


def test_kinematics_type2(capsys):
    code, out, _ = run(capsys, "kinematics", "fivebar", "--platform", "0", repr(Y_S), "--json")
    d = json.loads(out)
    assert code == 0
    assert d["singularity"] == "type2" and d["rank_loss"] == 1
    assert abs(d["delta"]) < 1e-9
    assert_allclose(d["t_s"], [0.0, 1.0], atol=1e-9)


def test_kinematics_working_mode_and_text(capsys):
    code, out, _ = run(capsys, "kinematics", "fivebar", "--platform", "0", "0.15", "--working-mode", "1", "1", "--json")
    assert code == 0 and json.loads(out)["working_mode"] == [1, 1]
    code, out, _ = run(capsys, "kinematics", "3rrr", "--platform", "0", "0", "0")
    assert code == 0 and "J_inv" in out and "singularity: none" in out


def test_modes_json_fivebar(capsys):
    code, out, _ = run(capsys, "modes", "fivebar", "--actuated", "1.7", "1.44", "--json")
    d = json.loads(out)
    assert code == 0 and len(d["assembly_modes"]) == 2
    for m in d["assembly_modes"]:
        assert {"q", "actuated", "platform"} <= set(m)
        assert_allclose(m["actuated"], [1.7, 1.44])
    assert {m["assembly_mode"] for m in d["assembly_modes"]} == {-1, 1}


def test_modes_text(capsys):
    code, out, _ = run(capsys, "modes", "fivebar", "--actuated", "1.7", "1.44")
    assert code == 0 and "2 assembly mode(s)" in out


@pytest.mark.parametrize("cmd", [[], ["check"], ["kinematics"], ["modes"]])
def test_help_exits_zero(capsys, cmd):
    with pytest.raises(SystemExit) as exc:
        main(cmd + ["--help"])
    assert exc.value.code == 0
    assert "usage: parallel-ctc" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv,fragment",
    [
        (["check", "no_such_robot"], "unknown robot 'no_such_robot'"),
        (["check", str(DATA / "unknown_joint.yaml")], "unknown joint 'q3'"),
        (["kinematics", "fivebar", "--platform", "0.1"], "platform coordinates x needs 2 values"),
        (["kinematics", "fivebar", "--platform", "0", "0.5"], "did not converge"),
        (["modes", "fivebar", "--actuated", "1", "2", "3"], "needs 2 values"),
    ],
)
def test_bad_input_exit_code_2(capsys, argv, fragment):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert f"parallel-ctc {argv[0]}: error:" in err and fragment in err
    assert "Traceback" not in err and out == ""


def test_entry_point_subprocess():
    exe = shutil.which("parallel-ctc") or str(__import__("pathlib").Path(sys.executable).with_name("parallel-ctc"))
    p = subprocess.run([exe, "kinematics", "fivebar", "--platform", "0", "0.15", "--json"],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert KIN_KEYS <= set(json.loads(p.stdout))
    p = subprocess.run([exe, "check", "nope"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 2 and "Traceback" not in p.stderr and "unknown robot 'nope'" in p.stderr


def test_kinematics_reports_near_type2_at_the_rounded_point(capsys):
    """The documented point typed with 6 digits is near a Type-2 singularity, not regular."""
    from parallel_ctc import analyze, inverse_geometry, load_robot

    code, out, _ = run(capsys, "kinematics", "fivebar", "--platform", "0", "0.084493", "--json")
    d = json.loads(out)
    assert code == 0 and d["singularity"] == "near_type2" and d["near_type2"] is True
    assert 0 < abs(d["delta"]) < d["eps"] == 0.03 and d["rank_loss"] == 0
    assert "near a Type-2 singularity" in d["hint"] and d["t_1"] is None and d["type1"] is False
    r = load_robot("fivebar")
    rd = r.create_data()
    rep = analyze(r, rd, inverse_geometry(r, rd, [0.0, 0.084493]))
    assert d["beta"] == pytest.approx(rep.beta, rel=1e-12) and d["delta"] == pytest.approx(rep.delta, rel=1e-9)
    code, out, _ = run(capsys, "kinematics", "fivebar", "--platform", "0", "0.084493")
    assert code == 0 and "singularity: near_type2" in out and "hint: near a Type-2" in out
    code, out, _ = run(capsys, "kinematics", "fivebar", "--platform", "0", "0.15")
    assert code == 0 and "singularity: none" in out and "hint" not in out  # no empty hint line


def test_kinematics_json_type1_and_coordinates_fields(capsys):
    """beta, t_1, type1, coordinates and hint: at the five-bar's both-legs-stretched pose (type1,
    t_1 the common actuated direction) and at gimbal lock of an Euler-angle 6-UPS (coordinates)."""
    y = math.sqrt(0.18**2 - 0.059**2)
    code, out, err = run(capsys, "kinematics", "fivebar", "--platform", "0", repr(y), "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["singularity"] == "type1" and d["type1"] is True and d["beta"] < 1e-3
    assert len(d["t_1"]) == 2 and abs(np.linalg.norm(d["t_1"]) - 1.0) < 1e-9 and "Type-1" in d["hint"]
    code, out, err = run(capsys, "kinematics", str(DATA / "kin" / "gs_euler.yaml"), "--platform", "0", "0", "0.7", "0.4",
                         repr(math.pi / 2), "0", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["singularity"] == "coordinates" and d["coordinates"] is True and "not a Type-2" in d["hint"]
    assert d["beta"] > 0.1 and d["t_1"] is None


def test_load_warnings_are_one_line(capsys):
    """A load-time warning (unresolved meshes) reaches the user as one line naming the command."""
    from parallel_ctc.cli import main

    assert main(["check", str(DATA / "cad" / "rod_fivebar.yaml")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("parallel-ctc check: warning: ") and "rod_1.stl" in err[0]


@pytest.mark.parametrize("argv,named", [(["demo", "fivebar", "--dur", "0.5"], "--dur"),
                                        (["demo", "fivebar", "--plant-fric", "0.5"], "--plant-fric"),
                                        (["check", "fivebar", "--js"], "--js")])
def test_abbreviated_options_are_errors_naming_them(argv, named, capsys):
    # argparse's prefix matching used to read --plant as --plant-friction ("invalid float value: 'mujoco'")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "unrecognized arguments" in err and named in err and "invalid float" not in err


def test_backend_option_is_passed_not_set_in_the_environment(capsys, monkeypatch):
    """--backend python reaches the loaded robot (load_robot(backend=)), the process environment is
    left as it was (no PARALLEL_CTC_NATIVE set behind the user's back), and the next command in the
    same process runs on its own --backend again."""
    import os

    monkeypatch.delenv("PARALLEL_CTC_NATIVE", raising=False)
    code, out, err = run(capsys, "check", "fivebar", "--backend", "python", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["backend"] == "python" and "--backend python" in d["backend_reason"]
    assert "PARALLEL_CTC_NATIVE" not in os.environ
    code, out, err = run(capsys, "check", "fivebar", "--json")
    from parallel_ctc.hotpath import native_status

    assert code == 0 and json.loads(out)["backend"] == ("native" if native_status()[0] else "python")
