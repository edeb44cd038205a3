"""Pinocchio's rigid constraint models of a robot's loop closures, for ``pin.constraintDynamics``
(the simulation plant, :class:`~parallel_ctc.simulation.Plant`). Re-exported by
:mod:`parallel_ctc.dynamics`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .errors import DescriptionError

__all__ = ["pinocchio_constraints"]


def _check_weldable(robot) -> None:
    """DescriptionError for a frame closure whose dropped rotation rows are not identically zero.

    Pinocchio's CONTACT_6D welds all six rows; a partial rotation set (a 5-DoF tool free
    to spin about its axis) leaves a nonzero residual rotation in the dropped rows, which a
    weld would forbid. Dropped rows that vanish at the reference (the out-of-plane rows of
    a planar loop) are redundant, not wrong, and accepted.
    """
    if robot.q_ref is None:
        return
    d = robot.model.createData()
    pin.framesForwardKinematics(robot.model, d, robot.q_ref)
    for c in robot.closures:
        if c.kind != "frame" or len(c.rows) == 6:
            continue
        M1, M2 = d.oMf[c.frame1_id], d.oMf[c.frame2_id]
        full = np.concatenate([M1.translation - M2.translation, pin.log3(M2.rotation.T @ M1.rotation)])
        dropped = [r for r in range(6) if r not in c.rows]
        worst = float(np.abs(full[dropped]).max())
        if worst > 1e-9:
            names = ["x", "y", "z", "rx", "ry", "rz"]
            raise DescriptionError(
                f"closure '{c.name}' keeps rows {[names[r] for r in c.rows]} and its dropped rows "
                f"{[names[r] for r in dropped]} are not zero at the reference ({worst:.2e}): a partial rotation "
                "set, which Pinocchio's rigid constraints (CONTACT_6D, no row mask) cannot simulate; the "
                "kinematic and dynamic models are valid, the rigid plant is not available for this robot"
            )


def pinocchio_constraints(robot, model=None):
    """Rigid constraint models/datas of the closures for ``pin.constraintDynamics``.

    Point closures are CONTACT_3D, frame closures CONTACT_6D, both LOCAL_WORLD_ALIGNED
    between the two closure frames. (Pinocchio has no row mask: the out-of-plane rows of
    a planar robot are kept and are redundant; use proximal settings with mu > 0.)
    Returns (StdVec_RigidConstraintModel, StdVec_RigidConstraintData).
    """
    model = robot.model if model is None else model
    _check_weldable(robot)
    cms = pin.StdVec_RigidConstraintModel()
    for c in robot.closures:
        f1, f2 = model.frames[c.frame1_id], model.frames[c.frame2_id]
        ct = pin.ContactType.CONTACT_3D if c.kind == "point" else pin.ContactType.CONTACT_6D
        ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED if c.kind == "point" else pin.ReferenceFrame.LOCAL
        cms.append(pin.RigidConstraintModel(ct, model, f1.parentJoint, f1.placement, f2.parentJoint, f2.placement, ref))
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    return cms, cds
