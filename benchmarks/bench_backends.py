"""The Python and native backends side by side in one process (prints figures, asserts nothing).

    python benchmarks/bench_backends.py [--robots fivebar,3rrr,gough_stewart,delta]
                                        [--rounds 9] [--number 40] [--experiments 5]

Each robot is loaded twice, with ``backend="python"`` (the lean pure-Python kernels) and
``backend="native"`` (the C++ kernels; build them first: ``parallel-ctc build-native``), and the
same public calls are timed on both (the cases of benchmarks/bench_python_core.py: warm FGM,
analyze, tau (6) incl. kinematics, the (27) controller step with its estimate, one plant period of
10 substeps). Calls are interleaved, a block of ``number`` calls of one backend then of the other,
``rounds`` times, so that the load of a shared machine weighs on both alike. Printed per case:
median per call (us), the ratio native / python (below 1: native faster) and, where one
is set, the target. Then the five-bar's whole 0.8 s paper experiment of (27) (``simulate``, 801
periods) on both backends, its real-time factor and experiments per second on one core, and the
same run with the loop itself in C++ (``kern.run_periods``).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

#: the targets, (robot, case) -> (kind, value): "ratio" native/python at most, or "us" at most
TARGETS = {
    ("fivebar", "FGM warm"): ("ratio", 0.35),
    ("fivebar", "analyze"): ("ratio", 0.35),
    ("fivebar", "tau (6) incl. kinematics"): ("ratio", 0.35),
    ("fivebar", "step (27) incl. estimate"): ("us", 20.0),
    ("gough_stewart", "step (27) incl. estimate"): ("us", 100.0),
}


def _core_bench():
    spec = importlib.util.spec_from_file_location("bench_python_core", HERE / "bench_python_core.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _verdict(name, label, mp, mn):
    t = TARGETS.get((name, label))
    if t is None:
        return ""
    kind, val = t
    ok = (mn / mp <= val) if kind == "ratio" else (mn <= val)
    return f"  target {'<=' if kind else ''}{val:g}{'x' if kind == 'ratio' else ' us'}: {'met' if ok else 'NOT met'}"


def _cpp_loop(pc, robot, js):
    """The five-bar's paper run of (27) on the native kernels with the loop in C++ (the logs in arrays)."""
    from parallel_ctc.control import Reference, make_controller
    from parallel_ctc.experiments import DEMO_PLANT, demo_config
    from parallel_ctc.simulation import Plant

    ctrl = make_controller("overconstraint_free", robot, Reference.from_joint_trajectory(js), demo_config(robot),
                           q0=js.q[0])
    plant = Plant(robot, DEMO_PLANT, q0=js.q[0])
    kern, N = robot.kernels, len(js.time)

    def run():
        ctrl.reset(js.q[0])
        plant.reset(js.q[0])
        rows, cs, ps, log = kern.run_periods(ctrl.kernel, plant.kernel, DEMO_PLANT.control_period, 0, N,
                                             DEMO_PLANT.torque_limit)
        assert rows == N and not cs and not ps
        return log

    return run


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", default="fivebar,3rrr,gough_stewart,delta")
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--number", type=int, default=40)
    ap.add_argument("--experiments", type=int, default=5)
    args = ap.parse_args(argv)

    import parallel_ctc as pc
    from parallel_ctc.hotpath import native_status

    factory, reason = native_status()
    if factory is None:
        print(f"native backend not available: {reason}")
        return 1
    core = _core_bench()
    print(f"python and native backends, interleaved; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"medians over {args.rounds} rounds of {args.number} calls; ratio = native / python (< 1: native faster)")
    print(f"{'robot':14s} {'hot path':30s} {'python [us]':>12s} {'native [us]':>12s} {'ratio':>7s}")
    five = None
    for name in args.robots.split(","):
        rp = pc.load_robot(name, backend="python")
        rn = pc.load_robot(name, backend="native")
        assert rp.backend == "python" and rn.backend == "native"
        cp, js_p = core.cases(pc, rp, name)
        cn, js_n = core.cases(pc, rn, name)
        if name == "fivebar":
            five = (rp, rn, js_p, js_n)
        for label in cn:
            if label not in cp:
                continue
            fp, fn = cp[label], cn[label]
            fp(), fn()  # warm-up
            tp, tn = [], []
            for _ in range(args.rounds):
                tp.append(core.time_calls(fp, args.number))
                tn.append(core.time_calls(fn, args.number))
            mp, mn = np.median(np.concatenate(tp)) * 1e6, np.median(np.concatenate(tn)) * 1e6
            print(f"{name:14s} {label:30s} {mp:12.1f} {mn:12.1f} {mn / mp:7.3f}{_verdict(name, label, mp, mn)}",
                  flush=True)
    if five is not None and args.experiments > 0:
        rp, rn, js_p, js_n = five
        run_p, run_n = core.experiment(pc, rp, js_p), core.experiment(pc, rn, js_n)
        run_p(), run_n()  # warm-up
        wp, wn = [], []
        for _ in range(args.experiments):
            t0 = time.perf_counter()
            res_p = run_p()
            wp.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            res_n = run_n()
            wn.append(time.perf_counter() - t0)
        mp, mn = np.median(wp), np.median(wn)
        T = float(js_n.time[-1])
        print(f"{'fivebar':14s} {'0.8 s paper experiment [ms]':30s} {mp * 1e3:12.1f} {mn * 1e3:12.1f} {mn / mp:7.3f}")
        print(f"{'':14s} {'  faster than real time':30s} {T / mp:12.1f} {T / mn:12.1f}"
              f"  target >= 8: {'met' if T / mn >= 8 else 'NOT met'}")
        print(f"{'':14s} {'  experiments/s (one core)':30s} {1 / mp:12.2f} {1 / mn:12.2f}")
        # the same run with the loop itself in C++ (kern.run_periods: no Python between the periods)
        loop = _cpp_loop(pc, rn, js_n)
        loop()
        wl = []
        for _ in range(args.experiments):
            t0 = time.perf_counter()
            loop()
            wl.append(time.perf_counter() - t0)
        ml = np.median(wl)
        print(f"{'':14s} {'  loop in C++ (run_periods) [ms]':30s} {'':12s} {ml * 1e3:12.1f} {ml / mp:7.3f}"
              f"  {T / ml:.1f}x real time, {1 / ml:.1f} experiments/s")
        sp, sn = res_p.summary(), res_n.summary()
        same = all(sp[k] == sn[k] for k in ("crossed", "returned", "assembly_modes"))
        err = float(np.max(np.abs(res_n.q - res_p.q))) if res_n.q.shape == res_p.q.shape else float("nan")
        print(f"{'':14s} outcome {'identical' if same else 'DIFFERENT'} (crossed={sn['crossed']}, "
              f"returned={sn['returned']}), max |q_native - q_python| = {err:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
