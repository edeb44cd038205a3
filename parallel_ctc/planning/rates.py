"""Platform rates: from the platform coordinates' time derivatives to the tree's velocity coordinates.

A plan gives x(t) and its derivatives; the dynamics take the tree's (q, v, a). For 1-DoF
platform joints the two agree; a free-flyer's velocity is Pinocchio's LOCAL twist.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..dynamics import state_from_platform

__all__ = ["platform_rates"]


def platform_rates(robot, x, xd, xdd):
    """Platform velocity and acceleration in the robot's velocity coordinates (v[idx_x], a[idx_x]).

    ``x``, ``xd``, ``xdd`` (n,) are the platform coordinates and their time derivatives. For
    1-DoF platform joints the rates are the derivatives themselves; for a free-flyer
    (x, y, z, roll, pitch, yaw) they are Pinocchio's LOCAL twist (R^T p', omega = J_rpy(rpy) rpy')
    and its time derivative (R^T p'' - omega x R^T p', J_rpy rpy'' + J_rpy' rpy').
    Returns two (n,) arrays.
    """
    x, xd, xdd = (np.asarray(a, dtype=float) for a in (x, xd, xdd))
    if not robot.free_flyer:
        return xd, xdd
    v = np.empty(robot.n)
    a = np.empty(robot.n)
    k = 0
    for i in robot.platform_joint_ids:
        j = robot.model.joints[i]
        if j.shortname() == "JointModelFreeFlyer":
            rpy, rpyd, rpydd = x[k + 3:k + 6], xd[k + 3:k + 6], xdd[k + 3:k + 6]
            R = pin.rpy.rpyToMatrix(*rpy)
            J = pin.rpy.computeRpyJacobian(rpy, pin.LOCAL)
            Jd = pin.rpy.computeRpyJacobianTimeDerivative(rpy, rpyd, pin.LOCAL)
            lin = R.T @ xd[k:k + 3]
            om = J @ rpyd
            v[k:k + 3], v[k + 3:k + 6] = lin, om
            a[k:k + 3] = R.T @ xdd[k:k + 3] - np.cross(om, lin)
            a[k + 3:k + 6] = J @ rpydd + Jd @ rpyd
            k += 6
        else:
            v[k:k + j.nv], a[k:k + j.nv] = xd[k:k + j.nv], xdd[k:k + j.nv]
            k += j.nv
    return v, a


def _state(robot, data, q, x, xd, xdd):
    """The tree velocity and acceleration (v, a) (nv,) at the closed q (nq,) of the platform jet (x, xd, xdd)."""
    vx, ax = platform_rates(robot, x, xd, xdd)
    return state_from_platform(robot, data, q, vx, ax)
