"""The quadratic programme solve of the crossing planner (ProxQP).

The control points of a plan (:mod:`parallel_ctc.planning.programme`) minimise a convex
quadratic cost under constraints:

- equalities: positions at the waypoints, rest conditions (velocity, acceleration, jerk and
  snap zero), the crossing conditions (linear in the acceleration form; linearised around
  the current iterate in the wrench form, see :mod:`parallel_ctc.planning.wrench`);
- inequalities: the corridor, sampled: along each segment between two waypoints the
  progress along the segment stays in [0, length] (no overshoot of either end) and the
  distance across it below the corridor half-width.

The programme is solved with ProxQP (``proxsuite``, dense backend), the QP solver of the
Pinocchio ecosystem: it takes equalities and two-sided inequalities as they come, reports
infeasibility instead of returning a wrong point, and solves these problems (100-300
unknowns, a few hundred rows) in milliseconds.
"""

from __future__ import annotations

import numpy as np
import proxsuite
from scipy.optimize import linprog

from ..errors import PlanningError

__all__ = ["solve_qp"]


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
        z_p, N = _affine_null_by_blocks(A, b, blocks, what)
    if N.shape[1] == 0:
        return z_p
    Hy, gy, y0 = _reduced_problem(H, g, z_p, N)
    if C is None or not len(C):
        return z_p + N @ y0
    Cs, ls, us = _reduced_rows(C, lo, hi, z_p, N, what)
    _check_feasible(Cs, ls, us, what)
    sy = max(float(np.abs(y0).max()), 1e-300)
    u = _constraint_generation(Hy, gy / sy, Cs, ls / sy, us / sy, y0 / sy, eps, what)
    y = sy * u
    z = z_p + N @ y
    if not np.all(np.isfinite(z)):
        raise PlanningError(f"{what}: the solver returned non-finite values", limit="feasibility")
    return z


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


def _affine_null_by_blocks(A, b, blocks, what):
    """(z_p, N) of :func:`_affine_null`, built block by block: the rows confined to one block of columns
    first (one small factorization each), then the rows that couple blocks, on the null space of the others."""
    nz = A.shape[1]
    nzr = A != 0
    owner = np.full(len(A), -1)
    for j, cols in enumerate(blocks):
        inside = nzr[:, cols].any(axis=1)
        owner[inside & (owner == -1)] = j
        owner[inside & (owner != j)] = -2  # touches two blocks or more: a coupling row
    z_p = np.zeros(nz)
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
    return z_p, N


def _reduced_problem(H, g, z_p, N):
    """(Hy, gy, y0): the cost on z = z_p + N y, normalised (largest entry of Hy 1), and its minimiser y0
    without the inequalities (a 1e-12 relative ridge)."""
    Hy = N.T @ H @ N
    hs = max(float(np.abs(Hy).max()), 1e-300)
    Hy = 0.5 * (Hy + Hy.T) / hs
    gy = N.T @ (H @ z_p + g) / hs
    ridge = 1e-12 * max(float(np.trace(Hy)) / len(Hy), 1e-300)
    y0 = np.linalg.solve(Hy + ridge * np.eye(len(Hy)), -gy)  # the optimum without the inequalities
    return Hy, gy, y0


def _reduced_rows(C, lo, hi, z_p, N, what):
    """(Cs, ls, us): the rows lo <= C z <= hi on y, in the units of the original rows (m, or L x rad), the
    rows the equalities already decide checked and dropped."""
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
    return Cy / rs[:, None], lo_y / rs, hi_y / rs


def _check_feasible(Cs, ls, us, what):
    """Feasibility first, by an LP (HiGHS): ProxQP is slow to give up on a programme without solution."""
    slack = _min_slack(Cs, ls, us)
    tol = 1e-9 * max(1.0, float(np.abs(np.concatenate([ls, us])).max()))
    if slack is None or slack > tol:
        shown = "" if slack is None else f": the closest motion leaves the corridor by {slack:.3g} (m, or L x rad)"
        raise PlanningError(f"{what}: the waypoint, rest and crossing conditions cannot be met inside the corridor"
                            f"{shown}; widen the corridor, move the waypoints or give the motion more time",
                            limit="corridor", value=slack, bound=0.0)


def _constraint_generation(Hy, gs, Cs, ls, us, u, eps, what):
    """ProxQP on the rows violated so far, from the unconstrained optimum ``u``, until no row is violated
    (most corridor rows are never active; a dense programme with all of them is many times slower)."""
    viol_tol = 1e-12 * max(1.0, float(np.abs(np.concatenate([ls, us])).max()))
    act = np.zeros(len(Cs), dtype=bool)
    for _ in range(30):
        r = Cs @ u
        new = ~act & ((r > us + viol_tol) | (r < ls - viol_tol))
        if not new.any():
            return u
        act |= new
        u = _proxqp(Hy, gs, Cs[act], ls[act], us[act], eps, what)
    raise PlanningError(f"{what}: the programme was not solved (constraint generation did not settle)",
                        limit="feasibility")


def _proxqp(H, g, C, lo, hi, eps, what):
    """ProxQP (dense) on min 1/2 u^T H u + g^T u, lo <= C u <= hi; one looser retry, then PlanningError."""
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
    m, n = C.shape
    ones = np.ones((m, 1))
    res = linprog(np.r_[np.zeros(n), 1.0], A_ub=np.vstack([np.hstack([C, -ones]), np.hstack([-C, -ones])]),
                  b_ub=np.r_[hi, -lo], bounds=[(None, None)] * n + [(0, None)], method="highs")
    return float(res.x[-1]) if res.status == 0 else None
