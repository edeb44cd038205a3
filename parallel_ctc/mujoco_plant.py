"""A second, independent plant: the robot simulated by MuJoCo (docs/mujoco.md).

:class:`MujocoPlant` has the interface of :class:`parallel_ctc.simulation.Plant` (``reset``,
``step``, ``measure``, ``saturate``, ``closure_forces``, ``internal_force``, ``q``, ``v``,
``max_residual``, ``config``), so :func:`parallel_ctc.simulation.simulate`, the paper
experiment, the overconstraint study and the campaign engine run any controller against it,
with the same control period, zero-order hold, saturation, encoder model (quantisation, noise,
finite-difference velocities) and log. Give them a :class:`MujocoConfig` instead of a
``PlantConfig``: ``simulate(robot, ctrl, js, config=MujocoConfig())``.

The true robot is the same as the Pinocchio plant's: :func:`~parallel_ctc.simulation.perturbed_model`
of the config (inertias times ``inertia_scale`` and the per-body scales, joint friction times
``friction_scale`` and the per-motor scales, the regularising ``armature`` on massless
joints), exported with :func:`parallel_ctc.mjcf.export_mjcf` and stepped by MuJoCo at its own
time step ``dt`` (default 0.1 ms, RK4) with its own solver. What differs physically:

- **closures** are MuJoCo's soft equality constraints (``solref`` time constant 0.5 ms, damping
  ratio 1, impedance 0.9999): the loop gap is physical and never projected away (it is the
  run's ``max_closure_residual``, m); the Pinocchio plant keeps rigid closures by Baumgarte
  stabilisation plus a projection every control period;
- **motor friction** is MuJoCo's ``frictionloss``, a dry-friction constraint with true
  stiction (solved as stiffly as the closures), instead of the regularised Coulomb law
  ``fs v / sqrt(v^2 + v_s^2)`` of the Pinocchio plant;
- **load-dependent passive friction** (``passive_friction`` mu, ``pin_radius`` r): the same law
  as the Pinocchio plant, ``mu r |F|`` in every passive and cut joint with F the force the leg
  transmits, regularised by ``coulomb_velocity``, applied as generalized forces
  (``qfrc_applied``) each MuJoCo step from the closure forces of the previous step (the Pinocchio
  plant's too); |F| is the norm of the equality's three translation rows of MuJoCo's constraint
  force. The logged closure forces (``closure_force``, ``internal_force``) are the equality part
  of ``qfrc_constraint`` expressed in the package's closure rows (least squares on K^T);
- **integrator**: MuJoCo's RK4 (fourth order) against the Pinocchio plant's semi-implicit
  Euler (first order): over 1 s of free coasting of the five-bar at 0.5 m/s the two plants
  differ by 2.3e-2 rad at 0.1 ms and by 4.5e-3 rad at 0.02 ms, the Pinocchio plant converging
  to MuJoCo's motion. In the paper's closed-loop run the two differ by 5.3e-3 rad on the
  motors, by 9e-5 rad without motor friction: the friction model is the difference there
  (docs/mujoco.md).

Elastic closures (``closure_stiffness``) have no counterpart here: MuJoCo's closures are soft by
``solref``/``solimp`` already, and a MujocoConfig refuses a stiffness. ``baumgarte`` is unused.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np
import pinocchio as pin

from .errors import InvalidInputError, SingularityError
from .geometry import CLOSURE_TOL, check_closed, closure_residual_and_jacobian
from .mjcf import (DEFAULT_INTEGRATOR, DEFAULT_SOLIMP, DEFAULT_SOLREF, INTEGRATORS, export_mjcf, mjcf_joint_map,
                   mujoco_to_pin, pin_to_mujoco, require_mujoco)
from .simulation import Plant, PlantConfig, perturbed_model
from .validation import check_choice, check_configuration, check_vector

__all__ = ["MujocoConfig", "MujocoPlant", "as_mujoco_config", "PLANTS"]

#: the plants ``--plant`` selects
PLANTS = ("pinocchio", "mujoco")


@dataclass(frozen=True)
class MujocoConfig(PlantConfig):
    """Settings of the MuJoCo plant: those of :class:`~parallel_ctc.simulation.PlantConfig`
    (``dt`` is MuJoCo's time step, s) plus the closures' ``solref`` (time constant s, damping
    ratio), ``solimp`` (d0, dwidth, width m, midpoint, power) and the ``integrator``."""

    solref: tuple = DEFAULT_SOLREF
    solimp: tuple = DEFAULT_SOLIMP
    integrator: str = DEFAULT_INTEGRATOR

    def __post_init__(self):
        super().__post_init__()
        if self.closure_stiffness is not None:
            raise InvalidInputError(
                f"closure_stiffness = {self.closure_stiffness:g}: the MuJoCo plant has no elastic-closure model "
                "(its closures are soft through solref/solimp); leave closure_stiffness None or use the Pinocchio plant")
        ref = check_vector("solref", self.solref, 2, fix="(time constant s, damping ratio), e.g. (0.001, 1)")
        imp = check_vector("solimp", self.solimp, 5, fix="(d0, dwidth, width, midpoint, power)")
        object.__setattr__(self, "solref", tuple(float(v) for v in ref))
        object.__setattr__(self, "solimp", tuple(float(v) for v in imp))
        object.__setattr__(self, "integrator", check_choice("integrator", self.integrator, INTEGRATORS))
        if self.solref[0] < 2 * self.dt:
            raise InvalidInputError(
                f"solref time constant {self.solref[0]:g} s is below 2 time steps (dt = {self.dt:g} s): MuJoCo's "
                "closures would not be stable; use a time constant of at least 2 dt (10 dt by default)")

    def make_plant(self, robot, q0=None):
        """The plant these settings describe (``simulate`` builds it when given no plant)."""
        return MujocoPlant(robot, self, q0=q0)


def as_mujoco_config(config: PlantConfig, **changes) -> MujocoConfig:
    """A :class:`MujocoConfig` with the fields of ``config`` (a PlantConfig), and ``changes``."""
    if not isinstance(config, PlantConfig):
        raise InvalidInputError(f"as_mujoco_config: config must be a PlantConfig, got {type(config).__name__}")
    names = {f.name for f in fields(PlantConfig)}
    values = {k: v for k, v in asdict(config).items() if k in names or isinstance(config, MujocoConfig)}
    values.update(changes)
    return MujocoConfig(**values)


def pin_force_to_mujoco(jmap, q, f) -> np.ndarray:
    """Generalized forces of the Pinocchio tree (nv,) as MuJoCo's (same power with qvel = T v: f_pin = T^T f_mj)."""
    out = np.zeros(sum(e["nv"] for e in jmap))
    for e in jmap:
        a, va, vb, k = e["idx_q"], e["idx_v"], e["dof"], e["kind"]
        ff = f[va : va + e["nv"]]
        if k == "free":
            R = e["placement"].rotation @ pin.XYZQUATToSE3(q[a : a + 7]).rotation
            out[vb : vb + 3] = R @ ff[:3]
            out[vb + 3 : vb + 6] = ff[3:]
        elif k == "planar":
            c, s = q[a + 2], q[a + 3]
            out[vb], out[vb + 1], out[vb + 2] = c * ff[0] - s * ff[1], s * ff[0] + c * ff[1], ff[2]
        else:
            out[vb : vb + e["nv"]] = ff
    return out


def mujoco_force_to_pin(jmap, q, f_mj, nv) -> np.ndarray:
    """MuJoCo generalized forces as the Pinocchio tree's (f_pin = T^T f_mj)."""
    out = np.zeros(nv)
    for e in jmap:
        a, va, vb, k = e["idx_q"], e["idx_v"], e["dof"], e["kind"]
        ff = f_mj[vb : vb + e["nv"]]
        if k == "free":
            R = e["placement"].rotation @ pin.XYZQUATToSE3(q[a : a + 7]).rotation
            out[va : va + 3] = R.T @ ff[:3]
            out[va + 3 : va + 6] = ff[3:]
        elif k == "planar":
            c, s = q[a + 2], q[a + 3]
            out[va], out[va + 1], out[va + 2] = c * ff[0] + s * ff[1], -s * ff[0] + c * ff[1], ff[2]
        else:
            out[va : va + e["nv"]] = ff
    return out


class MujocoPlant(Plant):
    """The true robot in MuJoCo: soft closures, dry friction, saturation, encoders (see the module docstring).

    A :class:`~parallel_ctc.simulation.Plant` by interface (``simulate`` accepts it); every
    method is its own. ``q``, ``v`` (the Pinocchio tree's coordinates of MuJoCo's state, updated
    every control period), ``lam`` (closure forces, Pinocchio's layout: 3 or 6 per closure,
    the kept rows filled), ``mj_model`` / ``mj_data``, ``xml`` (the exported model).
    """

    #: the closures are soft: simulate analyses the state without the rigid closure check
    soft_closures = True

    def __init__(self, robot, config: PlantConfig = None, q0=None):
        mujoco = require_mujoco()
        self._mujoco = mujoco
        config = MujocoConfig() if config is None else config
        if not isinstance(config, MujocoConfig):
            config = as_mujoco_config(config)
        self.robot, self.config = robot, config
        n = robot.n
        lim = config.torque_limit if config.torque_limit is not None else robot.actuator_limits
        self.torque_limit = None if lim is None else np.asarray(lim, dtype=float)
        if self.torque_limit is not None and self.torque_limit.shape != (n,):
            raise InvalidInputError(f"torque_limit needs {n} values, got {self.torque_limit.tolist()}")
        self.model = perturbed_model(robot, config=config)  # the true robot, as the Pinocchio plant's
        self.pdata = self.model.createData()
        self.xml = export_mjcf(robot, model=self.model, solref=config.solref, solimp=config.solimp,
                               timestep=config.dt, integrator=config.integrator, visuals=False)
        self.mj_model = mujoco.MjModel.from_xml_string(self.xml)
        self.mj_data = mujoco.MjData(self.mj_model)
        self.jmap = mjcf_joint_map(robot, self.mj_model)
        self._act = np.array([mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, j)
                              for j in robot.actuated_joints], dtype=int)
        self.nsub = int(round(config.control_period / config.dt))
        self.kdata = robot.create_data()
        self.rng = np.random.default_rng(config.seed)
        self._lam_rows, o = [], 0
        for c in robot.closures:
            size = 3 if c.kind == "point" else 6
            self._lam_rows.append(slice(o, o + size))
            o += size
        pas = set(int(i) for i in robot.idx_d)
        self._leg_passive = [np.array([j for j in c.leg_joints if j in pas], dtype=int) for c in robot.closures]
        self._friction_rows = int(mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF)
        self._equality_rows = int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)
        # 1-DoF joints only (the five-bar, the 3-RRR, the Delta): the state maps are permutations
        self._perm = None
        if all(e["kind"] == "1dof" for e in self.jmap):
            qi = np.array([e["idx_q"] for e in self.jmap]), np.array([e["qpos"] for e in self.jmap])
            vi = np.array([e["idx_v"] for e in self.jmap]), np.array([e["dof"] for e in self.jmap])
            self._perm = (qi, vi)
        self.reset(robot.q_ref if q0 is None else q0)

    # ---------------------------------------------------------------- state
    def reset(self, q0, v0=None, *, closure_tol=CLOSURE_TOL):
        """Start again at rest (or at ``v0`` (nv,)) at the closed configuration ``q0`` (nq,), as Plant.reset."""
        robot, mujoco = self.robot, self._mujoco
        q0 = check_configuration(robot, q0, "plant initial configuration q0")
        check_closed(robot, self.kdata, q0, closure_tol, "plant initial configuration q0")
        if v0 is not None:
            v0 = check_configuration(robot, v0, "plant initial velocity v0", robot.model.nv)
        v0 = np.zeros(robot.model.nv) if v0 is None else np.asarray(v0, dtype=float)
        m, d = self.mj_model, self.mj_data
        mujoco.mj_resetData(m, d)
        d.qpos[:], d.qvel[:] = pin_to_mujoco(self.jmap, q0, v0, m.nq, m.nv)
        mujoco.mj_forward(m, d)
        self.t = 0.0
        self.max_residual = 0.0
        self.lam = np.zeros(self._lam_rows[-1].stop if self._lam_rows else 0)
        self._sync()
        self._q_meas_prev = self.q[robot.idx_qa].copy()

    def _state(self):
        """The Pinocchio tree's (q, v) of MuJoCo's current state."""
        d, robot = self.mj_data, self.robot
        if self._perm is None:
            return mujoco_to_pin(self.jmap, d.qpos, d.qvel, robot.model.nq, robot.model.nv)
        (qp, qm), (vp, vm) = self._perm
        q, v = np.empty(robot.model.nq), np.empty(robot.model.nv)
        q[qp], v[vp] = d.qpos[qm], d.qvel[vm]
        return q, v

    def _to_mujoco_force(self, q, f):
        if self._perm is None:
            return pin_force_to_mujoco(self.jmap, q, f)
        (vp, vm) = self._perm[1]
        out = np.zeros(self.mj_model.nv)
        out[vm] = f[vp]
        return out

    def _closure_force_norms(self) -> np.ndarray:
        """|F| of every closure (N) from MuJoCo's constraint forces: the norm of its equality's
        three translation rows (a connect's rows are p1 - p2 in world axes; a weld's first three too)."""
        d = self.mj_data
        rows = np.flatnonzero(np.asarray(d.efc_type) == self._equality_rows)
        ids, force = np.asarray(d.efc_id)[rows], np.asarray(d.efc_force)[rows]
        out = np.zeros(len(self.robot.closures))
        for k in range(len(out)):
            fk = force[ids == k][:3]
            out[k] = float(np.sqrt(fk @ fk))
        return out

    def _sync(self):
        """q, v from MuJoCo's state; the closure gap (max_residual) and forces (lam) there."""
        robot = self.robot
        self.q, self.v = self._state()
        phi, K = closure_residual_and_jacobian(robot, self.kdata, self.q)
        self.max_residual = max(self.max_residual, float(np.max(np.abs(phi))) if phi.size else 0.0)
        self._update_lam(K)

    def _update_lam(self, K):
        """Closure forces in the package's rows: K^T lam = the equality part of MuJoCo's constraint force."""
        d = self.mj_data
        f = np.array(d.qfrc_constraint)
        fric = np.asarray(d.efc_type) == self._friction_rows
        if np.any(fric):  # dry-friction rows act on their own dof: not closure forces
            np.subtract.at(f, np.asarray(d.efc_id)[fric], np.asarray(d.efc_force)[fric])
        f_pin = mujoco_force_to_pin(self.jmap, self.q, f, self.robot.model.nv)
        lam, *_ = np.linalg.lstsq(K.T, f_pin, rcond=None)
        self.lam[:] = 0.0
        for k, (c, sl) in enumerate(zip(self.robot.closures, self._lam_rows)):
            self.lam[sl][list(c.rows)] = lam[self.robot.closure_rows[k]]

    # ---------------------------------------------------------------- Plant interface
    def saturate(self, tau):
        if self.torque_limit is None:
            return np.asarray(tau, dtype=float).copy(), False
        sat = np.clip(tau, -self.torque_limit, self.torque_limit)
        return sat, bool(np.any(np.abs(tau) > self.torque_limit))

    def _passive_friction(self, q, v, F):
        """mu r |F| in every passive and cut joint, opposing its rate (the Pinocchio plant's law), (nv,)
        Pinocchio; ``F`` (n closures,) the force each leg transmits (N)."""
        cfg, robot = self.config, self.robot
        f = np.zeros(self.model.nv)
        vs = cfg.coulomb_velocity
        pin.computeJointJacobians(self.model, self.pdata, q)
        for k, c in enumerate(robot.closures):
            mag = cfg.passive_friction * cfg.pin_radius * float(F[k])
            if mag == 0:
                continue
            js = self._leg_passive[k]
            if len(js):
                w = v[js]
                f[js] -= mag * w / np.sqrt(w * w + vs * vs)
            J1 = pin.getFrameJacobian(self.model, self.pdata, c.frame1_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[3:]
            J2 = pin.getFrameJacobian(self.model, self.pdata, c.frame2_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[3:]
            Jr = J1 - J2
            w = Jr @ v
            f += Jr.T @ (-mag * w / math.sqrt(float(w @ w) + vs * vs))
        return f

    def step(self, tau_applied):
        """Advance one control period: the (already saturated) torques held, ``nsub`` MuJoCo steps."""
        mujoco, m, d, cfg = self._mujoco, self.mj_model, self.mj_data, self.config
        d.ctrl[self._act] = tau_applied
        if cfg.passive_friction <= 0:
            d.qfrc_applied[:] = 0.0
            mujoco.mj_step(m, d, nstep=self.nsub)
        else:
            for _ in range(self.nsub):  # the friction of the closure forces of the last step, held for one step
                q, v = self._state()
                d.qfrc_applied[:] = self._to_mujoco_force(q, self._passive_friction(q, v, self._closure_force_norms()))
                mujoco.mj_step(m, d)
        self.t += self.nsub * cfg.dt
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise SingularityError(f"MuJoCo plant: non-finite state at t={self.t:.4f} s")
        if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            raise SingularityError(f"MuJoCo plant: bad acceleration (MuJoCo reset the state) at t={self.t:.4f} s")
        mujoco.mj_forward(m, d)  # the constraint forces of the new state (what the log reads)
        self._sync()

    def closure_forces(self):
        """Closure forces lambda (nc,) in the kept rows of each closure (N; N m for frame rows)."""
        return np.concatenate([self.lam[sl][list(c.rows)] for c, sl in zip(self.robot.closures, self._lam_rows)])

    def internal_force(self, kin):
        """(internal, |lambda|): the overconstraint force and the norm of all closure forces (N), as Plant's."""
        lam = self.closure_forces()
        mu = kin.N @ lam
        U, s, _ = np.linalg.svd(kin.A)
        return float(U[:, -1] @ mu), float(np.linalg.norm(lam))
