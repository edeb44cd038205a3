"""Computed-torque controllers for crossing Type-2 singularities (eqs. 18-27 and 12).

All controllers share one step API: ``tau = controller.step(t, q_a, qd_a)`` with the
measured actuated positions (rad or m) and velocities, returning the motor torques
(n,) in N m or N. Four laws, generic for any robot:

- :class:`CTC` (20): ``tau = M u + c`` with the general model (17) everywhere;
- :class:`MultiModel` (24): ``tau_f = (1 - sigma) (M u + c) + sigma (M_q u + c_q)``;
- :class:`OverconstraintFree` (27): ``tau_f = (1 - sigma) (M u + c) + sigma G (M_q u + c_q)``;
- :class:`OverconstraintEta` (27) + ``(I - G) eta``: the paper's overconstrained experiment (12).

Platform wrench (``ControllerConfig.platform_wrench``). The paper's simplified models (21)
``tau' = w_b`` and (25) ``tau* = G w_b`` delete the term ``J_inv^-T w_p`` of (6), assuming the
planner made w_p = 0 near the crossing (section 3.1.2). With gravity on the platform the
criterion (9) only makes ``t_s^T w_p = 0`` and w_p is the platform's weight (the 6-UPS: about
200 N at its crossing). ``"auto"`` (default): ``"keep"`` where gravity loads the platform
(:func:`platform_weight`, w_p at rest at the start pose, is not zero: the 6-UPS, the Delta, a
planar robot in a vertical plane), ``"drop"`` otherwise (a horizontal planar robot, the DexTAR
and the 3-RRR: the paper's law, the same torques bit for bit); the choice is
``controller.platform_wrench``. ``"drop"``: the paper's models. ``"keep"``: the exact
minimum-norm solution (13) with the attenuated pseudo-inverse of section 3.3,
(24) ``tau' = w_b + J^{T+}_g w_p`` and (27) ``tau* = G w_b + J^{T+}_g w_p`` (+ ``(I - G) eta``),
``J^{T+}_g = S_a U diag(g_i / s_i^2) U^T J_h S_x^-1`` from the same SVD and weights g_i as G
(bounded through the singularity, J_inv^-T far from it), w_p (n,) in N or N m evaluated like
w_b with the planned platform acceleration and the control signal u. CTC ignores it.

PD law and sign convention. The paper writes (19) as
``u = qdd_d + K_v (qd - qd_d) + K_p (q - q_d)`` with ``e = q - q_d`` and claims
``e'' + K_v e' + K_p e = 0``; substituting ``qdd = u`` actually gives
``e'' - K_v e' - K_p e = 0``, which is unstable for positive gains. This package uses

    u = qdd_d - K_v (qd - qd_d) - K_p (q - q_d),   e'' + K_v e' + K_p e = 0

with positive diagonal K_p, K_v (the paper's law with negative gains): the error decays
with natural frequency sqrt(K_p) and damping ratio K_v / (2 sqrt(K_p)).

Switching. ``sigma = 1 - transition(|delta|, eps, alpha)`` (C-infinity, see
:func:`parallel_ctc.dynamics.transition`): 0 for |delta| >= alpha eps, 1 for |delta| < eps.
Where sigma = 1 the general model is not evaluated at all. A step that evaluates it (sigma < 1)
with |delta| < eps (CTC, or a custom sigma) returns the general model's finite torque, unbounded
as delta -> 0, and is flagged: ``controller.last["degenerate_model"]``
(:meth:`Controller.is_degenerate`), counted by a run's summary as ``degenerate_model_steps``.

Platform estimation (:class:`PlatformEstimator`). The platform pose comes from the
FGM (closure residual below ``tol`` = 1e-9 m, three orders below what a 16-bit encoder
resolves at the DexTAR's tip) solved by Newton from a prediction ``q_track (+) dt v_track``:
the tracked pose moved by the estimated velocity over the control period (not a difference
of past estimates, which quantisation and noise corrupt near the singularity). Near a
Type-2 singularity the two FGM branches meet and the encoders cannot tell them apart (one
quantum moves the solution by up to sqrt(quantum / curvature of the fold)); Newton keeps
the side of its guess, so the branch is the side of the prediction, and along t_s the
tracked pose keeps the prediction (weight 1 - g_i of the attenuation of section 3.3): the
crossing is dead-reckoned with the planned velocity plus the platform's measured lead or
lag on the plan. Where the measured q_a admit no exact solution near the prediction (just
beyond the fold, from encoder noise or elastic closures) the closest configuration
(Levenberg-Marquardt) is taken if its residual is below ``accept_residual`` (default
1e-3 m, about 1 % of the DexTAR's links; logged as ``estimate_residual``), else a
:class:`~parallel_ctc.errors.ClosureError` says the encoders are inconsistent with the
closure model. The platform velocity is ``xd = J^+_g qd_a + (I - J^+_g J_inv) xd_d``: the
observable part from the encoders through the pseudo-inverse of J_inv whose smallest
singular values are attenuated by the same transition as G, the unobservable part
(along t_s near the singularity) from the plan. Far from singularity this is exactly
``J_inv^-1 qd_a``. See docs/control.md (state estimation) for the failure this replaces
and the assumption it makes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .dynamics import _check_regular, _kernel_state, transition, wrenches
from .errors import InvalidInputError, SingularityError
from .estimator import PlatformEstimator
from .hotpath import codes as _codes
from .kinematics import _COORD_HINT, COORDINATE_WEAKNESS_TOL, coordinate_weakness, has_angle_chain
from .validation import bounded_repr, check_in_range, check_int, check_number, check_vector

__all__ = ["ControllerConfig", "PLATFORM_WRENCH", "platform_weight", "auto_platform_wrench", "PlatformEstimator",
           "Controller", "CTC", "MultiModel", "OverconstraintFree", "OverconstraintEta", "make_controller", "CONTROLLERS",
           "Reference"]


#: values of ControllerConfig.platform_wrench: decided per robot, the paper's deletion of w_p, or eq. (13)'s term kept
PLATFORM_WRENCH = ("auto", "drop", "keep")

#: relative size below which the platform's weight counts as zero (of the whole tree's weight, N, and
#: of that weight times the characteristic length, N m, for the rotation coordinates): round-off only
WEIGHT_TOL = 1e-9


@dataclass(frozen=True)
class ControllerConfig:
    """Gains and switching parameters of a controller.

    kp (n,) in 1/s^2, kv (n,) in 1/s (positive; see the module docstring for the sign
    convention); eps, alpha: thresholds of sigma on |delta| (default: the robot's);
    eta (n,) N m: overconstraint of :class:`OverconstraintEta`; torque_limit (n,):
    motor limits used to flag saturation (the controller does not clip; the plant does);
    sigma: the switching function ``sigma(delta, eps, alpha) -> [0, 1]`` of (24)/(27)
    (default :func:`parallel_ctc.dynamics.sigma_function`, 1 for |delta| < eps, 0 for
    |delta| >= alpha eps, C-infinity and monotonic between). A custom one must return 1
    wherever the general model must not be evaluated; values are checked to lie in [0, 1].
    platform_wrench: ``"auto"`` (default: ``"keep"`` where gravity loads the platform,
    :func:`platform_weight` not zero, else ``"drop"``; decided by the controller, see
    ``Controller.platform_wrench``), ``"drop"`` (the paper's (21)/(25): the simplified torque is
    ``w_b = M_q u + c_q``, resp. ``G w_b``) or ``"keep"`` (eq. 13 with section 3.3's attenuated
    pseudo-inverse: (24) ``tau' = w_b + J^{T+}_g w_p``, (27) ``tau* = G w_b + J^{T+}_g w_p``,
    w_p (n,) the platform wrench, N or N m, at the planned platform acceleration and u); see the
    module docstring. Ignored by :class:`CTC`.
    """

    kp: tuple
    kv: tuple
    eps: float | None = None
    alpha: float | None = None
    eta: tuple | None = None
    torque_limit: tuple | None = None
    sigma: Callable[[float, float, float], float] | None = None
    platform_wrench: str = "auto"

    def __post_init__(self):
        # every field checked where it enters (InvalidInputError naming it); stored as tuples of floats
        def _vec(name, value, n=None, positive=False):
            arr = check_vector(name, value, n)
            if arr.size == 0:
                raise InvalidInputError(f"{name} is empty: give one value per actuated joint")
            if positive and not np.all(arr > 0):
                raise InvalidInputError(f"{name} = {arr.tolist()[:8]}: every entry must be positive (> 0)"
                                        + (" (gains of the PD law (19))" if name in ("kp", "kv") else " (motor limits)"))
            return tuple(float(v) for v in arr)

        kp = _vec("kp", self.kp, positive=True)
        object.__setattr__(self, "kp", kp)
        object.__setattr__(self, "kv", _vec("kv", self.kv, len(kp), positive=True))
        if self.eps is not None:
            object.__setattr__(self, "eps", check_in_range("eps", self.eps, 0.0, 1.0, lo_open=True,
                                                           fix="eps bounds |delta|, which lies in [0, 1]"))
        if self.alpha is not None:
            object.__setattr__(self, "alpha", check_in_range("alpha", self.alpha, 1.0, 1e6, lo_open=True,
                                                             fix="sigma goes from 1 to 0 between eps and alpha*eps"))
        if self.eta is not None:
            object.__setattr__(self, "eta", _vec("eta", self.eta, len(kp)))
        if self.torque_limit is not None:
            object.__setattr__(self, "torque_limit", _vec("torque_limit", self.torque_limit, len(kp), positive=True))
        if self.sigma is not None and not callable(self.sigma):
            raise InvalidInputError(f"sigma must be a function sigma(delta, eps, alpha) -> [0, 1], got a "
                                    f"{type(self.sigma).__name__}")
        if not (isinstance(self.platform_wrench, str) and self.platform_wrench in PLATFORM_WRENCH):
            raise InvalidInputError(f"platform_wrench = {bounded_repr(self.platform_wrench)}: expected one of "
                                    f"{', '.join(repr(v) for v in PLATFORM_WRENCH)} ('auto': keep where gravity loads "
                                    "the platform, else drop; 'drop': the paper's simplified models (21)/(25); "
                                    "'keep': + J^{T+}_g w_p, eq. 13)")

    @staticmethod
    def critically_damped(n: int, omega: float = 40.0, **kw) -> "ControllerConfig":
        """kp = omega^2, kv = 2 omega on every joint (error dynamics with a double pole at -omega).

        ``n`` >= 1 joints, ``omega`` > 0 rad/s (at most 1e4: beyond, the PD gains exceed any
        control rate the simulator supports).
        """
        n = check_int("n", n, 1, 64)
        omega = check_in_range("omega", omega, 0.0, 1e4, lo_open=True, fix="the PD bandwidth in rad/s, e.g. 40")
        return ControllerConfig(kp=(omega**2,) * n, kv=(2 * omega,) * n, **kw)


@dataclass
class Reference:
    """Desired actuated and platform trajectory sampled on a time grid (from CrossingPlan.sample)."""

    time: np.ndarray
    q_a: np.ndarray
    qd_a: np.ndarray
    qdd_a: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray

    @staticmethod
    def from_joint_trajectory(js) -> "Reference":
        return Reference(js.time, js.q_a, js.qd_a, js.qdd_a, js.x, js.xd, js.xdd)

    def at(self, t: float):
        """(q_a, qd_a, qdd_a, xd, xdd) at t (s, finite: InvalidInputError otherwise): linear
        interpolation, held at the ends."""
        if not (type(t) is float and math.isfinite(t)):
            t = check_number("t", t, fix="the time in s")
        T = self.time
        if t <= T[0]:
            k, w = 0, 0.0
        elif t >= T[-1]:
            k, w = len(T) - 2, 1.0
        else:
            k = int(np.searchsorted(T, t, side="right") - 1)
            k = min(k, len(T) - 2)
            w = (t - T[k]) / (T[k + 1] - T[k])
            if w < 1e-9:
                return self.q_a[k], self.qd_a[k], self.qdd_a[k], self.xd[k], self.xdd[k]
        def lerp(a):
            return a[k] + w * (a[k + 1] - a[k])
        if t >= T[-1]:
            return self.q_a[-1], np.zeros_like(self.qd_a[-1]), np.zeros_like(self.qdd_a[-1]), np.zeros_like(self.xd[-1]), np.zeros_like(self.xdd[-1])
        return lerp(self.q_a), lerp(self.qd_a), lerp(self.qdd_a), lerp(self.xd), lerp(self.xdd)


def platform_weight(robot, q=None) -> np.ndarray:
    """The platform wrench at rest, w_p (n,) of (5) at the closed ``q`` (nq,; default the robot's
    reference) with zero velocity and acceleration: the weight of the platform (and of the legs'
    share it carries) in the platform coordinates, N for translations and N m for rotations. Zero
    (to round-off) when gravity is normal to the platform's motion (a horizontal planar robot)."""
    q = robot.q_ref if q is None else q
    nv = robot.model.nv
    return wrenches(robot, robot.create_data(), q, np.zeros(nv), np.zeros(nv), closure_tol=None).w_p


def auto_platform_wrench(robot, q=None) -> str:
    """``"keep"`` if :func:`platform_weight` at ``q`` is not zero, else ``"drop"``: what
    ``ControllerConfig(platform_wrench="auto")`` resolves to. Zero means every entry below
    :data:`WEIGHT_TOL` times the tree's total weight (N; times the characteristic length for a
    rotation coordinate, N m). The paper's deletion of w_p (21)/(25) assumes w_p ~ 0 near the
    crossing, which a plan can only approach when gravity does not load the platform; under
    gravity the criterion (9) makes only t_s^T w_p vanish (docs/control.md: the 6-UPS's yaw
    crossing saturates its legs about twice as long with drop)."""
    g = float(np.linalg.norm(robot.model.gravity.linear))
    weight = g * float(sum(inertia.mass for inertia in robot.model.inertias))
    if weight <= 0.0:
        return "drop"
    w_p = np.abs(platform_weight(robot, q))
    scale = np.where(robot.platform_is_rotation, robot.characteristic_length, 1.0) * weight
    return "keep" if np.any(w_p > WEIGHT_TOL * scale) else "drop"


def _flags_of(kin) -> int:
    """The hot-path analyze flags of a KinematicsReport (the statuses the controller reads)."""
    return ((_codes.TYPE2 if kin.type2 else 0) | (_codes.COORDINATES if kin.coordinates else 0)
            | (_codes.TYPE1 if kin.type1 else 0) | (_codes.TYPE1_EXACT if kin.J_inv is None else 0)
            | (_codes.LEG if kin.leg else 0))


def _check_reference(reference, n) -> None:
    """InvalidInputError unless the reference has at least two samples at finite, strictly increasing
    times (s) and n actuated entries per sample (the controller interpolates between samples)."""
    T = np.asarray(reference.time, dtype=float)
    if T.ndim != 1 or len(T) < 2:
        at = "" if T.size == 0 else f" at t = {', '.join(f'{v:g}' for v in T.ravel()[:3])} s"
        raise InvalidInputError(f"reference: {T.size} time sample(s){at}; a reference needs at least two (a trajectory "
                                "at least one control period long, sampled on the control grid: "
                                "plan.sample(np.arange(0.0, T + dt / 2, dt)), dt in s)")
    if not (np.all(np.isfinite(T)) and np.all(np.diff(T) > 0)):
        raise InvalidInputError("reference: the sample times must be finite and strictly increasing (s)")
    for name in ("q_a", "qd_a", "qdd_a"):
        shape = np.shape(getattr(reference, name))
        if shape != (len(T), n):
            raise InvalidInputError(f"reference: {name} has shape {shape}, expected ({len(T)}, {n}) (one row per "
                                    "time sample, one entry per actuator)")


#: the kernel law of each controller name (the base class runs the CTC law)
_LAW = {"base": _codes.LAWS["ctc"], **_codes.LAWS}


class Controller:
    """Base class: PD law (19) in the stable convention + a dynamic model (one per subclass)."""

    name = "base"
    uses_general = True
    uses_simplified = False
    uses_G = False
    uses_eta = False

    def __init__(self, robot, reference: Reference, config: ControllerConfig, q0=None):
        n = robot.n
        _check_reference(reference, n)
        self.robot = robot
        self.reference = reference
        self.config = config
        self.kp = np.asarray(config.kp, dtype=float)
        self.kv = np.asarray(config.kv, dtype=float)
        if self.kp.shape != (n,) or self.kv.shape != (n,):
            raise InvalidInputError(f"kp and kv need {n} values each, got {self.kp.tolist()} and {self.kv.tolist()}")
        if np.any(self.kp <= 0) or np.any(self.kv <= 0):
            raise InvalidInputError(
                f"kp and kv must be positive (error dynamics e'' + kv e' + kp e = 0), got kp={self.kp.tolist()}, kv={self.kv.tolist()}"
            )
        self.eps = robot.eps if config.eps is None else float(config.eps)
        self.alpha = robot.alpha if config.alpha is None else float(config.alpha)
        if self.eps <= 0 or self.alpha <= 1:
            raise InvalidInputError(f"need eps > 0 and alpha > 1, got eps={self.eps}, alpha={self.alpha}")
        self.eta = np.zeros(n) if config.eta is None else np.asarray(config.eta, dtype=float)
        if self.eta.shape != (n,):
            raise InvalidInputError(f"eta needs {n} values, got {self.eta.tolist()}")
        self.data = robot.create_data()
        q0 = robot.q_ref if q0 is None else q0
        #: the platform wrench of the simplified models, "drop" or "keep" (``config.platform_wrench``, with
        #: "auto" decided here: :func:`auto_platform_wrench` at q0)
        self.platform_wrench = (config.platform_wrench if config.platform_wrench != "auto"
                                else auto_platform_wrench(robot, q0) if self.uses_simplified else "drop")
        # the hot-path controller kernel (estimator + law); a custom sigma function runs on the Python kernels
        kern = self.data.kernels if config.sigma is None else robot.python_kernels
        self._kern = kern
        self._k = self._make_kernel(kern, reference)
        self._ref = reference
        self.estimator = PlatformEstimator(robot, q0, eps=self.eps, alpha=self.alpha, attenuate=self.uses_simplified,
                                           _kernel=self._k.estimator)
        self._law_k = None  # the Python law kernel of a user-supplied estimator (made on first use)
        self.last = {}

    def _make_kernel(self, kern, reference):
        ref = tuple(np.asarray(a, dtype=float) for a in (reference.time, reference.q_a, reference.qd_a, reference.qdd_a,
                                                         reference.xd, reference.xdd))
        est = dict(accept_residual=1e-3, tol=1e-9, bias_time=5e-3, band_scale=3.0)
        keep = self.uses_simplified and self.platform_wrench == "keep"
        if keep:
            return kern.controller(_LAW[self.name], self.kp, self.kv, self.eps, self.alpha, self.eta, ref, est,
                                   self.config.sigma, keep_platform=True)
        return kern.controller(_LAW[self.name], self.kp, self.kv, self.eps, self.alpha, self.eta, ref, est,
                               self.config.sigma)

    def reset(self, q0):
        self.estimator.reset(q0)

    def sigma(self, delta: float) -> float:
        """Switching value at the proximity delta (0 for CTC, which never switches); NaN is an
        InvalidInputError."""
        if delta != delta:
            raise InvalidInputError(f"{self.name}: sigma(delta) with delta = nan; expected the proximity |delta| in [0, 1]")
        if not self.uses_simplified:
            return 0.0
        fn = self.config.sigma
        if fn is None:
            return 1.0 - transition(abs(delta), self.eps, self.alpha)
        val = float(fn(delta, self.eps, self.alpha))
        if not (0.0 <= val <= 1.0):
            raise InvalidInputError(f"{self.name}: the sigma function returned {val} at delta={delta:.3e}; it must lie in [0, 1]")
        return val

    def _stop_at_singularity(self, t: float, kin) -> None:
        """SingularityError at a Type-1 or a coordinate singularity of the estimated configuration.

        Neither is a Type-2 singularity: no model switching helps there. At Type 1 (beta below
        TYPE1_TOL, a leg stretched or folded) the general model would command unbounded
        torques; at a coordinate singularity the platform coordinates, not the mechanism, are
        singular (choose other coordinates). Near one (|delta| inside the switching band of a
        robot with an Euler-angle chain, and the weakest locked motion mostly a self-motion of
        the angles: kinematics.coordinate_weakness) the controller stops too rather than
        switching models for a singularity the mechanism does not have.
        """
        if kin.coordinates:
            raise SingularityError(f"{self.name}: stopped at t={t:.4f} s at a {kin.hint}")
        if (abs(kin.delta) < self.alpha * self.eps and has_angle_chain(self.robot)
                and coordinate_weakness(self.robot, self.data, kin) < COORDINATE_WEAKNESS_TOL):
            self._raise(_codes.STOP_NEAR_COORDINATES, t, kin.delta, None)
        if kin.type1 and not kin.type2:
            self._raise(_codes.STOP_TYPE1, t, kin.delta, kin)

    def _raise(self, status, t, delta, kin, q_a=None):
        """The package's error for a controller kernel's status (kin: the report, built if None)."""
        if status in (_codes.EST_INCONSISTENT, _codes.EST_TYPE1):
            self.estimator._raise(status, q_a)
        if kin is None and status in (_codes.STOP_COORDINATES, _codes.STOP_TYPE1, _codes.MODEL_SINGULAR):
            kin = self.estimator.report()
        if status == _codes.STOP_COORDINATES:
            raise SingularityError(f"{self.name}: stopped at t={t:.4f} s at a {_COORD_HINT}")
        if status == _codes.STOP_NEAR_COORDINATES:
            raise SingularityError(
                f"{self.name}: stopped at t={t:.4f} s near a coordinate singularity (|delta| = {abs(delta):.2e} "
                f"< alpha eps = {self.alpha * self.eps:.2e} because the platform's Euler angles approach gimbal lock, "
                "not a Type-2 singularity): choose other platform coordinates for this motion"
            )
        if status == _codes.STOP_TYPE1:
            lost = "" if kin.t_1 is None else f", lost actuated direction t_1 = {np.round(kin.t_1, 4).tolist()}"
            raise SingularityError(
                f"{self.name}: stopped at t={t:.4f} s at a Type-1 (serial) singularity (beta = {kin.beta:.1e}{lost}): "
                "a leg is stretched or folded at the workspace boundary; plan the motion inside the workspace"
            )
        if status == _codes.MODEL_SINGULAR:
            _check_regular(kin, "the general model (17)")
            raise SingularityError("admissible velocities (Type-2 singularity): the matrix is singular "
                                   "(or the solve gave non-finite values)")
        if status == _codes.NONFINITE_TORQUE:
            raise SingularityError(f"{self.name}: non-finite torque at t={t:.4f} s (delta={delta:.3e})")
        if status == _codes.BAD_SIGMA:
            raise InvalidInputError(f"{self.name}: the sigma function returned {self._kernel_for_law().bad_sigma} at "
                                    f"delta={delta:.3e}; it must lie in [0, 1]")
        raise SingularityError(f"{self.name}: the controller kernel stopped with status {status}")  # pragma: no cover

    @property
    def kernel(self):
        """The hot-path controller kernel (estimate + law in one ``step(t, q_a, qd_a) -> status``; its
        torques in ``kernel.tau``); what :meth:`step` calls when :attr:`on_kernel_path`."""
        return self._k

    @property
    def kernels(self):
        """The robot kernels (:mod:`parallel_ctc.hotpath`) that made :attr:`kernel`."""
        return self._kern

    @property
    def on_kernel_path(self) -> bool:
        """True when :meth:`step` is one kernel call (the controller's own estimator and reference):
        a loop may then call ``kernel.step`` itself and :meth:`raise_for_status` on a nonzero status."""
        est = self.estimator
        return type(est) is PlatformEstimator and est._k is self._k.estimator and self.reference is self._ref

    def raise_for_status(self, status: int, t: float, q_a=None, qd_a=None) -> None:
        """Raise the package's error for a nonzero status of ``kernel.step`` at time ``t`` (s), as
        :meth:`step` would (``q_a``, ``qd_a`` (n,): the measurement of that step, for the messages);
        :data:`parallel_ctc.hotpath.codes.NONFINITE_MEASUREMENT` is a non-finite measurement."""
        if status == _codes.NONFINITE_MEASUREMENT:
            shown = [np.asarray(a).tolist() if a is not None else None for a in (q_a, qd_a)]
            raise InvalidInputError(f"non-finite measurement: q_a={shown[0]}, qd_a={shown[1]}")
        if status:
            self._raise(status, t, self._k.delta, None, q_a)

    def is_degenerate(self, sigma: float, delta: float) -> bool:
        """Whether a step with switching value ``sigma`` at the estimated proximity ``delta`` used the
        general model (6)/(17) (sigma < 1) inside the band |delta| < eps where the paper's multi-model
        laws switch it off: there (17)'s M and c are unbounded as delta -> 0 (they contain J_inv^-1; CTC
        at rest 1e-9 m from the DexTAR's Type-2 point commands about 2.6e15 N m) and the torque is the
        law's expected degeneracy, not a usable command. Never true for the multi-model laws with the
        default sigma (1 below eps); CTC is degenerate at every |delta| < eps. :meth:`step` records it
        as ``last["degenerate_model"]``; a run's summary counts it (``degenerate_model_steps``)."""
        return bool(sigma < 1.0 and abs(delta) < self.eps)

    @property
    def degenerate_model(self) -> bool:
        """The last step's ``last["degenerate_model"]`` (see :meth:`is_degenerate`); False before any step."""
        return bool(self.last.get("degenerate_model", False))

    def _kernel_for_law(self):
        return self._law_k if self._law_k is not None else self._k

    def step(self, t: float, q_a, qd_a) -> np.ndarray:
        """Motor torques (n,) at time t from the measured q_a, qd_a (n,).

        Raises SingularityError at a Type-1 or a coordinate singularity (see
        :meth:`_stop_at_singularity`), never commanding the unbounded torques of (17) there (near a
        Type-2 singularity they are finite and flagged: ``last["degenerate_model"]``, see
        :meth:`is_degenerate`), and InvalidInputError naming the argument for a non-finite ``t``
        (s), ``q_a`` or ``qd_a``.
        """
        robot = self.robot
        n = robot.n
        if not (type(q_a) is np.ndarray and q_a.dtype == np.float64 and q_a.shape == (n,)):
            q_a = np.asarray(q_a, dtype=float)
        if not (type(qd_a) is np.ndarray and qd_a.dtype == np.float64 and qd_a.shape == (n,)):
            qd_a = np.asarray(qd_a, dtype=float)
        if q_a.shape != (n,) or qd_a.shape != (n,):
            raise InvalidInputError(f"measurements need {n} positions and {n} velocities")
        if not all(map(math.isfinite, q_a.tolist() + qd_a.tolist())):
            raise InvalidInputError(f"non-finite measurement: q_a={q_a.tolist()}, qd_a={qd_a.tolist()}")
        if not (type(t) is float and math.isfinite(t)):
            t = check_number("t", t, fix="the time of the step in s")
        k = self._k
        est = self.estimator
        if type(est) is PlatformEstimator and est._k is k.estimator and self.reference is self._ref:
            # the hot path: estimate and law in one kernel call
            status = k.step(t, q_a, qd_a)
            if status:
                self._raise(status, t, k.delta, None, q_a)
            state = k.estimator
            q, v = state.q, state.v
            law = k
        else:
            # a user-supplied estimator (or reference): its estimate, then the law on the Python kernels
            q_d, qd_d, qdd_d, xd_d, xdd_d = self.reference.at(t)
            q, v, kin = est.estimate(q_a, qd_a, xd_d, t)
            self._stop_at_singularity(t, kin)
            law = self._law_k
            if law is None:
                law = self._law_k = self._make_kernel(robot.python_kernels, self.reference)
            pk, ws, _ = _kernel_state(robot, self.data, q, kin, None)
            status = law.law(ws, np.asarray(q, dtype=float), np.asarray(v, dtype=float), _flags_of(kin), kin.delta,
                             q_a, qd_a, np.asarray(q_d, dtype=float), np.asarray(qd_d, dtype=float),
                             np.asarray(qdd_d, dtype=float), np.asarray(xdd_d, dtype=float))
            if status:
                self._raise(status, t, kin.delta, kin)
            law.q_d, law.qd_d = q_d, qd_d
            state = est
        native = self._kern.backend != "python" and law is k
        self.last = {"sigma": law.sigma, "delta": law.delta, "q": q, "v": np.array(v) if native else v,
                     "u": law.u, "error": law.e, "q_a_desired": law.q_d, "qd_a_desired": law.qd_d,
                     "assembly_mode": state.assembly_mode, "estimate_residual": state.residual,
                     "degenerate_model": self.is_degenerate(law.sigma, law.delta)}
        return np.array(law.tau) if native else law.tau


class CTC(Controller):
    """Computed-torque control (20) with the general model (17) everywhere (degenerates at Type 2)."""

    name = "ctc"


class MultiModel(Controller):
    """Multi-model CTC (24): general model far, simplified model (21) near Type 2 (with
    ``platform_wrench="keep"``: ``w_b + J^{T+}_g w_p``, eq. 13)."""

    name = "multi_model"
    uses_simplified = True


class OverconstraintFree(Controller):
    """(27): the multi-model law with the simplified torque projected by G (zero overconstraint;
    with ``platform_wrench="keep"``: ``G w_b + J^{T+}_g w_p``, eq. 13)."""

    name = "overconstraint_free"
    uses_simplified = True
    uses_G = True


class OverconstraintEta(Controller):
    """(27) + (I - G) eta: a solution (12) with overconstraint eta (the paper's Fig. 7 experiment)."""

    name = "overconstraint_eta"
    uses_simplified = True
    uses_G = True
    uses_eta = True


CONTROLLERS = {c.name: c for c in (CTC, MultiModel, OverconstraintFree, OverconstraintEta)}


def make_controller(name, robot, reference, config, q0=None) -> Controller:
    """Controller by name: one of ``ctc``, ``multi_model``, ``overconstraint_free``, ``overconstraint_eta``."""
    try:
        cls = CONTROLLERS[name]
    except (KeyError, TypeError):
        raise InvalidInputError(f"unknown controller {bounded_repr(name)}; valid: {sorted(CONTROLLERS)}") from None
    if not isinstance(reference, Reference): # the package's error, not an AttributeError later
        raise InvalidInputError(f"reference must be a Reference (Reference.from_joint_trajectory(plan.sample(t))), "
                                f"got {type(reference).__name__}")
    if not isinstance(config, ControllerConfig):
        raise InvalidInputError(f"config must be a ControllerConfig (e.g. ControllerConfig.critically_damped(n)), "
                                f"got {type(config).__name__}")
    return cls(robot, reference, config, q0)
