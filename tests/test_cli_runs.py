"""CLI of the control layer: demo (JSON keys, plots, page), simulate with a trajectory file, study."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from parallel_ctc.cli import main

RUN_KEYS = {"controller", "crossed", "returned", "assembly_modes", "max_error_deg", "max_torque",
            "saturated_steps", "peak_internal_force"}


@pytest.mark.slow
def test_demo_json_and_outputs(tmp_path, capsys):
    (tmp_path / "ctc.png").write_bytes(b"old")  # replaced atomically by the new plot
    assert main(["demo", "fivebar", "--json", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    listed = {Path(f).name for f in out["files"]}
    on_disk = {f.name for f in tmp_path.iterdir()}
    assert listed == on_disk, (listed ^ on_disk)  # every file written is listed, no staging folder left behind
    assert {"ctc.json", "ctc.npz", "overconstraint_eta.json", "crossing.html", "workspace.png"} <= listed
    assert [r["controller"] for r in out["runs"]] == ["ctc", "multi_model", "overconstraint_free", "overconstraint_eta"]
    for r in out["runs"]:
        assert RUN_KEYS <= set(r), r
        assert r["assembly_modes"] == [-1, 1, -1] and r["crossed"] and r["returned"]
        assert r["followed_plan"] and r["desired_assembly_modes"] == [-1, 1, -1]
        # units by actuator type (revolute): SI error in rad, the degrees key is the same value
        assert r["max_error_unit"] == "rad" and r["effort_unit"] == "N m"
        assert abs(math.degrees(r["max_error"]) - r["max_error_deg"]) < 1e-9
    assert abs(out["crossing_point"][1] - 0.0844926) < 1e-6
    for name in ("ctc", "multi_model", "overconstraint_free", "overconstraint_eta", "workspace"):
        png = tmp_path / f"{name}.png"
        assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    html = (tmp_path / "crossing.html").read_text()
    assert "<html" in html.lower() and len(html) > 10_000
    assert (tmp_path / "overconstraint_free.npz").is_file()
    summary = json.loads((tmp_path / "overconstraint_free.json").read_text())["summary"]
    assert summary["crossed"] is True


@pytest.mark.slow
def test_simulate_3rrr_with_a_trajectory_file(tmp_path, capsys):
    traj = tmp_path / "rrr.yaml"
    traj.write_text(
        "criterion: auto\n"
        "waypoints:\n"
        "  - {t: 0.0, x: [0.0, 0.0, 0.30], kind: rest}\n"
        "  - {t: 0.6, x: [0.0, 0.0, 0.64], kind: cross}\n"
        "  - {t: 1.2, x: [0.0, 0.0, 0.95], kind: rest}\n"
    )
    assert main(["simulate", "3rrr", "--controller", "overconstraint_free", "--trajectory", str(traj), "--json"]) == 0
    run = json.loads(capsys.readouterr().out)["run"]
    assert run["crossed"] and run["returned"] and run["assembly_modes"] == [-1, 1]


def test_simulate_bad_trajectory_file_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("waypoints:\n  - {t: 0.0, x: [0, 0.15]}\n  - {t: 1.0}\n")
    assert main(["simulate", "fivebar", "--controller", "ctc", "--trajectory", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "waypoint #2 has no 'x'" in err and "Traceback" not in err and err.count("\n") == 1
    assert main(["simulate", "fivebar", "--controller", "ctc", "--trajectory", str(tmp_path / "missing.yaml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_command_help(capsys):
    for cmd in ("demo", "simulate", "study"):
        with pytest.raises(SystemExit) as e:
            main([cmd, "--help"])
        assert e.value.code == 0
    assert "--plant-friction" in capsys.readouterr().out


def test_simulate_prints_the_snapped_crossings_and_their_speed(capsys):
    assert main(["simulate", "fivebar", "--controller", "multi_model", "--paper"]) == 0
    out = capsys.readouterr().out.splitlines()
    lines = [ln for ln in out if ln.startswith("crossing ")]
    assert len(lines) == 2, out[:4]
    y_s = math.sqrt(0.09**2 - 0.031**2)
    for k, (ln, t) in enumerate(zip(lines, ("0.3", "0.5")), 1):
        assert ln.startswith(f"crossing {k} at t = {t} s: Type-2 point x = [0, 0.0844926032")
        assert ln.endswith("m/s") and "(m, m)" in ln
        speed = float(ln.split("crossing speed ")[1].split()[0])
        assert 1.0 < speed < 1.5
    assert abs(float(lines[0].split("[0, ")[1].split("]")[0]) - y_s) < 1e-9
    assert "max_error_unit: rad" in out and "effort_unit: N m" in out


def test_crossing_info_matches_the_plan(paper):
    from parallel_ctc import load_robot
    from parallel_ctc.cli.runs import crossing_info

    robot = load_robot("fivebar")
    plan, _ = paper  # planning.paper_trajectory of the five-bar
    info = crossing_info(robot, plan)
    assert [c["t"] for c in info] == [0.3, 0.5]
    for c in info:  # the speed is the norm of the planned crossing velocity, evaluated independently here
        v = plan.trajectory.evaluate(c["t"], 1)[1]
        assert abs(c["speed_m_s"] - float((v @ v) ** 0.5)) < 1e-12 and c["angular_rate_rad_s"] is None


def test_demo_table_has_units_and_a_legend():
    from parallel_ctc.cli.runs import DEMO_COLUMNS, DEMO_LEGEND, _table

    row = {"controller": "ctc", "followed_plan": False, "crossed": False, "returned": False, "assembly_modes": [-1, 1],
           "max_error_deg": 21.5, "max_torque": 8.0, "max_commanded_torque": 104.0, "saturated_steps": 924,
           "saturated_time_s": 0.924, "peak_internal_force": 34.9}
    head = _table([row], list(DEMO_COLUMNS)).splitlines()[0].split()
    assert head[:5] == ["controller", "followed_plan", "crossed", "returned", "assembly_modes"]
    assert "max_error[deg]" in head and "max_torque[N" in head and "saturated_time[s]" in head
    assert "peak_internal_force[N]" in head
    legend = DEMO_LEGEND.format(planned=[-1, 1, -1])
    assert "followed_plan: the plant went through the planned assembly-mode sequence [-1, 1, -1]" in legend
    assert "modes [-1, 1], has followed_plan False, so crossed False" in legend
