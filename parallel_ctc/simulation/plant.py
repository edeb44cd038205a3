"""The simulated true robot: rigid or elastic constrained dynamics, saturation, friction, encoders."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..dynamics import pinocchio_constraints
from ..errors import InvalidInputError, SingularityError
from ..geometry import CLOSURE_TOL, check_closed
from ..validation import check_configuration
from .config import PlantConfig, perturbed_model

__all__ = ["Plant"]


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
