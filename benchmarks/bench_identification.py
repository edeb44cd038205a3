"""Identification time and peak memory on a 10 s, 1 kHz log of the 6-UPS (prints figures, asserts nothing).

    python benchmarks/bench_identification.py [--robot gough_stewart] [--duration 10] [--log FILE]

Without ``--log`` a log is simulated first (identification.simulated: the true robot +-30 %, 16-bit
encoders, 1 % torque noise, along an excitation of ``plan_excitation``; not timed). The
identification (``parallel_ctc.identification.identify``: base parameters, filtering, the forward
geometry along the log, the regressor, IDIM-WLS) then runs in a fresh process, which prints its wall
clock and CPU time and its peak resident memory (``ru_maxrss``; the package and Pinocchio loaded take
about 150 MB of it). The target of issue 21: under 30 s and under 1 GB.

Measured on the project's 2-core machine (other jobs running), the pure-Python kernels, a 10 s log at
1 kHz of the 6-UPS (10001 samples; 142 standard, 94 base parameters; 1237 samples kept after the
decimation by 8 at the 50 Hz cut-off): wall 5.8 s, CPU 5.8 s, peak RSS 196 MB (at 20 Hz and a
decimation by 20: 1.0 s, 174 MB). Simulating the log (not timed above) took 162 s.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _identify(robot_name, log_path):
    import parallel_ctc as pc
    from parallel_ctc.identification import identify
    from parallel_ctc.logs import read_log

    robot = pc.load_robot(robot_name)
    t0, c0 = time.perf_counter(), time.process_time()
    log = read_log(log_path, robot, require=("q", "tau"))
    ident = identify(robot, log)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    e = ident.estimate
    print(f"{robot_name}: {log.n_samples} samples ({log.t[-1] - log.t[0]:.1f} s at {1 / log.period:.0f} Hz), "
          f"{ident.base.rank} base parameters of {ident.base.params.size}, {e.n_samples} samples used")
    print(f"identification: wall {wall:.1f} s, CPU {cpu:.1f} s, peak RSS {rss:.0f} MB (target < 30 s, < 1024 MB)")


def _make_log(robot_name, duration, path):
    import numpy as np

    import parallel_ctc as pc
    from parallel_ctc.identification import plan_excitation
    from parallel_ctc.identification.simulated import simulated_log, true_plant_config
    from parallel_ctc.logs import write_log

    robot = pc.load_robot(robot_name)
    t0 = time.perf_counter()
    ex = plan_excitation(robot, duration=duration, period=2.0, n_waypoints=3, max_evaluations=40)
    log, res = simulated_log(robot, ex.plan.sample(np.arange(0.0, duration + 1e-9, 1e-3)), true_plant_config(robot))
    if res.failure:
        raise SystemExit(f"the excitation run failed: {res.failure}")
    write_log(path, log.t, log.q, joints=log.joints, tau=log.tau, robot=robot)
    print(f"log simulated in {time.perf_counter() - t0:.1f} s (excitation cond {ex.condition_number:.3g}): {path}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="gough_stewart")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--log", default=None)
    ap.add_argument("--case", choices=["identify"], default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.case == "identify":
        _identify(args.robot, args.log)
        return
    with tempfile.TemporaryDirectory() as d:
        log = args.log
        if log is None:
            log = str(Path(d) / f"{args.robot}.npz")
            _make_log(args.robot, args.duration, log)
        subprocess.run([sys.executable, __file__, "--case", "identify", "--robot", args.robot, "--log", log], check=True)


if __name__ == "__main__":
    main()
