"""Editing the virtual tree's Pinocchio model: joints replaced by chains, configurations carried over.

Used by the Gepetto joint conversions (:mod:`.gepetto`) and by the locking of idle spins inside
spherical joints (:mod:`.idle`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

#: per-q and per-v model attributes an unchanged joint keeps through :func:`_rebuild_model`
_PER_Q = ("lowerPositionLimit", "upperPositionLimit", "positionLimitMargin")
_PER_V = ("lowerEffortLimit", "upperEffortLimit", "lowerVelocityLimit", "upperVelocityLimit",
          "lowerDryFrictionLimit", "upperDryFrictionLimit", "damping", "armature", "rotorInertia", "rotorGearRatio")


def _rebuild_model(model, replace: dict[str, list]):
    """A copy of ``model`` in which each joint named in ``replace`` becomes a chain of joints.

    ``replace[name]`` is a list of ``(new name, JointModel, placement)``: the first placement
    is composed after the joint's own placement, the body (inertia) and every frame of the
    joint move to the last joint of the chain. Unchanged joints keep their limits, friction
    and damping. Returns the new model.
    """
    new = pin.Model()
    new.name = model.name
    new.gravity = model.gravity
    carried = {0: 0}  # old joint id -> new joint id that carries its body
    kept = []  # (old id, new id) of joints whose model is unchanged
    for i in range(1, model.njoints):
        name, jm, place = model.names[i], model.joints[i], model.jointPlacements[i]
        parent = carried[model.parents[i]]
        chain = replace.get(name)
        if chain:
            nid, M = parent, place
            for new_name, new_jm, placement in chain:
                nid = new.addJoint(nid, new_jm, M * placement, new_name)
                M = pin.SE3.Identity()
        else:
            nid = new.addJoint(parent, jm, place, name)
            kept.append((i, nid))
        new.appendBodyToJoint(nid, model.inertias[i], pin.SE3.Identity())
        carried[i] = nid
    for attr in _PER_Q + _PER_V:
        try:
            src, dst = np.array(getattr(model, attr)), np.array(getattr(new, attr))
        except AttributeError:  # pragma: no cover - attribute absent in this Pinocchio
            continue
        for i, nid in kept:
            a, b = model.joints[i], new.joints[nid]
            if attr in _PER_Q:
                dst[b.idx_q : b.idx_q + b.nq] = src[a.idx_q : a.idx_q + a.nq]
            else:
                dst[b.idx_v : b.idx_v + b.nv] = src[a.idx_v : a.idx_v + a.nv]
        try:
            setattr(new, attr, dst)
        except Exception:  # pragma: no cover - read-only alias
            pass
    frame_ids = {0: 0}
    for fid in range(1, len(model.frames)):
        f = model.frames[fid]
        nf = pin.Frame(f.name, carried[f.parentJoint], frame_ids.get(f.parentFrame, 0), f.placement, f.type, f.inertia)
        frame_ids[fid] = new.addFrame(nf, False)
    return new


def _map_configuration(src_model, q, dst_model) -> np.ndarray:
    """q of ``src_model`` expressed in ``dst_model`` (joints matched by name; locked ones dropped)."""
    out = pin.neutral(dst_model)
    for i in range(1, dst_model.njoints):
        j = dst_model.joints[i]
        if not src_model.existJointName(dst_model.names[i]):
            continue  # a joint that replaces a locked spherical spin: 0 at the reference
        s = src_model.joints[src_model.getJointId(dst_model.names[i])]
        out[j.idx_q : j.idx_q + j.nq] = q[s.idx_q : s.idx_q + s.nq]
    return out

