"""The wrench form of the crossing conditions: criterion (9) and its two derivatives where c_x is not zero.

Where the legs are massive or gravity acts on the platform, phi = t_s^T w_p, phi' and phi''
at a crossing are nonlinear in the jet (x, xd, xdd, jerk, snap) there. For a given crossing
velocity the jet that zeroes them is found by three one-dimensional solves
(:func:`_crossing_jet`); the programme is solved with that jet fixed and the velocity free,
and the two repeated until the crossing velocities settle (:func:`_solve_wrench`).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import PlanningError
from ..kinematics import analyze
from .criterion import CRITERION_STEP, _criterion_jet, _interval_around, _phi0
from .qp import solve_qp, stack_rows

def _crossing_jet(robot, data, x_c, v, q_c, t_ref, h, scale, u, corridor):
    """The acceleration, jerk and snap (3, n) at a crossing with velocity ``v`` that make phi, phi' and
    phi'' vanish (wrench form), each along d = S^-1 P S^-1 M^T t_s, with S the coordinate weights of
    the cost and P = u u^T + c^2 (I - u u^T) (u the unit direction of the path through the crossing in
    scaled coordinates, c the corridor): the least-cost direction in a metric where moving across the
    path costs 1 / c^2 times more than along it (the corridor is c times the length wide).

    phi is affine in xdd at fixed (x, xd), phi' in the jerk at fixed (x, xd, xdd), phi'' in the snap
    at fixed lower derivatives, all with the coefficient M^T t_s = dphi / dxdd: three one-dimensional
    solves in turn give the jet (a second pass removes what the finite differences in time of phi'
    and phi'' see of the higher derivatives). d is the least-cost direction for phi = 0 in the
    metric of the cost.
    """
    n = len(x_c)
    jet = np.zeros((4, n))
    jet[0] = v
    f0 = _phi0(robot, data, x_c, jet, q_c, t_ref)
    grad = np.empty(n)
    for j in range(n):  # exact: phi is affine in xdd
        jp = jet.copy()
        jp[1, j] = 1.0
        grad[j] = _phi0(robot, data, x_c, jp, q_c, t_ref) - f0
    g_s = grad / scale
    P = np.outer(u, u) + corridor**2 * (np.eye(n) - np.outer(u, u))
    d = (P @ g_s) / scale
    gd = float(grad @ d)
    if not gd > 0:
        raise PlanningError("the criterion (9) does not depend on the platform acceleration at this crossing "
                            "(M^T t_s = 0): the motion cannot make it vanish", limit="criterion")
    d = d / math.sqrt(gd)
    for _ in range(2):
        for k in (1, 2, 3):  # xdd for phi, the jerk for phi', the snap for phi''
            phi = _criterion_jet(robot, data, x_c, jet, q_c, t_ref, h)[k - 1]
            jp = jet.copy()
            jp[k] += d
            slope = _criterion_jet(robot, data, x_c, jp, q_c, t_ref, h)[k - 1] - phi
            if slope == 0.0:
                raise PlanningError("the criterion (9) at a crossing does not respond to the motion", limit="criterion")
            jet[k] -= (phi / slope) * d
    return jet[1:]


def _solve_wrench(robot, data, prog, plan, z, C, lo, hi, max_iter=8, velocities=None):
    """The wrench form: at each crossing the jet that zeroes phi, phi', phi'' for the current crossing
    velocity (:func:`_crossing_jet`), the programme solved with that jet fixed and the velocity free,
    repeated until the crossing velocities settle; then once more with the velocities fixed at
    their last value, so that the jet and the velocity at each crossing are consistent. With
    ``velocities`` (one (n,) per crossing), the programme with those crossing velocities and their jets."""
    A0, b0 = prog.equalities(crossing_rows=False)
    cross = [w for w in prog.wps if w.kind == "cross"]
    E = [prog.jet_rows(w.t, [1]) for w in cross]
    R = [prog.jet_rows(w.t, [2, 3, 4]) for w in cross]
    qc = [plan.configuration_at(w.t, data) for w in cross]
    ref = [analyze(robot, data, q).t_s for q in qc]
    hs = [CRITERION_STEP * _interval_around(prog.times, w.t) for w in cross]
    vscale = max(prog._path_scale(), 1e-9) / max(prog.times[-1] - prog.times[0], 1e-9)
    idx = [i for i, w in enumerate(prog.wps) if w.kind == "cross"]
    us = []
    for i in idx:  # direction of the path through the crossing (scaled), from its neighbours
        dd = prog.scale * (prog.X[i + 1] - prog.X[i - 1])
        us.append(dd / max(float(np.linalg.norm(dd)), 1e-300))

    def solve(vel, fix_velocity):
        rows, rhs = [A0], [b0]
        for c, w in enumerate(cross):
            jet = _crossing_jet(robot, data, np.asarray(w.x), vel[c], qc[c], ref[c], hs[c], prog.scale, us[c],
                                prog.corridor)
            rows.append(R[c])
            rhs.append(jet.ravel())
            if fix_velocity and w.velocity is None:
                rows.append(E[c])
                rhs.append(vel[c])
        return solve_qp(prog.H, None, stack_rows(rows, prog.nz), np.concatenate(rhs), C, lo, hi, blocks=prog.blocks,
                        what="the wrench-form plan (criterion (9) and its derivatives at the crossings)")

    if velocities is not None:
        return solve([np.asarray(v, dtype=float) for v in velocities], True)
    vel = [E[c] @ z for c in range(len(cross))]
    for _ in range(max_iter):
        z = solve(vel, False)
        new = [E[c] @ z for c in range(len(cross))]
        change = max(float(np.max(np.abs((a - b) * prog.scale))) for a, b in zip(new, vel))
        vel = new
        if change < 1e-6 * vscale:
            break
    return solve(vel, True)
