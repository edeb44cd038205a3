"""The platform estimator for a loop that has encoders and no plan: one :meth:`StreamingEstimator.update`
per encoder sample, an :class:`Estimate` back (platform pose, delta, sigma, assembly mode, residual,
whether the encoders alone determined it).

It is the controllers' estimator (:class:`~parallel_ctc.estimator.PlatformEstimator`, the same
hot-path kernel, Python or native) with the one input a controller has and a recorded run lacks,
the planned platform velocity ``xd_des``, replaced by the estimator's own prediction velocity:

- Far from a Type-2 singularity the pose is the forward geometric model (FGM) of the measured
  actuated positions q_a (Newton from the prediction, closure residual below ``tol``), exactly
  what the encoders determine; the platform velocity is ``J_inv^-1 qd_a``.
- Near one (the estimator's band, smallest over largest singular value of the scaled J_inv below
  ``alpha band_scale eps``) the two assembly modes meet and the encoders no longer determine the
  platform along t_s (eq. 7): one quantum of q_a moves the FGM solution by up to
  sqrt(quantum / curvature of the fold). There the pose along t_s is dead-reckoned: the
  prediction moves it with the velocity it had (constant-velocity extrapolation, the observed
  directions still from qd_a through the attenuated pseudo-inverse of section 3.3), and the FGM
  keeps the side of its starting point, so the assembly mode is the side the prediction reaches.
  ``Estimate.observed`` is the weight the encoders have on the least observed direction (1 far,
  0 deep in the band) and ``Estimate.confident`` is False wherever it is below 1 or the
  measured q_a had no exact FGM solution (``residual`` > 0, just beyond the fold).

The velocity qd_a is the caller's (a drive's velocity reading) or, when not given, the backward
difference ``(q_a - q_a_prev) / (t - t_prev)`` (zero at the first sample: the run starts at rest).
The first sample's assembly mode and working mode are those of the FGM solution reached from
``guess`` (default the robot's reference configuration), or of ``assembly_mode`` when given, or
the closed configuration ``q0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .dynamics import transition
from .errors import ClosureError, InvalidInputError, SingularityError
from .estimator import PlatformEstimator
from .geometry import check_closed, forward_geometry
from .validation import bounded_repr, check_in_range, check_vector

__all__ = ["Estimate", "StreamingEstimator"]


def _vector(name, value, n, fix):
    """A float copy of the vector ``value`` (n,), finite (check_vector; a float64 array of the right shape
    is checked without it, the loop's common case)."""
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (n,):
        arr = value.copy()
        if all(map(math.isfinite, arr.tolist())):
            return arr
    return check_vector(name, value, n, fix=fix)


@dataclass(frozen=True)
class Estimate:
    """One sample's estimate (:meth:`StreamingEstimator.update`).

    ``t`` s; ``q`` (nq,) the closed tree configuration (the FGM solution; beyond the fold the
    closest configuration, ``residual`` m from closed); ``platform`` (n,) its platform
    coordinates, m or rad per ``robot.platform_is_rotation``; ``delta`` the proximity (eq. 7,
    dimensionless, signed); ``sigma`` the switching value of the multi-model laws (24)/(27) at it
    (``1 - transition(|delta|, eps, alpha)``); ``assembly_mode`` +1/-1 (sign of det J_inv, 0 at
    the singularity); ``residual`` m, the closure residual of q (0 when the FGM closed exactly);
    ``observed`` in [0, 1], the encoders' weight on the least observed platform direction;
    ``confident``: ``observed == 1`` and ``residual == 0`` (the pose is the encoders' alone).
    """

    t: float
    q: np.ndarray
    platform: np.ndarray
    delta: float
    sigma: float
    assembly_mode: int
    residual: float
    observed: float
    confident: bool


class StreamingEstimator:
    """Platform estimate from the actuated encoders alone, one sample at a time (module docstring).

    ``robot``: a loaded robot. Start (first :meth:`update`): ``q0`` (nq,) a closed configuration,
    else the FGM of the first q_a from ``guess`` (nq,, default ``robot.q_ref``) of the aspect
    ``assembly_mode`` (+1/-1, default the one Newton reaches). ``eps``, ``alpha``: the switching
    thresholds (default the robot's); ``band_scale``, ``bias_time`` (s), ``accept_residual`` (m),
    ``tol`` (m): as :class:`~parallel_ctc.estimator.PlatformEstimator`.

    ``update(t, q_a, qd_a=None)`` raises InvalidInputError for a non-finite or wrongly sized
    sample and a time not after the previous one, ClosureError when the measured q_a are farther
    than ``accept_residual`` from every closed configuration near the prediction (encoders that
    do not fit the robot), SingularityError at a Type-1 singularity; the state is then unchanged
    except for a ClosureError or SingularityError, after which :meth:`reset` is needed.
    """

    def __init__(self, robot, *, q0=None, assembly_mode=None, guess=None, eps=None, alpha=None, band_scale=3.0,
                 bias_time=5e-3, accept_residual=1e-3, tol=1e-9):
        self.robot = robot
        self.eps = robot.eps if eps is None else check_in_range("eps", eps, 0.0, 1.0, lo_open=True,
                                                                fix="the switching threshold on |delta|, e.g. 0.03")
        self.alpha = robot.alpha if alpha is None else check_in_range("alpha", alpha, 1.0, 1e6, lo_open=True,
                                                                      fix="the band ratio alpha > 1, e.g. 4")
        self.accept_residual = check_in_range("accept_residual", accept_residual, 0.0, 1.0, lo_open=True,
                                              fix="the closure residual accepted beyond the fold, m, e.g. 1e-3")
        self._data = robot.create_data()
        self._start = self._check_start(q0, assembly_mode, guess)
        # attenuate=True: the velocity of the simplified laws' band (it is not reported; the tracking is the same)
        self._est = PlatformEstimator(robot, robot.q_ref, eps=self.eps, alpha=self.alpha, attenuate=True,
                                      accept_residual=self.accept_residual, tol=tol, bias_time=bias_time,
                                      band_scale=band_scale)
        self._k = self._est._k
        self._ix = np.asarray(robot.idx_x)
        self.reset()

    def _check_start(self, q0, assembly_mode, guess):
        robot = self.robot
        if q0 is not None:
            q0 = check_vector("q0", q0, robot.model.nq, fix="a closed tree configuration (nq values)")
            check_closed(robot, self._data, q0, what="q0")
        if assembly_mode is not None and assembly_mode not in (1, -1):
            raise InvalidInputError(f"assembly_mode = {bounded_repr(assembly_mode)}: expected +1 or -1 (the sign of "
                                    "det J_inv), or None for the mode the FGM reaches from the guess")
        if guess is not None:
            guess = check_vector("guess", guess, robot.model.nq, fix="a tree configuration to start the FGM from")
        return q0, assembly_mode, guess

    def reset(self) -> None:
        """Forget every sample: the next :meth:`update` starts again as the first one."""
        self._t = None
        self._q_a = None
        self.last: Estimate | None = None

    def _first(self, q_a):
        """Reset the kernel at the closed configuration of the first sample."""
        q0, mode, guess = self._start
        if q0 is None:
            q0 = forward_geometry(self.robot, self._data, q_a, self.robot.q_ref if guess is None else guess,
                                  assembly_mode=mode)
        self._est.reset(q0)

    def _check_sample(self, t, q_a, qd_a):
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise InvalidInputError(f"update: the time t must be a number (s), got {bounded_repr(t)}") from None
        if not math.isfinite(t):
            raise InvalidInputError(f"update: the time t must be finite (s), got {t}")
        if self._t is not None and not t > self._t:
            raise InvalidInputError(f"update: time t = {t:.9g} s is not after the previous sample's {self._t:.9g} s; "
                                    "samples must come in strictly increasing time")
        n = self.robot.n
        q_a = _vector("q_a", q_a, n, "the measured actuated positions (rad or m), one per actuated joint")
        if qd_a is not None:
            qd_a = _vector("qd_a", qd_a, n, "the measured actuated velocities (rad/s or m/s), or None")
        elif self._t is None:
            qd_a = np.zeros(n)
        else:
            qd_a = (q_a - self._q_a) / (t - self._t)
        return t, q_a, qd_a

    def update(self, t, q_a, qd_a=None) -> Estimate:
        """The estimate at time ``t`` (s) from the measured ``q_a`` (n,) rad or m and, optionally, ``qd_a``
        (n,) rad/s or m/s (default: the backward difference of q_a). See the class docstring for errors."""
        t, q_a, qd_a = self._check_sample(t, q_a, qd_a)
        if self._t is None:
            self._first(q_a)
        k = self._k
        # the plan's velocity replaced by the last prediction's, less the bias the kernel adds to it:
        # the prediction then keeps its velocity along t_s (see the module docstring)
        xd_hold = np.asarray(k.v_track, dtype=float)[self._ix] - np.asarray(k.bias, dtype=float)
        status = k.estimate(q_a, qd_a, xd_hold, t).status
        if status:
            self._raise(status, t, q_a)
        self._t, self._q_a = t, q_a
        self.last = self._sample(t)
        return self.last

    def _raise(self, status, t, q_a):
        try:
            self._est._raise(status, q_a)
        except (ClosureError, SingularityError) as exc:
            raise type(exc)(f"at t = {t:.6g} s: {exc}") from None

    def _sample(self, t) -> Estimate:
        k = self._k
        q = np.array(k.q, dtype=float)
        delta = float(k.delta)
        residual = float(k.residual)
        observed = float(k.observed)
        return Estimate(t=t, q=q, platform=self.robot.platform_coordinates(q), delta=delta,
                        sigma=1.0 - transition(abs(delta), self.eps, self.alpha), assembly_mode=int(k.assembly_mode),
                        residual=residual, observed=observed, confident=bool(observed >= 1.0 and residual == 0.0))
