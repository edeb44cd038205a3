"""The C++ loop (examples/cpp/realtime_loop) against the Python kernels' step, side by side (prints, asserts nothing).

    python benchmarks/bench_realtime.py [--robots fivebar,gough_stewart] [--law overconstraint_free]
                                        [--rounds 3] [--seconds 60] [--rt-priority 50] [--build-dir DIR]

Needs the native backend installed (``pip install ./native``), cmake and a C++17 compiler: the
example is built against ``parallel-ctc native-prefix`` as a user would, the robot files written by
``parallel-ctc export ROBOT --native``. Per robot, interleaved ``rounds`` times so that the load of a
shared machine weighs on both alike:

- C++: one run of the robot's experiment (the five-bar: the paper's, 801 periods; the others their
  reference crossing) in ``realtime_loop --paper --free-run``, timing each controller step
  (estimate + law, eq. 27) with steady_clock;
- Python: the same experiment with the pure-Python kernels (``backend="python"``: the controller
  kernel's ``step(t, q_a, qd_a)`` timed with perf_counter, the Python plant kernel between steps).

Printed: the medians (us), the ratio C++ / Python (target at most 0.05), then paced runs of
``seconds`` s at the control period (clock_nanosleep to each period) giving p99.9 / median (target at
most 6) and the largest step: one as an ordinary process (SCHED_OTHER, sharing the cores with
whatever else runs) and, where the process may (root or CAP_SYS_NICE), one as a real-time thread
(``--rt-priority``: SCHED_FIFO, memory locked); and the parity of the paper's experiment: the C++ run's measured
positions and applied torques against simulate on the Python kernels and on the native kernels (their
own loop, run_periods: the same kernels, bit-identical), against the Python kernels' controller on the
native plant, and open loop: the Python kernels' controller fed the C++ run's encoder readings (target
1e-10: the law computed alike). Closed loop, the two controllers' last-bit differences are amplified
by the loop itself (a crossing of the singularity), whichever plant: compare the last two lines.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TARGET_RATIO, TARGET_TAIL, TARGET_PARITY = 0.05, 6.0, 1e-10


def build(build_dir: Path) -> Path:
    from parallel_ctc.hotpath import native

    prefix = native.prefix()
    if prefix is None:
        sys.exit("bench_realtime: the native backend with its C++ API is not installed: pip install ./native")
    t0 = time.perf_counter()
    for cmd in (["cmake", "-S", str(ROOT / "examples" / "cpp"), "-B", str(build_dir), f"-DCMAKE_PREFIX_PATH={prefix}"],
                ["cmake", "--build", str(build_dir)]):
        subprocess.run(cmd, check=True, capture_output=True, text=True)
    print(f"examples/cpp configured and built in {time.perf_counter() - t0:.1f} s (prefix {prefix})")
    return build_dir / "realtime_loop"


def run_loop(exe, *args) -> dict:
    r = subprocess.run([str(exe), *map(str, args)], check=True, capture_output=True, text=True)
    return json.loads(r.stdout)


def experiment(robot):
    """(plant config, controller config, sampled reference) of the robot's experiment."""
    from parallel_ctc import experiments as ex

    if robot.name == "fivebar":
        plan = ex.paper_trajectory(robot)
        plant, cfg = ex.DEMO_PLANT, ex.demo_config(robot)
    else:
        ref = ex.load_reference(robot.name)
        plan, plant, cfg = ex.reference_plan(robot, ref), ref.plant, ex.reference_config(robot, ref)
    js = plan.sample(np.arange(0.0, float(plan.trajectory.times[-1]) + 1e-9, plant.control_period))
    return plant, cfg, js


def python_steps(robot, law, setting) -> np.ndarray:
    """Step times (us) of the Python kernels' controller over one run of the experiment."""
    from parallel_ctc.control import Reference, make_controller

    plant_cfg, cfg, js = setting
    ctrl = make_controller(law, robot, Reference.from_joint_trajectory(js), cfg, q0=js.q[0])
    plant = plant_cfg.make_plant(robot, q0=js.q[0])
    ctrl.reset(js.q[0])
    plant.reset(js.q[0])
    ck, pk = ctrl.kernel, plant.kernel
    lim = plant.torque_limit
    dtc = plant_cfg.control_period
    out = []
    for k in range(len(js.time)):
        q_a, qd_a = pk.q[robot.idx_qa].copy(), pk.v[robot.idx_a].copy()
        t0 = time.perf_counter()
        status = ck.step(k * dtc, q_a, qd_a)
        out.append((time.perf_counter() - t0) * 1e6)
        if status:
            break
        tau = np.asarray(ck.tau, dtype=float)
        pk.period(tau if lim is None else np.clip(tau, -lim, lim))
    return np.asarray(out)


def _paper_loop(robot_ctrl, robot_plant, law, readings=None):
    """(q_a, tau applied) per period of the paper's experiment: the controller of robot_ctrl's kernels
    against the plant of robot_plant's, or (readings given: (q_a, qd_a) rows) open loop on them."""
    from parallel_ctc import experiments as ex
    from parallel_ctc.control import Reference, make_controller

    plan = ex.paper_trajectory(robot_ctrl)
    plant_cfg, cfg = ex.DEMO_PLANT, ex.demo_config(robot_ctrl)
    js = plan.sample(np.arange(0.0, float(plan.trajectory.times[-1]) + 1e-9, plant_cfg.control_period))
    ctrl = make_controller(law, robot_ctrl, Reference.from_joint_trajectory(js), cfg, q0=js.q[0])
    ctrl.reset(js.q[0])
    ck = ctrl.kernel
    lim = np.asarray(cfg.torque_limit, dtype=float)
    pk = None
    if readings is None:
        plant = plant_cfg.make_plant(robot_plant, q0=js.q[0])
        plant.reset(js.q[0])
        pk = plant.kernel
    Q, T = [], []
    for k in range(len(js.time)):
        if pk is None:
            q_a, qd_a = readings[0][k].copy(), readings[1][k].copy()
        else:
            q_a, qd_a = pk.q[robot_plant.idx_qa].copy(), pk.v[robot_plant.idx_a].copy()
        ck.step(k * plant_cfg.control_period, q_a, qd_a)
        tau = np.clip(np.asarray(ck.tau, dtype=float), -lim, lim)
        Q.append(q_a)
        T.append(tau)
        if pk is not None and k < len(js.time) - 1:
            pk.period(tau)
    return np.asarray(Q), np.asarray(T)


def parity(exe, files, law):
    """(label, max |dq_a| rad, max |dtau| N m) of the C++ paper run against: simulate on each backend
    (closed loop: controller and plant of that backend); the Python kernels' controller on the native
    plant kernel (the loop alone amplifying the controllers' rounding); and the Python kernels'
    controller fed the C++ run's encoder readings row by row (open loop: the law itself)."""
    import parallel_ctc as pc
    from parallel_ctc import experiments as ex

    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "run.csv"
        run_loop(exe, "--robot", files / "fivebar.pctc", "--controller", law, "--paper", "--free-run", "--log", log)
        rows = np.loadtxt(log, delimiter=",", skiprows=1)
    q_c, tau_c = rows[:, 1:3], rows[:, 3:5]
    out = []
    for backend in ("python", "native"):
        _, _, res = ex.paper_experiment(pc.load_robot("fivebar", backend=backend), controllers=[law])
        r = res[law]
        out.append((f"closed loop, simulate on the {backend} kernels", float(np.max(np.abs(q_c - r.q_a))),
                    float(np.max(np.abs(tau_c - r.tau_applied)))))
    py, nat = pc.load_robot("fivebar", backend="python"), pc.load_robot("fivebar", backend="native")
    q, tau = _paper_loop(py, nat, law)
    out.append(("closed loop, the Python kernels' controller on the native plant", float(np.max(np.abs(q_c - q))),
                float(np.max(np.abs(tau_c - tau)))))
    _, tau = _paper_loop(py, None, law, readings=(q_c, rows[:, 5:7]))
    out.append(("open loop, the Python kernels' controller fed the C++ run's encoder readings", 0.0,
                float(np.max(np.abs(tau_c - tau)))))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="fivebar,gough_stewart")
    ap.add_argument("--law", default="overconstraint_free")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=60.0, help="length of the paced run (s)")
    ap.add_argument("--rt-priority", type=int, default=50, help="SCHED_FIFO priority of the real-time run "
                    "(0: none; it needs root or CAP_SYS_NICE)")
    ap.add_argument("--build-dir", default=None)
    args = ap.parse_args(argv)
    import parallel_ctc as pc
    from parallel_ctc.cli.export_native import export_native

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        exe = build(Path(args.build_dir) if args.build_dir else tmp / "build")
        files = tmp / "robots"
        files.mkdir()
        rows = []
        for name in args.robots.split(","):
            export_native(pc.load_robot(name), files / f"{name}.pctc")
            robot_py = pc.load_robot(name, backend="python")
            setting = experiment(robot_py)
            cpp, py = [], []
            for _ in range(args.rounds):
                cpp.append(run_loop(exe, "--robot", files / f"{name}.pctc", "--controller", args.law, "--paper",
                                    "--free-run")["median_us"])
                py.append(float(np.median(python_steps(robot_py, args.law, setting))))
            c, p = float(np.median(cpp)), float(np.median(py))
            paced = [("SCHED_OTHER", run_loop(exe, "--robot", files / f"{name}.pctc", "--controller", args.law,
                                              "--seconds", args.seconds))]
            if args.rt_priority > 0 and os.geteuid() == 0:
                paced.append((f"SCHED_FIFO {args.rt_priority}",
                              run_loop(exe, "--robot", files / f"{name}.pctc", "--controller", args.law, "--seconds",
                                       args.seconds, "--rt-priority", args.rt_priority)))
            rows.append((name, c, p, paced))
            print(f"{name}: C++ step {c:.2f} us, Python kernels' step {p:.1f} us, ratio {c / p:.3f} "
                  f"(target <= {TARGET_RATIO}: {'met' if c / p <= TARGET_RATIO else 'NOT met'})", flush=True)
        print()
        print(f"| robot | C++ step median [us] | Python kernels' step [us] | C++ / Python | paced {args.seconds:g} s | "
              f"median / p99 / p99.9 / max [us] | p99.9 / median | overruns | allocations |")
        print("|---|---|---|---|---|---|---|---|---|")
        for name, c, p, paced in rows:
            for sched, r in paced:
                tail = r["p999_us"] / r["median_us"]
                print(f"| {name} | {c:.2f} | {p:.1f} | {c / p:.3f} | {sched} | {r['median_us']:.1f} / {r['p99_us']:.1f} / "
                      f"{r['p999_us']:.1f} / {r['max_us']:.1f} | {tail:.2f} ({'met' if tail <= TARGET_TAIL else 'NOT met'}) | "
                      f"{r['overruns']} of {r['periods']} | {r['allocations']} |")
        if "fivebar" in args.robots.split(","):
            print()
            print(f"paper experiment, {args.law}, the C++ loop's measured positions and applied torques against:")
            for label, dq, dtau in parity(exe, files, args.law):
                print(f"  {label}: max |dq_a| {dq:.2e} rad, max |dtau| {dtau:.2e} N m (target {TARGET_PARITY:g})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
