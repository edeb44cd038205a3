"""Crossing points on the Type-2 locus: the singular point on a line, the snapping of crossing waypoints."""

from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidInputError, ParallelCtcError, PlanningError
from ..geometry import continuation, inverse_geometry
from ..kinematics import analyze
from .trajectory import Waypoint

__all__ = ["find_singularity_on_line"]


def find_singularity_on_line(robot, data, x_near, direction, *, span=0.02, q_guess=None, samples=41):
    """The Type-2 point on the line x_near + s * direction closest to x_near (root of delta).

    Samples delta at ``samples`` points of s in [-span, span] (units of x), walking outwards
    from s = 0 by IGM continuation (so the working mode of ``q_guess`` is kept); samples out
    of reach are skipped (a sign change is only accepted between two reachable neighbours),
    and the bracket nearest to s = 0 is refined by bisection. Raises
    :class:`~parallel_ctc.errors.PlanningError` when no sign change is found.
    """
    d = np.asarray(direction, dtype=float)
    nd = float(np.linalg.norm(d))
    if not nd > 0 or not np.isfinite(nd):
        raise InvalidInputError(f"direction must be a nonzero finite vector, got {_fmt(direction)}")
    d = d / nd
    x0 = np.asarray(x_near, dtype=float)
    samples = max(3, int(samples) | 1)
    ss = np.linspace(-span, span, samples)
    mid = samples // 2
    vals = np.full(samples, np.nan)
    qs = [None] * samples

    def solve(s, guess):
        try:
            q = inverse_geometry(robot, data, x0 + s * d, guess)
            return q, analyze(robot, data, q).delta
        except ParallelCtcError:
            return None, math.nan

    start = q_guess
    q_mid, vals[mid] = solve(0.0, start)
    qs[mid] = q_mid
    for step in (1, -1):  # outwards from s = 0, each side from the last reachable sample
        guess = q_mid if q_mid is not None else start
        for i in range(mid + step, samples if step > 0 else -1, step):
            q, vals[i] = solve(ss[i], guess)
            qs[i] = q
            if q is not None:
                guess = q
    ok = np.isfinite(vals)
    pair = ok[:-1] & ok[1:] & (np.sign(vals[:-1]) * np.sign(vals[1:]) <= 0)
    idx = np.flatnonzero(pair)
    if len(idx) == 0:
        reach = f"{int(ok.sum())} of {samples} samples reachable"
        raise PlanningError(f"no Type-2 singularity within {span:g} of {_fmt(x0)} along {_fmt(d)} ({reach}): delta keeps "
                            "its sign there; put the 'cross' waypoint nearer the singular locus", limit="crossings")
    k = idx[np.argmin(np.minimum(np.abs(ss[idx]), np.abs(ss[idx + 1])))]
    a, b = ss[k], ss[k + 1]
    fa, qa = vals[k], qs[k]
    if fa == 0.0:
        return x0 + a * d
    if vals[k + 1] == 0.0:
        return x0 + b * d
    for _ in range(60):
        m = 0.5 * (a + b)
        qm, fm = solve(m, qa)
        if qm is None:
            break
        if fm == 0.0:
            a = b = m
            break
        if np.sign(fm) == np.sign(fa):
            a, fa, qa = m, fm, qm
        else:
            b = m
    return x0 + 0.5 * (a + b) * d


def _snap(robot, data, wps, q_start):
    """Each crossing waypoint moved onto the nearest Type-2 point along the line joining its neighbours."""
    new = []
    for k, w in enumerate(wps):
        if w.kind == "cross":
            direction = np.asarray(wps[k + 1].x) - np.asarray(wps[k - 1].x)
            if np.linalg.norm(direction) == 0:
                direction = np.asarray(w.x) - np.asarray(wps[k - 1].x)
            if np.linalg.norm(direction) == 0:
                raise InvalidInputError(f"waypoint #{k + 1} (cross, t = {w.t:g} s) is at the same point as its "
                                        "neighbours: a crossing needs a motion through it")
            path = np.array([np.asarray(v.x) for v in wps[:k]] + [np.asarray(w.x)])
            dense = np.vstack([np.linspace(path[i], path[i + 1], 15) for i in range(len(path) - 1)])
            q_near = continuation(robot, data, dense, q_start, kind="igm")[-1]
            try:
                xs = find_singularity_on_line(robot, data, w.x, direction, q_guess=q_near)
            except PlanningError as exc:
                raise PlanningError(f"waypoint #{k + 1} (cross, t = {w.t:g} s, x = {_fmt(w.x)}): {exc}",
                                    limit="crossings") from None
            _check_between(k, wps, xs)
            w = Waypoint(w.t, xs, "cross", w.velocity)
        new.append(w)
    return new


def _fmt(x) -> str:
    """A point (its first 8 entries) for a message: [0.1, 0.0844926, ...]."""
    return "[" + ", ".join(f"{v:.6g}" for v in np.asarray(x, dtype=float).ravel()[:8]) + "]"


def _check_between(k, wps, xs):
    """Refuse a snapped crossing point ``xs`` of waypoint index ``k`` that is not strictly between
    its neighbours (projection on the line joining them outside (0, 1))."""
    a, b = np.asarray(wps[k - 1].x, dtype=float), np.asarray(wps[k + 1].x, dtype=float)
    d = b - a
    dd = float(d @ d)
    s = float((np.asarray(xs) - a) @ d / dd) if dd > 0 else math.nan
    if not 0.0 < s < 1.0:
        where = "before" if s <= 0 else "beyond"
        nb = k if s <= 0 else k + 2
        raise PlanningError(
            f"waypoint #{k + 1} (cross, t = {wps[k].t:g} s, x = {_fmt(wps[k].x)}): the nearest Type-2 point "
            f"{_fmt(xs)} is not between its neighbours #{k} {_fmt(a)} and #{k + 2} {_fmt(b)} "
            f"(it lies {where} #{nb}); move the crossing waypoint or its neighbours so that the locus "
            "is crossed between them", limit="crossings")
