"""The simulated true robot: its settings (:class:`PlantConfig`), its perturbed model and the
:class:`Plant` itself (rigid or elastic constrained dynamics, saturation, friction, encoders).

The true robot is a copy of the controller's model with its inertial parameters scaled by
``inertia_scale`` and its joint friction by ``friction_scale`` (per body and per motor on top);
see :mod:`parallel_ctc.simulation` for the physics every option sets.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..dynamics import pinocchio_constraints
from ..errors import InvalidInputError, SingularityError
from ..geometry import CLOSURE_TOL, check_closed
from ..validation import check_configuration, check_in_range, check_int, check_nonnegative, check_positive, check_vector

__all__ = ["PlantConfig", "Plant", "body_names", "perturbed_model"]


@dataclass(frozen=True)
class PlantConfig:
    """Settings of the simulated true robot (see the module docstring; SI units).

    The encoder options act on the measured actuated coordinates q_a, so their unit is each
    actuator's: ``encoder_resolution`` (the quantum) and ``encoder_noise`` (the standard deviation
    of a Gaussian reading noise) are in rad on a revolute actuator and in m on a prismatic one
    (``robot.actuated_is_prismatic``); one value serves every actuator. ``torque_limit`` is in
    N m (revolute) or N (prismatic) per actuator.
    """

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
 # per-body and per-motor perturbations, on top of inertia_scale / friction_scale (see perturbed_model)
    mass_scales: tuple | None = None  # (nbodies,) true/model mass ratio per body (joint 1..njoints-1 of the model)
    inertia_scales: tuple | None = None  # (nbodies,) true/model ratio of each body's rotational inertia about its COM
    motor_friction_scales: tuple | None = None  # (n,) true/model ratio of each motor's Coulomb and viscous friction

    def __post_init__(self):
        # every field checked where it enters (InvalidInputError naming it, the bad value and the range)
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
                                                     fix="a quantum in rad (m on a prismatic motor; 2 pi / 2^16 rad for 16 bits), or None"))
        put("encoder_noise", check_in_range("encoder_noise", self.encoder_noise, 0.0, 1.0,
                                            fix="a standard deviation >= 0 in rad (m on a prismatic motor)"))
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

    def make_plant(self, robot, q0=None):
        """The :class:`~parallel_ctc.simulation.Plant` these settings describe (:func:`simulate` builds
        it when given no plant; ``parallel_ctc.mujoco_plant.MujocoConfig`` makes a MuJoCo plant)."""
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
        self.model = perturbed_model(robot, config=config) # global and per-body scales of the config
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

    @property
    def kernel(self):
        """The hot-path plant kernel the periods run in (``period(tau)``, state ``q``, ``v``, ``lam``)."""
        return self._k

    @property
    def kernels(self):
        """The robot kernels (:mod:`parallel_ctc.hotpath`) that made :attr:`kernel`."""
        return self._kern

    def reset(self, q0, v0=None, *, closure_tol=CLOSURE_TOL):
        """Start again at rest (or at velocity ``v0`` (nv,)) at the closed configuration ``q0`` (nq,).

        ``q0`` must be nq finite numbers (else InvalidInputError) and closed: its largest closure
        residual (m, rotation rows times L) at most ``closure_tol * L`` (geometry.CLOSURE_TOL = 1e-6
        by default), else ClosureError; close it with forward_geometry or inverse_geometry. An
        elastic plant may start deflected on purpose with ``closure_tol=None``.
        """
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
