"""Campaign throughput on the Dask engine: 1 worker and 2 workers side by side, and the engine's
overhead per run against the same runs executed in this process (InlineEngine).

    python benchmarks/bench_campaign.py [--runs 8] [--controllers ctc multi_model ...]

Prints the wall time of each engine (engine start-up reported apart), runs/s, the speed-up of 2
workers over 1, and the overhead per run of a 1-worker Dask engine as a percentage of a run's
time. Run it on an otherwise idle machine: other processes on the 2 cores distort both.
The targets are a 2-worker throughput >= 1.7x the single-process rate and an overhead
under 5 % of a run.
"""

from __future__ import annotations

import argparse
import os

from parallel_ctc.campaign import DaskEngine, InlineEngine, Perturbation, run_campaign
from parallel_ctc.control import CONTROLLERS


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8, help="draws (each run with every controller)")
    ap.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    pert = Perturbation(mass_spread=0.1, inertia_spread=0.1, motor_friction_spread=0.1, passive_friction=(0.0, 0.1))
    kw = dict(controllers=a.controllers, runs=a.runs, seed=a.seed, perturbation=pert, progress=False)
    n = a.runs * len(a.controllers)
    print(f"{n} runs (fivebar, paper trajectory 0.8 s, {a.runs} draws x {len(a.controllers)} controllers), "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start")
    rows = {}
    for label, eng in (("in-process", InlineEngine()), ("dask 1 worker", DaskEngine(workers=1)),
                       ("dask 2 workers", DaskEngine(workers=2))):
        res = run_campaign("fivebar", engine=eng, **kw)
        work = res.wall_time - res.start_time
        rows[label] = (res, work)
        print(f"  {label:15s} start {res.start_time:5.2f} s  runs {work:7.2f} s  {n / work:6.3f} runs/s  "
              f"({work / n:.3f} s per run)")
    base = rows["in-process"]
    one, two = rows["dask 1 worker"], rows["dask 2 workers"]
    assert [r["max_error"] for r in base[0].runs] == [r["max_error"] for r in two[0].runs], "engines disagree"
    t_run = base[1] / n
    overhead = (one[1] - base[1]) / n
    for label, (res, work) in rows.items():  # measured inside each engine: wall x workers - the runs' own times
        busy = sum(r["elapsed_s"] for r in res.runs)
        w = res.engine["workers"]
        print(f"  {label:15s} scheduling overhead {1e3 * (work * w - busy) / n:6.1f} ms per run "
              f"= {100 * (work * w - busy) / busy:5.1f} % of the runs' own time (mean {busy / n:.3f} s)")
    print(f"throughput, 2 workers / 1 worker: {one[1] / two[1]:.2f}x;  2 workers / in-process: {base[1] / two[1]:.2f}x "
          f"(target >= 1.7x)")
    print(f"between engines (1 dask worker - in-process, affected by load changes): {overhead * 1e3:.1f} ms = "
          f"{100 * overhead / t_run:.1f} % of a run's {t_run:.3f} s (target < 5 %)")


if __name__ == "__main__":
    main()
