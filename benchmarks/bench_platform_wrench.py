"""Cost of platform_wrench="keep" against "drop" per controller step (prints figures, asserts nothing).

    python benchmarks/bench_platform_wrench.py [--robots fivebar,3rrr,gough_stewart,delta]
                                               [--rounds 9] [--number 200]

"keep" adds to the simplified models (24)/(27) the term J^{T+}_g w_p of eq. (13): the platform
rows of the simplified model (two products) and the attenuated pseudo-inverse (the SVD of G,
reused by (27), computed by (24)). It costs only where sigma > 0, so every step here is taken
inside the switching band: the controller is given eps = 1, alpha = 1.001 and stepped at a pose
near the reference (platform moved by 5 % of L, 0.05 rad; |delta| < 1: sigma = 1, the general
model (17) is not evaluated and the step is estimate + simplified model + G [+ the kept term],
with the SVD computed by G in both modes, since eps = 1 attenuates); on the 6-UPS also at its own
Type-2 crossing (yaw = 90 deg - 0.1 deg at z = 0.7 m) with its own eps and alpha. Each step
includes the FGM estimate (warm, at a fixed time: no prediction). Calls of the two modes are
interleaved, ``number`` steps of one then of the other, ``rounds`` times; printed per case: the
median per step (us) of drop and keep and their ratio, for the Python and the native kernels.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np


def _controller(pc, robot, law, mode, q, eps, alpha):
    from parallel_ctc.control import ControllerConfig, Reference, make_controller

    n = robot.n
    T = np.array([0.0, 1.0])
    rep = lambda x: np.tile(np.asarray(x, dtype=float), (2, 1))  # noqa: E731
    qa = q[robot.idx_qa]
    x = robot.platform_coordinates(q)
    ref = Reference(time=T, q_a=rep(qa), qd_a=rep(np.zeros(n)), qdd_a=rep(np.full(n, 0.1)), x=rep(x),
                    xd=rep(np.zeros(n)), xdd=rep(np.full(n, 0.2)))
    cfg = ControllerConfig.critically_damped(n, 40.0, eps=eps, alpha=alpha, platform_wrench=mode)
    ctl = make_controller(law, robot, ref, cfg, q0=q)
    ctl.step(0.0, qa, np.zeros(n))
    return ctl, qa


def _time(fn, number):
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number * 1e6


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="fivebar,3rrr,gough_stewart,delta")
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--number", type=int, default=200)
    args = ap.parse_args(argv)
    import parallel_ctc as pc

    print(f"{'robot':<14} {'state':<10} {'law':<20} {'backend':<7} {'drop us':>8} {'keep us':>8} {'keep/drop':>9}  sigma")
    for name in args.robots.split(","):
        for backend in ("python", "native"):
            try:
                robot = pc.load_robot(name, backend=backend)
            except Exception as exc:  # noqa: BLE001 - a missing native build: say so and go on
                print(f"{name:<14} {backend}: not available ({str(exc).splitlines()[0][:80]})")
                continue
            x0 = robot.platform_coordinates(robot.q_ref)
            q_band = pc.inverse_geometry(robot, robot.create_data(), x0 + np.where(
                robot.platform_is_rotation, 0.05, 0.05 * robot.characteristic_length))
            states = [("band", q_band, 1.0, 1.001)]
            if name == "gough_stewart":
                q = pc.inverse_geometry(robot, robot.create_data(), [0, 0, 0.7, 0, 0, math.pi / 2 - math.radians(0.1)])
                states.append(("crossing", q, robot.eps, robot.alpha))
            for label, q, eps, alpha in states:
                for law in ("multi_model", "overconstraint_free"):
                    runs = {m: _controller(pc, robot, law, m, q, eps, alpha) for m in ("drop", "keep")}
                    times = {m: [] for m in runs}
                    for _ in range(args.rounds):
                        for m, (ctl, qa) in runs.items():
                            zero = np.zeros(robot.n)
                            times[m].append(_time(lambda: ctl.step(0.0, qa, zero), args.number))
                    md, mk = (float(np.median(times[m])) for m in ("drop", "keep"))
                    sig = runs["keep"][0].last["sigma"]
                    print(f"{name:<14} {label:<10} {law:<20} {backend:<7} {md:8.1f} {mk:8.1f} {mk / md:9.2f}  {sig:.3f}")


if __name__ == "__main__":
    main()
