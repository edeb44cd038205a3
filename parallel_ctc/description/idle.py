"""Idle internal motions: passive joints that move while the actuators and the platform stay still.

Descriptions exported from CAD often carry them (a rod between two ball joints spinning about
its axis, coaxial revolutes welded at a cut). They are detected at load time from the null
space of the passive closure Jacobian K_d and, with ``idle: lock`` (the default), one joint per
motion is locked (:class:`IdleMotion`); a spin inside a spherical joint replaces that joint by
two revolutes normal to the spin.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import ClosureError, DescriptionError, MobilityError
from ..geometry import closure_jacobian, solve_closure
from ..validation import bounded_repr
from .meshes import _rebuild_visual
from .tree import _map_configuration, _rebuild_model


@dataclass(frozen=True)
class IdleMotion:
    """An idle internal motion: passive joints that move while the actuated joints and the platform stay still.

    A rod with a ball joint (three revolutes in CAD exports) at each end spins about its
    axis; two coaxial revolutes welded at a cut turn together. ``joints`` are the passive
    joints that move in it (at one of the sampled closed configurations at least),
    ``direction`` their rates along it at the reference configuration (unit norm, rad/s
    or m/s per unit, pivot component positive), ``locked_joint`` the joint locked to
    remove it (the largest component) and ``locked_value`` its value there (rad or m).
    A spin inside a spherical joint (Gepetto's SPHERICAL) is removed by replacing that
    joint with two revolutes normal to the spin axis at its closed orientation
    (``replaced_by``; ``locked_value`` is then 0).
    """

    joints: tuple[str, ...]
    direction: tuple[float, ...]
    locked_joint: str
    locked_value: float
    unit: str = "rad"
    replaced_by: tuple[str, ...] = ()

    def describe(self) -> str:
        if self.replaced_by:
            return (f"idle motion of [{', '.join(self.joints)}]: spin of spherical joint {self.locked_joint} locked at "
                    f"its closed orientation (replaced by revolutes {', '.join(self.replaced_by)})")
        return (f"idle motion of [{', '.join(self.joints)}]: locked {self.locked_joint} = "
                f"{self.locked_value:.6g} {self.unit}")


def _null_basis(M: np.ndarray, rtol: float = 1e-8) -> np.ndarray:
    """Orthonormal basis (cols, k) of the null space of M, rank by relative singular values."""
    if M.shape[1] == 0:
        return np.zeros((0, 0))
    _, s, Vt = np.linalg.svd(M, full_matrices=True)
    top = s[0] if s.size else 0.0
    rank = int(np.sum(s > rtol * max(top, 1e-300))) if top > 0 else 0
    return Vt[rank:].T.copy()


def _pivot_split(Z: np.ndarray, allowed: np.ndarray) -> tuple[np.ndarray, list[int], np.ndarray]:
    """Split the null-space basis Z (m, k) into k motions, one locked coordinate each.

    Gauss-Jordan elimination of Z^T with full pivoting restricted to the ``allowed``
    columns (1-DoF joints): each pivot is the largest remaining component, so disjoint
    motions (two rods) come out separated, each with its own largest component as pivot.
    Returns the rows (p, m) (1 at their pivot, 0 at the other pivots), the pivots and the
    rows left without a pivot (motions with no 1-DoF component).
    """
    R = Z.T.copy()
    k = R.shape[0]
    rows_left = list(range(k))
    pivots: list[int] = [-1] * k
    for _ in range(k):
        sub = np.abs(R[np.ix_(rows_left, allowed)])
        if sub.size == 0 or sub.max() < 1e-6:
            break
        a, b = np.unravel_index(int(np.argmax(sub)), sub.shape)
        i, j = rows_left[a], int(allowed[b])
        R[i] /= R[i, j]
        for i2 in range(k):
            if i2 != i:
                R[i2] -= R[i2, j] * R[i]
        rows_left.remove(i)
        pivots[i] = j
    done = [i for i in range(k) if pivots[i] >= 0]
    return R[done], [pivots[i] for i in done], R[rows_left]


def _spherical_spins(robot, rest: np.ndarray) -> list[tuple[int, np.ndarray]] | None:
    """Split motions with no 1-DoF component into spins inside single spherical joints.

    Returns ``[(joint id, unit angular velocity (3,) in the joint's child frame)]``, or None
    when ``rest`` (r, m) is not spanned by motions each inside one spherical joint.
    """
    out = []
    col = 0
    for i in robot.passive_joint_ids:
        jm = robot.model.joints[i]
        cols = np.arange(col, col + jm.nv)
        col += jm.nv
        if jm.shortname() != "JointModelSpherical":
            continue
        other = np.setdiff1d(np.arange(rest.shape[1]), cols)
        C = _null_basis(rest[:, other].T) if other.size else np.eye(rest.shape[0])
        for c in C.T:
            w = c @ rest
            out.append((i, w[cols] / np.linalg.norm(w[cols])))
    return out if len(out) == rest.shape[0] else None


def _sample_closed(robot, data, q_ref, n: int, free: str, rng) -> list[np.ndarray]:
    """Up to ``n`` closed configurations near q_ref: actuated and passive coordinates perturbed, re-closed."""
    L = robot.characteristic_length
    scale = np.zeros(robot.model.nv)
    for ids in (robot.actuated_joint_ids, robot.passive_joint_ids):
        for i in ids:
            j = robot.model.joints[i]
            prism = "JointModelP" in j.shortname() and "Planar" not in j.shortname()
            scale[j.idx_v : j.idx_v + j.nv] = 0.1 * L if prism else 0.1
    out = []
    for _ in range(3 * n):
        if len(out) == n:
            break
        dv = rng.uniform(-1.0, 1.0, robot.model.nv) * scale
        for shrink in (1.0, 0.3, 0.1):
            try:
                q = solve_closure(robot, data, pin.integrate(robot.model, q_ref, shrink * dv), free=free, max_iter=80)
            except ClosureError:
                continue
            out.append(q)
            break
    return out


def _moving_joints(basis: np.ndarray, names, rel: float = 1e-6) -> list[str]:
    """The joints that move in the motions ``basis`` (rows: velocity coordinates named by
    ``names``; columns: motions): those with a component above ``rel`` times the largest,
    each named once, in the order of ``names``."""
    w = np.abs(basis).max(axis=1)
    return sorted({names[i] for i in np.flatnonzero(w > rel * w.max())}, key=list(names).index)


def _coupled_error(robot, ypath: Path, K: np.ndarray, idle: np.ndarray) -> MobilityError:
    """The MobilityError for motions left with the actuators locked that move the platform (not idle)."""
    cols = np.concatenate([robot.idx_d, robot.idx_x])
    W = _null_basis(K[:, cols])
    if idle.size:
        P = np.zeros((len(cols), idle.shape[1]))
        P[: robot.m] = idle
        W = W - P @ (P.T @ W)
    U, s, _ = np.linalg.svd(W, full_matrices=False) if W.size else (np.zeros((len(cols), 0)), np.zeros(0), None)
    U = U[:, s > 1e-6] if s.size else U
    names = list(robot.passive_joints_v) + list(robot.platform_coordinate_names_v)
    if U.shape[1]:
        moving = _moving_joints(U, names)
        return MobilityError(
            f"{ypath.name}: with the actuated joints locked the mechanism still moves ({U.shape[1]} DoF): "
            f"joints {bounded_repr(moving, 300)} move together with the platform, so this is not an idle motion; "
            "add closures or rows, or declare more actuated joints"
        )
    return MobilityError(
        f"{ypath.name}: mobility nv - rank(K) exceeds n = {robot.n}: with the platform fixed the actuated joints still move; "
        "check the closures and the actuated joints"
    )


def _find_idle(robot, ypath: Path, q_ref: np.ndarray) -> tuple[list[IdleMotion], list[int], list]:
    """Idle internal motions of ``robot`` (closed at q_ref): the passive null space of K.

    At q_ref and at a few perturbed closed configurations, the null space of K_d (K
    restricted to the passive columns: actuated and platform velocities fixed) is
    computed. Idle motions are the directions present at every sample; a motion present
    at some samples only, or a mobility beyond n + k, is a :class:`MobilityError` naming
    the joints. Returns the motions (with the joint to lock), the model joint ids to lock
    and the spins inside spherical joints (:func:`_spherical_spins`, replaced, not locked).
    """
    Zs = _passive_null_spaces(robot, ypath, q_ref)
    if Zs[0].shape[1] == 0:
        return [], [], []
    R, pivots, spins = _split_motions(robot, ypath, Zs[0])
    supports = _supports(R, pivots, Zs, robot.passive_joints_v, ypath)
    motions, lock_ids = _locked_motions(robot, q_ref, R, pivots, supports)
    for jid, w in spins:
        jname = robot.model.names[jid]
        keep = np.abs(w) > 1e-9
        motions.append(IdleMotion(tuple(f"{jname}[{c}]" for c in np.flatnonzero(keep)), tuple(float(x) for x in w[keep]),
                                  jname, 0.0, "rad", replaced_by=(f"{jname}_u", f"{jname}_v")))
    return motions, lock_ids, spins


def _passive_null_spaces(robot, ypath: Path, q_ref: np.ndarray) -> list[np.ndarray]:
    """Null-space bases of K_d at q_ref and at closed samples near it, of one dimension k at every sample
    and with no mobility beyond n + k (else a :class:`MobilityError` naming the joints)."""
    data = robot.create_data()
    rng = np.random.default_rng(20261216)
    samples = [q_ref] + _sample_closed(robot, data, q_ref, 3, "passive_platform", rng)
    if len(samples) < 3:
        raise ClosureError(
            f"{ypath.name}: could not close configurations near the reference to check the idle motions "
            f"({len(samples) - 1} of 3); move reference.platform away from the workspace boundary"
        )
    Ks = [closure_jacobian(robot, data, q).copy() for q in samples]
    Zs = [_null_basis(K[:, robot.idx_d]) for K in Ks]
    ks = [Z.shape[1] for Z in Zs]
    if len(set(ks)) > 1:
        Z = Zs[int(np.argmax(ks))]
        joints = _moving_joints(Z, robot.passive_joints_v)
        raise MobilityError(
            f"{ypath.name}: joints {bounded_repr(joints, 300)} move with the actuated joints and the platform still at some "
            f"sampled closed configurations but not at others (passive null-space dimensions {ks}): not an idle "
            "motion but a leg singularity or a motion coupled to the platform; move the reference away from it or fix "
            "the closures"
        )
    k = ks[0]
    for K, Z in zip(Ks, Zs):
        mob = robot.model.nv - int(np.linalg.matrix_rank(K, tol=1e-8 * max(np.linalg.norm(K, 2), 1e-300)))
        if mob > robot.n + k:
            raise _coupled_error(robot, ypath, K, Z)
    return Zs


def _split_motions(robot, ypath: Path, Z: np.ndarray) -> tuple[np.ndarray, list[int], list]:
    """The idle motions of basis Z split into motions with a 1-DoF joint to lock (rows R, pivots) and
    spins inside spherical joints; a motion in multi-DoF joints that is neither is a DescriptionError."""
    one_dof = np.array([robot.model.joints[i].nv == 1 for i in robot.passive_joint_ids for _ in
                        range(robot.model.joints[i].nv)])
    R, pivots, rest = _pivot_split(Z, np.flatnonzero(one_dof))
    spins = []
    if rest.shape[0]:
        spins = _spherical_spins(robot, rest)
        if spins is None:
            joints = _moving_joints(rest.T, robot.passive_joints_v)
            raise DescriptionError(
                f"{ypath.name}: an idle motion of joints {bounded_repr(joints, 300)} lies in multi-DoF joints only "
                "and not inside one spherical joint: locking whole joints cannot remove it; describe the ball "
                "joints as revolutes (or joint_type CARDAN) so that one of them can be locked"
            )
    return R, pivots, spins


def _supports(R: np.ndarray, pivots: list[int], Zs: list[np.ndarray], names, ypath: Path) -> list[set[int]]:
    """The passive coordinates each motion of R moves at one sample at least (Zs[1:] re-split on the same
    pivots); a MobilityError when locking the pivots does not remove the motions at some sample."""
    supports = [set(np.flatnonzero(np.abs(r) > 1e-6 * np.abs(r).max())) for r in R]
    for Z in Zs[1:] if pivots else ():
        C = Z.T[:, pivots]  # (k, p): p = k unless some motions are spherical spins
        sv = np.linalg.svd(C, compute_uv=False)
        if sv[-1] < 1e-8 * sv[0]:
            raise MobilityError(
                f"{ypath.name}: the idle motions of joints {[names[p] for p in pivots]} cannot be removed by locking "
                "those joints at every sampled configuration; describe the mechanism without the duplicated joints"
            )
        Rs = np.linalg.pinv(C) @ Z.T
        for i, r in enumerate(Rs):
            supports[i] |= set(np.flatnonzero(np.abs(r) > 1e-6 * np.abs(r).max()))
    return supports


def _locked_motions(robot, q_ref: np.ndarray, R: np.ndarray, pivots: list[int],
                    supports: list[set[int]]) -> tuple[list[IdleMotion], list[int]]:
    """One :class:`IdleMotion` per pivot, locked at its value in q_ref, and the joint ids to lock,
    in the order of the passive coordinates."""
    names = robot.passive_joints_v
    motions, lock_ids = [], []
    for i, p in enumerate(pivots):
        r = R[i] / np.linalg.norm(R[i])
        sup = sorted(supports[i])
        jname = names[p]
        jid = robot.model.getJointId(jname)
        jm = robot.model.joints[jid]
        qq = q_ref[jm.idx_q : jm.idx_q + jm.nq]
        value = float(np.arctan2(qq[1], qq[0])) if jm.nq == 2 else float(qq[0])  # continuous: (cos, sin)
        unit = "m" if "JointModelP" in jm.shortname() else "rad"
        motions.append(IdleMotion(tuple(names[j] for j in sup), tuple(float(r[j]) for j in sup), jname, value, unit))
        lock_ids.append(jid)
    order = np.argsort([robot.passive_joints_v.index(m.locked_joint) for m in motions])
    return [motions[i] for i in order], [lock_ids[i] for i in order]


def _lock_spherical_spins(model, q, spins, upath: Path, text: str | None, visual):
    """Replace each spherical joint of ``spins`` by two revolutes normal to its idle spin axis.

    The joint's closed orientation R (from q) moves into the placement, so the new revolutes
    (``<name>_u``, ``<name>_v``, axes a1, a2 with a1, a2, w orthonormal in the child frame)
    are 0 at the reference. Returns ``(model, q in it, visual)``.
    """
    replace = {}
    for jid, w in spins:
        jm = model.joints[jid]
        x, y, z, qw = q[jm.idx_q : jm.idx_q + 4]
        R = pin.Quaternion(qw, x, y, z).normalized().matrix()
        a1 = np.cross(w, [1.0, 0.0, 0.0] if abs(w[0]) < 0.9 else [0.0, 1.0, 0.0])
        a1 /= np.linalg.norm(a1)
        a2 = np.cross(w, a1)
        name = model.names[jid]
        replace[name] = [(f"{name}_u", pin.JointModelRevoluteUnaligned(*a1), pin.SE3(R, np.zeros(3))),
                         (f"{name}_v", pin.JointModelRevoluteUnaligned(*a2), pin.SE3.Identity())]
    new = _rebuild_model(model, replace)
    q_new = _map_configuration(model, q, new)
    return new, q_new, (_rebuild_visual(new, upath, text) if visual is not None else None)
