"""The quadratic programme of a crossing plan: knots, cost, the rows of the waypoint conditions, the corridor.

The unknowns z are the control points of the platform trajectory (a clamped B-spline of
degree 7, :mod:`parallel_ctc.planning.splines`), coordinate by coordinate; the cost is the
integral of the squared jerk or snap (:data:`OBJECTIVES`) of every coordinate, rotations
weighted by the robot's characteristic length L (a rad counts as L metres). The rows are
built here, as sparse matrices (``scipy.sparse``: every row involves the 8 control points of each
coordinate whose support holds its instant, the cost is banded), and solved by
:func:`parallel_ctc.planning.qp.solve_qp`.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from .qp import stack_rows
from .splines import DEGREE, SplineTrajectory, basis_sparse, cost_matrix_sparse, knot_vector

__all__ = ["OBJECTIVES", "BAND_SPEED"]

#: the cost: integral of the squared derivative of this order of every coordinate
OBJECTIVES = {"jerk": 3, "snap": 4}
#: knot intervals per waypoint interval (fewer only for waypoint lists so long that the unknowns would pass MAX_UNKNOWNS)
KNOTS_PER_INTERVAL = 16
#: knot intervals per waypoint interval next to a crossing (the crossing conditions need a fast local change of
#: the acceleration where c_x is not zero)
KNOTS_NEAR_CROSSING = 32
#: longest knot interval (s) within FINE_HALF_WIDTH (s) of a crossing: the acceleration a crossing needs where
#: gravity acts along t_s (the 6-UPS: about 38 rad/s^2) must build up within the last tens of ms before the locus,
#: whatever the duration, without the motion backing off (:meth:`_Programme.progress_rows`)
KNOT_SPACING_NEAR_CROSSING = 0.02
FINE_HALF_WIDTH = 0.2
#: corridor samples per waypoint interval in the programme (the check uses 8 times as many)
CORRIDOR_SAMPLES = 48
#: most unknowns (control points x coordinates) of the programme: a guard on memory, not a design limit. The
#: sparse programme grows linearly with the knots (200 rest waypoints over 180 s on the five-bar: 6400 unknowns,
#: 32 s, 345 MB); it was 2400 while the programme was dense, and then fewer knots per interval made long
#: waypoint lists infeasible ("the equality conditions put the trajectory outside its corridor")
MAX_UNKNOWNS = 20000

#: inside the controller's switching band around a crossing (|delta| < alpha eps), the faster plans of the
#: crossing-speed search progress at least this fraction of their crossing speed (:meth:`_Programme.band_rows`)
BAND_SPEED = 0.5


class _Programme:
    """The quadratic programme of a plan: knots, cost, rows of the waypoint conditions, corridor."""

    def __init__(self, robot, wps, objective, corridor):
        self.robot, self.wps = robot, wps
        self.n = n = robot.n
        self.times = np.array([w.t for w in wps])
        self.X = np.array([w.x for w in wps], dtype=float)
        self.kinds = [w.kind for w in wps]
        L = float(robot.characteristic_length)
        self.scale = np.where(np.asarray(robot.platform_is_rotation, dtype=bool), L, 1.0)
        n_int = len(wps) - 1
        near = [self.kinds[k] == "cross" or self.kinds[k + 1] == "cross" for k in range(n_int)]
        want = np.array([KNOTS_NEAR_CROSSING if c else KNOTS_PER_INTERVAL for c in near], dtype=float)
        budget = (MAX_UNKNOWNS / n - DEGREE)
        if want.sum() > budget:  # long waypoint lists: fewer knots, at least 4 per interval
            want = want * budget / want.sum()
        per = [int(max(4, math.floor(w))) for w in want]
        self.per = per
        # a crossing in the middle of a knot interval: x is a polynomial around it, so phi is smooth there
        crossings = [i for i, k in enumerate(self.kinds) if k == "cross"]
        self.knots = knot_vector(self.times, per, centred=crossings,
                                 fine=[(i, FINE_HALF_WIDTH, KNOT_SPACING_NEAR_CROSSING) for i in crossings])
        self.nb = nb = len(self.knots) - DEGREE - 1
        Q = cost_matrix_sparse(self.knots, OBJECTIVES[objective])
        self.H = sp.csc_matrix(sp.kron(sp.diags(self.scale**2), Q))  # (nz, nz), banded per coordinate
        self.H /= max(float(np.abs(self.H.data).max()), 1e-300)
        self.nz = n * nb
        self.blocks = [np.arange(j * nb, (j + 1) * nb) for j in range(n)]  # z: the control points coordinate by coordinate
        self.corridor = corridor
        self._polys = [self._polytope(k) for k in range(n_int)]
        #: segments that stay at one point (a dwell between two rest waypoints)
        self._dwells = [k for k in range(n_int) if np.all(self.X[k] == self.X[k + 1])]

    # rows -----------------------------------------------------------------
    def jet_rows(self, t, orders, sparse=False):
        """Rows (len(orders) * n, nz) giving the derivatives ``orders`` of every coordinate at t (a dense array,
        or with ``sparse`` a csr matrix)."""
        blocks = []
        for d in orders:
            b = basis_sparse(self.knots, [t], d)
            blocks.append(sp.block_diag([b] * self.n, format="csr"))  # row j: coordinate j
        rows = stack_rows(blocks, self.nz)
        return rows if sparse else rows.toarray()

    def equalities(self, crossing_rows=True):
        """Positions at the waypoints, rest conditions, given crossing velocities and (with
        ``crossing_rows``) the acceleration form of the crossing conditions: (A sparse (m, nz), b (m,))."""
        A, b = [], []
        for w in self.wps:
            A.append(self.jet_rows(w.t, [0], sparse=True))
            b.append(np.asarray(w.x, dtype=float))
            if w.kind == "rest":
                A.append(self.jet_rows(w.t, [1, 2, 3, 4], sparse=True))
                b.append(np.zeros(4 * self.n))
            else:
                if w.velocity is not None:
                    A.append(self.jet_rows(w.t, [1], sparse=True))
                    b.append(np.asarray(w.velocity, dtype=float))
                if crossing_rows:
                    A.append(self.jet_rows(w.t, [2, 3, 4], sparse=True))
                    b.append(np.zeros(3 * self.n))
        for k in self._dwells:  # a rest between two rest waypoints at one point: every control point there at it
            idx = [i for i in range(self.nb)
                   if self.knots[i] < self.times[k + 1] and self.knots[i + DEGREE + 1] > self.times[k]]
            for i in idx:
                cols = np.arange(self.n) * self.nb + i
                A.append(sp.csr_matrix((np.ones(self.n), (np.arange(self.n), cols)), shape=(self.n, self.nz)))
                b.append(self.X[k].astype(float))
        return stack_rows(A, self.nz), np.concatenate(b)

    def _polytope(self, k):
        """Corridor of segment k as rows (vec (n,), lo, hi) on the scaled coordinates S x."""
        a, b = self.scale * self.X[k], self.scale * self.X[k + 1]
        L = float(np.linalg.norm(b - a))
        if L <= 1e-12 * max(1.0, float(np.abs(a).max())):
            w = 1e-6 * max(self._path_scale(), 1e-9)
            return [(e, float(e @ a) - w, float(e @ a) + w) for e in np.eye(self.n)]
        u = (b - a) / L
        U = np.linalg.svd(u[:, None])[0][:, 1:]
        w = self.corridor * L
        return [(u, float(u @ a), float(u @ a) + L)] + [(U[:, i], float(U[:, i] @ a) - w, float(U[:, i] @ a) + w)
                                                        for i in range(self.n - 1)]

    def _path_scale(self):
        d = np.diff(self.scale * self.X, axis=0)
        return float(np.linalg.norm(d, axis=1).sum())

    def _rows_for(self, B0, poly):
        """Rows of the polytope ``poly`` ((vec, lo, hi) on S x) at the basis rows B0 (m, nb) (sparse): lists of
        sparse row blocks C (m, nz), lo, hi."""
        B0 = sp.coo_matrix(B0)
        m = B0.shape[0]
        C, lo, hi = [], [], []
        for vec, l, h in poly:
            js = [j for j in range(self.n) if vec[j] != 0.0]
            data = np.concatenate([(vec[j] * self.scale[j]) * B0.data for j in js] + [np.zeros(0)])
            rows = np.concatenate([B0.row for _ in js] + [np.zeros(0, int)])
            cols = np.concatenate([B0.col + j * self.nb for j in js] + [np.zeros(0, int)])
            C.append(sp.csr_matrix((data, (rows, cols)), shape=(m, self.nz)))
            lo.append(np.full(m, l))
            hi.append(np.full(m, h))
        return C, lo, hi

    def inequalities(self):
        """The corridor: sampled rows in every interval, and rows on the control points whose
        support lies in one interval or straddles a rest waypoint (exact by the convex-hull
        property of B-splines)."""
        C, lo, hi = self._sampled_corridor_rows()
        c, l, h = self._control_point_rows()
        C, lo, hi = C + c, lo + l, hi + h
        if not C:
            return sp.csr_matrix((0, self.nz)), np.zeros(0), np.zeros(0)
        return stack_rows(C, self.nz), np.concatenate(lo), np.concatenate(hi)

    def _sampled_corridor_rows(self):
        """The corridor rows at samples of every interval (lists of row blocks C, lo, hi)."""
        C, lo, hi = [], [], []
        T = self.times
        for k in range(len(T) - 1):
            if k in self._dwells:
                continue
            ts = np.linspace(T[k], T[k + 1], max(CORRIDOR_SAMPLES, 4 * self.per[k]) + 1)[1:-1]
            # where the along-track rows are sampled only (the supports of the control points that straddle a
            # crossing), 16 samples per knot interval
            for j in (k, k + 1):
                if self.kinds[j] == "cross":
                    brk = np.unique(self.knots)
                    i = int(np.searchsorted(brk, T[j]))
                    a, b = brk[max(i - DEGREE - 1, 0)], brk[min(i + DEGREE, len(brk) - 1)]
                    a, b = max(a, T[k]), min(b, T[k + 1])
                    if b > a:
                        ts = np.concatenate([ts, np.linspace(a, b, 16 * (DEGREE + 1) + 1)[1:-1]])
            ts = np.unique(ts)
            c, l, h = self._rows_for(basis_sparse(self.knots, ts, 0), self._polys[k])
            C += c
            lo += l
            hi += h
        return C, lo, hi

    def _control_point_rows(self):
        """The corridor rows on the control points (lists of row blocks C, lo, hi): each control point in the
        corridor of every segment its support overlaps (across rows only where it straddles a crossing)."""
        T = self.times
        groups = {}  # (segment, across rows only) -> the control points in that corridor
        for i in range(self.nb):
            s0, s1 = self.knots[i], self.knots[i + DEGREE + 1]
            k0, k1 = np.searchsorted(T, s0, side="right"), np.searchsorted(T, s1, side="left")
            inner = [k for k in range(max(k0, 1), min(k1, len(T) - 1))]  # the waypoints with s0 < T[k] < s1
            straddles = any(self.kinds[k] == "cross" for k in inner)
            if straddles and not self._straight_through(inner):
                continue
            for k in range(max(k0 - 1, 0), min(k1, len(T) - 1)):  # the segments with T[k] < s1 and T[k+1] > s0
                if k not in self._dwells:
                    groups.setdefault((k, straddles), []).append(i)
        C, lo, hi = [], [], []
        for (k, straddles), idx in groups.items():
            # the along-track rows of the two sides of a crossing meet only at the crossing point: where a
            # control point straddles one, only the across rows, and only where both sides share them (a
            # straight path)
            poly = self._polys[k][1:] if straddles else self._polys[k]
            e = sp.csr_matrix((np.ones(len(idx)), (np.arange(len(idx)), idx)), shape=(len(idx), self.nb))
            c, l, h = self._rows_for(e, poly)
            C += c
            lo += l
            hi += h
        return C, lo, hi

    def progress_rows(self, samples=None):
        """Monotonic progress on the segments next to a crossing: 0 <= u^T S xd(t) (u the segment's
        direction in scaled coordinates S x) at ``samples`` (default 4 CORRIDOR_SAMPLES) times inside
        each such segment, as rows (C, lo, hi) on z: the motion may slow down but never back off
        from the locus and come at it again."""
        samples = samples or 4 * CORRIDOR_SAMPLES
        C, lo, hi = [], [], []
        T = self.times
        for k in range(len(T) - 1):
            if k in self._dwells or not (self.kinds[k] == "cross" or self.kinds[k + 1] == "cross"):
                continue
            poly = self._polys[k]
            if len(poly) != self.n:  # a segment of zero length
                continue
            ts = np.linspace(T[k], T[k + 1], samples + 1)[1:-1]
            c, _, _ = self._rows_for(basis_sparse(self.knots, ts, 1), poly[:1])
            C += c
            lo.append(np.zeros(len(ts)))
            # an upper bound that never binds (ProxQP and the LP take finite bounds): 100 times the mean speed
            hi.append(np.full(len(ts), 100.0 * (poly[0][2] - poly[0][1]) / (T[k + 1] - T[k])))
        if not C:
            return sp.csr_matrix((0, self.nz)), np.zeros(0), np.zeros(0)
        return stack_rows(C, self.nz), np.concatenate(lo), np.concatenate(hi)

    def band_rows(self, idx, velocities, bands, samples=40):
        """Progress at least BAND_SPEED times the crossing speed while the motion is in the switching band
        around each crossing waypoint of index in ``idx``: u^T S xd(t) >= BAND_SPEED u^T S v_c for t within
        (band length) / (u^T S v_c) of the crossing on each side (``bands``: (before, after) lengths,
        scaled units), u the direction of the segment; rows (C, lo, hi) on z."""
        C, lo, hi = [], [], []
        for i, v, (b_in, b_out) in zip(idx, velocities, bands):
            tc = self.times[i]
            for k, length, sign in ((i - 1, b_in, -1.0), (i, b_out, 1.0)):
                poly = self._polys[k]
                if len(poly) != self.n:
                    continue
                speed = float(poly[0][0] @ (self.scale * v))
                if speed <= 0.0:
                    continue
                span = min(length / speed, self.times[k + 1] - self.times[k])
                ts = tc + sign * np.linspace(0.0, span, samples + 1)[1:]
                c, _, _ = self._rows_for(basis_sparse(self.knots, ts, 1), poly[:1])
                C += c
                lo.append(np.full(len(ts), BAND_SPEED * speed))
                hi.append(np.full(len(ts), 100.0 * speed))
        if not C:
            return sp.csr_matrix((0, self.nz)), np.zeros(0), np.zeros(0)
        return stack_rows(C, self.nz), np.concatenate(lo), np.concatenate(hi)

    def _straight_through(self, inner):
        """Whether the path is straight (the two segments collinear, same direction) through every
        crossing waypoint of index in ``inner``."""
        for k in inner:
            if self.kinds[k] != "cross":
                continue
            u1 = self._polys[k - 1][0][0]
            u2 = self._polys[k][0][0]
            if len(self._polys[k - 1]) != self.n or len(self._polys[k]) != self.n or float(u1 @ u2) < 1 - 1e-9:
                return False
        return True

    def trajectory(self, z):
        """The platform trajectory of the unknowns z (nz,)."""
        return SplineTrajectory(self.times, self.knots, z.reshape(self.n, self.nb).T)

    def corridor_deviation(self, traj, samples=8 * CORRIDOR_SAMPLES):
        """Largest corridor violation along ``traj`` (scaled units, >= 0 inside) and where:
        (excess, time, segment index, allowed width)."""
        worst = (0.0, float(self.times[0]), 0, 0.0)
        for k in range(len(self.times) - 1):
            ts = np.linspace(self.times[k], self.times[k + 1], samples + 1)
            Y = traj.evaluate(ts, order=0)[:, 0, :] * self.scale
            for vec, l, h in self._polys[k]:
                p = Y @ vec
                ex = np.maximum(l - p, p - h)
                i = int(np.argmax(ex))
                if ex[i] > worst[0]:
                    worst = (float(ex[i]), float(ts[i]), k, float(h - l))
        return worst
