"""Benchmark: controller step and whole-experiment wall time (prints figures, asserts nothing).

Targets: five-bar (27) step <= 60 us including the platform estimate; the 0.8 s
paper experiment for one controller (8000 plant steps) <= 0.4 s of wall time.
Run: python benchmarks/bench_control.py ("best" is the 5th percentile of the steps, the
fastest of the 3 experiment runs).
"""

from __future__ import annotations

import os
import time

import numpy as np

import parallel_ctc as pc
from parallel_ctc.control import Reference, make_controller
from parallel_ctc.experiments import DEMO_PLANT, demo_config
from parallel_ctc.planning import paper_trajectory
from parallel_ctc.simulation import simulate


def main():
    robot = pc.load_robot("fivebar")
    plan = paper_trajectory(robot)
    js = plan.sample(np.arange(0.0, 0.8 + 1e-9, 1e-3))
    ref = Reference.from_joint_trajectory(js)
    load = os.getloadavg()[0]
    print(f"load average {load:.2f} on {os.cpu_count()} cores (shared machine: figures inflate with load and neighbours)")
    print(f"{'quantity':58s} {'median':>12s} {'best':>10s} {'target':>10s} {'ratio':>7s}")
    for name in ("overconstraint_free", "ctc"):
        ctrl = make_controller(name, robot, ref, demo_config(robot))
        ctrl.reset(js.q[0])
        times = []
        for k in range(1, len(js.time)):
            t0 = time.perf_counter()
            ctrl.step(js.time[k], js.q_a[k], js.qd_a[k])
            times.append(time.perf_counter() - t0)
        med = np.median(times) * 1e6
        best = np.percentile(times, 5) * 1e6
        tgt = 60.0
        print(f"{'five-bar ' + name + ' step (incl. FGM estimate) [us]':58s} {med:12.1f} {best:10.1f} {tgt:10.1f} {med / tgt:7.2f}")
    for name in ("overconstraint_free",):
        ctrl = make_controller(name, robot, ref, demo_config(robot))
        walls = []
        for _ in range(3):
            t0 = time.perf_counter()
            simulate(robot, ctrl, js, config=DEMO_PLANT)
            walls.append(time.perf_counter() - t0)
        w = float(np.median(walls))
        print(f"{'paper experiment 0.8 s, 8000 plant steps, ' + name + ' [s]':58s} {w:12.3f} {min(walls):10.3f} {0.4:10.3f} {w / 0.4:7.2f}")
        print(f"{'  ratio to real time (wall / simulated)':58s} {w / 0.8:12.2f}")


if __name__ == "__main__":
    main()
