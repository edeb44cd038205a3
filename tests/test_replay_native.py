"""The log of the C++ loop (examples/cpp/realtime_loop --log) replayed: the same answer as the replay of
the Python run's log.

realtime_loop runs the paper's experiment in C++ with no Python and writes its run as a CSV log
(t, q:, tau:, qd: per actuated joint); ``parallel-ctc replay`` must read it as any other log, and
since the C++ run is the native kernels' own loop (positions within 1e-10 of the Python kernels',
tests/test_native_realtime.py), its replay must give the Python run's replay: the same assembly
modes, crossing instants and path, to the parity of the two runs. Built with CMake against the
installed package as a user would; skipped without the native backend, cmake or a compiler.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import parallel_ctc as pc
from conftest import paper_plan, require_native
from parallel_ctc.cli import main
from parallel_ctc.logs import log_from_result

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def cpp_log(tmp_path_factory):
    """(log path, realtime_loop's JSON) of the paper's experiment run in C++ under (27)."""
    require_native()
    if shutil.which("cmake") is None or (shutil.which("c++") is None and shutil.which("g++") is None):
        pytest.skip("cmake and a C++ compiler are needed to build examples/cpp")
    tmp = tmp_path_factory.mktemp("replay_cpp")
    prefix = subprocess.run([sys.executable, "-m", "parallel_ctc", "native-prefix"], capture_output=True, text=True,
                            timeout=120, check=True).stdout.strip()
    for cmd in (["cmake", "-S", str(ROOT / "examples" / "cpp"), "-B", str(tmp / "build"),
                 f"-DCMAKE_PREFIX_PATH={prefix}"], ["cmake", "--build", str(tmp / "build")]):
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert main(["export", "fivebar", "--native", str(tmp / "fivebar.pctc")]) == 0
    log = tmp / "run_cpp.csv"
    r = subprocess.run([str(tmp / "build" / "realtime_loop"), "--robot", str(tmp / "fivebar.pctc"), "--controller",
                        "overconstraint_free", "--paper", "--free-run", "--log", str(log)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return log, json.loads(r.stdout)


def test_the_cpp_runs_log_replays_as_the_python_runs(cpp_log):
    path, out = cpp_log
    assert out["crossed"] and out["assembly_modes"] == [-1, 1, -1]
    robot = pc.load_robot("fivebar")
    cpp = pc.read_log(path, robot)
    _, js = paper_plan()
    ctrl = pc.make_controller("overconstraint_free", robot, pc.Reference.from_joint_trajectory(js),
                              pc.ControllerConfig.critically_damped(robot.n, omega=40.0), q0=js.q[0])
    from parallel_ctc.experiments import DEMO_PLANT

    res = pc.simulate(robot, ctrl, js, config=DEMO_PLANT)  # the plant `simulate --paper` and the robot file use
    py = log_from_result(robot, res)
    assert cpp.n_samples == py.n_samples == out["periods"]
    assert np.max(np.abs(cpp.q - py.q)) < 1e-9  # the two runs (parity: tests/test_native_realtime.py)
    a, b = pc.replay_log(robot, cpp), pc.replay_log(robot, py)
    assert a.mode_sequence() == b.mode_sequence() == [-1, 1, -1]
    assert np.allclose([c["t"] for c in a.crossings()], [c["t"] for c in b.crossings()], atol=1e-9, rtol=0)
    assert np.max(np.abs(a.platform - b.platform)) < 1e-7
    assert np.array_equal(a.confident, b.confident)
