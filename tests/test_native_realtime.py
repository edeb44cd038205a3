"""The C++ API with no Python in the loop (native/include/parallel_ctc/realtime.hpp, examples/cpp).

Built here with CMake against the installed package (``parallel-ctc native-prefix``), as a user
would: examples/cpp/realtime_loop (a 1 kHz loop on the package's C++ plant; it counts every heap
allocation inside the steps with its replaced operator new/delete and malloc) and tests/cpp/check_api
(the statuses and safe outputs). The robot files come from ``parallel-ctc export ROBOT --native``.
What is checked: no allocation over 10,000 steps of every law on every built-in robot; the paper's
experiment in C++ gives simulate's outcome, its configurations within 1e-10 of the Python kernels'
and bit-identical to the native kernels' own loop; every bad input is a status naming it with the
documented safe output; a robot file of another format version is refused with one line.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import parallel_ctc as pc
from parallel_ctc import experiments as ex
from parallel_ctc.cli import main as cli_main

from conftest import require_native

ROOT = Path(__file__).resolve().parents[1]
LAWS = ("ctc", "multi_model", "overconstraint_free", "overconstraint_eta")
ROBOTS = ("fivebar", "3rrr", "delta", "gough_stewart")

pytestmark = pytest.mark.slow


def _cmake_build(src: Path, build: Path, prefix: str) -> None:
    for cmd in (["cmake", "-S", str(src), "-B", str(build), f"-DCMAKE_PREFIX_PATH={prefix}",
                 "-DCMAKE_BUILD_TYPE=Release"], ["cmake", "--build", str(build)]):
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """(realtime_loop, check_api, folder of robot files): built against the installed package's prefix."""
    require_native()
    if shutil.which("cmake") is None or shutil.which("c++") is None and shutil.which("g++") is None:
        pytest.skip("cmake and a C++ compiler are needed to build examples/cpp")
    r = subprocess.run([sys.executable, "-m", "parallel_ctc", "native-prefix"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    prefix = r.stdout.strip()
    assert (Path(prefix) / "include" / "parallel_ctc" / "realtime.hpp").is_file()
    tmp = tmp_path_factory.mktemp("cpp")
    _cmake_build(ROOT / "examples" / "cpp", tmp / "example", prefix)
    _cmake_build(ROOT / "tests" / "cpp", tmp / "check", prefix)
    files = tmp / "robots"
    files.mkdir()
    for name in ROBOTS:
        assert cli_main(["export", name, "--native", str(files / f"{name}.pctc")]) == 0
    return tmp / "example" / "realtime_loop", tmp / "check" / "check_api", files


def _run(exe, *args) -> dict:
    r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.mark.parametrize("robot", ROBOTS)
def test_no_heap_allocation_in_10000_steps_of_every_law(built, robot):
    """The counting allocator of realtime_loop sees no allocation inside 10,000 controller steps
    (estimator + law) of each of the four laws, the file's reference repeating (cyclic run)."""
    loop, _, files = built
    for law in LAWS:
        out = _run(loop, "--robot", files / f"{robot}.pctc", "--controller", law, "--seconds", 10, "--free-run")
        assert out["failure"] is None and out["periods"] == 10000, out
        assert out["allocations"] == 0, out
        assert 0 < out["median_us"] <= out["p99_us"] <= out["p999_us"] <= out["max_us"]


def test_the_counting_allocator_counts(built, tmp_path):
    """The count is real: the plant, which allocates its temporaries, is counted apart and is not 0."""
    loop, _, files = built
    out = _run(loop, "--robot", files / "fivebar.pctc", "--controller", "ctc", "--seconds", 0.05, "--free-run")
    assert out["allocations"] == 0 and out["plant_allocations"] > 0


@pytest.fixture(scope="module")
def paper_python():
    """simulate on the Python kernels: the paper's experiment, every law."""
    robot = pc.load_robot("fivebar", backend="python")
    _, _, results = ex.paper_experiment(robot)
    return results


@pytest.mark.parametrize("law", LAWS)
def test_paper_experiment_in_cpp_matches_simulate(built, paper_python, law, tmp_path):
    """--paper gives simulate's outcome (crossed, returned, max_error) and, per period, the measured
    positions within 1e-10 rad of the Python kernels' run (the same algorithms; torques within 1e-7
    relative: they differ in the last bits of LAPACK against Eigen, amplified near the singularity)."""
    loop, _, files = built
    log = tmp_path / "run.csv"
    out = _run(loop, "--robot", files / "fivebar.pctc", "--controller", law, "--paper", "--free-run", "--log", log)
    res = paper_python[law]
    s = res.summary(ex.PAPER_TARGETS())
    assert (out["crossed"], out["returned"], out["assembly_modes"]) == (s["crossed"], s["returned"], s["assembly_modes"])
    assert out["periods"] == len(res.time) == 801 and out["allocations"] == 0
    assert out["max_error"] == pytest.approx(s["max_error"], abs=1e-10) and out["max_error_unit"] == "rad"
    j1, j2 = pc.load_robot("fivebar").actuated_joints
    assert log.read_text().splitlines()[0].split(",") == [
        "t [s]", f"q:{j1} [rad]", f"q:{j2} [rad]", f"tau:{j1} [N m]", f"tau:{j2} [N m]", f"qd:{j1} [rad/s]",
        f"qd:{j2} [rad/s]"]  # the shared log format (parallel_ctc.logs)
    rows = np.loadtxt(log, delimiter=",", skiprows=1)
    np.testing.assert_allclose(rows[:, 0], res.time, rtol=0, atol=1e-12)
    assert np.max(np.abs(rows[:, 1:3] - res.q_a)) < 1e-10
    assert np.max(np.abs(rows[:, 5:7] - res.qd_a)) < 1e-7
    assert np.max(np.abs(rows[:, 3:5] - res.tau_applied)) < 1e-7 * max(1.0, np.max(np.abs(res.tau_applied)))


@pytest.mark.parametrize("law", LAWS)
def test_paper_experiment_open_loop_the_law_is_computed_alike(built, law, tmp_path):
    """Parity of the law itself: the Python kernels' controller fed the C++ run's encoder readings,
    row by row, gives the C++ run's torques within 1e-10 N m (measured 1.5e-13 N m). Closed loop
    (the test above) the runs drift apart to ~1e-9 N m, the loop amplifying these last bits through
    the crossing: benchmarks/bench_realtime.py shows it with the same native plant on both sides."""
    from parallel_ctc.control import Reference, make_controller

    loop, _, files = built
    log = tmp_path / "run.csv"
    _run(loop, "--robot", files / "fivebar.pctc", "--controller", law, "--paper", "--free-run", "--log", log)
    rows = np.loadtxt(log, delimiter=",", skiprows=1)
    robot = pc.load_robot("fivebar", backend="python")
    cfg = ex.demo_config(robot)
    plan = ex.paper_trajectory(robot)
    js = plan.sample(rows[:, 0])
    ctrl = make_controller(law, robot, Reference.from_joint_trajectory(js), cfg, q0=js.q[0])
    ctrl.reset(js.q[0])
    lim = np.asarray(cfg.torque_limit, dtype=float)
    worst = 0.0
    for t, q_a, tau, qd_a in zip(rows[:, 0], rows[:, 1:3], rows[:, 3:5], rows[:, 5:7]):
        assert ctrl.kernel.step(float(t), q_a.copy(), qd_a.copy()) == 0
        worst = max(worst, float(np.max(np.abs(np.clip(np.asarray(ctrl.kernel.tau), -lim, lim) - tau))))
    assert worst < 1e-10, worst


def test_rt_thread_runs_the_paper_experiment_in_a_periodic_thread(built):
    """examples/cpp/rt_thread (the PREEMPT_RT thread of docs/hardware.md, compiled): 800 periods of
    the paper's experiment in a SCHED_FIFO thread (an ordinary one where the priority is refused),
    the simulated robot crossing the singularity and coming back; bad arguments exit 2."""
    loop, _, files = built
    exe = loop.parent / "rt_thread"
    out = _run(exe, "--robot", files / "fivebar.pctc", "--controller", "overconstraint_free", "--seconds", 0.8)
    assert out["periods"] == 800 and out["status"] == "ok", out
    assert out["plant_modes"] == [-1, 1, -1], out
    assert out["scheduler"].startswith("SCHED_FIFO") or "refused" in out["scheduler"]
    assert 0 < out["median_us"] <= out["max_us"]
    ok = ["--robot", files / "fivebar.pctc", "--controller", "ctc"]
    for args, names in (([], "--robot"), (ok[:2], "--controller"), ([*ok[:3], "pid"], "pid"),
                        ([*ok, "--seconds", "-1"], "--seconds"), ([*ok, "--seconds", "nan"], "--seconds"),
                        ([*ok, "--secnds", "1"], "--secnds"), ([*ok, "--priority", "50.5"], "--priority"),
                        ([*ok, "--cpu", str(os.cpu_count())], "--cpu"), ([*ok, "--cpu", "one"], "--cpu")):
        r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and r.stdout == "" and r.stderr.startswith("rt_thread: error: "), r.stderr
        assert names in r.stderr.splitlines()[0], r.stderr


def test_paper_experiment_in_cpp_is_the_native_kernels_loop_bit_for_bit(built, tmp_path):
    """The C++ loop and simulate on the native kernels (their run_periods) run the same kernels: the
    same numbers to the last bit, (27) on the paper's experiment."""
    loop, _, files = built
    log = tmp_path / "run.csv"
    _run(loop, "--robot", files / "fivebar.pctc", "--controller", "overconstraint_free", "--paper", "--free-run",
         "--log", log)
    robot = pc.load_robot("fivebar", backend="native")
    _, _, res = ex.paper_experiment(robot, controllers=["overconstraint_free"])
    r = res["overconstraint_free"]
    rows = np.loadtxt(log, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(rows[:, 1:3], r.q_a)
    np.testing.assert_array_equal(rows[:, 3:5], r.tau_applied)


def _check_api(built, tmp_path):
    _, check, files = built
    text = (files / "fivebar.pctc").read_text(encoding="utf-8")
    other = tmp_path / "other.pctc"
    other.write_text(text.replace("format i 1\n1\n", "format i 1\n2\n", 1), encoding="utf-8")
    damaged = tmp_path / "damaged.pctc"
    damaged.write_text(text[: len(text) // 2], encoding="utf-8")
    r = subprocess.run([str(check), str(files / "fivebar.pctc"), str(other), str(damaged)], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    return {d["case"]: d for d in map(json.loads, r.stdout.splitlines())}


def test_bad_inputs_are_statuses_naming_the_argument_with_zero_torque(built, tmp_path):
    c = _check_api(built, tmp_path)
    assert c["good"]["status"] == "ok" and any(x != 0 for x in c["good"]["tau"])
    expected = {"short_q_a": "bad_size_q_a", "short_qd_a": "bad_size_qd_a", "nan_q_a": "nonfinite_q_a",
                "inf_qd_a": "nonfinite_qd_a", "nan_t": "nonfinite_t", "time_backwards": "time_backwards",
                "inconsistent": "estimator_inconsistent"}
    for case, status in expected.items():
        assert c[case]["status"] == status, c[case]
        assert c[case]["tau"] == [0.0, 0.0], c[case]  # SafeOutput::zero
    # a wrongly sized output is not written at all
    assert c["short_tau"]["status"] == "bad_size_tau" and c["short_tau"]["tau"] == [123.0]
    # SafeOutput::hold: the last good torque (of the step "good")
    assert c["hold_nan_q_a"]["status"] == "nonfinite_q_a" and c["hold_nan_q_a"]["tau"] == c["after_bad"]["tau"]


def test_a_bad_input_leaves_the_state_untouched(built, tmp_path):
    """After the rejected calls, a step gives exactly what a controller that never saw them gives."""
    c = _check_api(built, tmp_path)
    assert c["after_bad"]["status"] == "ok" and c["after_bad"]["tau"] == c["fresh"]["tau"]


def test_plant_estimator_and_construction_errors(built, tmp_path):
    c = _check_api(built, tmp_path)
    assert c["plant_nan_tau"]["status"] == "nonfinite_tau" and c["plant_short_tau"]["status"] == "bad_size_tau"
    assert c["estimator_good"]["status"] == "ok" and c["estimator_short"]["status"] == "bad_size_q_a"
    assert c["unknown_law"]["created"] is False and "unknown law 'pid'" in c["unknown_law"]["error"]
    assert c["missing_file"]["loaded"] is False and "cannot open robot file" in c["missing_file"]["error"]
    other = c["other_version"]
    assert other["loaded"] is False and "format version 2, this library reads version 1" in other["error"]
    assert "\n" not in other["error"] and "export it again" in other["error"]
    assert c["damaged"]["loaded"] is False and c["damaged"]["error"]


def test_realtime_loop_bad_arguments_exit_2(built):
    loop, _, files = built
    for args in (["--robot", files / "fivebar.pctc", "--controller", "pid", "--seconds", 1],
                 ["--robot", files / "nope.pctc", "--controller", "ctc", "--seconds", 1],
                 ["--robot", files / "fivebar.pctc", "--controller", "ctc", "--seconds", "-1"],
                 ["--robot", files / "3rrr.pctc", "--controller", "ctc", "--paper"]):
        r = subprocess.run([str(loop), *map(str, args)], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and r.stdout == "" and r.stderr.startswith("realtime_loop: error: "), r.stderr


def test_native_prefix_names_the_installed_cmake_package(built, capsys):
    """``native-prefix`` prints the folder holding the header, the library and the CMake config;
    ``--cmake-dir`` the config's own folder (parallel_ctc_DIR)."""
    assert cli_main(["native-prefix"]) == 0
    root = Path(capsys.readouterr().out.strip())
    assert (root / "include" / "parallel_ctc" / "realtime.hpp").is_file()
    assert (root / "lib" / "libparallel_ctc.so").is_file()
    assert cli_main(["native-prefix", "--cmake-dir"]) == 0
    cmake_dir = Path(capsys.readouterr().out.strip())
    assert cmake_dir == root / "lib" / "cmake" / "parallel_ctc" and (cmake_dir / "parallel_ctcConfig.cmake").is_file()


def test_cpp_estimator_without_a_plan_is_the_streaming_estimator(built, paper_python, tmp_path):
    """Estimator::estimate with no plan velocity holds the last prediction's (as StreamingEstimator
    does): over the paper run's log the two give the same configurations (1e-9 m: the same kernel,
    native against Python arithmetic) and the same assembly modes, so the crossings are found where
    the plant crossed (before, a zero velocity put them 7-9 ms late)."""
    _, check, files = built
    res = paper_python["overconstraint_free"]
    robot = pc.load_robot("fivebar", backend="python")
    log = tmp_path / "log.csv"
    np.savetxt(log, np.column_stack([res.time, res.q_a, res.qd_a]), delimiter=",", fmt="%.17g", header="t,q,qd",
               comments="")
    q0 = tmp_path / "q0.csv"
    q0.write_text(",".join(repr(float(v)) for v in res.q[0]) + "\n")
    r = subprocess.run([str(check.parent / "stream_estimate"), str(files / "fivebar.pctc"), str(log), str(q0)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rows = np.loadtxt(r.stdout.splitlines(), delimiter=",")
    stream = pc.StreamingEstimator(robot, q0=res.q[0])
    est = [stream.update(t, qa, qd) for t, qa, qd in zip(res.time, res.q_a, res.qd_a)]
    assert np.max(np.abs(rows[:, 4:] - np.array([e.q for e in est]))) < 1e-9
    assert rows[:, 1].astype(int).tolist() == [e.assembly_mode for e in est]
    flips = res.time[np.flatnonzero(np.diff(rows[:, 1]) != 0) + 1]
    plant_flips = res.time[np.flatnonzero(np.diff(res.assembly_mode) != 0) + 1]
    assert len(flips) == len(plant_flips) == 2
    assert np.max(np.abs(flips - plant_flips)) <= 2e-3 + 1e-9  # within two control periods
