"""Benchmark: replay of a 10 s log at 1 kHz through the platform estimator (prints figures, asserts nothing).

Target (issue 22): the replay of a 10 s log sampled at 1 kHz (10,001 samples) takes under 2 s. The
log: the paper's five-bar crossing (P0 -> Pf -> P0 in 0.8 s, two Type-2 crossings) repeated 12.5
times (25 crossings), its planned actuated positions quantised to 16-bit encoders (2 pi / 2^16 rad),
written as CSV and as .npz. Figures, per backend the robot can load (python, and native when it
is installed): reading the log (read_log), the replay (``replay``: one StreamingEstimator.update
per sample), their sum and its ratio to the 2 s target, the per-update median and p99 (us), and
the crossings found (25 expected). Best of 3 runs.

Then the accuracy against the simulation (python backend): the paper's run under (27) on the
default plant with exact, 20-, 16-, 14- and 12-bit encoders and 16-bit ones with Gaussian noise,
written as a log and replayed (velocities: backward difference): whether the replayed
assembly-mode sequence is the plant's, the largest gap between the replayed and the plant's
crossing instants (ms), whether each plant crossing lies in an interval the replay reports as
dead-reckoned, the largest platform error where the replay is confident and over all samples (m).
Under the exact-encoder row, "zero plan velocity": the same log through the estimator kernel given
a zero plan velocity (what the C++ Estimator::estimate did without xd_des before it held the last
prediction's velocity), for comparison.

Run: python benchmarks/bench_replay.py
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import parallel_ctc as pc
from parallel_ctc.logs import read_log, write_log
from parallel_ctc.planning import paper_trajectory
from parallel_ctc.replay import replay_log
from parallel_ctc.streaming import StreamingEstimator

TARGET_S = 2.0
DURATION_S = 10.0
PERIOD_S = 1e-3


def ten_second_log(robot):
    """(t (N,) s, q_a (N, n) rad): the paper's 0.8 s crossing repeated over 10 s, 16-bit encoders."""
    plan = paper_trajectory(robot)
    one = plan.sample(np.arange(0.0, 0.8 + 1e-9, PERIOD_S)).q_a[:-1]  # 800 samples, the last = the first
    t = np.round(np.arange(0.0, DURATION_S + 1e-9, PERIOD_S), 9)
    q = np.vstack([one] * (len(t) // len(one) + 1))[: len(t)]
    quantum = 2 * math.pi / 2**16
    return t, np.round(q / quantum) * quantum


def _best(fn, runs=3):
    best, out = math.inf, None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def bench(backend, files):
    robot = pc.load_robot("fivebar", backend=backend)
    rows = []
    for path in files:
        t_read, log = _best(lambda: read_log(path, robot))
        t_rep, rep = _best(lambda: replay_log(robot, log))
        total = t_read + t_rep
        rows.append((f"{backend}: read {path.suffix} + replay ({log.n_samples} samples)", t_read, t_rep, total,
                     len(rep.crossings())))
    est = StreamingEstimator(robot)
    times = []
    for tk, qk in zip(log.t, log.q):
        t0 = time.perf_counter()
        est.update(tk, qk)
        times.append(time.perf_counter() - t0)
    return rows, np.median(times) * 1e6, np.percentile(times, 99) * 1e6


def accuracy():
    """The replay against the simulated plant, per encoder setting (module docstring)."""
    from parallel_ctc.logs import log_from_result
    from parallel_ctc.viz.plots import crossing_times

    robot = pc.load_robot("fivebar", backend="python")
    js = paper_trajectory(robot).sample(np.arange(0.0, 0.8 + 1e-9, PERIOD_S))
    print(f"{'encoders':28s} {'modes ok':>8s} {'crossing gap [ms]':>17s} {'bracketed':>9s} "
          f"{'err confident [m]':>17s} {'err all [m]':>11s} {'confident':>9s}")
    for bits, noise in ((None, 0.0), (20, 0.0), (16, 0.0), (14, 0.0), (12, 0.0), (16, 2e-5), (16, 5e-5)):
        ctrl = pc.make_controller("overconstraint_free", robot, pc.Reference.from_joint_trajectory(js),
                                  pc.ControllerConfig.critically_damped(robot.n, omega=40.0))
        cfg = pc.PlantConfig(encoder_resolution=None if bits is None else 2 * math.pi / 2**bits, encoder_noise=noise,
                             seed=1)
        res = pc.simulate(robot, ctrl, js, config=cfg)
        rep = replay_log(robot, log_from_result(robot, res), velocity="difference")
        sim_t = crossing_times(res.time, res.delta)
        rep_t = np.array([c["t"] for c in rep.crossings()])
        gap = f"{1e3 * np.max(np.abs(rep_t - sim_t)):.2f}" if len(rep_t) == len(sim_t) else "count differs"
        bracketed = all(any(iv["start"] <= ts <= iv["end"] for iv in rep.lost_confidence()) for ts in sim_t)
        err = np.max(np.abs(rep.platform - res.platform), axis=1)
        name = "exact" if bits is None else f"{bits} bit" + (f", noise {noise:g} rad" if noise else "")
        print(f"{name:28s} {str(rep.mode_sequence() == res.mode_sequence()):>8s} {gap:>17s} {str(bracketed):>9s} "
              f"{err[rep.confident].max():17.2g} {err.max():11.2g} {rep.confident.mean():9.3f}")
        if bits is None:
            zero_plan_velocity(robot, res, sim_t)


def zero_plan_velocity(robot, res, sim_t):
    """The same exact-encoder run through the estimator kernel with a zero plan velocity (what the C++
    Estimator::estimate once did without xd_des): the crossing gap (ms) and the largest pose error (m)."""
    from parallel_ctc.estimator import PlatformEstimator

    est = PlatformEstimator(robot, res.q[0])
    X, M = [], []
    for k, t in enumerate(res.time):
        qd = np.zeros(robot.n) if k == 0 else (res.q_a[k] - res.q_a[k - 1]) / (t - res.time[k - 1])
        q, _, _ = est.estimate(res.q_a[k], qd, np.zeros(robot.n), t)
        X.append(robot.platform_coordinates(q))
        M.append(est.assembly_mode)
    M = np.array(M)
    k = np.flatnonzero(np.diff(M) != 0) + 1
    gap = (1e3 * np.abs(res.time[k] - sim_t)).tolist() if len(k) == len(sim_t) else None
    err = np.max(np.abs(np.array(X) - res.platform))
    print(f"{'  zero plan velocity':28s} {str(res.mode_sequence(M) == res.mode_sequence()):>8s} "
          f"{'count differs' if gap is None else f'{min(gap):.2f}-{max(gap):.2f}':>17s} {'':>9s} {'':>17s} {err:11.2g}")


def main():
    from parallel_ctc.hotpath import native

    robot = pc.load_robot("fivebar", backend="python")
    t, q = ten_second_log(robot)
    load = os.getloadavg()[0]
    print(f"load average {load:.2f} on {os.cpu_count()} cores (shared machine: figures inflate with load)")
    print(f"log: {len(t)} samples over {t[-1]:g} s at {1 / PERIOD_S:g} Hz, the paper's crossing x 12.5, 16-bit encoders")
    backends = ["python"] + (["native"] if native.load()[0] is not None else [])
    with tempfile.TemporaryDirectory() as tmp:
        files = [write_log(Path(tmp) / "run.csv", t, q, joints=robot.actuated_joints, robot=robot),
                 write_log(Path(tmp) / "run.npz", t, q, joints=robot.actuated_joints, robot=robot)]
        print(f"{'what':52s} {'read [s]':>9s} {'replay [s]':>10s} {'total [s]':>9s} {'/ 2 s':>6s} {'crossings':>9s}")
        for b in backends:
            rows, med, p99 = bench(b, files)
            for name, tr, tp, tot, nc in rows:
                print(f"{name:52s} {tr:9.3f} {tp:10.3f} {tot:9.3f} {tot / TARGET_S:6.2f} {nc:9d}")
            print(f"{b}: StreamingEstimator.update median {med:.1f} us, p99 {p99:.1f} us")
    if "native" not in backends:
        print("native backend not installed (pip install ./native): python figures only")
    print()
    accuracy()


if __name__ == "__main__":
    main()
