"""Closed-loop simulation: a rigid "true" robot under a sampled controller.

The plant integrates Pinocchio's constrained forward dynamics
(``pin.constraintDynamics``) of the virtual tree with the loop closures as rigid
constraints (Baumgarte stabilisation inside, plus a projection of q and v onto the
closure manifold after every control period), semi-implicit Euler with a fixed step
(default 0.1 ms), the motor torques held constant over the control period (default
1 ms, zero-order hold) and saturated at the motor limits.

Model/plant mismatch: the true robot is a copy of the controller's with its inertial
parameters scaled by ``inertia_scale`` and its joint friction by ``friction_scale``.
Pinocchio's constrained dynamics needs a positive-definite tree mass matrix, so joints
with zero inertia (the DexTAR's massless distal links) get a regularising armature
(``armature``, default 1e-9 kg m^2, i.e. 1e-7 of the proximal inertia).

Physical options that matter for the overconstraint:

- ``passive_friction`` (mu, -) and ``pin_radius`` (r, m): Coulomb friction in every
  passive joint and every cut joint, of magnitude ``mu r |F|`` with F the closure force
  transmitted by that leg (exact for massless distal links), opposing the joint rate;
- Coulomb friction everywhere is regularised as ``F v / sqrt(v^2 + v_s^2)`` with
  ``coulomb_velocity`` v_s (default 1e-3 rad/s); the motor-joint friction is integrated
  linearly implicitly (its velocity derivative times dt is added to the joint inertia
  for the step) so that this stiff law stays stable at the 0.1 ms step;
- ``closure_stiffness`` k (N/m) and ``closure_damping`` c (N s/m): elastic closures (the cut
  joints and the links' axial compliance lumped at the closures) with forces
  ``lambda = -(k Phi + c dPhi/dt)``, integrated linearly implicitly (stable at any k);
  the deflection Phi is then physical, reported as ``max_closure_residual``, and not
  projected away;
- encoder quantisation (``encoder_resolution``, rad) and Gaussian noise
  (``encoder_noise``, rad; velocities by finite differences of the measured positions
  when noise or quantisation is on).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from .control import Controller
from .dynamics import pinocchio_constraints
from .errors import InvalidInputError, ParallelCtcError, SingularityError
from .geometry import CLOSURE_TOL

__all__ = ["PlantConfig", "Plant", "SimulationResult", "simulate", "perturbed_model", "body_names"]


@dataclass(frozen=True)
class PlantConfig:
    """Settings of the simulated true robot (see the module docstring; SI units)."""

    dt: float = 1e-4
    control_period: float = 1e-3
    torque_limit: tuple | None = None  # (n,), default: the robot's actuator_limits
    inertia_scale: float = 1.05
    friction_scale: float = 0.90
    armature: float = 1e-9
    baumgarte: tuple = (400.0, 40.0)  # (Kp 1/s^2, Kd 1/s) of the closure error
    passive_friction: float = 0.0
    pin_radius: float = 0.005
    coulomb_velocity: float = 1e-3
    closure_stiffness: float | None = None  # N/m (N m/rad for frame rows); None: rigid closures
    closure_damping: float = 0.0  # N s/m
    encoder_resolution: float | None = None
    encoder_noise: float = 0.0
    seed: int = 0
    # (H9) per-body and per-motor perturbations, on top of inertia_scale / friction_scale (see perturbed_model)
    mass_scales: tuple | None = None  # (nbodies,) true/model mass ratio per body (joint 1..njoints-1 of the model)
    inertia_scales: tuple | None = None  # (nbodies,) true/model ratio of each body's rotational inertia about its COM
    motor_friction_scales: tuple | None = None  # (n,) true/model ratio of each motor's Coulomb and viscous friction

    def __post_init__(self):
        # every field checked where it enters (InvalidInputError naming it, the bad value and the range)
        from .validation import check_in_range, check_int, check_nonnegative, check_positive, check_vector

        def put(name, value):
            object.__setattr__(self, name, value)

        put("dt", check_in_range("dt", self.dt, 1e-7, 1e-2, fix="the integration step in s, e.g. 1e-4"))
        put("control_period", check_in_range("control_period", self.control_period, 1e-7, 1.0,
                                             fix="the control period in s, e.g. 1e-3"))
        ratio = self.control_period / self.dt
        if abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio) or round(ratio) < 1:
            raise InvalidInputError(f"control_period = {self.control_period:g} s must be a whole multiple of "
                                    f"dt = {self.dt:g} s (e.g. dt=1e-4, control_period=1e-3)")
        if self.torque_limit is not None:
            lim = check_vector("torque_limit", self.torque_limit)
            if lim.size == 0 or not np.all(lim > 0):
                raise InvalidInputError(f"torque_limit = {lim.tolist()[:8]}: one motor limit > 0 (N m or N) per "
                                        "actuated joint, or None for the robot's own actuator_limits")
            put("torque_limit", tuple(float(v) for v in lim))
        put("inertia_scale", check_in_range("inertia_scale", self.inertia_scale, 0.0, 100.0, lo_open=True,
                                            fix="a true/model ratio > 0, e.g. 1.05"))
        put("friction_scale", check_in_range("friction_scale", self.friction_scale, 0.0, 100.0,
                                             fix="a true/model ratio >= 0 (0: frictionless joints), e.g. 0.9"))
        put("armature", check_in_range("armature", self.armature, 0.0, 1.0, fix="a regularising inertia in kg m^2, e.g. 1e-9"))
        kb = check_vector("baumgarte", self.baumgarte, 2, fix="(Kp 1/s^2, Kd 1/s), e.g. (400, 40)")
        if np.any(kb < 0):
            raise InvalidInputError(f"baumgarte = {kb.tolist()}: Kp and Kd must be >= 0, e.g. (400, 40)")
        put("baumgarte", (float(kb[0]), float(kb[1])))
        put("passive_friction", check_in_range("passive_friction", self.passive_friction, 0.0, 10.0,
                                               fix="a Coulomb coefficient mu >= 0, e.g. 0.2"))
        put("pin_radius", check_in_range("pin_radius", self.pin_radius, 0.0, 1.0, lo_open=True, fix="a radius in m, e.g. 0.005"))
        put("coulomb_velocity", check_positive("coulomb_velocity", self.coulomb_velocity, fix="e.g. 1e-3 rad/s"))
        if self.closure_stiffness is not None:
            put("closure_stiffness", check_in_range("closure_stiffness", self.closure_stiffness, 0.0, 1e12, lo_open=True,
                                                    fix="a stiffness in N/m > 0, or None for rigid closures"))
        put("closure_damping", check_nonnegative("closure_damping", self.closure_damping, fix="a damping in N s/m >= 0"))
        if self.encoder_resolution is not None:
            put("encoder_resolution", check_in_range("encoder_resolution", self.encoder_resolution, 0.0, 1.0, lo_open=True,
                                                     fix="a quantum in rad (2 pi / 2^16 for 16 bits), or None"))
        put("encoder_noise", check_in_range("encoder_noise", self.encoder_noise, 0.0, 1.0,
                                            fix="a standard deviation in rad >= 0"))
        put("seed", check_int("seed", self.seed, 0, 2**63 - 1, fix="a non-negative integer"))
        for name, lo_open in (("mass_scales", True), ("inertia_scales", True), ("motor_friction_scales", False)):
            value = getattr(self, name)
            if value is None:
                continue
            arr = check_vector(name, value)
            if arr.size == 0:
                raise InvalidInputError(f"{name} is empty: give one ratio per {'motor' if name.startswith('motor') else 'body'}, or None")
            for v in arr:
                check_in_range(name, float(v), 0.0, 100.0, lo_open=lo_open,
                               fix="a true/model ratio" + (" > 0" if lo_open else " >= 0") + ", e.g. 1.05")
            put(name, tuple(float(v) for v in arr))

    def make_plant(self, robot, q0=None) -> "Plant":
        """The plant these settings describe (:func:`simulate` builds it when given no plant;
        ``parallel_ctc.mujoco_plant.MujocoConfig`` makes a MuJoCo plant)."""
        return Plant(robot, self, q0=q0)


def body_names(robot) -> list:
    """Names of the bodies that ``PlantConfig.mass_scales`` / ``inertia_scales`` address, in order:
    the body carried by each joint 1..njoints-1 of the robot's (reduced) Pinocchio model."""
    return [str(robot.model.names[j]) for j in range(1, robot.model.njoints)]


def perturbed_model(robot, inertia_scale=1.0, friction_scale=1.0, armature=1e-9, *, config=None):
    """Copy of the robot's model with scaled inertias and friction, and a regularising armature.

    Global scales: every body's mass m and rotational inertia I_c (kg, kg m^2) times
    ``inertia_scale``; every joint's Coulomb friction and viscous damping (N m or N; N m s/rad
    or N s/m) times ``friction_scale``. With ``config`` (a :class:`PlantConfig`) its global
    scales replace the arguments and its per-body options apply on top: body j's mass times
    ``mass_scales[j]`` (its centre of mass unchanged), its I_c times ``inertia_scales[j]``
    (bodies in :func:`body_names` order), motor k's friction and damping times
    ``motor_friction_scales[k]`` (k in ``robot.actuated_joints`` order). A length that does not
    match the robot raises InvalidInputError naming the option and the expected names.
    """
    nb = robot.model.njoints - 1
    ms = ins = mfs = None
    if config is not None:
        if not isinstance(config, PlantConfig):
            raise InvalidInputError(f"perturbed_model: config must be a PlantConfig, got {type(config).__name__}")
        inertia_scale, friction_scale, armature = config.inertia_scale, config.friction_scale, config.armature
        for name, size, what in (("mass_scales", nb, body_names(robot)), ("inertia_scales", nb, body_names(robot)),
                                 ("motor_friction_scales", robot.n, list(robot.actuated_joints))):
            value = getattr(config, name)
            if value is not None and len(value) != size:
                shown = ", ".join(what[:12]) + (" ..." if len(what) > 12 else "")
                raise InvalidInputError(f"{name} has {len(value)} values; robot '{robot.name}' needs {size} "
                                        f"(one per {'motor' if name.startswith('motor') else 'body'}: {shown})")
        ms, ins, mfs = config.mass_scales, config.inertia_scales, config.motor_friction_scales
    model = pin.Model(robot.model)
    for j in range(1, model.njoints):
        I = model.inertias[j]
        sm = inertia_scale * (1.0 if ms is None else ms[j - 1])
        si = inertia_scale * (1.0 if ins is None else ins[j - 1])
        model.inertias[j] = pin.Inertia(I.mass * sm, I.lever, I.inertia * si)
    friction = robot.model.friction * friction_scale
    damping = robot.model.damping * friction_scale
    if mfs is not None:
        idx = np.asarray(robot.idx_a, dtype=int)
        friction[idx] *= np.asarray(mfs)
        damping[idx] *= np.asarray(mfs)
    model.friction = friction
    model.damping = damping
    d = model.createData()
    M = pin.crba(model, d, robot.q_ref if robot.q_ref is not None else pin.neutral(model))
    arm = model.armature.copy()
    arm[np.diag(M) < 1e-12] = armature
    model.armature = arm
    return model


class Plant:
    """The true robot: rigid constrained dynamics, motor saturation, passive friction, encoders."""

    def __init__(self, robot, config: PlantConfig = PlantConfig(), q0=None):
        self.robot = robot
        self.config = config
        n = robot.n
        lim = config.torque_limit if config.torque_limit is not None else robot.actuator_limits
        self.torque_limit = None if lim is None else np.asarray(lim, dtype=float)
        if self.torque_limit is not None and self.torque_limit.shape != (n,):
            raise InvalidInputError(f"torque_limit needs {n} values, got {self.torque_limit.tolist()}")
        self.model = perturbed_model(robot, config=config)  # (H9) global and per-body scales of the config
        self.pdata = self.model.createData()
        self.cms, self.cds = pinocchio_constraints(robot, self.model)
        for cm in self.cms:
            bp = cm.m_baumgarte_parameters
            bp.Kp = np.full(np.size(bp.Kp), float(config.baumgarte[0])) if np.ndim(bp.Kp) else float(config.baumgarte[0])
            bp.Kd = np.full(np.size(bp.Kd), float(config.baumgarte[1])) if np.ndim(bp.Kd) else float(config.baumgarte[1])
            cm.setBaumgarteCorrectorParameters(bp)
        self.prox = pin.ProximalSettings(1e-12, 1e-10, 20)
        self._armature0 = self.model.armature.copy()
        self.kdata = robot.create_data()
        self.rng = np.random.default_rng(config.seed)
        self.nsub = int(round(config.control_period / config.dt))
        if abs(self.nsub * config.dt - config.control_period) > 1e-12 or self.nsub < 1:
            raise InvalidInputError("control_period must be a whole multiple of dt")
        # per closure: force rows in lambda_c and the passive joints of its leg
        self._lam_rows, o = [], 0
        for cm in self.cms:
            self._lam_rows.append(slice(o, o + cm.residualSize()))
            o += cm.residualSize()
        pas = set(int(i) for i in robot.idx_d)
        self._leg_passive = [np.array([j for j in c.leg_joints if j in pas], dtype=int) for c in robot.closures]
        # the kept rows of every closure in lambda_c (closure_forces)
        self._kept = np.array([sl.start + r for c, sl in zip(robot.closures, self._lam_rows) for r in c.rows], dtype=np.int64)
        # the periods run in the hot-path plant kernel (the robot's backend when it covers the options)
        kern = robot.kernels
        if ((config.closure_stiffness is not None and not kern.supports("plant_elastic"))
                or (config.passive_friction > 0 and not kern.supports("plant_passive_friction"))):
            kern = robot.python_kernels
        self._kern = kern
        self._k = kern.plant(self.model, self.cms, self.cds, dt=config.dt, nsub=self.nsub,
                             coulomb_velocity=config.coulomb_velocity, passive_friction=config.passive_friction,
                             pin_radius=config.pin_radius, closure_stiffness=config.closure_stiffness,
                             closure_damping=config.closure_damping, lam_rows=tuple(self._lam_rows),
                             leg_passive=tuple(self._leg_passive))
        self.pdata = getattr(self._k, "pdata", self.pdata)  # the Python kernel's (constraint dynamics initialised)
        lim = None if self.torque_limit is None else self.torque_limit.tolist()
        self._limits = None if lim is None else tuple(zip([-x for x in lim], lim))
        self.reset(robot.q_ref if q0 is None else q0)

    def reset(self, q0, v0=None, *, closure_tol=CLOSURE_TOL):
        """Start again at rest (or at velocity ``v0`` (nv,)) at the closed configuration ``q0`` (nq,).

        ``q0`` must be nq finite numbers (else InvalidInputError) and closed: its largest closure
        residual (m, rotation rows times L) at most ``closure_tol * L`` (geometry.CLOSURE_TOL = 1e-6
        by default), else ClosureError; close it with forward_geometry or inverse_geometry. An
        elastic plant may start deflected on purpose with ``closure_tol=None``.
        """
        from .geometry import check_closed
        from .validation import check_configuration

        robot = self.robot
        q0 = check_configuration(robot, q0, "plant initial configuration q0")
        check_closed(robot, self.kdata, q0, closure_tol, "plant initial configuration q0")
        if v0 is not None:
            v0 = check_configuration(robot, v0, "plant initial velocity v0", robot.model.nv)
        k = self._k
        k.reset(np.array(q0, dtype=float), None if v0 is None else np.array(v0, dtype=float))
        self.q, self.v, self.lam, self.t, self.max_residual = k.q, k.v, k.lam, k.t, k.max_residual
        self._q_meas_prev = self.q[self.robot.idx_qa].copy()

    def saturate(self, tau):
        """(tau clipped to +-torque_limit (n,), whether any entry exceeded its limit)."""
        if self.torque_limit is None:
            return np.asarray(tau, dtype=float).copy(), False
        vals = np.asarray(tau, dtype=float).tolist()
        out = [lo if x < lo else (hi if x > hi else x) for x, (lo, hi) in zip(vals, self._limits)]
        return np.array(out), any(abs(x) > hi for x, (_, hi) in zip(vals, self._limits))

    def step(self, tau_applied):
        """Advance one control period with the (already saturated) motor torques held constant.

        Rigid closures: ``nsub`` steps of ``pin.constraintDynamics`` (semi-implicit Euler, the
        motor friction linearly implicit, the passive-joint friction explicit), then q and v
        projected onto the closure manifold (minimum-norm Gauss-Newton). Elastic closures:
        the linearly implicit spring-damper step. The hot-path plant kernel does the work
        (hotpath/python/plant.py); SingularityError on a non-finite state.
        """
        k = self._k
        if self.q is not k.q or self.v is not k.v:  # the state was set from outside
            k.q, k.v = np.array(self.q, dtype=float), np.array(self.v, dtype=float)
        status = k.period(np.asarray(tau_applied, dtype=float))
        self.t, self.max_residual, self.lam = k.t, k.max_residual, k.lam
        if status:
            raise SingularityError(f"plant: non-finite state at t={self.t:.4f} s")
        self.q, self.v = k.q, k.v

    def measure(self):
        """Encoder readings (q_a, qd_a) with optional quantisation and noise."""
        robot, cfg = self.robot, self.config
        q_a = self.q[robot.idx_qa].copy()
        qd_a = self.v[robot.idx_a].copy()
        if cfg.encoder_resolution or cfg.encoder_noise:
            if cfg.encoder_noise:
                q_a = q_a + self.rng.normal(0.0, cfg.encoder_noise, q_a.shape)
            if cfg.encoder_resolution:
                q_a = np.round(q_a / cfg.encoder_resolution) * cfg.encoder_resolution
            qd_a = (q_a - self._q_meas_prev) / cfg.control_period
            self._q_meas_prev = q_a.copy()
        return q_a, qd_a

    def closure_forces(self):
        """Closure forces lambda (nc,) in the kept rows of each closure (N; N m for frame rows)."""
        return self.lam.take(self._kept)

    def internal_force(self, kin):
        """(internal, |lambda|): the overconstraint force and the norm of all closure forces (N).

        With massless legs lambda = N^T mu and A^T mu = w_p; the part of mu along the left
        singular vector u of A for its smallest singular value is the force the legs exert
        on each other without acting on the platform (the overconstraint, eq. 12). Its sign
        follows N's row orientation. Meaningful near a Type-2 singularity only.
        """
        lam = self.closure_forces()
        mu = kin.N @ lam
        U, s, _ = np.linalg.svd(kin.A)
        return float(U[:, -1] @ mu), float(np.linalg.norm(lam))


@dataclass
class SimulationResult:
    """Logged closed-loop run, one row per control period.

    time (N,) s; q (N, nq) true tree configuration; q_a, qd_a, q_a_desired, qd_a_desired,
    error (N, n) rad or m (per actuator type, ``actuated_is_prismatic``); platform, platform_desired (N, n);
    tau_commanded, tau_applied (N, n) N m or N; sigma, delta (N,) true proximity, delta_estimated (N,);
    assembly_mode, assembly_mode_estimated (N,) sign of delta; closure_force (N,) |lambda|,
    internal_force (N,) signed overconstraint force (N, see Plant.internal_force); closure_residual (N,); saturated (N,) bool;
    estimate_residual (N,) m, closure residual of the platform estimate (0 when the FGM closed exactly);
    platform_estimated (N, n), the controller's platform estimate. ``failure`` holds
    the reason a run stopped early (or None); ``meta`` the settings.
    """

    robot_name: str
    controller: str
    time: np.ndarray
    q: np.ndarray
    q_a: np.ndarray
    qd_a: np.ndarray
    q_a_desired: np.ndarray
    qd_a_desired: np.ndarray
    error: np.ndarray
    platform: np.ndarray
    platform_desired: np.ndarray
    tau_commanded: np.ndarray
    tau_applied: np.ndarray
    sigma: np.ndarray
    delta: np.ndarray
    delta_estimated: np.ndarray
    assembly_mode: np.ndarray
    assembly_mode_estimated: np.ndarray
    closure_force: np.ndarray
    internal_force: np.ndarray
    closure_residual: np.ndarray
    saturated: np.ndarray
    estimate_residual: np.ndarray = field(default_factory=lambda: np.zeros(0))
    platform_estimated: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    failure: str | None = None
    meta: dict = field(default_factory=dict)

    # ---------------------------------------------------------------- metrics
    def mode_sequence(self, modes=None) -> list:
        """Run-length compressed sequence of assembly modes (zeros ignored)."""
        seq = []
        for m in (self.assembly_mode if modes is None else modes):
            m = int(m)
            if m != 0 and (not seq or seq[-1] != m):
                seq.append(m)
        return seq

    def summary(self, targets=None, tolerance=2e-3) -> dict:
        """Outcome metrics. ``targets``: list of (time, x) the platform must reach within
        ``tolerance`` (m) at some instant within 20 ms of time (and the last one at the end).

        Outcome keys: ``followed_plan``, the plant's assembly-mode sequence equals the planned
        one (``desired_assembly_modes``, from the signs of the planned delta) and the run did
        not stop; ``plant_crossed``, that with at least one crossing planned; ``crossed``,
        that and the controller's estimated mode agreed with the plant's outside the singular
        band; ``returned``, crossed, every target reached and the end within ``tolerance``.
        Error and effort keys carry their units: see :meth:`_error_and_effort`.
        """
        desired_seq = self.mode_sequence(np.sign(self.meta.get("desired_delta", self.delta)))
        seq = self.mode_sequence()
        plant_crossed = self.failure is None and seq == desired_seq and len(seq) > 1
        est = self.estimator_check()
        # a crossing is reported only if the controller knew which assembly mode it was in
        crossed = plant_crossed and est["estimator_mode_mismatch_steps"] == 0
        reached = []
        for (tt, x) in (targets or []):
            mask = np.abs(self.time - tt) <= 0.02
            d = np.linalg.norm(self.platform[mask] - np.asarray(x), axis=1) if np.any(mask) else np.array([np.inf])
            reached.append(bool(d.min() <= tolerance))
        end_err = float(np.linalg.norm(self.platform[-1] - self.platform_desired[-1])) if len(self.time) else math.inf
        returned = bool(crossed and all(reached) and end_err <= tolerance)
        return {
            "controller": self.controller,
            "crossed": bool(crossed),
            "plant_crossed": bool(plant_crossed),
            "followed_plan": bool(self.failure is None and seq == desired_seq),
            "returned": returned,
            "assembly_modes": seq,
            "desired_assembly_modes": desired_seq,
            "reached_targets": reached,
            "final_error_m": end_err,
            **self._error_and_effort(),
            "saturated_steps": int(np.sum(self.saturated)),
            "saturated_time_s": float(np.sum(self.saturated) * self.meta.get("control_period", 1e-3)),
            "peak_internal_force": self._peak_internal(),
            "peak_closure_force": float(np.max(self.closure_force)) if len(self.time) else None,
            "max_closure_residual": float(self.meta.get("max_closure_residual", np.max(self.closure_residual) if len(self.time) else 0.0)),
            "estimator_mode_errors": int(np.sum((self.assembly_mode != self.assembly_mode_estimated) & (self.assembly_mode != 0))),
            "max_estimate_residual": float(np.max(self.estimate_residual)) if len(self.estimate_residual) else 0.0,
            **est,
            "failure": self.failure,
        }

    @property
    def actuated_is_prismatic(self) -> np.ndarray:
        """(n,) bool: which actuated joints are prismatic (q_a in m, effort in N); the others
        are revolute (rad, N m). Read from ``meta`` (runs logged before it was recorded: revolute)."""
        n = self.error.shape[1] if self.error.ndim == 2 else 0
        flags = self.meta.get("actuated_is_prismatic")
        return np.zeros(n, bool) if flags is None else np.asarray(flags, dtype=bool)

    def _error_and_effort(self) -> dict:
        """Tracking-error and actuator-effort peaks with their units (by actuator type).

        ``max_error`` is max_j |e_j| in SI units of the joints: rad when every actuator is
        revolute, m when every one is prismatic (``max_error_unit`` says which; a robot mixing
        both reports ``"rad|m"`` there, and the per-type keys are the meaningful ones);
        ``max_error_rad`` / ``max_error_m`` are the peaks over the revolute / prismatic
        actuators (None when there is none); ``max_error_deg`` is ``max_error_rad`` in degrees
        (None without a revolute actuator: never degrees of metres). ``max_torque`` and
        ``max_commanded_torque`` (applied / commanded) are in ``effort_unit``: N m (revolute),
        N (prismatic), ``"N m|N"`` when mixed.
        """
        pri = self.actuated_is_prismatic
        logged = bool(len(self.time))
        e = np.abs(self.error) if logged else np.zeros((0, len(pri)))

        def peak(mask):
            return float(np.max(e[:, mask])) if logged and np.any(mask) else None

        err_rad, err_m = peak(~pri), peak(pri)
        kinds = {bool(p) for p in pri}
        error_unit = "m" if kinds == {True} else ("rad" if kinds == {False} else "rad|m")
        effort_unit = "N" if kinds == {True} else ("N m" if kinds == {False} else "N m|N")
        return {
            "max_error": float(np.max(e)) if logged and e.size else None,
            "max_error_unit": error_unit,
            "max_error_rad": err_rad,
            "max_error_m": err_m,
            "max_error_deg": None if err_rad is None else float(np.degrees(err_rad)),
            "max_torque": float(np.max(np.abs(self.tau_applied))) if logged else None,
            "max_commanded_torque": float(np.max(np.abs(self.tau_commanded))) if logged else None,
            "effort_unit": effort_unit,
        }

    def estimator_check(self) -> dict:
        """Agreement of the controller's estimate with the plant, per control period.

        ``estimator_mode_mismatch_steps``: periods where the estimated assembly mode differs from
        the plant's while the plant is outside the singular band, |delta| >= ``estimator_band``
        (default alpha eps, where sigma = 0; inside it the two FGM branches are closer than the
        encoders resolve and the estimator dead-reckons, see docs/control.md);
        ``max_estimate_error`` (m): the largest |x_estimated - x| of the platform position over
        the run, and ``max_estimate_error_outside_band`` the same outside the band.
        """
        band = float(self.meta.get("estimator_band", self.meta.get("alpha", 4.0) * self.meta.get("eps", 0.03)))
        if not len(self.time) or self.platform_estimated.shape != self.platform.shape:
            return {"estimator_band": band, "estimator_mode_mismatch_steps": 0, "max_estimate_error": None,
                    "max_estimate_error_outside_band": None}
        outside = np.abs(self.delta) >= band
        mism = (self.assembly_mode != self.assembly_mode_estimated) & outside
        pos = ~np.asarray(self.meta.get("platform_is_rotation", np.zeros(self.platform.shape[1], bool)), dtype=bool)
        err = np.linalg.norm((self.platform_estimated - self.platform)[:, pos], axis=1)
        return {"estimator_band": band, "estimator_mode_mismatch_steps": int(np.sum(mism)),
                "max_estimate_error": float(np.max(err)),
                "max_estimate_error_outside_band": float(np.max(err[outside])) if np.any(outside) else 0.0}

    def _peak_internal(self):
        """Peak |overconstraint force| inside the singular zone |delta| < eps (where the plan makes w_p ~ 0)."""
        if not len(self.time):
            return None
        zone = np.abs(self.delta) < self.meta.get("eps", 0.03)
        return float(np.max(np.abs(self.internal_force[zone]))) if np.any(zone) else 0.0

    def save(self, path) -> Path:
        """Save all arrays to ``path`` (.npz) and the summary/meta beside it (.json)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: v for k, v in self.__dict__.items() if isinstance(v, np.ndarray)}
        np.savez_compressed(path.with_suffix(".npz"), **arrays)
        from ._json import jsonable

        path.with_suffix(".json").write_text(json.dumps(jsonable({"summary": self.summary(self.meta.get("targets")), "meta": {k: v for k, v in self.meta.items() if k != "desired_delta"}}), indent=2))
        return path.with_suffix(".npz")

    def plot(self, path=None, title=None):
        """Torques and joint tracking errors against time (the paper's Figs. 6-7); PNG if path."""
        from .plots import plot_run

        return plot_run(self, path=path, title=title)


def _native_loop_ok(robot, controller, plant) -> bool:
    """Whether simulate may run its periods in the native kernels' loop (``run_periods``): native
    controller and plant kernels of the robot, the controller on its kernel path, a Plant of this
    module without encoder quantisation or noise."""
    kern = robot.kernels
    return (kern.backend == "native" and hasattr(kern, "run_periods") and type(plant) is Plant
            and getattr(plant, "_kern", None) is kern and getattr(controller, "_kern", None) is kern
            and type(controller).step is Controller.step and controller._on_kernel_path()
            and not plant.config.encoder_resolution and not plant.config.encoder_noise)


def _native_loop(robot, controller, plant, ref, N, dtc, progress, log):
    """The control loop of :func:`simulate` in the native kernels (``run_periods``, 100 periods a
    call): the same log rows, failures as the Python loop words them. Returns (failure, told)."""
    kern = robot.kernels
    ck, pk = controller._k, plant._k
    ki_scale = 1.0 / (ref.time[1] - ref.time[0])
    ki_last = len(ref.time) - 1
    chunks, failure, told, k0 = [], None, 0, 0
    while k0 < N:
        k1 = min(N, k0 + 100)
        rows, ctl_status, plant_status, lg = kern.run_periods(ck, pk, dtc, k0, k1, plant.torque_limit,
                                                              last_is_final=k1 == N)
        if rows:
            chunks.append(lg)
        if progress is not None and k1 < N and not (ctl_status or plant_status):
            progress.update(k1 - k0)  # as the Python loop: every 100 periods, the rest at the end
            told = k1
        if ctl_status:
            t = (k0 + rows) * dtc
            q_a, qd_a = pk.q[robot.idx_qa], pk.v[robot.idx_a]
            try:
                if ctl_status == 100:
                    raise InvalidInputError(f"non-finite measurement: q_a={q_a.tolist()}, qd_a={qd_a.tolist()}")
                controller._raise(ctl_status, t, ck.delta, None, q_a)
            except ParallelCtcError as exc:
                failure = f"controller stopped at t={t:.3f} s: {exc}"
            break
        if plant_status:
            t = (k0 + rows - 1) * dtc
            failure = f"plant stopped at t={t:.3f} s: plant: non-finite state at t={pk.t:.4f} s"
            break
        k0 = k1
    plant.q, plant.v, plant.lam, plant.t, plant.max_residual = pk.q, pk.v, pk.lam, pk.t, pk.max_residual
    if not chunks:
        return failure, told
    L = {key: np.concatenate([c[key] for c in chunks]) for key in chunks[0]}
    R = len(L["q"])
    times = [k * dtc for k in range(R)]
    log["time"] = times
    log["q"], log["q_a"], log["qd_a"], log["q_a_d"], log["qd_a_d"] = L["q"], L["q_a"], L["qd_a"], L["q_a_d"], L["qd_a_d"]
    log["x_d"] = ref.x[[min(int(round(t * ki_scale)), ki_last) for t in times]]
    log["tau_c"], log["tau_a"], log["sigma"], log["delta_est"] = L["tau_c"], L["tau_a"], L["sigma"], L["delta_est"]
    log["mode_est"], log["res"], log["sat"], log["est_res"] = L["mode_est"], L["res"], L["sat"], L["est_res"]
    log["lam"] = L["lam"][:, plant._kept]  # what closure_forces gives
    log["x_est"] = list(L["q_est"])
    est = ck.estimator
    controller.last = {"sigma": float(L["sigma"][-1]), "delta": float(L["delta_est"][-1]), "q": np.array(L["q_est"][-1]),
                       "v": np.array(est.v), "u": np.array(ck.u), "error": L["q_a"][-1] - L["q_a_d"][-1],
                       "q_a_desired": L["q_a_d"][-1], "qd_a_desired": L["qd_a_d"][-1],
                       "assembly_mode": int(L["mode_est"][-1]), "estimate_residual": float(L["est_res"][-1])}
    return failure, told


def _platform_rows(robot, Q):
    """Platform coordinates (N, n) of the configurations Q (N, nq) (robot.platform_coordinates per row)."""
    if not len(Q):
        return np.zeros((0, robot.n))
    if robot.free_flyer:
        return np.array([robot.platform_coordinates(q) for q in Q])
    return np.asarray(Q)[:, robot.idx_qx]


def _logged_kinematics(robot, Q, LAM, closure_tol):
    """The logging-only quantities of a run, from its logged states: the true delta and assembly
    mode at each q of Q (N, nq), the overconstraint force and |lambda| (N) of the closure forces
    LAM (N, nc) logged with it (:meth:`Plant.internal_force`). ClosureError for a logged q that is
    not closed to ``closure_tol`` (None: open on purpose, elastic or soft closures)."""
    from .geometry import _closed_or_raise
    from .hotpath import codes
    from .hotpath.python.small import svd_full

    N = len(Q)
    delta, mode, internal, norm = np.zeros(N), np.zeros(N, dtype=int), np.zeros(N), np.zeros(N)
    if not N:
        return delta, mode, internal, norm
    kern = robot.kernels
    ws = robot.workspace(robot.create_data())
    tol = 0.0 if closure_tol is None else float(closure_tol)
    for k in range(N):
        q = Q[k]
        out = kern.analyze(ws, q, tol, False)
        if out[0] & codes.OPEN:
            _closed_or_raise(robot, out[7], closure_tol, "configuration q")
        d = out[1]
        delta[k] = d
        mode[k] = 1 if d > 0 else (-1 if d < 0 else 0)
        lam = LAM[k]
        U = svd_full(ws.A)[0]
        internal[k] = float(U[:, -1] @ (ws.N @ lam))
        norm[k] = float(np.linalg.norm(lam))
    return delta, mode, internal, norm


def simulate(robot, controller: Controller, plan_or_reference, *, plant: Plant | None = None,
             config: PlantConfig = PlantConfig(), duration=None, targets=None, progress=None) -> SimulationResult:
    """Run ``controller`` on the plant from the plan's start at rest; returns the log.

    ``plan_or_reference`` is a :class:`~parallel_ctc.planning.JointTrajectory` (desired
    states on the control grid). A controller or plant error (e.g. CTC undefined at the
    singularity) ends the run early with ``failure`` set. ``progress``: an object with
    ``update(n)`` (e.g. :class:`parallel_ctc.progress.Progress`) told every 100 control
    periods, and of the periods not run when the run ends early.
    """
    from .planning import MAX_DURATION, JointTrajectory
    from .validation import check_in_range

    # (H5) bad arguments raise the package's errors before any step
    if not isinstance(plan_or_reference, JointTrajectory):
        raise InvalidInputError(f"simulate: plan_or_reference must be a JointTrajectory (plan.sample(times)), "
                                f"got {type(plan_or_reference).__name__}")
    if not isinstance(config, PlantConfig) or (plant is not None and not isinstance(plant, Plant)):
        raise InvalidInputError("simulate: config must be a PlantConfig and plant a Plant (or None)")
    if not isinstance(controller, Controller):
        raise InvalidInputError(f"simulate: controller must be a Controller (make_controller(...)), got "
                                f"{type(controller).__name__}")
    if duration is not None:
        duration = check_in_range("duration", duration, 0.0, MAX_DURATION, fix="the simulated time in s")
    ref = plan_or_reference
    plant = plant or config.make_plant(robot, q0=ref.q[0])  # a MujocoConfig makes a MujocoPlant
    plant.reset(ref.q[0])
    controller.reset(ref.q[0])
    dtc = plant.config.control_period
    T = ref.time[-1] if duration is None else duration
    N = int(round(T / dtc)) + 1
    n, nq = robot.n, robot.model.nq
    log = {k: [] for k in ("time", "q", "q_a", "qd_a", "q_a_d", "qd_a_d", "x", "x_d", "tau_c", "tau_a", "sigma", "delta",
                            "delta_est", "mode", "mode_est", "lam", "lam_int", "res", "sat", "est_res", "x_est")}
    failure = None
    x_des = ref.x
    if progress is not None and not callable(getattr(progress, "update", None)):
        raise InvalidInputError(f"simulate: progress needs an update(n) method, got {type(progress).__name__}")
    # (H7) an elastic plant's state is open by its deflection: no closure check there
    # (MuJoCo's closures are soft too: its gap is physical, max_closure_residual)
    soft = plant.config.closure_stiffness is not None or getattr(plant, "soft_closures", False)
    told = 0  # control periods reported to progress
    ki_scale = 1.0 / (ref.time[1] - ref.time[0])
    ki_last = len(ref.time) - 1
    # the loop keeps what the run needs; what only the log shows (the true delta and mode, the
    # closure and overconstraint forces, the platform coordinates) is computed after the run from
    # the logged states (_logged_kinematics)
    logged_q, logged_lam, logged_q_est = log["q"], log["lam"], log["x_est"]
    native = _native_loop_ok(robot, controller, plant)
    if native:  # the whole loop in the native kernels, 100 periods a call
        failure, told = _native_loop(robot, controller, plant, ref, N, dtc, progress, log)
        logged_q, logged_lam, logged_q_est = log["q"], log["lam"], log["x_est"]
    for k in range(0 if native else N):
        t = k * dtc
        if progress is not None and k - told >= 100:
            progress.update(k - told)
            told = k
        q_a, qd_a = plant.measure()
        q_now = plant.q.copy()
        try:
            tau_c = controller.step(t, q_a, qd_a)
        except ParallelCtcError as exc:
            failure = f"controller stopped at t={t:.3f} s: {exc}"
            break
        tau_a, sat = plant.saturate(tau_c)
        ki = min(int(round(t * ki_scale)), ki_last)
        last = controller.last
        log["time"].append(t)
        logged_q.append(q_now)
        log["q_a"].append(q_a)
        log["qd_a"].append(qd_a)
        log["q_a_d"].append(last["q_a_desired"])  # what the controller tracked at t
        log["qd_a_d"].append(last["qd_a_desired"])
        log["x_d"].append(x_des[ki])
        log["tau_c"].append(tau_c)
        log["tau_a"].append(tau_a)
        log["sigma"].append(last.get("sigma", 0.0))
        log["delta_est"].append(last.get("delta", np.nan))
        log["mode_est"].append(last.get("assembly_mode", 0))
        logged_lam.append(plant.closure_forces())
        log["res"].append(plant.max_residual)
        log["sat"].append(sat)
        log["est_res"].append(last.get("estimate_residual", 0.0))
        q_est = last.get("q")
        logged_q_est.append(None if q_est is None else np.array(q_est, dtype=float))
        if k == N - 1:
            break
        try:
            plant.step(tau_a)
        except ParallelCtcError as exc:
            failure = f"plant stopped at t={t:.3f} s: {exc}"
            break
    if progress is not None:
        progress.update(N - told)  # the rest of the N periods (also after an early end)
    log["delta"], log["mode"], log["lam_int"], log["lam"] = _logged_kinematics(
        robot, logged_q, logged_lam, None if soft else CLOSURE_TOL)
    log["x"] = _platform_rows(robot, logged_q)
    log["x_est"] = [np.full(n, np.nan) if q is None else robot.platform_coordinates(q) for q in logged_q_est] \
        if robot.free_flyer or any(q is None for q in logged_q_est) else _platform_rows(robot, logged_q_est)
    arr = {k: np.asarray(v) for k, v in log.items()}
    empty = (0, n)
    def A(key, shape=empty):
        return arr[key] if len(arr[key]) else np.zeros(shape)
    res = SimulationResult(
        robot_name=robot.name, controller=controller.name, time=A("time", (0,)), q=A("q", (0, nq)),
        q_a=A("q_a"), qd_a=A("qd_a"), q_a_desired=A("q_a_d"), qd_a_desired=A("qd_a_d"),
        error=A("q_a") - A("q_a_d"), platform=A("x"), platform_desired=A("x_d"),
        tau_commanded=A("tau_c"), tau_applied=A("tau_a"), sigma=A("sigma", (0,)), delta=A("delta", (0,)),
        delta_estimated=A("delta_est", (0,)), assembly_mode=A("mode", (0,)).astype(int),
        assembly_mode_estimated=A("mode_est", (0,)).astype(int), closure_force=A("lam", (0,)),
        internal_force=A("lam_int", (0,)), closure_residual=A("res", (0,)), saturated=A("sat", (0,)).astype(bool),
        estimate_residual=A("est_res", (0,)), platform_estimated=A("x_est"),
        failure=failure,
        meta={"control_period": dtc, "dt": plant.config.dt, "plant": asdict(plant.config),
              "plant_class": type(plant).__name__,
              "controller_config": asdict(controller.config), "eps": controller.eps, "alpha": controller.alpha,
              "desired_delta": ref.delta, "max_closure_residual": plant.max_residual, "targets": targets,
              "estimator_band": controller.alpha * controller.eps,
              "platform_is_rotation": np.asarray(robot.platform_is_rotation, dtype=bool).tolist(),
              "actuated_is_prismatic": np.asarray(robot.actuated_is_prismatic, dtype=bool).tolist(),
              "torque_limit": None if plant.torque_limit is None else plant.torque_limit.tolist()},
    )
    return res
