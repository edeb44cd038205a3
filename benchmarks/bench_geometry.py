#!/usr/bin/env python3
"""Benchmark of the foundation hot path: one warm-started FGM solve and one ``analyze``.

For each built-in robot: the FGM is solved for the actuated coordinates of a closed
configuration, starting from the solution at a nearby q_a (1e-3 rad or m away), which is
the situation of a controller or a simulator step; ``analyze`` is timed at that closed
configuration. Prints the median (and the best) over many repetitions next to the targets
of the geometry kernels; the median is compared with the target.
A script that prints, never an assertion (run: ``python benchmarks/bench_geometry.py``).
"""

from __future__ import annotations

import os
import statistics
import time

import parallel_ctc as pc

#: targets (microseconds): (FGM, analyze); None where none is set
TARGETS_US = {"fivebar": (40.0, 40.0), "gough_stewart": (400.0, 400.0)}


def time_us(fn, repeat: int = 400, inner: int = 5) -> tuple[float, float]:
    """(median, best) time of one call of fn, in microseconds."""
    fn()  # warm-up
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        samples.append((time.perf_counter() - t0) / inner)
    return 1e6 * statistics.median(samples), 1e6 * min(samples)


def bench(name: str):
    robot = pc.load_robot(name)
    data = robot.create_data()
    q = robot.q_ref
    q_a = robot.actuated(q)
    near = pc.forward_geometry(robot, data, q_a + 1e-3, guess=q)  # solution at a nearby q_a
    t_fgm = time_us(lambda: pc.forward_geometry(robot, data, q_a, guess=near))
    t_kin = time_us(lambda: pc.analyze(robot, data, q))
    return t_fgm, t_kin


def main() -> None:
    try:
        load = os.getloadavg()[0]
        print(f"load average {load:.2f} on {os.cpu_count()} cores (figures inflate with load)")
    except OSError:  # pragma: no cover
        pass
    print(f"{'robot':<15}{'FGM (warm) us':>15}{'best':>8}{'target':>12}{'analyze us':>13}{'best':>8}{'target':>12}")
    for name in pc.builtin_robots():
        (f_med, f_min), (k_med, k_min) = bench(name)
        tf, tk = TARGETS_US.get(name, (None, None))

        def tgt(t, v):
            return "-" if t is None else f"<={t:.0f}" + ("" if v <= t else " MISS")

        print(f"{name:<15}{f_med:>15.1f}{f_min:>8.1f}{tgt(tf, f_med):>12}{k_med:>13.1f}{k_min:>8.1f}{tgt(tk, k_med):>12}")


if __name__ == "__main__":
    main()
