"""Median time per call of the dynamic models (against their targets), with a breakdown.

    python benchmarks/bench_dynamics.py [--repeat 7] [--number 300]

"tau (6)" is ``inverse_dynamics`` from a closed state (q, v, a), including the kinematics
it needs (``analyze``: K, N, A, B, J_inv, delta); "simplified + G" is ``analyze`` +
``simplified_model`` (21) + ``projector_G`` (section 3.3). The breakdown times the
pieces separately so the share of kinematics (geometry.py / kinematics.py) and of the
dynamics proper (dynamics.py) is visible.
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np
import pinocchio as pin

from parallel_ctc import analyze, inverse_geometry, load_robot
from parallel_ctc import dynamics as dy
from parallel_ctc.geometry import closure_jacobian

TARGETS_US = {"fivebar": 40.0, "gough_stewart": 400.0}


def median_us(fn, number, repeat):
    fn()
    return float(np.median(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6)


def bench(name, number, repeat):
    r = load_robot(name)
    d = r.create_data()
    x = r.platform_coordinates(r.q_ref) + 0.01
    q = inverse_geometry(r, d, x)
    v, a = dy.state_from_platform(r, d, q, np.full(r.n, 0.1), np.full(r.n, 0.5))
    xdd = a[r.idx_x]
    kin = analyze(r, d, q)

    def tau6():
        return dy.inverse_dynamics(r, d, q, v, a)

    def simplified_G():
        k = analyze(r, d, q)
        sm = dy.simplified_model(r, d, q, v, xdd, kin=k)
        return sm, dy.projector_G(r, k)

    target = TARGETS_US[name]
    rows = [("tau (6) incl. kinematics", tau6), ("simplified (21) + G incl. kinematics", simplified_G)]
    print(f"{name}:")
    for label, fn in rows:
        t = median_us(fn, number, repeat)
        flag = "ok" if t <= target else "ABOVE TARGET"
        print(f"  {label:40s} {t:8.1f} us   target <= {target:5.0f} us   {flag}")
    pieces = [
        ("analyze (kinematics.py)", lambda: analyze(r, d, q)),
        ("  closure_jacobian (geometry.py)", lambda: closure_jacobian(r, d, q)),
        ("wrenches, kin given", lambda: dy.wrenches(r, d, q, v, a, kin=kin)),
        ("  tree_forces (rnea + friction)", lambda: dy.tree_forces(r, d, q, v, a)),
        ("inverse_dynamics, kin given", lambda: dy.inverse_dynamics(r, d, q, v, a, kin=kin)),
        ("simplified_model, kin given", lambda: dy.simplified_model(r, d, q, v, xdd, kin=kin)),
        ("  closure_drift", lambda: dy.closure_drift(r, d, q, v)),
        ("  pin.crba", lambda: pin.crba(r.model, d.pin_data, q)),
        ("projector_G, kin given", lambda: dy.projector_G(r, kin)),
    ]
    print("  breakdown:")
    for label, fn in pieces:
        print(f"    {label:38s} {median_us(fn, number, repeat):8.1f} us")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--number", type=int, default=300)
    args = p.parse_args(argv)
    print(f"median of {args.repeat} x {args.number} calls; pinocchio {pin.__version__}, numpy {np.__version__}")
    for name in TARGETS_US:
        bench(name, args.number, args.repeat)


if __name__ == "__main__":
    main()
