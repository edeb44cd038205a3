"""idle: lock against idle: keep, side by side on the same robots and states (prints, asserts nothing).

    python benchmarks/bench_idle.py [--robots rod_fivebar,weld_inertia_fivebar,rod_leg,rod_hexa]
                                    [--rounds 7] [--number 40] [--simulate]

Each robot is loaded twice from one description (tests/data/cad/rod_fivebar.yaml, the fixtures
of tests/data/idle/), with ``idle: lock`` (one joint locked per idle motion, the default) and
``idle: keep`` (nothing locked; the rank-revealing split of K_d and the idle dynamics of
hotpath/python/idle.py), both on the pure-Python backend (the native one refuses keep). The calls
are interleaved (a block of ``number`` calls of lock, then of keep, ``rounds`` times) so that
the load of a shared machine weighs on both alike. Printed: the median per call (us) of each and
the ratio keep / lock (1.2 = keep 20 % slower). Hot paths, at a closed configuration near the
reference:

- analyze: ``analyze`` (the full KinematicsReport);
- state: ``state_from_platform`` (v and a from the platform rates);
- tau (6): ``inverse_dynamics`` from (q, v, a), kinematics included;
- general (17): ``general_model`` at (q, v);
- simplified (21): ``simplified_model`` at (q, v);
- with ``--simulate`` (five-bars only): a 0.6 s planned crossing under (27), ``simulate``.

Figures of one run on the 2-core project machine are in docs/robot-format.md (idle section).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import parallel_ctc as pc
from parallel_ctc.dynamics import general_model, inverse_dynamics, simplified_model, state_from_platform

ROOT = Path(__file__).resolve().parents[1]
FILES = {"rod_fivebar": ROOT / "tests" / "data" / "cad" / "rod_fivebar.yaml",
         "weld_inertia_fivebar": ROOT / "tests" / "data" / "idle" / "weld_inertia_fivebar.yaml",
         "rod_leg": ROOT / "tests" / "data" / "idle" / "rod_leg.yaml",
         "rod_hexa": ROOT / "tests" / "data" / "idle" / "rod_hexa.yaml"}


def load_both(name: str, tmp: Path):
    """(lock, keep) robots of one description (keep: the same YAML plus ``idle: keep``)."""
    src = FILES[name]
    text = src.read_text()
    urdf = src.with_suffix(".urdf")
    text = "\n".join(line for line in text.splitlines() if not line.startswith("urdf:"))
    keep_yaml = tmp / f"{name}_keep.yaml"
    keep_yaml.write_text(text + f"\nurdf: {urdf}\nidle: keep\n")
    lock_yaml = tmp / f"{name}_lock.yaml"
    lock_yaml.write_text(text + f"\nurdf: {urdf}\nidle: lock\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return pc.load_robot(lock_yaml, backend="python"), pc.load_robot(keep_yaml, backend="python")


def calls(robot):
    """The benchmarked callables at a closed state near the reference."""
    data = robot.create_data()
    q = robot.q_ref
    rng = np.random.default_rng(0)
    scale = np.where(robot.platform_is_rotation, 1.0, robot.characteristic_length)
    xd, xdd = rng.uniform(-1, 1, robot.n) * scale, rng.uniform(-1, 1, robot.n) * 10 * scale
    v, a = state_from_platform(robot, data, q, xd, xdd)
    return {
        "analyze": lambda: pc.analyze(robot, data, q),
        "state": lambda: state_from_platform(robot, data, q, xd, xdd),
        "tau (6)": lambda: inverse_dynamics(robot, data, q, v, a),
        "general (17)": lambda: general_model(robot, data, q, v=v),
        "simplified (21)": lambda: simplified_model(robot, data, q, v, xdd),
    }


def timed(fn, number: int) -> float:
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number * 1e6


def simulate_once(robot) -> float:
    """Seconds of one planned 0.6 s crossing of the five-bar's Type-2 line under (27)."""
    waypoints = [(0.0, [0.0, 0.15], "rest"), (0.4, [0.0, 0.085], "cross"), (0.6, [0.0, 0.02], "rest")]
    plan = pc.plan_crossing(robot, waypoints, criterion="wrench")
    js = plan.sample(np.arange(0.0, 0.6 + 1e-9, 1e-3))
    ctrl = pc.make_controller("overconstraint_free", robot, pc.Reference.from_joint_trajectory(js),
                              pc.ControllerConfig.critically_damped(robot.n, omega=40.0))
    t0 = time.perf_counter()
    pc.simulate(robot, ctrl, js, config=pc.PlantConfig())
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default=",".join(FILES))
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--number", type=int, default=40)
    ap.add_argument("--simulate", action="store_true")
    args = ap.parse_args(argv)
    tmp = Path("/tmp") / "bench_idle"
    tmp.mkdir(exist_ok=True)
    print(f"{'robot':22s} {'path':16s} {'lock (us)':>10s} {'keep (us)':>10s} {'keep/lock':>9s}")
    for name in args.robots.split(","):
        lock, keep = load_both(name, tmp)
        cl, ck = calls(lock), calls(keep)
        for path in cl:
            tl, tk = [], []
            for _ in range(args.rounds):
                tl.append(timed(cl[path], args.number))
                tk.append(timed(ck[path], args.number))
            ml, mk = statistics.median(tl), statistics.median(tk)
            print(f"{name:22s} {path:16s} {ml:10.1f} {mk:10.1f} {mk / ml:9.2f}")
        if args.simulate and lock.n == 2:
            sl, sk = simulate_once(lock), simulate_once(keep)
            print(f"{name:22s} {'simulate 0.6 s':16s} {sl * 1e6:10.0f} {sk * 1e6:10.0f} {sk / sl:9.2f}")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
