"""The pure-Python hot paths against a previous commit, side by side in one process (prints, asserts nothing).

    python benchmarks/bench_python_core.py [--base 3c807c6] [--robots fivebar,3rrr,gough_stewart,delta]
                                           [--rounds 9] [--number 40] [--experiments 3]

The base commit is checked out once into a ``git worktree`` (``/tmp/pctc_base`` by default,
created if missing) and imported as a second package, ``pctc_base``, beside this checkout's
``parallel_ctc`` (forced onto the pure-Python backend). Both are driven through the same public
API, on the same robot files and states; the calls are interleaved (a block of ``number`` calls
of the base, then of this checkout, ``rounds`` times), so that the load of a shared machine
weighs on both alike. Printed: median per call of each (us) and the ratio base / new (above 1:
this checkout is faster). Hot paths:

- FGM: ``forward_geometry`` warm-started at a closed q for actuated coordinates 2e-3 away (a
  few Newton iterations);
- analyze: ``analyze`` at a regular closed configuration (the full KinematicsReport);
- tau (6): ``inverse_dynamics`` from (q, v, a), kinematics included;
- step (27): ``OverconstraintFree.step`` with its FGM estimate, along the paper's trajectory
  for the five-bar, along a slow motion about the reference for the others;
- plant period: ``Plant.step`` (10 substeps of 0.1 ms of constrained dynamics + projection);
- experiment: the five-bar's 0.8 s paper run of (27) (``simulate``, 801 control periods).

``--memory SECONDS`` (this checkout only): a closed loop of (27) step + plant period on the five-bar
for SECONDS of simulated time (the paper trajectory repeated), printing the traced Python memory
(tracemalloc) and the peak RSS every simulated second: flat figures mean no per-step allocation growth.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent


def load_base(commit: str, where: Path):
    """The package of ``commit`` imported as ``pctc_base`` from a git worktree at ``where``."""
    if not (where / "parallel_ctc" / "__init__.py").is_file():
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(where), commit],
                       check=True, stdout=subprocess.DEVNULL)
    head = subprocess.run(["git", "-C", str(where), "rev-parse", "--short", "HEAD"], check=True,
                          capture_output=True, text=True).stdout.strip()
    if not commit.startswith(head) and not head.startswith(commit[:7]):
        subprocess.run(["git", "-C", str(where), "checkout", "--detach", commit], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    pkg = where / "parallel_ctc"
    spec = importlib.util.spec_from_file_location("pctc_base", pkg / "__init__.py",
                                                  submodule_search_locations=[str(pkg)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules["pctc_base"] = mod
    spec.loader.exec_module(mod)
    return mod, head


def _sub(pkg, name):
    return importlib.import_module(f"{pkg.__name__}.{name}")


def load(pkg, name):
    """The robot, on the pure-Python backend where the package has backends."""
    try:
        return pkg.load_robot(name, backend="python")
    except TypeError:  # the base commit: no backend argument
        return pkg.load_robot(name)


def cases(pkg, robot, name):
    """name -> (setup() -> callable) built with ``pkg``'s public API only (same for both packages)."""
    dyn = _sub(pkg, "dynamics")
    ctl, sim, pl = _sub(pkg, "control"), _sub(pkg, "simulation"), _sub(pkg, "planning")
    data = robot.create_data()
    x0 = robot.platform_coordinates(robot.q_ref)
    # a regular closed configuration near the reference: platform moved by 1 % of L (0.01 rad)
    q = pkg.inverse_geometry(robot, data, x0 + np.where(robot.platform_is_rotation, 0.01,
                                                        0.01 * robot.characteristic_length))
    qa = robot.actuated(q) + 2e-3
    v, a = dyn.state_from_platform(robot, data, q, np.full(robot.n, 0.1), np.full(robot.n, 0.5))
    out = {
        "FGM warm": lambda: pkg.forward_geometry(robot, data, qa, q),
        "analyze": lambda: pkg.analyze(robot, data, q),
        "tau (6) incl. kinematics": lambda: dyn.inverse_dynamics(robot, data, q, v, a),
    }
    # controller (27) with its estimate, stepping along a reference
    if name == "fivebar":
        plan = pl.paper_trajectory(robot)
        js = plan.sample(np.arange(0.0, 0.8 + 1e-9, 1e-3))
    else:
        T = 0.4
        tt = np.arange(0.0, T + 1e-9, 1e-3)
        amp = 0.004 * np.where(robot.platform_is_rotation, 2.0, 1.0)
        s = 0.5 - 0.5 * np.cos(np.pi * tt / T)
        sd = 0.5 * np.pi / T * np.sin(np.pi * tt / T)
        sdd = 0.5 * (np.pi / T) ** 2 * np.cos(np.pi * tt / T)
        X = x0[None, :] + s[:, None] * amp[None, :]
        # the data= keyword style: the one both this checkout (deprecated there) and older bases accept
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            Q = pkg.continuation(robot, X, robot.q_ref, kind="igm", data=data)
        Vs, As = zip(*(dyn.state_from_platform(robot, data, Q[k], sd[k] * amp, sdd[k] * amp) for k in range(len(tt))))
        Vs, As = np.array(Vs), np.array(As)
        js = pl.JointTrajectory(time=tt, q=Q, v=Vs, a=As, q_a=Q[:, robot.idx_qa], qd_a=Vs[:, robot.idx_a],
                                qdd_a=As[:, robot.idx_a], x=X, xd=sd[:, None] * amp, xdd=sdd[:, None] * amp,
                                delta=np.zeros(len(tt)), criterion=np.zeros(len(tt)))
    ref = ctl.Reference.from_joint_trajectory(js)
    cfg = ctl.ControllerConfig.critically_damped(robot.n, 40.0)
    controller = ctl.make_controller("overconstraint_free", robot, ref, cfg, q0=js.q[0])
    state = {"k": 0}

    def step():
        k = state["k"] + 1
        if k >= len(js.time):
            controller.reset(js.q[0])
            k = 1
        state["k"] = k
        controller.step(js.time[k], js.q_a[k], js.qd_a[k])

    out["step (27) incl. estimate"] = step
    try:
        plant = sim.Plant(robot, sim.PlantConfig(), q0=robot.q_ref)
        tau = np.zeros(robot.n)
        pstate = {"k": 0}

        def period():
            pstate["k"] += 1
            if pstate["k"] % 50 == 0:
                plant.reset(robot.q_ref)
            plant.step(tau)

        out["plant period (10 substeps)"] = period
    except Exception as exc:  # a robot the rigid plant cannot simulate
        print(f"  ({name}: no plant: {type(exc).__name__}: {str(exc)[:80]})")
    return out, js


def experiment(pkg, robot, js):
    ctl, sim, ex = _sub(pkg, "control"), _sub(pkg, "simulation"), _sub(pkg, "experiments")
    ref = ctl.Reference.from_joint_trajectory(js)
    c = ctl.make_controller("overconstraint_free", robot, ref, ex.demo_config(robot), q0=js.q[0])

    def run():
        return sim.simulate(robot, c, js, config=ex.DEMO_PLANT)

    return run


def memory(seconds):
    """Traced memory and peak RSS along a long closed loop of (27) + plant periods (five-bar)."""
    import resource
    import tracemalloc

    import parallel_ctc as pc
    from parallel_ctc.control import Reference, make_controller
    from parallel_ctc.experiments import DEMO_PLANT, demo_config
    from parallel_ctc.planning import paper_trajectory
    from parallel_ctc.simulation import Plant

    robot = pc.load_robot("fivebar", backend="python")
    js = paper_trajectory(robot).sample(np.arange(0.0, 0.8 + 1e-9, 1e-3))
    ctrl = make_controller("overconstraint_free", robot, Reference.from_joint_trajectory(js), demo_config(robot),
                           q0=js.q[0])
    plant = Plant(robot, DEMO_PLANT, q0=js.q[0])
    per_s = int(round(1.0 / DEMO_PLANT.control_period))
    tracemalloc.start()
    print(f"memory: (27) + plant period, five-bar, {seconds:g} s simulated ({per_s} periods per s)")
    print(f"{'simulated [s]':>14s} {'traced [kB]':>12s} {'traced peak [kB]':>17s} {'max RSS [MB]':>13s}")
    k = 0
    for sec in range(1, int(seconds) + 1):
        for _ in range(per_s):
            kk = k % len(js.time)
            if kk == 0:
                plant.reset(js.q[0])
                ctrl.reset(js.q[0])
            q_a, qd_a = plant.measure()
            tau, _ = plant.saturate(ctrl.step(js.time[kk], q_a, qd_a))
            plant.step(tau)
            k += 1
        cur, peak = tracemalloc.get_traced_memory()
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        print(f"{sec:14d} {cur / 1024:12.1f} {peak / 1024:17.1f} {rss:13.1f}", flush=True)
    tracemalloc.stop()


def time_calls(fn, number):
    ts = np.empty(number)
    for i in range(number):
        t0 = time.perf_counter()
        fn()
        ts[i] = time.perf_counter() - t0
    return ts


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", default="3c807c6")
    ap.add_argument("--worktree", default="/tmp/pctc_base")
    ap.add_argument("--robots", default="fivebar,3rrr,gough_stewart,delta")
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--number", type=int, default=40)
    ap.add_argument("--experiments", type=int, default=3)
    ap.add_argument("--memory", type=float, default=0.0, help="only the memory run, of this many simulated seconds")
    args = ap.parse_args(argv)
    if args.memory > 0:
        return memory(args.memory)

    import parallel_ctc as new

    base, head = load_base(args.base, Path(args.worktree))
    print(f"base {head} ({args.worktree}) vs this checkout ({REPO.name}), pure-Python backend; "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print(f"medians over {args.rounds} interleaved rounds of {args.number} calls; ratio = base / new (> 1: faster now)")
    print(f"{'robot':14s} {'hot path':30s} {'base [us]':>11s} {'new [us]':>11s} {'ratio':>7s}")
    fivebar_js = None
    for name in args.robots.split(","):
        rb = load(base, name)
        rn = load(new, name)
        cb, js_b = cases(base, rb, name)
        cn, js_n = cases(new, rn, name)
        if name == "fivebar":
            fivebar_js = (rb, rn, js_b, js_n)
        for label in cn:
            if label not in cb:
                continue
            fb, fnew = cb[label], cn[label]
            fb(), fnew()  # warm-up (caches)
            tb, tn = [], []
            for _ in range(args.rounds):
                tb.append(time_calls(fb, args.number))
                tn.append(time_calls(fnew, args.number))
            mb, mn = np.median(np.concatenate(tb)) * 1e6, np.median(np.concatenate(tn)) * 1e6
            print(f"{name:14s} {label:30s} {mb:11.1f} {mn:11.1f} {mb / mn:7.2f}", flush=True)
    if fivebar_js is not None and args.experiments > 0:
        rb, rn, js_b, js_n = fivebar_js
        run_b, run_n = experiment(base, rb, js_b), experiment(new, rn, js_n)
        wb, wn = [], []
        for _ in range(args.experiments):
            t0 = time.perf_counter()
            run_b()
            wb.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            run_n()
            wn.append(time.perf_counter() - t0)
        mb, mn = np.median(wb) * 1e3, np.median(wn) * 1e3
        print(f"{'fivebar':14s} {'0.8 s paper experiment [ms]':30s} {mb:11.1f} {mn:11.1f} {mb / mn:7.2f}")
        print(f"{'':14s} {'  experiments per second':30s} {1e3 / mb:11.2f} {1e3 / mn:11.2f}")


if __name__ == "__main__":
    main()
