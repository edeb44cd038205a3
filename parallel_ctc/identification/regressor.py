"""The closed-loop regressor: the inverse dynamic model (6) linear in the standard parameters.

Pinocchio's tree regressor ``Y_t(q, v, a)`` (nv, 10 nb) gives the tree inverse dynamics as
``f = Y_t pi_b`` with, per body (the body carried by joint j of the model), the ten standard
parameters in Pinocchio's order (``pin.Inertia.toDynamicParameters``)::

    m, mx, my, mz, xx, xy, yy, xz, yz, zz

(kg; kg m; kg m^2: the first moment m c and the inertia tensor about the **joint frame's
origin**, in the joint frame's axes). The joint friction of the package's model,
``fs sign(v) + fv v`` (:func:`parallel_ctc.dynamics.friction_forces`, ``sign(0) = 0`` as in the
paper's eq. 28), is linear in its coefficients too, with the columns ``sign(v_j) e_j`` and
``v_j e_j``.

The actuated torques (6) are a linear map of f: with ``lambda_d = K_d (K_d^T K_d)^-1 f_d``
(eqs. 4, 5) and ``tau = w_b - B^T A^-T w_p``,

    tau = S f,   S = [I  |  -K_a^T P - S_x K_x^T P  |  S_x]  (n, nv), columns (a, d, x)
    P = K_d (K_d^T K_d)^-1 (nc, m),   S_x = -B^T A^-T = J_inv^-T (n, n)

so that ``tau = Y pi`` with ``Y = S [Y_t | friction columns]`` (n, p). S is undefined at a
Type-2 singularity (A singular) and so is Y: :func:`closed_loop_regressor` raises
:class:`~parallel_ctc.errors.SingularityError` there, as :func:`~parallel_ctc.dynamics.inverse_dynamics` does.
Units: rows in N m (revolute actuators) or N (prismatic); columns per parameter unit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError, SingularityError
from ..kinematics import analyze

__all__ = ["INERTIAL_NAMES", "INERTIAL_UNITS", "FRICTION_KINDS", "ParameterSet", "parameter_set",
           "closed_loop_regressor", "actuation_map", "body_link_names"]

#: the ten standard inertial parameters of a body, Pinocchio's order
INERTIAL_NAMES = ("m", "mx", "my", "mz", "xx", "xy", "yy", "xz", "yz", "zz")
#: their units
INERTIAL_UNITS = ("kg", "kg m", "kg m", "kg m", "kg m^2", "kg m^2", "kg m^2", "kg m^2", "kg m^2", "kg m^2")
#: friction laws, their parameter prefix
FRICTION_KINDS = {"coulomb": "fs", "viscous": "fv"}


def body_link_names(model) -> list[str]:
    """Name of the body of every joint 1..njoints-1: the URDF link the joint carries (its first
    BODY frame), or the joint's name when it has none."""
    names = [str(model.names[j]) for j in range(model.njoints)]
    found = [False] * model.njoints
    for f in model.frames:
        j = f.parentJoint
        if f.type == pin.FrameType.BODY and 0 < j and not found[j]:
            names[j], found[j] = str(f.name), True
    return names[1:]


@dataclass(frozen=True)
class ParameterSet:
    """The standard parameters pi (p,) of a robot's closed-loop regressor.

    ``bodies``: model joint ids whose body's ten inertial parameters are columns (in that order);
    ``friction``: the friction kinds (``"coulomb"``, ``"viscous"``); ``friction_dofs``: the velocity
    indices that carry them (the actuated joints, plus the passive ones when asked); ``names`` (p,)
    e.g. ``"zz:proximal_1"``, ``"m:platform"``, ``"fs:q1"``; ``units`` (p,); ``nominal`` (p,) the
    values of the robot's model (the URDF's); ``fixed_bodies``: joint ids of bodies left out (their
    parameters are known: zero for the massless ones), whose torques ``fixed_torque`` adds.
    """

    bodies: tuple
    friction: tuple
    friction_dofs: tuple
    names: tuple
    units: tuple
    nominal: np.ndarray
    fixed_bodies: tuple

    @property
    def size(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise InvalidInputError(f"no standard parameter '{name}'; valid: {', '.join(self.names[:12])} ...") from None


def _standard_values(model, bodies, friction, dofs):
    vals = [model.inertias[j].toDynamicParameters() for j in bodies]
    for kind in friction:
        src = model.friction if kind == "coulomb" else model.damping
        vals.append(np.asarray(src)[list(dofs)])
    return np.concatenate(vals) if vals else np.zeros(0)


def parameter_set(robot, *, friction=("coulomb", "viscous"), passive_friction=False, bodies="massive") -> ParameterSet:
    """The standard parameter set of ``robot``.

    ``bodies``: ``"massive"`` (default) every body whose nominal mass or inertia is not zero (the
    massless ones, as the DexTAR's distal links or the virtual links of a platform chain, are
    known: they stay zero and are not identified), ``"all"`` every body, or a list of body (link)
    or joint names. ``friction``: a subset of ``("coulomb", "viscous")`` on every actuated joint
    (and every passive one with ``passive_friction``). InvalidInputError for unknown names, and for a
    robot loaded with ``idle: keep`` (not supported).
    """
    model = robot.model
    if getattr(robot.python_kernels, "n_idle", 0):
        raise InvalidInputError(f"robot '{robot.name}' keeps idle motions (idle: keep): its (6) uses a truncated "
                                "pseudo-inverse of K_d that the regressor does not follow; identify it with idle: lock "
                                "(the default; the locked spins carry no inertia)")
    friction = tuple(friction)
    for kind in friction:
        if kind not in FRICTION_KINDS:
            raise InvalidInputError(f"unknown friction law '{kind}'; valid: coulomb, viscous (or none)")
    links = body_link_names(model)
    all_ids = list(range(1, model.njoints))
    if bodies == "all":
        ids = all_ids
    elif bodies == "massive":
        ids = [j for j in all_ids if np.any(model.inertias[j].toDynamicParameters() != 0.0)]
    else:
        lookup = {name: j for j, name in zip(all_ids, links)}
        lookup.update({str(model.names[j]): j for j in all_ids})
        bad = [b for b in bodies if b not in lookup]
        if bad:
            raise InvalidInputError(f"unknown bodies {bad}; valid: {', '.join(links)} (or 'massive', 'all')")
        ids = sorted({lookup[b] for b in bodies})
    dofs = [int(i) for i in robot.idx_a]
    if passive_friction:
        dofs += [int(i) for i in robot.idx_d]
    names, units = [], []
    for j in ids:
        names += [f"{p}:{links[j - 1]}" for p in INERTIAL_NAMES]
        units += list(INERTIAL_UNITS)
    vnames = _dof_names(model)
    for kind in friction:
        for i in dofs:
            names.append(f"{FRICTION_KINDS[kind]}:{vnames[i]}")
            prism = _dof_is_prismatic(model, i)
            units.append(("N" if prism else "N m") if kind == "coulomb" else ("N s/m" if prism else "N m s/rad"))
    nominal = _standard_values(model, ids, friction, dofs)
    fixed = tuple(j for j in all_ids if j not in ids)
    return ParameterSet(bodies=tuple(ids), friction=friction, friction_dofs=tuple(dofs), names=tuple(names),
                        units=tuple(units), nominal=nominal, fixed_bodies=fixed)


def _dof_names(model) -> list[str]:
    """A name per velocity coordinate: the joint's, with an index for multi-DoF joints."""
    out = [""] * model.nv
    for j in range(1, model.njoints):
        jm = model.joints[j]
        for k in range(jm.nv):
            out[jm.idx_v + k] = str(model.names[j]) if jm.nv == 1 else f"{model.names[j]}[{k}]"
    return out


def _dof_is_prismatic(model, i) -> bool:
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if jm.idx_v <= i < jm.idx_v + jm.nv:
            return jm.shortname() in ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
    return False


def actuation_map(robot, kin) -> np.ndarray:
    """S (n, nv) with tau = S f (6) at the kinematics report ``kin`` (module docstring).

    SingularityError at a Type-2 or Type-1 singularity (A or K_d^T K_d singular)."""
    if kin.type2 or kin.J_inv is None:
        raise SingularityError(f"the regressor of (6) is undefined at a {kin.singularity} singularity "
                               f"(delta = {kin.delta:.2e})")
    n = robot.n
    S = np.zeros((n, robot.model.nv))
    try:
        Sx = -np.linalg.solve(kin.A, kin.B).T  # -B^T A^-T
        S[:, robot.idx_a] = np.eye(n)
        S[:, robot.idx_x] = Sx
        if robot.m:
            P = kin.K_d @ np.linalg.inv(kin.K_d.T @ kin.K_d)
            S[:, robot.idx_d] = -(kin.K_a.T @ P) - Sx @ (kin.K_x.T @ P)
    except np.linalg.LinAlgError:
        raise SingularityError("the regressor of (6): a singular matrix (Type-2 or leg singularity)") from None
    if not np.all(np.isfinite(S)):
        raise SingularityError("the regressor of (6) is not finite here (Type-2 singularity)")
    return S


def tree_columns(robot, params: ParameterSet, pdata, q, v, a):
    """(F (nv, p), f_fixed (nv,)): the tree forces per standard parameter and those of the fixed bodies."""
    Yt = pin.computeJointTorqueRegressor(robot.model, pdata, q, v, a)
    cols = [Yt[:, 10 * (j - 1):10 * j] for j in params.bodies]
    fixed = np.zeros(robot.model.nv)
    for j in params.fixed_bodies:
        fixed += Yt[:, 10 * (j - 1):10 * j] @ robot.model.inertias[j].toDynamicParameters()
    nv = robot.model.nv
    for kind in params.friction:
        for i in params.friction_dofs:
            c = np.zeros((nv, 1))
            c[i, 0] = np.sign(v[i]) if kind == "coulomb" else v[i]
            cols.append(c)
    # the friction of the joints that are not identified stays the model's (a known torque)
    known = np.ones(nv, dtype=bool)
    known[list(params.friction_dofs)] = False
    m = robot.model
    fk = np.zeros(nv)
    if "coulomb" in params.friction:
        fk += np.where(known, m.friction * np.sign(v), 0.0)
    else:
        fk += m.friction * np.sign(v)
    if "viscous" in params.friction:
        fk += np.where(known, m.damping * v, 0.0)
    else:
        fk += m.damping * v
    F = np.hstack(cols) if cols else np.zeros((nv, 0))
    return F, fixed + fk


def closed_loop_regressor(robot, data, q, v, a, params: ParameterSet, *, kin=None):
    """(Y (n, p), tau_known (n,)) with ``tau = Y pi + tau_known`` the inverse dynamic model (6).

    q (nq,) closed, v (nv,), a (nv,) a consistent closed state (:func:`parallel_ctc.dynamics.state_from_actuated`);
    ``tau_known`` holds the torques of the bodies and friction that are not identified (known from
    the model: zero for massless bodies). SingularityError where (6) is undefined.
    """
    kin = analyze(robot, data, q) if kin is None else kin
    S = actuation_map(robot, kin)
    F, f_known = tree_columns(robot, params, data.pin_data, np.asarray(q, float), np.asarray(v, float),
                              np.asarray(a, float))
    return S @ F, S @ f_known
