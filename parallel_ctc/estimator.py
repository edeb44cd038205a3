"""The platform estimator of the controllers: the closed tree state (q, v) from the actuated
encoders, through the Type-2 singularity (the design and its assumptions: docs/control.md, "State
estimation"; the derivation of its bounds: docs/derivations.md). Used by :mod:`parallel_ctc.control`,
which re-exports :class:`PlatformEstimator`.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ClosureError, InvalidInputError, SingularityError
from .hotpath import codes as _codes
from .hotpath.python.small import svd_values
from .kinematics import report_from_workspace
from .validation import bounded_repr, check_vector

__all__ = ["PlatformEstimator"]


class PlatformEstimator:
    """Closed tree state (q, v) from the actuated measurements (see the module docstring).

    State kept between calls: ``q_track`` (nq,), the tracked pose (the FGM solution with its
    unobservable part along t_s replaced by the prediction, not necessarily closed), ``v_track``
    (nv,), the velocity used to predict the next pose, and the time of the last call. The
    computation is the hot-path estimator kernel of the robot's backend
    (:mod:`parallel_ctc.hotpath`); the attributes read and write its state.
    """

    _STATE = ("q", "q_track", "v_track", "bias", "t_last", "residual", "observed", "assembly_mode",
              "eps", "alpha", "attenuate", "accept_residual", "tol", "bias_time", "band_scale")

    def __init__(self, robot, q0, *, eps=None, alpha=None, attenuate=True, accept_residual=1e-3, tol=1e-9,
                 bias_time=5e-3, band_scale=3.0, _kernel=None):
        # the estimator's own band: it dead-reckons along t_s where s_n / s_1 < band_scale eps and
        # blends FGM and prediction up to band_scale alpha eps (dimensionless, >= 1; see estimate)
        try:
            band = float(band_scale)
        except (TypeError, ValueError):
            band = math.nan
        if not (math.isfinite(band) and band >= 1.0):
            raise InvalidInputError(f"band_scale = {bounded_repr(band_scale)}: expected a finite factor >= 1 "
                                    "(1 = the controller's switching band), e.g. 3")
        bias_time = float(bias_time)  # s, time constant of the velocity-bias filter (step 3)
        if not (math.isfinite(bias_time) and bias_time > 0):
            raise InvalidInputError(f"bias_time = {bias_time!r}: expected a finite time > 0 s, e.g. 5e-3")
        object.__setattr__(self, "robot", robot)
        object.__setattr__(self, "data", robot.create_data())
        eps = robot.eps if eps is None else eps
        alpha = robot.alpha if alpha is None else alpha
        k = _kernel if _kernel is not None else robot.kernels.estimator(
            float(eps), float(alpha), bool(attenuate), float(accept_residual), float(tol), bias_time, band)
        object.__setattr__(self, "_k", k)
        self.reset(q0)

    # the state lives in the kernel: attributes read and write it
    def __getattr__(self, name):
        if name in PlatformEstimator._STATE:
            return getattr(object.__getattribute__(self, "_k"), name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __setattr__(self, name, value):
        if name in PlatformEstimator._STATE:
            setattr(self._k, name, value)
        else:
            object.__setattr__(self, name, value)

    def reset(self, q0, v0=None):
        """Start from the closed configuration q0 (nq,) with velocity v0 (nv,, default at rest)."""
        nq, nv = self.robot.model.nq, self.robot.model.nv
        q = np.array(q0, dtype=float)
        v = np.zeros(nv) if v0 is None else np.array(v0, dtype=float)
        if q.shape != (nq,) or v.shape != (nv,):
            raise InvalidInputError(f"estimator reset: q0 needs {nq} values and v0 {nv}, "
                                    f"got shapes {q.shape} and {v.shape}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise InvalidInputError("estimator reset: q0 and v0 must be finite")
        self._k.reset(q, v)

    def _raise(self, status, q_a):
        if status == _codes.EST_INCONSISTENT:
            raise ClosureError(
                f"the measured actuated positions {np.round(np.asarray(q_a, dtype=float), 6).tolist()} are "
                f"{self.residual:.2e} m from any closed configuration near the prediction (accepted: "
                f"{self.accept_residual:.1e} m); the encoders are inconsistent with the rigid closure model (closure "
                "deflection larger than the FGM can absorb)")
        raise SingularityError("Type-1 singularity: the platform velocity cannot be estimated")

    def report(self):
        """The KinematicsReport of the last estimate (at ``q``), built from the kernel's workspace."""
        k = self._k
        cond_A, cond_B, cond_J = k.conds
        if math.isnan(cond_A) or math.isnan(cond_B):
            # the native estimator leaves them out where a bound proves the flags they decide (its
            # analysis skips the SVDs of A and B there): computed here from the same A and B
            cond_A, cond_B = (_cond(M) for M in (k.ws.A, k.ws.B))
        return report_from_workspace(self.robot, k.ws, k.q, (k.flags, k.delta, k.rank_loss, k.beta, cond_A, cond_B,
                                                           cond_J))

    def estimate(self, q_a, qd_a, xd_des, t=None):
        """(q, v, kin) at time t (s) from the measured q_a, qd_a (n,) and the planned xd_des (n,).

        1. Prediction: ``q_pred = q_track (+) (t - t_last) v_track`` (no motion on the first call
           after :meth:`reset` or without ``t``), with the measured q_a substituted.
        2. FGM by Newton from q_pred. Near the fold of a Type-2 singularity Newton keeps the
           side of its starting point, so the branch is the side of the prediction. Beyond the
           fold (no exact solution) the closest configuration, within ``accept_residual``.
        3. Velocity: the observable part from qd_a and the unobservable one (along t_s) from
           the plan, through the attenuated pseudo-inverse of J_inv (section 3.3). The
           prediction's velocity replaces the plan's xd_des by xd_des + b, b (n,) the deviation of
           the estimated velocity from the plan, low-passed with time constant ``bias_time``
           (5 ms) in the observed directions and held along t_s: the platform keeps, through
           the band, the lead or lag on the plan it had when it entered it.
        4. Tracked pose: ``x_track = x + S_x V diag(1 - g) V^T S_x^-1 (x_pred - x)``: the FGM gives
           the directions the encoders observe; along t_s, where a one-count change of q_a
           moves the FGM solution by a distance that grows as the fold is approached, the
           prediction is kept. The next prediction starts from it, so the crossing is
           dead-reckoned with the velocity of step 3, not with differences of noisy estimates.

        Bands. The velocity returned for the controller (step 3, ``v``) is attenuated in the
        controller's band (g_i = transition(s_i / s_1, eps, alpha), as G). Steps 3-4 (the
        prediction's velocity, the bias and the tracked pose) use the estimator's wider band,
        g_i = transition(s_i / s_1, band_scale eps, alpha) (default band_scale = 3: dead
        reckoning below s_n / s_1 = 0.09 on the DexTAR, blending up to 0.36). Reason: with
        compliant closures the measured q_a are not on the rigid closure model; on the five-bar
        at k = 1e5-3e5 N/m the rigid FGM of the measured q_a never comes closer to the fold than
        |delta| = 0.08-0.10 while the plant crosses it, so in the controller's band the FGM
        pulls the estimate back to the starting branch (docs/control.md, elastic closures).
        """
        if t is not None:
            try:
                t = float(t)
            except (TypeError, ValueError):
                raise InvalidInputError(f"estimator: the time t must be a finite number (s), got {bounded_repr(t)}") from None
            if not math.isfinite(t):
                raise InvalidInputError(f"estimator: the time t must be finite, got {t}")
        n = self.robot.n
        q_a = check_vector("q_a", q_a, n, fix="the measured actuated positions (rad or m)")
        qd_a = check_vector("qd_a", qd_a, n, fix="the measured actuated velocities (rad/s or m/s)")
        xd_des = check_vector("xd_des", xd_des, n, fix="the planned platform velocity (m/s, rad/s)")
        status, _, _ = self._k.estimate(q_a, qd_a, xd_des, t)
        if status:
            self._raise(status, q_a)
        k = self._k
        return k.q, np.array(k.v), self.report()


def _cond(M) -> float:
    """s_max / s_min of a square matrix (inf when singular), as the Python kernels' analysis computes it."""
    s = svd_values(np.asarray(M, dtype=float))
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf
