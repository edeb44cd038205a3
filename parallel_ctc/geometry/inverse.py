"""The inverse geometric model (IGM): the closed configurations with given platform coordinates.

For given platform coordinates x a parallel robot has several closed configurations, its
**working modes** (a leg's elbow up or down); :func:`working_mode` labels one by the sign of the
determinant of each leg's block of the closure Jacobian (constant while no Type-1 or leg
singularity is crossed). :func:`inverse_geometry` solves the IGM from a guess and, given a label,
returns the solution of that working mode; :func:`working_modes` finds one solution per label from
many seeds.
"""

from __future__ import annotations

import numpy as np

from ..errors import ClosureError, ConvergenceError
from ..validation import check_int
from ._legacy import data_second
from .closure import _check_vec, _close_platform, closure_jacobian, solve_closure
from .seeding import _seeds

__all__ = ["inverse_geometry", "working_mode", "working_modes"]


def _sign(x: float) -> int:
    return 1 if x > 0 else (-1 if x < 0 else 0)


def _label_columns(robot):
    """Per closure: the leg columns (v-indices) of its working-mode block, or None (cached).

    A joint that supports both closure frames (the platform, or frame 2's body, hanging from
    the leg: a CAD export's tree) moves them together: its column of the translation rows is
    ``w x (p1 - p2)``, zero at a closed configuration, so it is left out. What remains labels
    the closure when the block is square; otherwise the closure gets no label.
    """
    cols = robot.__dict__.get("_wm_cols")
    if cols is None:
        model = robot.model
        cols = []
        for c, rows in zip(robot.closures, robot.closure_rows):
            both = set()
            for i in model.supports[model.frames[c.frame2_id].parentJoint]:
                if i:
                    j = model.joints[i]
                    both.update(range(j.idx_v, j.idx_v + j.nv))
            own = [v for v in c.leg_joints if v not in both]
            cols.append(own if (len(own) == len(rows) and len(rows) > 0) else None)
        robot._wm_cols = cols
    return cols


def working_mode(robot, data, q, K=None) -> tuple[int, ...]:
    """Working-mode label: per closure with a square leg block, sign det(dPhi_i/d(leg joints)).

    For an RR leg of a planar robot this is the elbow orientation (sign of sin of the
    distal angle). Constant as long as no leg (Type-1 or leg) singularity is crossed.
    Joints that move both frames of a closure are not part of its block (see
    :func:`_label_columns`): a leg whose block is degenerate by structure gets no label,
    rather than the sign of a determinant of rounding errors (~1e-18).
    """
    if K is None:
        K = closure_jacobian(robot, data, q)
    out = []
    for rows, cols in zip(robot.closure_rows, _label_columns(robot)):
        if cols is not None:
            out.append(_sign(float(np.linalg.det(K[np.ix_(rows, cols)]))))
    return tuple(out)


_label = working_mode  # inverse_geometry's keyword ``working_mode`` hides the function there


def inverse_geometry(robot, data, x, guess=None, *, working_mode=None, tol=1e-11, max_iter=60):
    """Inverse geometric model: the closed configuration q (nq,) with platform coordinates x.

    ``guess`` defaults to the reference configuration (the reference working mode).
    ``working_mode``: a label of :func:`working_mode` (tuple of +1/-1 per leg); the
    solution with that label is returned (searched among :func:`working_modes`).
    """
    x = _check_vec(x, robot.n, "platform coordinates x")
    try:
        q = _close_platform(robot, data, x, guess, tol=tol, max_iter=max_iter)
    except ConvergenceError:
        if working_mode is None:
            raise
        q = None
    if working_mode is None:
        return q
    working_mode = tuple(int(s) for s in working_mode)
    if q is not None and _label(robot, data, q) == working_mode:
        return q
    for sol in working_modes(robot, None, x):
        if _label(robot, data, sol) == working_mode:
            return sol
    raise ClosureError(
        f"no solution in working mode {working_mode} for platform coordinates {x.tolist()}; "
        f"available: {[_label(robot, data, s) for s in working_modes(robot, None, x)]}"
    )


@data_second
def working_modes(robot, data, x, *, n_seeds=64, seed=0, tol=1e-11):
    """All distinct IGM solutions for platform coordinates x, one per working-mode label (``data``: the
    robot's data, or None for a fresh one)."""
    x = _check_vec(x, robot.n, "platform coordinates x")
    n_seeds = check_int("n_seeds", n_seeds, 0, 100000)
    seed = check_int("seed", seed, 0)
    data = robot.create_data() if data is None else data
    rng = np.random.default_rng(seed)
    starts = ([robot.q_ref] if robot.q_ref is not None else []) + _seeds(robot, n_seeds, rng, "igm")
    by_label = {}
    for q0 in starts:
        try:
            q = solve_closure(robot, data, robot.set_platform(q0, x), "actuated_passive", tol=tol, max_iter=80)
        except ConvergenceError:
            continue
        lab = working_mode(robot, data, q)
        by_label.setdefault(lab, q)
    return [by_label[k] for k in sorted(by_label, reverse=True)]
