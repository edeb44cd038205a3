"""Planning time and peak memory against the number of crossings (prints a table, asserts nothing).

    python benchmarks/bench_planning.py [--crossings 2,6,12,24,48] [--period 0.8333]

The five-bar's path of the estimator study (scripts/estimator_study.py): P0 -> Pf -> P0 through the
Type-2 point on the y axis, two crossings per cycle of ``period`` s (10/12 s: 24 crossings in 10 s),
rest at P0 and Pf, ``plan_crossing(..., criterion="acceleration")`` with the limits checked. Each case
runs in its own process (``--case N``): printed per case, the waypoints, the unknowns of the
programme (control points x coordinates), the planning time (s, wall clock) and the peak resident
memory of the process (MB, ``ru_maxrss``; the package and Pinocchio loaded take about 150 MB of it).

Measured on the project's 2-core machine (other jobs running: wall clock and CPU time of the planning,
peak RSS of the process), the Python kernels, before (dense rows, cost and null space, dense ProxQP, the
limit samples computed twice) and after (sparse rows and banded cost, a null space per waypoint group,
sparse ProxQP, the limit samples computed once, the derivative maps of the knots built once):

crossings  waypoints  before: unknowns  wall s  CPU s  MB     after: unknowns  wall s  CPU s  MB
2          7          330               2.4     2.5    190    330              1.4     1.4    152
6          17         898               7.0     7.2    491    898              3.2     3.2    174
12         32         1750              17.5    19.5   1385   1750             5.8     5.7    206
24         62         2242              51.3    54.3   2578   3454             13.5    13.4   269
48         122        2088              155.0   154.7  5861   6862             25.5    25.3   395

Before, the dense programme capped the unknowns at 2400 (fewer knots per interval on long paths, which
made long waypoint lists infeasible); after, the cap is a memory guard (``programme.MAX_UNKNOWNS`` =
20000) and time and memory grow linearly with the crossings: about 0.5 s and 5 MB per crossing, most of
it the limit check (400 exact-effort samples per waypoint interval next to a crossing). Under a heavier
load the 24-crossing plan took 155 s and 2.6 GB before; about 150 MB of every figure is the package and
Pinocchio loaded.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np


def waypoints(cycles, period):
    """P0 -> Pf -> P0 ``cycles`` times, ``period`` s each, two crossings per cycle (as scripts/estimator_study.py)."""
    from parallel_ctc.planning import reference_instance

    spec = reference_instance()["trajectory"]
    P0, Ps, Pf = (np.asarray(spec[k], dtype=float) for k in ("P0", "Ps", "Pf"))
    wps = [(0.0, P0, "rest")]
    for c in range(cycles):
        t0 = c * period
        wps += [(t0 + 0.25 * period, P0, "rest"), (t0 + 0.375 * period, Ps, "cross"), (t0 + 0.5 * period, Pf, "rest"),
                (t0 + 0.625 * period, Ps, "cross"), (t0 + 0.75 * period, P0, "rest")]
    wps.append((cycles * period, P0, "rest"))
    return wps


def one_case(crossings, period):
    """Plan the path with ``crossings`` crossings in this process: a dict of the figures."""
    import parallel_ctc as pc
    from parallel_ctc.planning import plan_crossing
    from parallel_ctc.planning.programme import _Programme

    robot = pc.load_robot("fivebar")
    wps = waypoints(crossings // 2, period)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t, c = time.perf_counter(), time.process_time()
    plan = plan_crossing(robot, wps, criterion="acceleration")
    dt, dc = time.perf_counter() - t, time.process_time() - c
    prog = _Programme(robot, plan.waypoints, "jerk", 0.1)
    return {"crossings": len(plan.crossing_times), "waypoints": len(wps), "unknowns": prog.nz, "time_s": dt, "cpu_s": dc,
            "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, "rss_before_mb": rss0}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--crossings", default="2,6,12,24,48", help="numbers of crossings (even), comma-separated")
    ap.add_argument("--period", type=float, default=10.0 / 12, help="duration of one cycle (two crossings), s")
    ap.add_argument("--case", type=int, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.case is not None:
        print(json.dumps(one_case(a.case, a.period)))
        return
    print(f"five-bar, {a.period:.4g} s per cycle (two crossings), criterion 'acceleration', limits checked")
    print(f"{'crossings':>9s} {'waypoints':>9s} {'unknowns':>8s} {'time_s':>8s} {'cpu_s':>8s} {'peak_rss_MB':>11s}")
    for n in (int(c) for c in a.crossings.split(",")):
        out = subprocess.run([sys.executable, __file__, "--case", str(n), "--period", str(a.period)],
                             capture_output=True, text=True, env=os.environ.copy())
        if out.returncode:
            print(f"{n:9d} failed: {out.stderr.strip().splitlines()[-1] if out.stderr.strip() else out.returncode}")
            continue
        r = json.loads(out.stdout.strip().splitlines()[-1])
        print(f"{r['crossings']:9d} {r['waypoints']:9d} {r['unknowns']:8d} {r['time_s']:8.2f} {r.get('cpu_s', 0):8.2f} "
              f"{r['rss_mb']:11.0f}",
              flush=True)


if __name__ == "__main__":
    main()
