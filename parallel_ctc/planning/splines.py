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
import scipy.sparse as sp
from scipy.interpolate import BSpline

__all__ = ["SplineTrajectory", "DEGREE", "knot_vector", "basis", "basis_sparse", "cost_matrix", "cost_matrix_sparse"]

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
    """Values of the ``order``-th derivative of every B-spline basis function at ``ts``: (len(ts), nb)
    (dense; :func:`basis_sparse` gives the same values as a sparse matrix)."""
    return basis_sparse(knots, ts, order, degree).toarray()


def basis_sparse(knots, ts, order, degree=DEGREE) -> sp.csr_matrix:
    """:func:`basis` as a sparse matrix (len(ts), nb): at most degree + 1 nonzeros per row (the basis
    functions whose support holds t), so the rows of the programme cost O(1) each whatever the number
    of knots. The ``order``-th derivative of a spline of coefficients c is the spline of degree
    degree - order on the knots without their ``order`` first and last entries with coefficients
    D_order ... D_1 c (:func:`_derivative_map`): the design matrix of that lower-degree basis times
    those sparse difference maps."""
    knots = np.asarray(knots, dtype=float)
    nb = len(knots) - degree - 1
    ts = np.clip(np.atleast_1d(np.asarray(ts, dtype=float)), knots[0], knots[-1])
    if order > degree:
        return sp.csr_matrix((len(ts), nb))
    inner = knots[order:len(knots) - order]
    M = sp.csr_matrix(BSpline.design_matrix(ts, inner, degree - order))
    return sp.csr_matrix(M @ _derivative_chain(knots, order, degree)) if order else M


#: the chains D_order ... D_1 of the knot vectors seen last (:func:`_derivative_chain`)
_CHAINS: dict = {}


def _derivative_chain(knots, order, degree) -> sp.csr_matrix:
    """D_order ... D_1 (nb - order, nb), the coefficients of the ``order``-th derivative (:func:`_derivative_map`),
    kept for the last few knot vectors: a programme asks for rows of one knot vector many times, and the chain
    costs O(nb) to build."""
    key = (knots.tobytes(), order, degree)
    D = _CHAINS.get(key)
    if D is None:
        D = sp.identity(len(knots) - degree - 1, format="csr")
        for m in range(degree, degree - order, -1):  # D_1 first (degree), then the lower degrees
            D = _derivative_map(knots[degree - m:len(knots) - (degree - m)], m) @ D
        if len(_CHAINS) >= 32:
            _CHAINS.clear()
        _CHAINS[key] = D = sp.csr_matrix(D)
    return D


def _derivative_map(knots, degree) -> sp.csr_matrix:
    """D (nb - 1, nb): the coefficients of the derivative of a spline of degree ``degree`` on ``knots``
    (on ``knots[1:-1]``, degree - 1) from its own, c'_j = degree (c_{j+1} - c_j) / (t_{j+degree+1} - t_{j+1})
    (0 where that knot span is empty)."""
    nb = len(knots) - degree - 1
    span = knots[degree + 1:degree + nb] - knots[1:nb]
    f = np.divide(degree, span, out=np.zeros(nb - 1), where=span > 0)
    j = np.arange(nb - 1)
    return sp.csr_matrix((np.r_[-f, f], (np.r_[j, j], np.r_[j, j + 1])), shape=(nb - 1, nb))


def cost_matrix(knots, order, degree=DEGREE) -> np.ndarray:
    """Gram matrix Q (nb, nb) with c^T Q c = integral of (d^order x / dt^order)^2 dt (exact:
    Gauss-Legendre with degree - order + 1 points per knot interval); dense (:func:`cost_matrix_sparse`:
    the same, banded, as a sparse matrix)."""
    return cost_matrix_sparse(knots, order, degree).toarray()


def cost_matrix_sparse(knots, order, degree=DEGREE) -> sp.csc_matrix:
    """:func:`cost_matrix` as a sparse matrix: banded, 2 degree + 1 diagonals (two basis functions
    overlap only within degree + 1 knot intervals)."""
    npts = degree - order + 1
    g, w = np.polynomial.legendre.leggauss(npts)
    brk = np.unique(knots)
    a, b = brk[:-1], brk[1:]
    ts = (0.5 * (b - a)[:, None] * g[None, :] + 0.5 * (a + b)[:, None]).ravel()
    ws = (0.5 * (b - a)[:, None] * w[None, :]).ravel()
    D = basis_sparse(knots, ts, order, degree)
    return sp.csc_matrix(D.T @ sp.diags(ws) @ D)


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
