"""The quadratic programme solve of the crossing planner (ProxQP, sparse backend).

The control points of a plan (:mod:`parallel_ctc.planning.programme`) minimise a convex
quadratic cost under constraints:

- equalities: positions at the waypoints, rest conditions (velocity, acceleration, jerk and
  snap zero), the crossing conditions (linear in the acceleration form; linearised around
  the current iterate in the wrench form, see :mod:`parallel_ctc.planning.wrench`);
- inequalities: the corridor, sampled: along each segment between two waypoints the
  progress along the segment stays in [0, length] (no overshoot of either end) and the
  distance across it below the corridor half-width.

Every row involves the control points of one instant or one segment only (a B-spline of degree
7 has 8 basis functions nonzero at a time), and the cost's Gram matrix is banded: the matrices are
sparse (``scipy.sparse``) from end to end, so the cost of a solve grows linearly with the number
of knots and waypoints. The programme is solved with ProxQP (``proxsuite``, sparse backend), the
QP solver of the Pinocchio ecosystem: it takes two-sided inequalities as they come and solves
these problems (hundreds to thousands of unknowns and rows) in milliseconds to a second.
"""

from __future__ import annotations

import numpy as np
import proxsuite
import scipy.sparse as sp
from scipy.optimize import linprog
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import splu

from ..errors import PlanningError

__all__ = ["solve_qp", "stack_rows"]


def stack_rows(blocks, nz=None) -> sp.csr_matrix:
    """The row blocks ``blocks`` (dense arrays or sparse matrices, each (rows, nz)) stacked into one sparse
    matrix (sum of rows, nz); ``nz`` gives the width of an empty stack."""
    blocks = [sp.csr_matrix(np.atleast_2d(B)) if not sp.issparse(B) else B for B in blocks]
    blocks = [B for B in blocks if B.shape[0]]
    if not blocks:
        return sp.csr_matrix((0, 0 if nz is None else nz))
    return sp.csr_matrix(sp.vstack(blocks, format="csr"))


def _rows(M, nz):
    """M (rows, nz) dense or sparse, or None: a csr matrix."""
    if M is None:
        return sp.csr_matrix((0, nz))
    if sp.issparse(M):
        return sp.csr_matrix(M)
    M = np.asarray(M, dtype=float)
    return sp.csr_matrix((0, nz)) if M.size == 0 else sp.csr_matrix(np.atleast_2d(M))


def _row_max(M):
    """Largest |entry| of every row of the sparse M (rows,)."""
    return np.asarray(abs(M).max(axis=1).todense(), dtype=float).ravel() if M.shape[0] else np.zeros(0)


def solve_qp(H, g, A, b, C=None, lo=None, hi=None, *, blocks=None, what="the trajectory", eps=1e-12):
    """min 1/2 z^T H z + g^T z subject to A z = b and lo <= C z <= hi (ProxQP, sparse).

    H (nz, nz), A (m, nz), C (p, nz): dense arrays or ``scipy.sparse`` matrices (sparse throughout
    inside). The equalities are eliminated first (z = z_p + N y with N an orthonormal basis of the
    null space of the row-equilibrated A, so they hold to round-off): the rows and the columns
    they touch fall apart into independent groups (the conditions at one waypoint involve its 8
    neighbouring control points of each coordinate), each factorized on its own (a small SVD), so
    N is sparse. The reduced cost is normalised (largest entry 1) and y measured in units of the
    optimum without the inequalities, so ProxQP's absolute tolerances fit every time scale and
    derivative order. ``blocks`` is accepted for compatibility (the groups are found from the rows).
    Raises :class:`PlanningError` when the equalities contradict each other, when the inequalities
    cannot hold with them (an LP decides it first), or when ProxQP does not converge.
    """
    H = sp.csc_matrix(H) if sp.issparse(H) else sp.csc_matrix(np.asarray(H, dtype=float))
    nz = H.shape[0]
    g = np.zeros(nz) if g is None else np.asarray(g, dtype=float)
    A = _rows(A, nz)
    b = np.asarray(b, dtype=float).ravel() if A.shape[0] else np.zeros(0)
    z_p, N = _affine_null(A, b, what)
    if N.shape[1] == 0:
        return z_p
    Hy, gy, y0 = _reduced_problem(H, g, z_p, N)
    C = _rows(C, nz)
    if not C.shape[0]:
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
    """(z_p, N): a particular solution of A z = b (rows equilibrated) and an orthonormal basis of null(A),
    sparse (nz, nz - rank): the rows grouped with the columns they touch into connected components (a
    row and a column are linked when the row involves the column), one dense SVD per component; the
    columns no row touches are their own basis vectors."""
    m, nz = A.shape
    if not m:
        return np.zeros(nz), sp.identity(nz, format="csc")
    A = sp.csr_matrix(A)
    A.eliminate_zeros()
    sa = np.maximum(_row_max(A), 1e-300)
    As, bs = sp.csr_matrix(sp.diags(1.0 / sa) @ A), b / sa
    tol = 1e-8 * max(1.0, float(np.abs(bs).max()))
    pattern = sp.csr_matrix((np.ones(As.nnz), As.indices, As.indptr), shape=As.shape)
    graph = sp.bmat([[None, pattern], [pattern.T, None]], format="csr")
    _, label = connected_components(graph, directed=False)
    row_lab, col_lab = label[:m], label[m:]
    z_p = np.zeros(nz)
    ii, jj, vv, ny = [], [], [], 0
    order_r, order_c = np.argsort(row_lab, kind="stable"), np.argsort(col_lab, kind="stable")
    rl, cl = row_lab[order_r], col_lab[order_c]
    for c in np.unique(row_lab):
        rows = order_r[np.searchsorted(rl, c, "left"):np.searchsorted(rl, c, "right")]
        cols = order_c[np.searchsorted(cl, c, "left"):np.searchsorted(cl, c, "right")]
        if not len(cols):  # rows of zeros: 0 = b
            if np.abs(bs[rows]).max() > tol:
                raise PlanningError(f"{what}: the equality conditions (waypoints, rest and crossing conditions) "
                                    "contradict each other", limit="feasibility")
            continue
        Ab = As[rows][:, cols].toarray()
        U, sv, Vt = np.linalg.svd(Ab, full_matrices=True)
        rank = int(np.sum(sv > 1e-10 * sv[0])) if sv.size and sv[0] > 0 else 0
        zc = Vt[:rank].T @ ((U[:, :rank].T @ bs[rows]) / sv[:rank])
        if np.abs(Ab @ zc - bs[rows]).max() > tol:
            raise PlanningError(f"{what}: the equality conditions (waypoints, rest and crossing conditions) contradict "
                                "each other", limit="feasibility")
        z_p[cols] = zc
        Nb = Vt[rank:].T  # (len(cols), len(cols) - rank)
        k = Nb.shape[1]
        ii.append(np.repeat(cols, k))
        jj.append(np.tile(ny + np.arange(k), len(cols)))
        vv.append(Nb.ravel())
        ny += k
    free = np.flatnonzero(np.diff(sp.csc_matrix(As).indptr) == 0)  # columns in no row
    ii.append(free)
    jj.append(ny + np.arange(len(free)))
    vv.append(np.ones(len(free)))
    ny += len(free)
    N = sp.csc_matrix((np.concatenate(vv), (np.concatenate(ii), np.concatenate(jj))), shape=(nz, ny))
    N.eliminate_zeros()
    return z_p, N


def _reduced_problem(H, g, z_p, N):
    """(Hy, gy, y0): the cost on z = z_p + N y, normalised (largest entry of Hy 1), sparse, and its
    minimiser y0 without the inequalities (a 1e-12 relative ridge; sparse LU)."""
    Hy = sp.csc_matrix(N.T @ H @ N)
    hs = max(float(np.abs(Hy.data).max()) if Hy.nnz else 0.0, 1e-300)
    Hy = sp.csc_matrix(0.5 * (Hy + Hy.T) / hs)
    gy = N.T @ (H @ z_p + g) / hs
    ny = Hy.shape[0]
    ridge = 1e-12 * max(float(Hy.diagonal().sum()) / ny, 1e-300)
    y0 = splu(sp.csc_matrix(Hy + ridge * sp.identity(ny, format="csc"))).solve(-gy)  # the optimum without the inequalities
    return Hy, gy, y0


def _reduced_rows(C, lo, hi, z_p, N, what):
    """(Cs, ls, us): the rows lo <= C z <= hi on y (sparse), in the units of the original rows (m, or L x rad),
    the rows the equalities already decide checked and dropped."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    Cy = sp.csr_matrix(C @ N)
    off = C @ z_p
    lo_y, hi_y = lo - off, hi - off
    sc = _row_max(Cy)
    fixed = sc <= 1e-12 * max(float(sc.max()), 1e-300)  # rows the equalities already decide
    if np.any(fixed):
        tol = 1e-9 * np.maximum(np.maximum(np.abs(lo[fixed]), np.abs(hi[fixed])), 1.0)
        if np.any(lo_y[fixed] > tol) or np.any(hi_y[fixed] < -tol):
            raise PlanningError(f"{what}: the equality conditions put the trajectory outside its corridor",
                                limit="feasibility")
        keep = np.flatnonzero(~fixed)
        C, Cy, lo_y, hi_y = C[keep], Cy[keep], lo_y[keep], hi_y[keep]
    # rows in the units of the original ones (m, or L x rad), y in units of the unconstrained optimum
    # (ProxQP's tolerances are absolute)
    rs = np.maximum(_row_max(C), 1e-300)
    return sp.csr_matrix(sp.diags(1.0 / rs) @ Cy), lo_y / rs, hi_y / rs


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
    (most corridor rows are never active; a programme with all of them is many times slower)."""
    viol_tol = 1e-12 * max(1.0, float(np.abs(np.concatenate([ls, us])).max()))
    act = np.zeros(Cs.shape[0], dtype=bool)
    for _ in range(30):
        r = Cs @ u
        new = ~act & ((r > us + viol_tol) | (r < ls - viol_tol))
        if not new.any():
            return u
        act |= new
        rows = np.flatnonzero(act)
        u = _proxqp(Hy, gs, Cs[rows], ls[rows], us[rows], eps, what)
    raise PlanningError(f"{what}: the programme was not solved (constraint generation did not settle)",
                        limit="feasibility")


def _proxqp(H, g, C, lo, hi, eps, what):
    """ProxQP (sparse) on min 1/2 u^T H u + g^T u, lo <= C u <= hi; one looser retry, then PlanningError."""
    name = ""
    H, C = sp.csc_matrix(H), sp.csc_matrix(C)
    for eps_abs in (eps, 1e3 * eps):
        qp = proxsuite.proxqp.sparse.QP(H.shape[0], 0, C.shape[0])
        qp.settings.eps_abs = eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = 3000
        qp.settings.max_iter_in = 150
        qp.settings.verbose = False
        # ProxQP's default infeasibility test (1e-4) calls feasible programmes of this kind infeasible;
        # feasibility is decided beforehand by an LP instead
        qp.settings.eps_primal_inf = 1e-12
        qp.settings.eps_dual_inf = 1e-12
        # the sparse backend stops on the primal and dual residuals alone, with the active rows' multipliers
        # not yet settled (1e-8 away from the optimum on a projection): the duality gap is checked too
        qp.settings.check_duality_gap = True
        qp.settings.eps_duality_gap_abs = eps_abs
        qp.settings.eps_duality_gap_rel = 0.0
        qp.init(H, g, None, None, C, lo, hi)
        qp.solve()
        name = str(qp.results.info.status).split(".")[-1]
        if name == "PROXQP_SOLVED":
            return np.array(qp.results.x, dtype=float)
    raise PlanningError(f"{what}: the programme was not solved ({name}); widen the corridor, move the waypoints or "
                        "give the motion more time", limit="feasibility")


def _min_slack(C, lo, hi):
    """The smallest s >= 0 such that lo - s <= C y <= hi + s has a solution (an LP, HiGHS, sparse C), or None."""
    m, n = C.shape
    ones = sp.csr_matrix(np.ones((m, 1)))
    A_ub = sp.bmat([[C, -ones], [-C, -ones]], format="csc")
    res = linprog(np.r_[np.zeros(n), 1.0], A_ub=A_ub, b_ub=np.r_[hi, -lo], bounds=[(None, None)] * n + [(0, None)],
                  method="highs")
    return float(res.x[-1]) if res.status == 0 else None
