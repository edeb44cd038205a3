"""Spline trajectories of the crossing planner: the B-spline basis, the cost's Gram matrix, x(t).

A platform trajectory x(t) (n,) is a clamped B-spline of degree 7 (C6 across every interior
knot, so the criterion (9) and its first two time derivatives, which involve x up to its
fourth derivative, are continuous at a crossing) on a knot vector that contains every
waypoint time. Its control points are the unknowns of the planner's convex quadratic
programme (:mod:`parallel_ctc.planning.programme`, solved by
:func:`parallel_ctc.planning.qp.solve_qp`), whose cost is the integral of the squared jerk
(or snap) of every coordinate (:func:`cost_matrix`). Times in s, coordinates in the robot's
units (m, rad).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import BSpline

__all__ = ["SplineTrajectory", "DEGREE", "knot_vector", "basis", "cost_matrix"]

#: degree of the B-splines (7: C6 at simple knots)
DEGREE = 7


def knot_vector(times, per_interval, degree=DEGREE, centred=(), fine=()) -> np.ndarray:
    """Clamped knot vector on [times[0], times[-1]] with ``per_interval[k]`` equal sub-intervals
    in each waypoint interval [times[k], times[k+1]], so every waypoint time is a knot, except
    the interior waypoints of index in ``centred``, which sit in the middle of a knot interval
    instead (knots at t -+ half the neighbouring spacings): there x is a polynomial, C-infinity.
    ``fine``: (index of an interior waypoint, half-width s, spacing s) triples: in each of the
    waypoint's two intervals whose own spacing exceeds it, the knots within that half-width of
    the waypoint are made at most that far apart (knots added, none removed: graded refinement
    where the motion must change fast).
    """
    times = np.asarray(times, dtype=float)
    inner = []
    for k in range(len(times) - 1):
        inner.extend(np.linspace(times[k], times[k + 1], int(per_interval[k]) + 1)[1:-1])
        if k + 1 < len(times) - 1 and (k + 1) not in centred:
            inner.append(times[k + 1])
    inner = np.sort(np.array(inner))
    for k, hw, h in fine:
        if not 0 < k < len(times) - 1:
            continue
        t = times[k]
        for j in (k - 1, k):  # the two intervals around the waypoint, where their own spacing exceeds h
            if (times[j + 1] - times[j]) / int(per_interval[j]) <= h:
                continue
            a, b = max(t - hw, times[j]), min(t + hw, times[j + 1])
            pts = np.unique(np.concatenate([[a, b], inner[(inner > a) & (inner < b)]]))
            extra = [np.linspace(p0, p1, int(math.ceil((p1 - p0) / h)) + 1)[1:-1]
                     for p0, p1 in zip(pts[:-1], pts[1:]) if p1 - p0 > h]
            if extra:  # only knots added: the gaps longer than h subdivided evenly
                inner = np.sort(np.concatenate([inner] + extra))
    for k in centred:
        if not 0 < k < len(times) - 1:
            continue
        t = times[k]
        left = inner[inner < t].max() if np.any(inner < t) else times[0]
        right = inner[inner > t].min() if np.any(inner > t) else times[-1]
        # the knots either side of t replaced by the midpoints: t in the middle of one knot interval
        inner = np.sort(np.concatenate([inner[(inner < left) | (inner > right)],
                                        [0.5 * (left + t), 0.5 * (t + right)]]))
    return np.concatenate([np.full(degree + 1, times[0]), inner, np.full(degree + 1, times[-1])])


def basis(knots, ts, order, degree=DEGREE) -> np.ndarray:
    """Values of the ``order``-th derivative of every B-spline basis function at ``ts``: (len(ts), nb)."""
    nb = len(knots) - degree - 1
    spl = BSpline(knots, np.eye(nb), degree, extrapolate=False)
    if order:
        spl = spl.derivative(order)
    ts = np.clip(np.atleast_1d(np.asarray(ts, dtype=float)), knots[0], knots[-1])
    out = spl(ts)
    return np.nan_to_num(out, nan=0.0)


def cost_matrix(knots, order, degree=DEGREE) -> np.ndarray:
    """Gram matrix Q (nb, nb) with c^T Q c = integral of (d^order x / dt^order)^2 dt (exact:
    Gauss-Legendre with degree - order + 1 points per knot interval)."""
    npts = degree - order + 1
    g, w = np.polynomial.legendre.leggauss(npts)
    brk = np.unique(knots)
    a, b = brk[:-1], brk[1:]
    ts = (0.5 * (b - a)[:, None] * g[None, :] + 0.5 * (a + b)[:, None]).ravel()
    ws = (0.5 * (b - a)[:, None] * w[None, :]).ravel()
    D = basis(knots, ts, order, degree)
    return D.T @ (ws[:, None] * D)


class SplineTrajectory:
    """x(t) (n,) as a clamped B-spline of degree :data:`DEGREE` through the waypoint times.

    ``times`` (waypoint times, s), ``knots``, ``coeffs`` (nb, n) control points. Outside
    [times[0], times[-1]] the trajectory is at rest at its end points (the plans start and
    end at rest).
    """

    def __init__(self, times, knots, coeffs, degree=DEGREE):
        self.times = np.asarray(times, dtype=float)
        self.knots = np.asarray(knots, dtype=float)
        self.coeffs = np.asarray(coeffs, dtype=float)
        self.degree = int(degree)
        self.n = self.coeffs.shape[1]
        self._spl = [BSpline(self.knots, self.coeffs, self.degree, extrapolate=False)]

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    def _derivative(self, d):
        while len(self._spl) <= d:
            self._spl.append(self._spl[-1].derivative(1))
        return self._spl[d]

    def evaluate(self, t, order: int = 2) -> np.ndarray:
        """Derivatives 0..order of x at time(s) t: array (order+1, n) or (len(t), order+1, n)."""
        scalar = np.ndim(t) == 0
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        tc = np.clip(ts, self.times[0], self.times[-1])
        out = np.empty((len(ts), order + 1, self.n))
        for d in range(order + 1):
            out[:, d] = self._derivative(d)(tc)
        outside = (ts < self.times[0]) | (ts > self.times[-1])
        out[outside, 1:] = 0.0
        return out[0] if scalar else out
