"""Every script of examples/ runs headless and prints a meaningful result.

Each example runs as a subprocess from the repository root (as a user would run it), on the
backend the session uses (PARALLEL_CTC_NATIVE is inherited). The checks read its printed lines:
a crossing example must print crossed=True, the analysis the exact Type-2 point, and so on.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def _run(name: str, timeout: float = 900) -> str:
    env = dict(os.environ, MPLBACKEND="Agg")
    run = subprocess.run([sys.executable, str(EXAMPLES / name)], capture_output=True, text=True,
                         cwd=ROOT, env=env, timeout=timeout)
    assert run.returncode == 0, f"{name} exited {run.returncode}:\n{run.stdout[-2000:]}\n{run.stderr[-3000:]}"
    assert "Traceback" not in run.stderr, run.stderr[-3000:]
    return run.stdout


def test_every_example_is_tested_and_documented():
    scripts = sorted(p.name for p in EXAMPLES.glob("*.py"))
    tested = {"analyse_pose.py", "add_robot.py", "plan_and_simulate.py", "own_control_loop.py",
              "small_campaign.py", "mjcf_round_trip.py"}
    assert set(scripts) == tested, set(scripts) ^ tested
    for name in scripts:
        text = (EXAMPLES / name).read_text(encoding="utf-8")
        assert text.startswith('"""') and "Takes about" in text.split('"""')[1], f"{name}: docstring with a duration"
        assert len(text.splitlines()) <= 60, f"{name}: {len(text.splitlines())} lines (keep examples short)"


def test_analyse_pose():
    out = _run("analyse_pose.py")
    assert "P0: singularity=none" in out and "assembly_mode=-1" in out
    m = re.search(r"type-2 point: singularity=type2 \|delta\|=(\S+) t_s=\[0\. 1\.\]", out)
    assert m and float(m.group(1)) < 1e-9, out
    assert "assembly modes at q_a(P0): 2, labels [-1, 1]" in out


def test_add_robot():
    out = _run("add_robot.py")
    assert "loaded my_fivebar: n=2 actuated=('q1', 'q2') closure rows=4" in out, out
    m = re.search(r"max \|Phi\| = (\S+) m", out)
    assert m and float(m.group(1)) < 1e-9, out
    assert "reference: singularity=none" in out


@pytest.mark.slow
def test_plan_and_simulate():
    out = _run("plan_and_simulate.py")
    assert "point [0.0, 0.0844926] m" in out, out
    m = re.search(r"derivatives there: (\S+)", out)
    assert m and float(m.group(1)) < 1e-6, out
    assert "crossed=True assembly_modes=[-1, 1]" in out, out


@pytest.mark.slow
def test_own_control_loop():
    out = _run("own_control_loop.py")
    assert "assembly_modes=[-1, 1, -1] crossed=True" in out, out
    m = re.search(r"max tracking error (\S+) deg", out)
    assert m and 0 < float(m.group(1)) < 2.0, out


@pytest.mark.slow
def test_small_campaign():
    out = _run("small_campaign.py")
    for controller in ("multi_model", "overconstraint_free"):
        assert re.search(rf"^{controller}: crossed_and_returned=\d/2 ", out, re.M), out
    assert out.count("crossed=") == 4, out


def test_mjcf_round_trip():
    out = _run("mjcf_round_trip.py")
    try:
        import mujoco  # noqa: F401
    except ImportError:
        assert out.startswith("skipped: mujoco is not installed")
        return
    assert "exported fivebar.xml:" in out and "2 closures, 2 actuators" in out, out
    m = re.search(r"max \|J_inv - J_inv\(import\)\| = (\S+)", out)
    assert m and float(m.group(1)) < 1e-9, out
