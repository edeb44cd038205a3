"""Platform estimator under quantised and noisy encoders on a long multi-crossing run.

Prints, for encoder resolutions of 12, 14, 16 and 20 bits (2 pi / 2^bits rad) and Gaussian
noise of 0, 2e-5 and 5e-5 rad: the control periods where the estimated assembly mode differs
from the plant's outside the singular band (|delta| >= alpha eps), the worst platform
estimate error (m) outside the band and over the whole run, and a resolution-implied scale
(m): (2 pi / 2^bits + 3 noise) times the largest ||J_inv^-1||_2 met outside the band.

The run: the DexTAR five-bar going P0 -> Pf -> P0 through its Type-2 point (0, 0.0844926032) m,
12 cycles in 10 s (24 crossings at about 1.2 m/s), controller ``overconstraint_free``, demo
plant (``parallel_ctc.experiments.DEMO_PLANT``). ``--before`` adds the estimator as it was
before the tracked-pose estimator (constant-velocity predictor from the last two estimates, in the controller's
band), for comparison; ``--band-scale`` sets the estimator's band of the other runs (default 3).

    python scripts/estimator_study.py [--before] [--controller NAME] [--seed 1] [--cycles 12] [--band-scale 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace

import numpy as np
import pinocchio as pin

import parallel_ctc as pc
from parallel_ctc.control import PlatformEstimator, Reference, make_controller
from parallel_ctc.experiments import DEMO_PLANT, demo_config
from parallel_ctc.kinematics import analyze
from parallel_ctc.planning import plan_crossing, reference_instance
from parallel_ctc.simulation import simulate


def multi_crossing_plan(robot, cycles=12, duration=10.0):
    """P0 -> Pf -> P0 ``cycles`` times in ``duration`` s, two crossings per cycle (rest at P0 and Pf)."""
    spec = reference_instance()["trajectory"]
    P0, Ps, Pf = (np.asarray(spec[k], dtype=float) for k in ("P0", "Ps", "Pf"))
    T = duration / cycles
    wps = [(0.0, P0, "rest")]
    for c in range(cycles):
        t0 = c * T
        wps += [(t0 + 0.25 * T, P0, "rest"), (t0 + 0.375 * T, Ps, "cross"), (t0 + 0.5 * T, Pf, "rest"),
                (t0 + 0.625 * T, Ps, "cross"), (t0 + 0.75 * T, P0, "rest")]
    wps.append((duration, P0, "rest"))
    return plan_crossing(robot, wps, criterion="acceleration")


class FiniteDifferenceEstimator(PlatformEstimator):
    """The earlier estimator (before the tracked pose), for comparison only: Newton from q_k (+) (q_k (-) q_{k-1})."""

    def reset(self, q0, v0=None):
        super().reset(q0, v0)
        self.q_prev = self.q.copy()

    def estimate(self, q_a, qd_a, xd_des, t=None):
        model = self.robot.model
        self.q_track = pin.integrate(model, self.q, pin.difference(model, self.q_prev, self.q))
        self.t_last = None  # no time: the guess is q_track itself
        q_prev = self.q
        q, v, kin = super().estimate(q_a, qd_a, xd_des, None)
        self.q_prev = q_prev
        return q, v, kin


def resolution_scale(robot, res, band, resolution):
    """(2 pi / 2^bits + 3 noise) x max ||J_inv^-1||_2 over the true states outside the band (m)."""
    d = robot.create_data()
    outside = np.flatnonzero(np.abs(res.delta) >= band)
    worst = 0.0
    for k in outside[:: max(1, len(outside) // 400)]:
        kin = analyze(robot, d, res.q[k])
        worst = max(worst, float(np.linalg.norm(np.linalg.inv(kin.J_inv), 2)))
    return resolution * worst


def run(robot, js, bits, noise, controller, seed, before, band_scale=3.0):
    plant = replace(DEMO_PLANT, encoder_resolution=2 * np.pi / 2**bits, encoder_noise=noise, seed=seed)
    ctrl = make_controller(controller, robot, Reference.from_joint_trajectory(js), demo_config(robot), q0=js.q[0])
    if before:
        ctrl.estimator = FiniteDifferenceEstimator(robot, js.q[0], eps=ctrl.eps, alpha=ctrl.alpha,
                                                   attenuate=ctrl.uses_simplified, band_scale=1.0)
    else:
        ctrl.estimator.band_scale = band_scale
    res = simulate(robot, ctrl, js, config=plant)
    s = res.summary()
    scale = resolution_scale(robot, res, s["estimator_band"], 2 * np.pi / 2**bits + 3 * noise)
    return res, s, scale


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", action="store_true", help="also run the earlier estimator (before the tracked pose)")
    ap.add_argument("--controller", default="overconstraint_free")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cycles", type=int, default=12)
    ap.add_argument("--band-scale", type=float, default=3.0,
                    help="PlatformEstimator band_scale of the 'after' runs (1 = the controller's band)")
    ap.add_argument("--bits", type=int, nargs="+", default=[12, 14, 16, 20])
    ap.add_argument("--noise", type=float, nargs="+", default=[0.0, 2e-5, 5e-5])
    a = ap.parse_args(argv)
    robot = pc.load_robot("fivebar")
    duration = 10.0 * a.cycles / 12
    plan = multi_crossing_plan(robot, a.cycles, duration)
    js = plan.sample(np.arange(0.0, duration + 1e-9, DEMO_PLANT.control_period))
    n_periods = len(js.time)
    print(f"five-bar, {len(plan.crossing_times)} crossings in {duration:.3g} s ({n_periods} control periods), "
          f"controller {a.controller}, seed {a.seed}, band_scale {a.band_scale:g}")
    print(f"{'estimator':10s} {'bits':>4s} {'noise':>7s} {'mismatch':>8s} {'share':>7s} {'err_out_mm':>10s} "
          f"{'err_max_mm':>10s} {'scale_mm':>8s} {'crossed':>7s} {'plant_crossed':>13s} failure")
    for before in ([True, False] if a.before else [False]):
        for bits in a.bits:
            for noise in a.noise:
                t0 = time.time()
                res, s, scale = run(robot, js, bits, noise, a.controller, a.seed, before, a.band_scale)
                mm = s["estimator_mode_mismatch_steps"]
                print(f"{'before' if before else 'after':10s} {bits:4d} {noise:7.0e} {mm:8d} {mm / len(res.time):7.1%} "
                      f"{1e3 * s['max_estimate_error_outside_band']:10.3f} {1e3 * s['max_estimate_error']:10.3f} "
                      f"{1e3 * scale:8.3f} {str(s['crossed']):>7s} {str(s['plant_crossed']):>13s} "
                      f"{(s['failure'] or '')[:60]}  ({time.time() - t0:.0f} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
