#!/usr/bin/env python3
"""Benchmark of the foundation hot path: one warm-started FGM solve and one ``analyze``.

For each built-in robot: the FGM is solved for the actuated coordinates of a closed
configuration, starting from the solution at a nearby q_a (1e-3 rad or m away), which is
the situation of a controller or a simulator step; ``analyze`` is timed at that closed
configuration. Prints the median over many repetitions next to the targets of issue 2.
A script that prints, never an assertion (run: ``python benchmarks/bench_geometry.py``).
"""

from __future__ import annotations

import statistics
import time

import numpy as np

import parallel_ctc as pc

#: targets of issue 2 (microseconds): (FGM, analyze); None where the issue sets none
TARGETS_US = {"fivebar": (40.0, 40.0), "gough_stewart": (400.0, 400.0)}


def median_us(fn, repeat: int = 400, inner: int = 5) -> float:
    fn()  # warm-up
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        samples.append((time.perf_counter() - t0) / inner)
    return 1e6 * statistics.median(samples)


def bench(name: str) -> tuple[float, float]:
    robot = pc.load_robot(name)
    data = robot.create_data()
    q = robot.q_ref
    q_a = robot.actuated(q)
    near = pc.forward_geometry(robot, data, q_a + 1e-3, guess=q)  # solution at a nearby q_a
    t_fgm = median_us(lambda: pc.forward_geometry(robot, data, q_a, guess=near))
    t_kin = median_us(lambda: pc.analyze(robot, data, q))
    return t_fgm, t_kin


def main() -> None:
    print(f"{'robot':<15}{'FGM (warm) us':>15}{'target':>12}{'analyze us':>13}{'target':>12}")
    for name in pc.builtin_robots():
        t_fgm, t_kin = bench(name)
        tf, tk = TARGETS_US.get(name, (None, None))

        def tgt(t, v):
            return "-" if t is None else f"<={t:.0f}" + ("" if v <= t else " MISS")

        print(f"{name:<15}{t_fgm:>15.1f}{tgt(tf, t_fgm):>12}{t_kin:>13.1f}{tgt(tk, t_kin):>12}")


if __name__ == "__main__":
    main()
