"""First-order kinematics and singularity classification at a configuration (eqs. 3, 7).

The algorithms of :mod:`parallel_ctc.kinematics` (its module notes define N, A, B, J_inv,
delta, t_s, beta and the statuses), run on the workspace's buffers and returning a few
numbers and flags (:mod:`parallel_ctc.hotpath.codes`) instead of a report:

- ``K = [K_a K_d K_x]`` as column blocks (views) of one product ``K P`` with a permutation
  matrix (no fancy gather);
- the left null space N of K_d in closed form when K_d is block diagonal by closure (the
  perpendicular of a 2x1 block, the cross product of a 3x2 block), else from the SVD;
- the 2x2 algebra of a 2-DoF robot in float arithmetic (closed-form singular values);
- the classification of the rare cases (locked motions that move no body, coordinate
  weakness, the lost actuated direction t_1) only where the regular tests fail.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .. import codes
from . import idle as _idle
from ..results import Analysis
from .small import det_sign, solve, sv2, svd2, svd_full, svd_small, svd_values

#: relative singular-value threshold below which a matrix is called rank deficient
RANK_TOL = 1e-9
#: beta below which the status is type1 (kinematics.TYPE1_TOL)
TYPE1_TOL = 1e-3
#: relative size of the leg and platform twists below which a locked motion moves no body
RIGID_TOL = 1e-6
#: below this coordinate weakness, a small |delta| comes from the platform coordinates
COORDINATE_WEAKNESS_TOL = 0.5

_cjj = pin.computeJointJacobians
_fk = pin.forwardKinematics
_joint_jacobian = pin.getJointJacobian
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def null_plan(spec):
    """Index arrays of the closed-form left null space (kinematics._null_plan), or None."""
    blocks = spec.kd_blocks
    if blocks is None:
        return None
    g1 = [(i, rows[0]) for i, (rows, cols) in enumerate(blocks) if len(rows) == 1]
    g2 = [(i, rows[0], rows[1], cols[0]) for i, (rows, cols) in enumerate(blocks) if len(rows) == 2]
    g3 = [(i, *rows, *cols) for i, (rows, cols) in enumerate(blocks) if len(rows) == 3]

    def cols_of(g, k):
        return np.array([t[k] for t in g], dtype=int)

    return {
        "g1": tuple(cols_of(g1, k) for k in range(2)) if g1 else None,
        "g2": tuple(cols_of(g2, k) for k in range(4)) if g2 else None,
        "g3": tuple(cols_of(g3, k) for k in range(6)) if g3 else None,
        "g2_only": (tuple((int(i), int(r0), int(r1), int(c)) for i, r0, r1, c in g2)
                    if g2 and not g1 and not g3 else None),
        "g3_only": (tuple(tuple(int(v) for v in t) for t in g3) if g3 and not g1 and not g2 else None),
        # per g3 block: K_d[(r0, r1, r2), c0] then K_d[(r0, r1, r2), c1]; N's (row, column) of x, y, z
        "g3_gather": (np.array([r for (i, r0, r1, r2, c0, c1) in g3 for r in (r0, r1, r2, r0, r1, r2)], dtype=np.int64),
                      np.array([c for (i, r0, r1, r2, c0, c1) in g3 for c in (c0, c0, c0, c1, c1, c1)], dtype=np.int64),
                      np.array([i for (i, *_) in g3 for _ in range(3)], dtype=np.int64),
                      np.array([r for (i, r0, r1, r2, c0, c1) in g3 for r in (r0, r1, r2)], dtype=np.int64))
        if g3 else None,
    }


def left_null_space(n, plan, K_d):
    """Orthonormal basis N (n, nc) of the left null space of K_d and whether K_d loses column rank."""
    nc, m = K_d.shape
    if plan is not None and plan["g2_only"] is not None:
        # planar point closures, one passive column each (five-bar, 3-RRR): float arithmetic
        Kl = K_d.tolist()
        scale = max(max(map(max, Kl)), -min(map(min, Kl))) if m else 1.0
        tol = RANK_TOL * max(scale, 1e-300)
        rows = [[0.0] * nc for _ in range(n)]
        leg_sing = False
        for i, r0, r1, c in plan["g2_only"]:
            u, w = -Kl[r1][c], Kl[r0][c]
            nn = math.hypot(u, w)
            if nn <= tol:
                leg_sing, nn = True, 1.0
            row = rows[i]
            row[r0], row[r1] = u / nn, w / nn
        return np.array(rows), leg_sing
    if plan is not None and plan["g3_only"] is not None:
        # spatial point closures, two passive columns each (6-UPS): the cross product in floats, the
        # block entries read in one gather and N written in one scatter
        rr, cc, ni, nr = plan["g3_gather"]
        vals = K_d[rr, cc].tolist() if m else []
        scale = max(float(K_d.max()), -float(K_d.min()), 1e-300) if m else 1.0
        tol = RANK_TOL * scale * scale
        out = []
        leg_sing = False
        for k in range(0, len(vals), 6):
            a0, a1, a2, b0, b1, b2 = vals[k:k + 6]
            x, y, z = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
            nn = math.sqrt(x * x + y * y + z * z)
            if nn <= tol:
                leg_sing, nn = True, 1.0
            out += (x / nn, y / nn, z / nn)
        N = np.zeros((n, nc))
        N[ni, nr] = out
        return N, leg_sing
    if plan is not None:
        N = np.zeros((n, nc))
        scale = max(float(max(K_d.max(), -K_d.min())), 1e-300) if K_d.size else 1.0
        leg_sing = False
        if plan["g1"] is not None:
            i, r0 = plan["g1"]
            N[i, r0] = 1.0
        if plan["g2"] is not None:
            i, r0, r1, c = plan["g2"]
            u, w = -K_d[r1, c], K_d[r0, c]
            nn = np.sqrt(u * u + w * w)
            if nn.min() <= RANK_TOL * scale:
                leg_sing = True
                nn = np.where(nn <= RANK_TOL * scale, 1.0, nn)
            N[i, r0] = u / nn
            N[i, r1] = w / nn
        if plan["g3"] is not None:
            i, r0, r1, r2, c0, c1 = plan["g3"]
            a0, a1, a2 = K_d[r0, c0], K_d[r1, c0], K_d[r2, c0]
            b0, b1, b2 = K_d[r0, c1], K_d[r1, c1], K_d[r2, c1]
            x, y, z = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
            nn = np.sqrt(x * x + y * y + z * z)
            if nn.min() <= RANK_TOL * scale * scale:
                leg_sing = True
                nn = np.where(nn <= RANK_TOL * scale * scale, 1.0, nn)
            N[i, r0] = x / nn
            N[i, r1] = y / nn
            N[i, r2] = z / nn
        return N, leg_sing
    if m == 0:
        return np.eye(nc), False
    U, s, _ = svd_full(K_d)
    # rank r = nc - n: m, or m - k with k idle motions kept (their null space of K_d is not a loss)
    r = nc - n
    leg_sing = bool(r > 0 and s[r - 1] <= RANK_TOL * s[0]) if s.size else False
    return U[:, r:].T.copy(), leg_sing


def _orthonormal_rows(N):
    Q, _ = np.linalg.qr(np.asarray(N, dtype=float).T)
    return Q.T


def type1_proximity(kern, K_a, K_d, N, orthonormal, B):
    """(beta, B_n, D) of kinematics.type1_proximity (B_n, D None on the 2x2 fast path above TYPE1_TOL)."""
    r = kern.row_scale
    if r is None and orthonormal and B is not None and B.shape == (2, 2):
        c0, c1 = K_a.T.tolist()
        d0, d1 = math.hypot(*c0), math.hypot(*c1)
        if min(d0, d1) > 1e-12 * max(d0, d1):
            b11, b12, b21, b22 = B.ravel().tolist()
            beta = sv2(b11 / d0, b12 / d1, b21 / d0, b22 / d1)[1]
            if beta > TYPE1_TOL:
                return float(beta), None, None
            D = np.array([d0, d1])
            return float(beta), B / D, D
    if r is None:
        Ka = K_a
        Nh = N if orthonormal else _orthonormal_rows(N)
    else:
        Ka = r[:, None] * K_a
        Nh = _orthonormal_rows(N / r[None, :])
    D = np.sqrt((Ka * Ka).sum(axis=0))
    Dmax = float(D.max()) if D.size else 0.0
    if float(D.min()) > 1e-12 * Dmax:
        Bn = (B if (r is None and orthonormal and B is not None) else Nh @ Ka) / D
    else:
        keep = D > 1e-12 * max(Dmax, 1e-300)
        Bn = (Nh @ Ka) * np.where(keep, 1.0 / np.where(keep, D, 1.0), 0.0)[None, :]
    if Bn.shape == (2, 2):
        beta = sv2(*Bn.ravel().tolist())[1]
    elif orthonormal and r is None and kern.b_monomial:
        # one nonzero per column of B (row: the closure of that actuator): the column max of |B_n|
        beta = float(np.abs(Bn.take(kern.b_diag)).min())
    else:
        beta = float(svd_values(Bn)[-1])
    return float(beta), Bn, D


def lost_direction(Bn, D):
    """Unit actuated-velocity direction t_1 (n,) with B t_1 ~ 0 (largest component positive)."""
    _, _, Vt = svd_full(Bn)
    v = Vt[-1]
    keep = D > 1e-12 * max(float(D.max()), 1e-300)
    u = np.where(keep, v / np.where(keep, D, 1.0), v)
    u = u / float(np.linalg.norm(u))
    k = int(np.argmax(np.abs(u)))
    return -u if u[k] < 0 else u


def locked_motions(kern, Kdx, k):
    """The k locked motions (nv, k): right singular vectors of [K_d K_x] (nc, m + n), embedded in v.

    With idle motions kept (``kern.n_idle``) the idle directions (the null space of K_d) are
    projected out first: they are motions of the locked mechanism at every configuration, not the
    motion a singularity adds."""
    Z = np.zeros((kern.nv, k))
    if getattr(kern, "n_idle", 0):
        Q = complement_of_idle(Kdx, kern.m, kern.n_idle)
        _, _, Vt = svd_full(Kdx @ Q)
        Z[kern.dx_cols] = Q @ Vt[-k:].T
        return Z
    _, _, Vt = svd_full(Kdx)
    Z[kern.dx_cols] = Vt[-k:].T
    return Z


def complement_of_idle(Kdx, m, k):
    """Orthonormal basis (m + n, m + n - k) of the [qd_d; xd] space orthogonal to the k idle motions
    (the null space of K_d = Kdx[:, :m], platform part zero)."""
    _, _, Vt = np.linalg.svd(Kdx[:, :m])
    Zi = np.zeros((Kdx.shape[1], k))
    Zi[:m] = Vt[m - k:].T
    U, _, _ = np.linalg.svd(Zi)
    return U[:, k:]


def moves_no_body(kern, d, q, Z):
    """True when no locked motion in Z (nv, k) moves a body (kinematics._moves_no_body)."""
    model = kern.model
    _cjj(model, d, q)
    L = kern.L
    zs = np.sqrt(np.sum(Z[kern.idx_d] ** 2, axis=0) + np.sum(Z[kern.idx_x] ** 2, axis=0))
    for jid in kern.body_joint_ids:
        T = _joint_jacobian(model, d, jid, LWA) @ Z  # (6, k)
        size = np.sqrt(np.sum(T[:3] ** 2, axis=0)) + L * np.sqrt(np.sum(T[3:] ** 2, axis=0))
        if np.any(size > RIGID_TOL * L * np.maximum(zs, 1e-300)):
            return False
    return True


def coordinate_weakness(kern, d, q, K_a, K_d, K_x) -> float:
    """How much of the weakest locked motion moves the mechanism (kinematics.coordinate_weakness)."""
    K = np.zeros((kern.nc, kern.nv))
    K[:, kern.idx_a], K[:, kern.idx_d], K[:, kern.idx_x] = K_a, K_d, K_x
    z = locked_motions(kern, K[:, kern.dx_cols], 1)[:, 0]
    model = kern.model
    _cjj(model, d, q)
    L = kern.L
    worst = 0.0
    for jid in kern.body_joint_ids:
        T = _joint_jacobian(model, d, jid, LWA) @ z
        worst = max(worst, float(np.linalg.norm(T[:3])) / L + float(np.linalg.norm(T[3:])))
    return worst / max(float(np.linalg.norm(z)), 1e-300)


class AnalysisKernels:
    """Mixin of :class:`~parallel_ctc.hotpath.python.PythonKernels`: ``analyze``."""

    def analyze(self, ws, q, closure_tol, use_K, N=None):
        """K blocks, N, A, B, J_inv, delta, t_s and the singularity flags at q (kinematics.analyze).

        ``use_K``: ws.K already holds K at q (else one kinematics pass computes it);
        ``closure_tol`` > 0: the closure error must be at most closure_tol * L, else the flags
        are OPEN and nothing else is computed. Returns an
        :class:`~parallel_ctc.hotpath.results.Analysis` ``(flags, delta, rank_loss, beta, cond_A, cond_B,
        cond_J, closure_error)`` (closure_error -1.0 when not computed); writes ws.Ka/Kd/Kx (views of ws.Kp), N, A, B, J_inv, t_s, sv, t_1.
        ``N`` (python kernels only): another basis (n, nc) of the left null space of K_d to use.
        """
        model, d = self.model, ws.pin_data
        r_cl = -1.0
        if not use_K:
            _cjj(model, d, q)  # includes the forward kinematics
            self._jacobian(ws)
            if closure_tol > 0.0:
                r_cl = self.closure_error(ws)
        elif closure_tol > 0.0:
            _fk(model, d, q)
            r_cl = self.closure_error_scaled(ws, self._residual(ws))
        if closure_tol > 0.0 and not r_cl <= closure_tol * self.L:
            return Analysis(codes.OPEN, 0.0, 0, 0.0, math.inf, math.inf, math.inf, r_cl)
        np.dot(ws.K, self.perm_P, out=ws.Kp)
        K_a, K_d, K_x = ws.Ka, ws.Kd, ws.Kx
        orthonormal = N is None
        if orthonormal and self.n_idle:
            N, leg = _idle.left_null_space_idle(ws, K_d, self.n, self.n_idle)
        elif orthonormal:
            N, leg = left_null_space(self.n, self.nplan, K_d)
        else:
            N, leg = np.asarray(N, dtype=float), False
        ws.N = N
        # fresh arrays (N, A, B, J_inv, t_s, sv, t_1 are rebound by every call: a report may keep them)
        A = ws.A = N @ K_x
        B = ws.B = N @ K_a
        if self.n == 2:
            out = self._analyze_2(ws, q, K_a, K_d, K_x, N, A, B, leg, orthonormal)
        else:
            out = self._analyze_n(ws, q, K_a, K_d, K_x, N, A, B, leg, orthonormal)
        return Analysis(*out, r_cl)

    # ------------------------------------------------------------------ n = 2
    def _analyze_2(self, ws, q, K_a, K_d, K_x, N, A, B, leg, orthonormal):
        (a11, a12), (a21, a22) = A.tolist()
        (b11, b12), (b21, b22) = B.tolist()
        sA = sv2(a11, a12, a21, a22)
        sB = sv2(b11, b12, b21, b22)
        cond_A = sA[0] / sA[1] if sA[1] > 0 else math.inf
        cond_B = sB[0] / sB[1] if sB[1] > 0 else math.inf
        type1 = sB[1] <= RANK_TOL * max(sB[0], 1e-300)
        typeA = sA[1] <= RANK_TOL * max(sA[0], 1e-300)
        if type1:
            delta = 0.0
            ws.sv = np.zeros(2)
            _, sv, Vt = svd_full(A)
            t0, t1 = Vt[-1].tolist()
            rank_loss = int(np.sum(sv <= RANK_TOL * max(sv[0], 1e-300)))
            cond_J = math.inf
        else:
            detB = b11 * b22 - b12 * b21
            j11 = -(b22 * a11 - b12 * a21) / detB
            j12 = -(b22 * a12 - b12 * a22) / detB
            j21 = -(-b21 * a11 + b11 * a21) / detB
            j22 = -(-b21 * a12 + b11 * a22) / detB
            ws.J_inv = np.array(((j11, j12), (j21, j22)))
            sa0, sa1 = self.s_a_list
            sx0, sx1 = self.s_x_inv_list
            s0, s1, V = svd2(sa0 * j11 * sx0, sa0 * j12 * sx1, sa1 * j21 * sx0, sa1 * j22 * sx1)
            ws.sv = np.array((s0, s1))
            rank_loss = int(s1 <= RANK_TOL * max(s0, 1e-300))
            t0, t1 = sx0 * V[0][1], sx1 * V[1][1]
            det = j11 * j22 - j12 * j21
            ratio = s1 / s0 if s0 > 0 else 0.0
            delta = math.copysign(ratio, det) if det != 0 else 0.0
            cond_J = s0 / s1 if s1 > 0 else math.inf
        nt = math.sqrt(t0 * t0 + t1 * t1)
        t0, t1 = t0 / nt, t1 / nt
        if abs(t1) > abs(t0):
            if t1 < 0:
                t0, t1 = -t0, -t1
        elif t0 < 0:
            t0, t1 = -t0, -t1
        ws.t_s = np.array((t0, t1))
        type2 = rank_loss > 0 or typeA
        rank_loss = max(rank_loss, int(typeA))
        if not (type1 or type2 or leg) and orthonormal and abs(delta) >= self.eps and self.row_scale is None:
            # regular configuration (the hot path): beta in float arithmetic
            c0, c1 = K_a.T.tolist()
            d0, d1 = math.hypot(*c0), math.hypot(*c1)
            if d0 > 1e-12 * d1 and d1 > 1e-12 * d0:
                beta = sv2(b11 / d0, b12 / d1, b21 / d0, b22 / d1)[1]
                if beta > TYPE1_TOL:
                    return 0, float(delta), rank_loss, beta, float(cond_A), float(cond_B), float(cond_J)
        return self._finish(ws, q, K_a, K_d, K_x, N, B, leg, orthonormal, bool(type1), type2, delta, rank_loss,
                            cond_A, cond_B, cond_J)

    # ------------------------------------------------------------------ any n
    def _analyze_n(self, ws, q, K_a, K_d, K_x, N, A, B, leg, orthonormal):
        n = self.n
        sB = svd_values(B).tolist()
        sA = svd_values(A).tolist()
        cond_B = sB[0] / sB[-1] if sB[-1] > 0 else math.inf
        cond_A = sA[0] / sA[-1] if sA[-1] > 0 else math.inf
        type1 = sB[-1] <= RANK_TOL * max(sB[0], 1e-300)
        if type1:
            delta = 0.0
            ws.sv = np.zeros(n)
            _, sv, Vt = svd_full(A)
            t = Vt[-1].tolist()
            rank_loss = int(np.sum(sv <= RANK_TOL * max(sv[0], 1e-300)))
            cond_J = math.inf
        else:
            J_inv = solve(B, A)
            np.negative(J_inv, out=J_inv)
            ws.J_inv = J_inv
            J_h = (self.s_a_col * J_inv) * self.s_x_row
            s, V = svd_small(J_h)
            ws.sv = s
            s = s.tolist()
            thr = RANK_TOL * max(s[0], 1e-300)
            rank_loss = sum(1 for x in s if x <= thr)
            t = [a * b for a, b in zip(self.s_x_inv_list, V[:, -1].tolist())]
            det = det_sign(J_inv) if n > 2 else J_inv[0, 0].item()
            ratio = s[-1] / s[0] if s[0] > 0 else 0.0
            delta = math.copysign(ratio, det) if det != 0 else 0.0
            cond_J = s[0] / s[-1] if s[-1] > 0 else math.inf
        nt = math.sqrt(sum(x * x for x in t))
        t = [x / nt for x in t]
        k = max(range(n), key=lambda i: abs(t[i]))
        if t[k] < 0:
            t = [-x for x in t]
        ws.t_s = np.array(t)
        thr_A = RANK_TOL * max(sA[0], 1e-300)
        type2 = rank_loss > 0 or sA[-1] <= thr_A
        rank_loss = max(rank_loss, sum(1 for x in sA if x <= thr_A))
        return self._finish(ws, q, K_a, K_d, K_x, N, B, leg, orthonormal, bool(type1), type2, delta, rank_loss,
                            float(cond_A), float(cond_B), float(cond_J))

    # ------------------------------------------------------------------ classification
    def _finish(self, ws, q, K_a, K_d, K_x, N, B, leg, orthonormal, type1_exact, type2, delta, rank_loss,
                cond_A, cond_B, cond_J):
        """Type-1 proximity, coordinate-singularity checks, flags (kinematics._finish)."""
        beta, Bn, D = type1_proximity(self, K_a, K_d, N, orthonormal, B)
        type1 = bool(type1_exact or beta <= TYPE1_TOL)
        if type1:
            ws.t_1 = lost_direction(Bn, D)
        coordinates = False
        d = ws.pin_data
        if type2 and not leg:
            Z = locked_motions(self, ws.Kp[:, self.n:], max(rank_loss, 1))
            if moves_no_body(self, d, q, Z):
                coordinates, type2 = True, False
        near = near_coord = False
        if not (leg or type2 or coordinates or type1) and abs(delta) < self.eps:
            near = True
            if self.has_angle_chain and coordinate_weakness(self, d, q, K_a, K_d, K_x) < COORDINATE_WEAKNESS_TOL:
                near, near_coord = False, True
        flags = ((codes.LEG if leg else 0) | (codes.TYPE1_EXACT if type1_exact else 0) | (codes.TYPE2 if type2 else 0)
                 | (codes.TYPE1 if type1 else 0) | (codes.NEAR if near else 0) | (codes.COORDINATES if coordinates else 0)
                 | (codes.NEAR_COORDINATES if near_coord else 0))
        return flags, float(delta), int(rank_loss), float(beta), float(cond_A), float(cond_B), float(cond_J)
