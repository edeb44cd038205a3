"""Spline trajectories and the quadratic programme of the crossing planner.

A platform trajectory x(t) (n,) is a clamped B-spline of degree 7 (C6 across every interior
knot, so the criterion (9) and its first two time derivatives, which involve x up to its
fourth derivative, are continuous at a crossing) on a knot vector that contains every
waypoint time. Its control points are the unknowns of a convex quadratic programme:

- cost: the integral of the squared jerk (or snap) of every coordinate, rotations weighted
  by the robot's characteristic length L (so a rad counts as L metres);
- equalities: positions at the waypoints, rest conditions (velocity, acceleration, jerk and
  snap zero), the crossing conditions (linear in the acceleration form; linearised around
  the current iterate in the wrench form, see :mod:`parallel_ctc.planning`);
- inequalities: the corridor, sampled: along each segment between two waypoints the
  progress along the segment stays in [0, length] (no overshoot of either end) and the
  distance across it below the corridor half-width.

The programme is solved with ProxQP (``proxsuite``, dense backend), the QP solver of the
Pinocchio ecosystem: it takes equalities and two-sided inequalities as they come, reports
infeasibility instead of returning a wrong point, and solves these problems (100-300
unknowns, a few hundred rows) in milliseconds. Times in s, coordinates in the robot's
units (m, rad).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import BSpline

from .errors import InvalidInputError, PlanningError

__all__ = ["SplineTrajectory", "DEGREE", "knot_vector", "basis", "cost_matrix", "solve_qp"]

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


def _affine_null(A, b, what):
    """(z_p, N): a particular solution of A z = b (rows equilibrated) and an orthonormal basis of null(A)."""
    nz = A.shape[1]
    if not len(A):
        return np.zeros(nz), np.eye(nz)
    sa = np.maximum(np.abs(A).max(axis=1), 1e-300)
    As, bs = A / sa[:, None], b / sa
    U, sv, Vt = np.linalg.svd(As, full_matrices=True)
    rank = int(np.sum(sv > 1e-10 * sv[0])) if sv.size and sv[0] > 0 else 0
    z_p = Vt[:rank].T @ ((U[:, :rank].T @ bs) / sv[:rank])
    if np.abs(As @ z_p - bs).max() > 1e-8 * max(1.0, float(np.abs(bs).max())):
        raise PlanningError(f"{what}: the equality conditions (waypoints, rest and crossing conditions) contradict "
                            "each other", limit="feasibility")
    return z_p, Vt[rank:].T


def solve_qp(H, g, A, b, C=None, lo=None, hi=None, *, blocks=None, what="the trajectory", eps=1e-12):
    """min 1/2 z^T H z + g^T z subject to A z = b and lo <= C z <= hi (ProxQP, dense).

    The equalities are eliminated first (z = z_p + N y with N an orthonormal basis of the null
    space of the row-equilibrated A, so they hold to round-off), and the reduced Hessian is
    whitened (y = R^-1 w with R^T R = N^T H N + a 1e-12 relative ridge), so ProxQP solves a
    well-conditioned projection problem in w whatever the time scales and derivative orders.
    ``blocks`` (list of index arrays of z, e.g. one per coordinate): the null space is built
    block by block for the rows confined to one block, then for the rows that couple blocks
    (small factorizations: large dense LAPACK calls are slow when BLAS threads compete for the cores).
    Raises :class:`PlanningError` when ProxQP reports the problem infeasible or does not converge.
    """
    nz = H.shape[0]
    g = np.zeros(nz) if g is None else np.asarray(g, dtype=float)
    A = np.zeros((0, nz)) if A is None or not len(A) else np.atleast_2d(np.asarray(A, dtype=float))
    b = np.asarray(b, dtype=float) if len(A) else np.zeros(0)
    if blocks is None:
        z_p, N = _affine_null(A, b, what)
    else:
        nzr = A != 0
        owner = np.full(len(A), -1)
        for j, cols in enumerate(blocks):
            inside = nzr[:, cols].any(axis=1)
            owner[inside & (owner == -1)] = j
            owner[inside & (owner != j)] = -2  # touches two blocks or more: a coupling row
        z_p = np.zeros(nz)
        N = np.zeros((nz, 0))
        parts = []
        for j, cols in enumerate(blocks):
            rows = owner == j
            zj, Nj = _affine_null(A[rows][:, cols], b[rows], what)
            z_p[cols] = zj
            Nfull = np.zeros((nz, Nj.shape[1]))
            Nfull[cols] = Nj
            parts.append(Nfull)
        N = np.hstack(parts) if parts else np.zeros((nz, 0))
        free = np.ones(nz, bool)
        for cols in blocks:
            free[cols] = False
        if np.any(free):  # columns in no block
            E = np.zeros((nz, int(free.sum())))
            E[np.flatnonzero(free), np.arange(int(free.sum()))] = 1.0
            N = np.hstack([N, E])
        rows = owner < 0
        if np.any(rows):
            Ac = A[rows]
            y_p, N2 = _affine_null(Ac @ N, b[rows] - Ac @ z_p, what)
            z_p = z_p + N @ y_p
            N = N @ N2
    if N.shape[1] == 0:
        return z_p
    Hy = N.T @ H @ N
    hs = max(float(np.abs(Hy).max()), 1e-300)
    Hy = 0.5 * (Hy + Hy.T) / hs
    gy = N.T @ (H @ z_p + g) / hs
    ridge = 1e-12 * max(float(np.trace(Hy)) / len(Hy), 1e-300)
    y0 = np.linalg.solve(Hy + ridge * np.eye(len(Hy)), -gy)  # the optimum without the inequalities
    if C is None or not len(C):
        return z_p + N @ y0
    C = np.atleast_2d(np.asarray(C, dtype=float))
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    Cy = C @ N
    off = C @ z_p
    lo_y, hi_y = lo - off, hi - off
    sc = np.abs(Cy).max(axis=1)
    fixed = sc <= 1e-12 * max(float(sc.max()), 1e-300)  # rows the equalities already decide
    if np.any(fixed):
        tol = 1e-9 * np.maximum(np.maximum(np.abs(lo[fixed]), np.abs(hi[fixed])), 1.0)
        if np.any(lo_y[fixed] > tol) or np.any(hi_y[fixed] < -tol):
            raise PlanningError(f"{what}: the equality conditions put the trajectory outside its corridor",
                                limit="feasibility")
        keep = ~fixed
        C, Cy, lo_y, hi_y = C[keep], Cy[keep], lo_y[keep], hi_y[keep]
    # rows in the units of the original ones (m, or L x rad), y in units of the unconstrained optimum
    # (ProxQP's tolerances are absolute)
    rs = np.maximum(np.abs(C).max(axis=1), 1e-300)
    Cs, ls, us = Cy / rs[:, None], lo_y / rs, hi_y / rs
    # feasibility first, by an LP (HiGHS): ProxQP is slow to give up on a programme without solution
    slack = _min_slack(Cs, ls, us)
    tol = 1e-9 * max(1.0, float(np.abs(np.concatenate([ls, us])).max()))
    if slack is None or slack > tol:
        shown = "" if slack is None else f": the closest motion leaves the corridor by {slack:.3g} (m, or L x rad)"
        raise PlanningError(f"{what}: the waypoint, rest and crossing conditions cannot be met inside the corridor"
                            f"{shown}; widen the corridor, move the waypoints or give the motion more time",
                            limit="corridor", value=slack, bound=0.0)
    sy = max(float(np.abs(y0).max()), 1e-300)
    ls, us, gs = ls / sy, us / sy, gy / sy
    # constraint generation: ProxQP on the rows violated so far, until no row is violated (most corridor
    # rows are never active; a dense programme with all of them is many times slower)
    viol_tol = 1e-12 * max(1.0, float(np.abs(np.concatenate([ls, us])).max()))
    u = y0 / sy
    act = np.zeros(len(Cs), dtype=bool)
    for _ in range(30):
        r = Cs @ u
        new = ~act & ((r > us + viol_tol) | (r < ls - viol_tol))
        if not new.any():
            break
        act |= new
        u = _proxqp(Hy, gs, Cs[act], ls[act], us[act], eps, what)
    else:
        raise PlanningError(f"{what}: the programme was not solved (constraint generation did not settle)",
                            limit="feasibility")
    y = sy * u
    z = z_p + N @ y
    if not np.all(np.isfinite(z)):
        raise PlanningError(f"{what}: the solver returned non-finite values", limit="feasibility")
    return z


def _proxqp(H, g, C, lo, hi, eps, what):
    """ProxQP (dense) on min 1/2 u^T H u + g^T u, lo <= C u <= hi; one looser retry, then PlanningError."""
    import proxsuite

    name = ""
    for eps_abs in (eps, 1e3 * eps):
        qp = proxsuite.proxqp.dense.QP(len(H), 0, len(C))
        qp.settings.eps_abs = eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = 3000
        qp.settings.max_iter_in = 150
        qp.settings.verbose = False
        # ProxQP's default infeasibility test (1e-4) calls feasible programmes of this kind infeasible;
        # feasibility is decided beforehand by an LP instead
        qp.settings.eps_primal_inf = 1e-12
        qp.settings.eps_dual_inf = 1e-12
        qp.init(H, g, None, None, C, lo, hi)
        qp.solve()
        name = str(qp.results.info.status).split(".")[-1]
        if name == "PROXQP_SOLVED":
            return np.array(qp.results.x, dtype=float)
    raise PlanningError(f"{what}: the programme was not solved ({name}); widen the corridor, move the waypoints or "
                        "give the motion more time", limit="feasibility")


def _min_slack(C, lo, hi):
    """The smallest s >= 0 such that lo - s <= C y <= hi + s has a solution (an LP, HiGHS), or None."""
    from scipy.optimize import linprog

    m, n = C.shape
    ones = np.ones((m, 1))
    res = linprog(np.r_[np.zeros(n), 1.0], A_ub=np.vstack([np.hstack([C, -ones]), np.hstack([-C, -ones])]),
                  b_ub=np.r_[hi, -lo], bounds=[(None, None)] * n + [(0, None)], method="highs")
    return float(res.x[-1]) if res.status == 0 else None
