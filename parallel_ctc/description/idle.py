"""Idle internal motions: passive joints that move while the actuators and the platform stay still.

Descriptions exported from CAD often carry them (a rod between two ball joints spinning about
its axis, coaxial revolutes welded at a cut). They are detected at load time from the null
space of the passive closure Jacobian K_d and, with ``idle: lock`` (the default), one joint per
motion is locked (:class:`IdleMotion`); a spin inside a spherical joint replaces that joint by
two revolutes normal to the spin. The joint locked is the one whose part in its motion stays
largest over closed poses spread over the workspace (:func:`_robust_pivots`). Each motion's
inertia z^T M_t z and the part of the passive joint forces along it are measured
(:func:`measure_idle`); a lock that is not negligible, or whose margin is small, is warned
(:class:`IdleMotionWarning`). With ``idle: keep`` nothing is locked (hotpath/python/idle.py
carries the motions through the kinematics and the dynamics).
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import ClosureError, DescriptionError, MobilityError
from ..geometry import closure_jacobian, solve_closure
from ..validation import bounded_repr
from .meshes import _rebuild_visual
from .tree import _map_configuration, _rebuild_model


#: relative generalised inertia (z^T M_t z / max diag M_t) above which a locked idle motion is not
#: negligible: ``idle: lock`` warns (:class:`IdleMotionWarning`) with the figures (1e-5)
INERTIA_RTOL = 1e-5
#: fraction of the passive joint forces along an idle motion above which a lock is not negligible (1e-4)
FORCE_RTOL = 1e-4
#: smallest part of a locked joint in its unit motion over the sampled workspace poses below which
#: ``idle: lock`` warns that the lock makes up a leg singularity nearby (0.05)
LOCK_MARGIN_TOL = 0.05


class IdleMotionWarning(UserWarning):
    """A locked idle motion carries inertia or joint forces: the locked dynamics is approximate."""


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
    #: generalised inertia z^T M_t z along the unit motion z at the reference (kg m^2 per rad^2, or kg)
    inertia: float = 0.0
    #: z^T M_t z over the largest diagonal entry of M_t (dimensionless; :data:`INERTIA_RTOL`)
    relative_inertia: float = 0.0
    #: largest |z^T f_d| / |f_d| over the sampled states: the part of the passive joint forces acting
    #: along the motion, which a lock absorbs (dimensionless; :data:`FORCE_RTOL`)
    force_fraction: float = 0.0
    #: smallest |component| of ``locked_joint`` in the unit motion over the sampled workspace poses
    #: (the lock's margin from a made-up leg singularity; nan for a spherical spin)
    lock_margin: float = float("nan")
    #: True with ``idle: keep`` (the motion is carried, nothing is locked; ``locked_joint`` is the
    #: joint a lock would take)
    kept: bool = False

    @property
    def negligible(self) -> bool:
        """True when the motion carries neither inertia nor force beyond INERTIA_RTOL / FORCE_RTOL."""
        return self.relative_inertia <= INERTIA_RTOL and self.force_fraction <= FORCE_RTOL

    def figures(self) -> str:
        """The inertia and force figures in one phrase (units included)."""
        return (f"z^T M z = {self.inertia:.3g} {'kg m^2' if self.unit == 'rad' else 'kg'} "
                f"({self.relative_inertia:.2e} of max diag M), {100 * self.force_fraction:.3g} % of the passive "
                "joint forces along it")

    def describe(self) -> str:
        if self.kept:
            return f"idle motion of [{', '.join(self.joints)}]: kept ({self.figures()})"
        if self.replaced_by:
            return (f"idle motion of [{', '.join(self.joints)}]: spin of spherical joint {self.locked_joint} locked at "
                    f"its closed orientation (replaced by revolutes {', '.join(self.replaced_by)})")
        margin = "" if self.lock_margin != self.lock_margin else f", lock margin {self.lock_margin:.2g}"
        return (f"idle motion of [{', '.join(self.joints)}]: locked {self.locked_joint} = "
                f"{self.locked_value:.6g} {self.unit} ({self.figures()}{margin})")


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
    margins = [float("nan")] * len(pivots)
    if pivots and not spins:
        far = _workspace_null_spaces(robot, q_ref, Zs[0].shape[1])
        pivots, margins = _robust_pivots(robot, pivots, Zs + far)
        R = np.linalg.solve(Zs[0].T[:, pivots], Zs[0].T)  # rows: 1 at their pivot, 0 at the others
    supports = _supports(R, pivots, Zs, robot.passive_joints_v, ypath)
    motions, lock_ids = _locked_motions(robot, q_ref, R, pivots, supports, margins)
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


def _workspace_null_spaces(robot, q_ref: np.ndarray, k: int, n: int = 12) -> list[np.ndarray]:
    """Null-space bases (m, k) of K_d at up to ``n`` closed poses spread over the workspace.

    Each pose is reached from the reference by moving the actuated coordinates by up to 0.8 rad
    (0.8 L for a prismatic one) in four steps, closing the passive and platform coordinates at each
    (the assembly mode of the reference). Poses where K_d has another null dimension than ``k``
    (a leg singularity of the unlocked mechanism) are left out.
    """
    data = robot.create_data()
    rng = np.random.default_rng(20261224)
    scale = np.where(robot.actuated_is_prismatic, 0.8 * robot.characteristic_length, 0.8)
    out = []
    for _ in range(2 * n):
        if len(out) == n:
            break
        step = rng.uniform(-1.0, 1.0, robot.n) * scale * rng.uniform(0.3, 1.0)
        q = np.array(q_ref)
        try:
            for t in (0.25, 0.5, 0.75, 1.0):
                q = robot.set_actuated(q, robot.actuated(q_ref) + t * step)
                q = solve_closure(robot, data, q, free="passive_platform", max_iter=60)
        except ClosureError:
            continue
        Z = _null_basis(closure_jacobian(robot, data, q)[:, robot.idx_d])
        if Z.shape[1] == k:
            out.append(Z)
    return out


def _pivot_margins(Zs: list[np.ndarray], pivots: list[int]) -> np.ndarray:
    """Per motion, the smallest component of its pivot in the unit motion over the samples Zs.

    With C = Z^T[:, pivots] (k, k) the motions split on the pivots are the rows of C^-1 Z^T; Z
    orthonormal makes the norm of row i that of C^-1's, so the pivot's part of unit motion i is
    1 / |row i of C^-1| (0 where C is singular: the lock would leave the motion free there).
    """
    worst = np.full(len(pivots), np.inf)
    for Z in Zs:
        C = Z.T[:, pivots]
        sv = np.linalg.svd(C, compute_uv=False)
        if sv[-1] < 1e-12 * max(sv[0], 1e-300):
            return np.zeros(len(pivots))
        worst = np.minimum(worst, 1.0 / np.linalg.norm(np.linalg.inv(C), axis=1))
    return worst


def _robust_pivots(robot, pivots: list[int], Zs: list[np.ndarray]) -> tuple[list[int], list[float]]:
    """Joints to lock chosen so that each one's part in its motion stays away from zero over the poses
    Zs (the reference's first), starting from the largest components at the reference and swapping
    one pivot at a time for another 1-DoF passive joint while the smallest margin grows."""
    one_dof = [c for c, i in enumerate(j for j in robot.passive_joint_ids for _ in range(robot.model.joints[j].nv))
               if robot.model.joints[i].nv == 1]
    best = list(pivots)
    score = float(_pivot_margins(Zs, best).min())
    for _ in range(2):
        improved = False
        for i in range(len(best)):
            for j in one_dof:
                if j in best:
                    continue
                trial = best[:i] + [j] + best[i + 1:]
                s = float(_pivot_margins(Zs, trial).min())
                if s > score + 1e-9:
                    best, score, improved = trial, s, True
        if not improved:
            break
    return best, [float(x) for x in _pivot_margins(Zs, best)]


def _locked_motions(robot, q_ref: np.ndarray, R: np.ndarray, pivots: list[int],
                    supports: list[set[int]], margins=None) -> tuple[list[IdleMotion], list[int]]:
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
        margin = float("nan") if margins is None else margins[i]
        motions.append(IdleMotion(tuple(names[j] for j in sup), tuple(float(r[j]) for j in sup), jname, value, unit,
                                  lock_margin=margin))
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


def _motion_rows(robot, motions) -> np.ndarray:
    """The unit motions (p, m) in the passive velocity coordinates, from their joints and directions."""
    names = list(robot.passive_joints_v)
    rows = np.zeros((len(motions), robot.m))
    for i, mo in enumerate(motions):
        for j, c in zip(mo.joints, mo.direction):
            rows[i, names.index(j)] = c
        rows[i] /= np.linalg.norm(rows[i])
    return rows


def _state_forces(robot, data, q: np.ndarray, xd: np.ndarray, xdd: np.ndarray) -> np.ndarray:
    """Tree forces f (nv,) at q with platform rates (xd, xdd) and the minimum-norm actuated and passive
    rates of K v = 0, K a + Kdot v = 0 (the idle rates and accelerations zero, as a lock has them)."""
    K = closure_jacobian(robot, data, q)
    other = np.concatenate([robot.idx_a, robot.idx_d])
    Kp = np.linalg.pinv(K[:, other], rcond=1e-10)
    v, a = np.zeros(robot.model.nv), np.zeros(robot.model.nv)
    v[robot.idx_x], a[robot.idx_x] = xd, xdd
    v[other] = -Kp @ (K[:, robot.idx_x] @ xd)
    gamma = robot.python_kernels.closure_drift(robot.python_workspace(data), q, v)
    a[other] = -Kp @ (K[:, robot.idx_x] @ xdd + gamma)
    m = robot.model
    return pin.rnea(m, data.pin_data, q, v, a) + m.friction * np.sign(v) + m.damping * v


def measure_idle(robot, q: np.ndarray, motions) -> list[IdleMotion]:
    """``motions`` with their inertia and force figures measured on the unlocked ``robot`` at closed q.

    For each unit motion z (nv,; its passive rates, zero elsewhere): ``inertia = z^T M_t z`` (crba
    at q; kg m^2 for a rotation), ``relative_inertia`` = that over max diag M_t, and
    ``force_fraction`` = max |z_d^T f_d| / |f_d| over five states at q (gravity alone, then four
    platform rates of 1 rad/s or L/s per unit, accelerations of 10 per unit, drawn at random):
    the part of the passive joint forces f_d acting along the motion, which a lock absorbs.
    """
    if not motions:
        return []
    data = robot.create_data()
    rows = _motion_rows(robot, motions)
    Mt = pin.crba(robot.model, data.pin_data, q)
    Mt = np.triu(Mt) + np.triu(Mt, 1).T
    Md = Mt[np.ix_(robot.idx_d, robot.idx_d)]
    inertia = np.einsum("ij,jk,ik->i", rows, Md, rows)
    top = float(np.max(np.diag(Mt))) if Mt.size else 1.0
    rng = np.random.default_rng(20261224)
    scale = np.where(robot.platform_is_rotation, 1.0, robot.characteristic_length)
    frac = np.zeros(len(motions))
    for k in range(5):
        xd = np.zeros(robot.n) if k == 0 else rng.uniform(-1.0, 1.0, robot.n) * scale
        xdd = np.zeros(robot.n) if k == 0 else 10.0 * rng.uniform(-1.0, 1.0, robot.n) * scale
        f_d = _state_forces(robot, data, q, xd, xdd)[robot.idx_d]
        norm = float(np.linalg.norm(f_d))
        if norm > 0.0:
            frac = np.maximum(frac, np.abs(rows @ f_d) / norm)
    return [dataclasses.replace(mo, inertia=float(max(i, 0.0)), relative_inertia=float(max(i, 0.0) / max(top, 1e-300)),
                                force_fraction=float(fr)) for mo, i, fr in zip(motions, inertia, frac)]


def warn_if_not_negligible(ypath: Path, motions) -> None:
    """With ``idle: lock``: one :class:`IdleMotionWarning` naming every locked motion that carries
    inertia or joint forces (above INERTIA_RTOL / FORCE_RTOL), with its figures, and one naming the
    motions whose locked joint's part falls below LOCK_MARGIN_TOL somewhere in the workspace."""
    weak = [mo for mo in motions if mo.lock_margin < LOCK_MARGIN_TOL]  # nan (spherical spins) compares False
    if weak:
        warnings.warn(
            f"{ypath.name}: no joint of idle motion(s) "
            + "; ".join(f"[{', '.join(mo.joints)}] (best {mo.locked_joint}: {mo.lock_margin:.2g})" for mo in weak)
            + f" keeps a part above {LOCK_MARGIN_TOL} of the motion at every sampled workspace pose: the locked "
            "tree has a leg singularity there that the mechanism has not; use 'idle: keep'",
            IdleMotionWarning, stacklevel=3)
    bad = [mo for mo in motions if not mo.negligible]
    if bad:
        warnings.warn(
            f"{ypath.name}: locking {len(bad)} idle motion(s) that are not negligible, so the locked dynamics is "
            "approximate: " + "; ".join(f"[{', '.join(mo.joints)}] locked at {mo.locked_joint}: {mo.figures()}"
                                        for mo in bad)
            + "; use 'idle: keep' for the exact dynamics", IdleMotionWarning, stacklevel=3)


def attach_unlocked(locked, unlocked, q_full: np.ndarray) -> None:
    """Keep the unlocked tree beside a locked robot (``idle: lock`` without replaced spherical joints),
    so that a leg singularity of the locked tree can be checked against the mechanism
    (:func:`unlocked_configuration`, :func:`parallel_ctc.kinematics.analyze`)."""
    src, dst = locked.model, unlocked.model
    pairs = []
    for i in range(1, src.njoints):
        j = dst.joints[dst.getJointId(src.names[i])]
        s = src.joints[i]
        pairs.append((j.idx_q, s.idx_q, s.nq))
    unlocked.q_ref = np.array(q_full)
    unlocked.q_ref.setflags(write=False)
    locked._unlocked = (unlocked, np.array(q_full), tuple(pairs))


def unlocked_configuration(locked, q: np.ndarray) -> np.ndarray:
    """q (nq,) of a locked robot in its unlocked tree: the locked joints at their locked values."""
    _, q_full, pairs = locked._unlocked
    out = q_full.copy()
    for d, s, nq in pairs:
        out[d:d + nq] = q[s:s + nq]
    return out
