"""The Type-2 locus (``delta = 0``) of a planar robot's workspace slice, contoured on a grid."""

from __future__ import annotations

import weakref

import numpy as np
import pinocchio as pin
from contourpy import contour_generator

from ..errors import ClosureError, InvalidInputError
from ..geometry import inverse_geometry, solve_closure, working_mode
from ..kinematics import analyze

#: the eight neighbours of a grid point, in the order the grid is grown
_NEIGHBOURS = ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (-1, -1), (1, -1), (-1, 1))
#: how many times a grid point that fails to close is retried (from another solved neighbour)
_ATTEMPTS = 4


def _is_planar(robot) -> bool:
    """A planar robot: no free-flyer and every closure keeps only in-plane rows (x, y, rz)."""
    if robot.free_flyer:
        return False
    for c in robot.closures:
        allowed = {0, 1} if c.kind == "point" else {0, 1, 5}
        if not set(c.rows) <= allowed:
            return False
    return int(np.sum(~robot.platform_is_rotation)) == 2


#: robot -> {(slice, resolution): locus}: memoised loci, forgotten with their robot
_LOCI: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _cached_locus(robot, x, resolution):
    """type2_locus memoised per robot (immutable: its locus never changes) for a slice and a resolution."""
    cache = _LOCI.setdefault(robot, {})
    # the slice depends only on the non-translational coordinates (the grid spans the others)
    rot = None if x is None else tuple(np.round(np.asarray(x, dtype=float)[robot.platform_is_rotation], 12))
    key = (rot, int(resolution))
    if key not in cache:
        cache[key] = type2_locus(robot, x, resolution=resolution, data=robot.create_data())
    return [seg.copy() for seg in cache[key]]


def type2_locus(robot, x_shown=None, *, resolution: int = 61, data=None) -> list[np.ndarray]:
    """Type-2 locus (``delta = 0``) of the planar workspace slice through ``x_shown``.

    The two translational platform coordinates span a grid of ``resolution`` x
    ``resolution`` points over the robot's workspace box (YAML ``workspace``); the other
    platform coordinates (e.g. the 3-RRR's theta) are held at their values in
    ``x_shown`` (default: the reference pose). Each grid point is closed with the IGM,
    warm-started from a solved neighbour, and kept only if it is in the reference
    working mode; ``delta`` is contoured at level 0 with matplotlib's contour generator
    (contourpy). Points where the IGM fails are masked, so the workspace boundary
    (a Type-1 locus, where delta also tends to 0 without changing sign) is not drawn.

    Returns a list of polylines (k, 3) of platform-point positions in the world frame (m).
    Only for planar robots (see :func:`_is_planar`); raises InvalidInputError otherwise.
    """
    if not _is_planar(robot):
        raise InvalidInputError(f"robot '{robot.name}' is not planar; the Type-2 locus slice is drawn for planar robots only")
    if robot.workspace_lower is None or robot.workspace_upper is None:
        raise InvalidInputError(f"robot '{robot.name}' has no 'workspace' box in its closure file; add workspace.lower/upper")
    data = data or robot.create_data()
    x0 = robot.platform_coordinates(robot.q_ref) if x_shown is None else np.asarray(x_shown, dtype=float).copy()
    trans = np.flatnonzero(~robot.platform_is_rotation)
    i0, i1 = int(trans[0]), int(trans[1])
    lo, hi = robot.workspace_lower, robot.workspace_upper
    g0 = np.linspace(lo[i0], hi[i0], resolution)
    g1 = np.linspace(lo[i1], hi[i1], resolution)
    delta, world = _slice_grid(robot, data, x0, x_shown is not None, (i0, i1), (g0, g1))
    z = np.ma.masked_invalid(delta)
    lines = contour_generator(g0, g1, z).lines(0.0)
    out = []
    for ln in lines:
        if len(ln) < 2:
            continue
        out.append(np.array([_bilinear(world, g0, g1, u, v) for u, v in ln]))
    return [p for p in out if np.all(np.isfinite(p))]


def _slice_grid(robot, data, x0, shown, coords, axes, beta=None, qa=None):
    """delta and the world platform point on the grid ``axes`` (g0, g1) of platform coordinates ``coords``
    (i0, i1), the others at ``x0``: NaN where the IGM fails or leaves the reference working mode.
    ``beta``: an array (len(g1), len(g0)) that receives the Type-1 proximity of each solved point;
    ``qa``: an array (len(g1), len(g0), n) that receives its actuated joint positions (rad or m).

    Grown outward (breadth first) from the grid point nearest to the reference pose, every point
    warm-started from an already solved neighbour; a point that fails from one neighbour is
    retried from the others. Arrays indexed [row j (coordinate i1), column i (i0)].
    """
    (i0, i1), (g0, g1) = coords, axes
    resolution = len(g0)
    if len(g1) != resolution:
        raise InvalidInputError(f"the slice grid must be square, got {len(g0)} x {len(g1)} points")
    q_ref = robot.q_ref
    mode_ref = working_mode(robot, data, q_ref)
    delta = np.full((resolution, resolution), np.nan)
    world = np.full((resolution, resolution, 3), np.nan)
    sols: dict[tuple[int, int], np.ndarray] = {}
    plat_jid = robot.platform_joint_ids[-1]

    def solve(j, i, guess):
        x = x0.copy()
        x[i0], x[i1] = g0[i], g1[j]
        try:
            q = solve_closure(robot, data, robot.set_platform(guess, x), "actuated_passive", tol=1e-10, max_iter=30)
        except ClosureError:
            return False
        if working_mode(robot, data, q) != mode_ref:
            return False
        sols[(j, i)] = q
        rep = analyze(robot, data, q)
        delta[j, i] = rep.delta
        if beta is not None:
            beta[j, i] = rep.beta
        if qa is not None:
            qa[j, i] = robot.actuated(q)
        pin.forwardKinematics(robot.model, data.pin_data, q)
        world[j, i] = data.pin_data.oMi[plat_jid].translation
        return True

    x_ref = robot.platform_coordinates(q_ref)
    start = (int(np.argmin(np.abs(g1 - x_ref[i1]))), int(np.argmin(np.abs(g0 - x_ref[i0]))))
    guess0 = robot.set_platform(q_ref, x0)
    if shown and not np.allclose(x0, x_ref):
        try:
            guess0 = inverse_geometry(robot, data, x0, guess=q_ref)
        except ClosureError:
            pass
    queue = []
    if solve(*start, guess0):
        queue.append(start)
    attempts = {start: _ATTEMPTS}
    while queue:
        nxt = []
        for (j, i) in queue:
            for dj, di in _NEIGHBOURS:
                jj, ii = j + dj, i + di
                if 0 <= jj < resolution and 0 <= ii < resolution and (jj, ii) not in sols and attempts.get((jj, ii), 0) < _ATTEMPTS:
                    attempts[(jj, ii)] = attempts.get((jj, ii), 0) + 1
                    if solve(jj, ii, sols[(j, i)]):
                        nxt.append((jj, ii))
        queue = nxt
    return delta, world


def _bilinear(world, g0, g1, u, v):
    """World position at platform coordinates (u, v) by bilinear interpolation of the grid."""
    n0, n1 = len(g0), len(g1)
    fi = np.clip((u - g0[0]) / (g0[1] - g0[0]), 0, n0 - 1 - 1e-9)
    fj = np.clip((v - g1[0]) / (g1[1] - g1[0]), 0, n1 - 1 - 1e-9)
    i, j = int(fi), int(fj)
    a, b = fi - i, fj - j
    corners = [(j, i, (1 - a) * (1 - b)), (j, i + 1, a * (1 - b)), (j + 1, i, (1 - a) * b), (j + 1, i + 1, a * b)]
    acc, wsum = np.zeros(3), 0.0
    for jj, ii, w in corners:
        p = world[jj, ii]
        if w > 0 and np.all(np.isfinite(p)):
            acc += w * p
            wsum += w
    return acc / wsum if wsum > 0 else np.full(3, np.nan)
