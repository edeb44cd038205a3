"""Seeds and identities for the search of every closed configuration (assembly and working modes).

The mode searches (:func:`~parallel_ctc.geometry.assembly_modes`, :func:`~parallel_ctc.geometry.working_modes`)
solve the closure from many random configurations: :func:`joint_range` gives each 1-DoF joint's
seeding range (degenerate joint limits treated as absent), ``_seeds`` draws the configurations,
and the platform keys (``_platform_key``, ``_key_distance``) tell two solutions apart by the
platform pose they put the platform at (angles times the characteristic length L).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

__all__ = ["joint_range"]


def _geometric_scale(robot) -> float:
    """A length bounding the mechanism's size (m): the sum of the joint placement offsets (cached).

    Used for the range of a prismatic coordinate whose limits the description does not give.
    """
    sc = robot.__dict__.get("_geometric_scale")
    if sc is None:
        m = robot.model
        sc = float(sum(np.linalg.norm(m.jointPlacements[i].translation) for i in range(1, m.njoints)))
        sc += float(sum(np.linalg.norm(f.placement.translation) for f in m.frames))
        sc = max(sc, robot.characteristic_length, 1e-3)
        robot._geometric_scale = sc
    return sc


def joint_range(robot, jid) -> tuple[float, float]:
    """Seeding range (lo, hi) of the 1-DoF joint ``jid``, with degenerate limits treated as absent.

    Descriptions often give no limits: Pinocchio then reads lower = upper = 0 (or +-inf,
    or +-1.8e308; :meth:`ParallelRobot.position_limits` says (-inf, inf) for all of these). A
    revolute joint with no usable limits ranges over [-pi, pi] (its
    coordinate is periodic, so a range wider than 2 pi is cut to 2 pi); a prismatic one
    over +-:func:`_geometric_scale`.
    """
    m = robot.model
    j = m.joints[jid]
    lo, hi = robot.position_limits(jid)
    prismatic = "JointModelP" in j.shortname() and "Planar" not in j.shortname()
    scale = _geometric_scale(robot)
    usable = math.isfinite(lo)
    if prismatic:
        if not usable or hi - lo > 1e3 * scale:
            return -scale, scale
        return lo, hi
    if not usable or hi - lo > 1e3:
        return -math.pi, math.pi
    return lo, min(hi, lo + 2 * math.pi)


def _platform_box(robot, workspace=True):
    """(lo, hi) (n,) box of platform coordinates for seeding: the workspace box if given (and
    ``workspace``), else the platform joints' ranges (:func:`joint_range`; a free-flyer:
    +-scale in position, +-pi in angles)."""
    if workspace and robot.workspace_lower is not None and robot.workspace_upper is not None:
        return robot.workspace_lower, robot.workspace_upper
    lo, hi = [], []
    scale = _geometric_scale(robot)
    for jid in robot.platform_joint_ids:
        j = robot.model.joints[jid]
        if j.nq == 1:
            a, b = joint_range(robot, jid)
            lo.append(a)
            hi.append(b)
        elif j.shortname() == "JointModelFreeFlyer":
            lo += [-scale] * 3 + [-math.pi] * 3
            hi += [scale] * 3 + [math.pi] * 3
        elif j.shortname() == "JointModelPlanar":
            lo += [-scale, -scale, -math.pi]
            hi += [scale, scale, math.pi]
        else:
            return None, None
    return np.array(lo), np.array(hi)


def _rotation_slots(robot, ids):
    """The joints of ``ids`` that :func:`_seeds` draws as rotations: ``(idx_q, kind)`` with kind
    ``"angle"`` for an unbounded revolute (Pinocchio's continuous joint, (cos, sin) of its angle)
    and ``"quaternion"`` for a spherical joint."""
    out = []
    for jid in ids:
        j = robot.model.joints[jid]
        name = j.shortname()
        if j.nq == 2 and j.nv == 1:  # JointModelRUBX..., RevoluteUnboundedUnaligned
            out.append((j.idx_q, "angle"))
        elif name == "JointModelSpherical":
            out.append((j.idx_q, "quaternion"))
    return out


def _seeds(robot, n_seeds, rng, which):
    """Random seed configurations: passive (and actuated, or platform) coordinates drawn
    uniformly in their ranges (:func:`joint_range`, :func:`_platform_box`): every 1-DoF
    joint over its range, an unbounded (continuous) revolute over [-pi, pi], a spherical
    joint over all orientations (a uniform random unit quaternion)."""
    model = robot.model
    base = robot.q_ref if robot.q_ref is not None else robot.neutral()
    ids = robot.passive_joint_ids + (robot.actuated_joint_ids if which == "igm" else ())
    ranges = [(model.joints[jid].idx_q, *joint_range(robot, jid)) for jid in ids if model.joints[jid].nq == 1]
    rotations = _rotation_slots(robot, ids)
    # platform seeds alternate between the workspace box and the wider joint ranges (modes
    # outside the workspace, e.g. the mirror image of a Gough-Stewart platform below its base)
    boxes = [_platform_box(robot), _platform_box(robot, workspace=False)] if which == "fgm" else [(None, None)]
    out = []
    for k in range(n_seeds):
        q = np.array(base)
        for iq, a, b in ranges:
            q[iq] = rng.uniform(a, b)
        for iq, kind in rotations:
            if kind == "angle":
                t = rng.uniform(-math.pi, math.pi)
                q[iq:iq + 2] = (math.cos(t), math.sin(t))
            else:
                u = rng.normal(size=4)
                q[iq:iq + 4] = u / np.linalg.norm(u)
        lo, hi = boxes[k % len(boxes)]
        if lo is not None:
            q = robot.set_platform(q, rng.uniform(lo, hi))
        out.append(q)
    return out


def _merge_tolerance(robot, tol):
    """Distance (m, angles times L) below which two closed configurations are one mode.

    Newton stops at a residual ``tol``; near a double root of the closure equations (a
    Type-2 singularity for the FGM) the distance to the root is then ~ sqrt(tol L), not
    tol: solutions closer than 10 sqrt(tol L) cannot be told apart by the solver.
    """
    return max(1e-7, 10.0 * math.sqrt(tol * robot.characteristic_length))


def _dedupe(robot, sols, key, tol=1e-7):
    """Solutions clustered by key distance (single linkage within ``tol``); the member with
    the smallest residual (first found on ties) represents each cluster."""
    keys = [key(q) for q in sols]
    labels = list(range(len(sols)))

    def find(i):
        while labels[i] != i:
            labels[i] = labels[labels[i]]
            i = labels[i]
        return i

    for i in range(len(sols)):
        for k in range(i):
            if _key_distance(robot, keys[i], keys[k]) <= tol:
                labels[find(i)] = find(k)
    groups: dict[int, list[int]] = {}
    for i in range(len(sols)):
        groups.setdefault(find(i), []).append(i)
    return [sols[min(g)] for g in sorted(groups.values(), key=min)]


def _pose_joint(robot) -> int | None:
    """The platform joint whose placement gives the platform pose: the deepest joint of the
    platform chain (the others support it); None when every platform coordinate is a translation
    of its own prismatic joint, where the coordinates are the pose (cached)."""
    jid = robot.__dict__.get("_pose_jid", -1)
    if jid == -1:
        jid = None
        if robot.free_flyer or np.any(robot.platform_is_rotation):
            model = robot.model
            jid = max(robot.platform_joint_ids, key=lambda i: len(model.supports[i]))
        robot._pose_jid = jid
    return jid


def _platform_key(robot, q):
    """A key identifying the platform pose of q, for deduplication.

    Where the platform has rotation coordinates (Euler angles, a planar angle, a free-flyer),
    the key is the pose of the platform chain's last joint: position (m) and the 9 entries of
    its rotation matrix, computed by forward kinematics, so that every coordinate triple of one
    rotation (theta and theta + 2 pi; (a, b, c) and (a + pi, pi - b, c + pi) of an Euler chain;
    a quaternion and its opposite) gives one key. A platform of translations only: its
    coordinates.
    """
    q = np.asarray(q, dtype=float)
    jid = _pose_joint(robot)
    if jid is None:
        return q[robot.idx_qx].copy()
    pdata = robot.__dict__.get("_key_pin_data")
    if pdata is None:
        pdata = robot._key_pin_data = robot.model.createData()
    pin.forwardKinematics(robot.model, pdata, q)
    M = pdata.oMi[jid]
    return np.concatenate([M.translation, M.rotation.ravel()])


def _key_distance(robot, k1, k2):
    """Max-norm distance of two platform keys (m): positions, and rotation-matrix entries times L."""
    d = np.abs(k1 - k2)
    if _pose_joint(robot) is not None:
        d[3:] *= robot.characteristic_length
    return float(np.max(d)) if d.size else 0.0


