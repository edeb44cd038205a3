"""Dynamic models on the workspace: tree terms, general model (17), simplified model (21), G, tau (6).

Formulas of :mod:`parallel_ctc.dynamics` (its module notes): ``f = rnea(q, v, a) + friction(v)``,
``w_b = f_a - K_a^T lambda_d``, ``w_p = f_x - K_x^T lambda_d`` with ``lambda_d = K_d^{T+} f_d``
(eqs. 4, 5), ``tau = w_b - B^T A^-T w_p`` (6); (17) ``tau = M qdd_a + c`` with
``M = W^T M_t W``, ``c = W^T (M_t a_0 + h)``; (21) ``tau' = M_q u + c_q``; G of section 3.3;
the platform wrench at the accelerations of (21), ``w_p(u) = M_p u + c_p``, and the attenuated
pseudo-inverse ``J^{T+}_g`` of J_inv^T (section 3.3) of the ``platform_wrench="keep"`` laws
(24)/(27) ``+ J^{T+}_g w_p`` (eq. 13).
Each kernel reads the K blocks, N, A, B, J_inv of the last ``analyze`` on the workspace and the
tree terms of the last ``tree_terms``; results go to the workspace's buffers.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from . import idle as _idle
from .small import solve, solve_or_none, svd_small

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_fk = pin.forwardKinematics
_classical = pin.getFrameClassicalAcceleration
_place = pin.updateFramePlacement
_velocity = pin.getFrameVelocity
_crba = pin.crba
_rnea = pin.rnea


def smooth_step(t: float) -> float:
    """C-infinity monotonic step: 0 for t <= 0, 1 for t >= 1 (dynamics.smooth_step)."""
    if t <= 0.0:
        return 0.0
    if t >= 1.0:
        return 1.0
    a = math.exp(-1.0 / t)
    b = math.exp(-1.0 / (1.0 - t))
    return a / (a + b)


def transition(abs_delta: float, eps: float, alpha: float) -> float:
    """Attenuation in [0, 1]: 0 for |delta| < eps, 1 for |delta| >= alpha eps (no argument checks)."""
    return smooth_step((abs_delta - eps) / ((alpha - 1.0) * eps))


def _rotation_drift(model, d, f1, f2, dalpha):
    """Drift of the rotation rows log3(R2^T R1) of a frame closure (dynamics._rotation_drift)."""
    M1, M2 = _place(model, d, f1), _place(model, d, f2)
    R1 = M1.rotation
    R = M2.rotation.T @ R1
    w1 = _velocity(model, d, f1, LWA).angular
    w2 = _velocity(model, d, f2, LWA).angular
    dw = w1 - w2
    delta = R1.T @ dw
    Jl = pin.Jlog3(R)
    out = Jl @ (R1.T @ (dalpha - np.cross(w1, dw)))
    nd = float(np.linalg.norm(delta))
    if nd > 0.0:
        h = 1e-5 / nd
        dJ = (pin.Jlog3(R @ pin.exp3(h * delta)) - pin.Jlog3(R @ pin.exp3(-h * delta))) / (2 * h)
        out = out + dJ @ delta
    return out


class ModelKernels:
    """Mixin of :class:`~parallel_ctc.hotpath.python.PythonKernels`: the dynamic models."""

    # ------------------------------------------------------------------ tree level
    def friction_into(self, v, out):
        """out += fs sign(v) + fv v (nv,), the joint friction of the URDF ``<dynamics>``.

        Read from the model at every call (a user may change ``model.friction`` / ``damping``); a model
        without joint friction adds nothing (the sum would add exact zeros)."""
        model = self.model
        fs, fv = model.friction, model.damping
        if fs.any() or fv.any():
            out += fs * np.sign(v) + fv * v
        return out

    def closure_drift(self, ws, q, v):
        """gamma = Kdot v (nc,) into ws.gamma: classical accelerations of the closure frames at a = 0."""
        model, d = self.model, ws.pin_data
        _fk(model, d, q, v, self.zero_v)
        plan = self.cplan
        if plan.point_only:
            acc = [_classical(model, d, f, LWA).linear.tolist() for f in plan.frames]
            ws.gamma[:] = [acc[a][r] - acc[b][r] for a, b, r in plan.rowplan]
            return ws.gamma
        acc = [_classical(model, d, f, LWA).vector for f in plan.frames]
        gamma = ws.gamma
        for a, b, o, cnt, sel, rot in plan.blocks:
            g = acc[a] - acc[b]
            if rot:
                g[3:] = _rotation_drift(model, d, plan.frames[a], plan.frames[b], g[3:])
            gamma[o:o + cnt] = g[sel]
        return gamma

    def tree_terms(self, ws, q, v):
        """ws.gamma = Kdot v, ws.Mt = M_t(q) (symmetric), ws.h = rnea(q, v, 0) + friction(v)."""
        self.closure_drift(ws, q, v)
        model, d = self.model, ws.pin_data
        M = _crba(model, d, q)
        Mt = ws.Mt
        np.copyto(Mt, M)
        np.copyto(Mt, M.T, where=self.lower_mask)
        np.copyto(ws.h, _rnea(model, d, q, v, self.zero_v))
        self.friction_into(v, ws.h)

    # ------------------------------------------------------------------ (17)
    def general_model(self, ws, v):
        """(17) at the state of the last analyze / tree_terms: ws.W, ws.a0, ws.M, ws.c. Returns
        0, or 1 when H = [K_d K_x] is singular (a Type-2 singularity) or the solve not finite."""
        n = self.n
        rhs = ws.rhs_g
        rhs[:, :n] = ws.Ka
        rhs[:, n] = ws.gamma
        if self.n_idle:
            return self._general_model_idle(ws, rhs)
        sol = solve_or_none(ws.Kp[:, n:], rhs)
        if sol is None or not np.isfinite(sol).all():
            return 1
        # W = P [I; -sol[:, :n]], a0 = P [0; -sol[:, n]] in tree order (P: the [a d x] permutation)
        Wp, a0p = ws.Wp, ws.a0p
        np.negative(sol[:, :n], out=Wp[n:])
        np.negative(sol[:, n], out=a0p[n:])
        W = np.dot(self.perm_P, Wp, out=ws.W)
        a0 = np.dot(self.perm_P, a0p, out=ws.a0)
        Mt = ws.Mt
        WT = W.T
        M = WT @ Mt @ W
        np.multiply(M + M.T, 0.5, out=ws.M)
        np.matmul(WT, Mt @ a0 + ws.h, out=ws.c)
        return 0

    def _general_model_idle(self, ws, rhs):
        """(17) with k idle motions kept: H = [K_d K_x] (nc, m + n) has full row rank nc off Type 2;
        the minimum-norm W and a0, then the idle accelerations from their own dynamics
        (hotpath/python/idle.py: W <- W - Z (Z^T M_t Z)^+ Z^T M_t W, likewise a0), which is the
        Schur complement of the idle block of the (n + k)-DoF model."""
        n = self.n
        Hp, Zdx, ratio = _idle.null_split(ws.Kp[:, n:], self.nc)
        if not ratio > 1e-9:  # RANK_TOL: H loses rank beyond the idle motions (Type 2, leg)
            return 1
        sol = Hp @ rhs
        Wp, a0p = ws.Wp, ws.a0p
        np.negative(sol[:, :n], out=Wp[n:])
        np.negative(sol[:, n], out=a0p[n:])
        Z = self.perm_P[:, n:] @ Zdx  # (nv, k) the idle directions in tree order
        W0, a00 = self.perm_P @ Wp, self.perm_P @ a0p
        a0, W = _idle.idle_consistent(ws.Mt, ws.h, Z, a00, W0)
        ws.W[:], ws.a0[:] = W, a0
        Mt = ws.Mt
        M = W.T @ Mt @ W
        np.multiply(M + M.T, 0.5, out=ws.M)
        np.matmul(W.T, Mt @ a0 + ws.h, out=ws.c)
        return 0 if np.isfinite(ws.M).all() and np.isfinite(ws.c).all() else 1

    # ------------------------------------------------------------------ (21)
    def simplified_model(self, ws, xdd, platform=False):
        """(21) at the state of the last analyze / tree_terms with planned xdd (n,): ws.Mq, ws.cq.

        With ``platform``: also ws.Mp (n, n), ws.cp (n,), the platform wrench (5) at the same
        accelerations, ``w_p(u) = M_p u + c_p = f_x + P_x f_d`` with ``P_x = -K_x^T K_d^{+T}``
        (N or N m per platform coordinate; ``wrenches``' ``w_p = f_x - K_x^T lambda_d``)."""
        idx_a, idx_d = self.idx_a, self.idx_d
        Mt = ws.Mt
        a_c = ws.a_c
        a_c[self.idx_x] = xdd
        if self.m:
            Kd, K_a = ws.Kd, ws.Ka
            if self.n_idle:  # rank m - k: the truncated pseudo-inverse, idle accelerations from their dynamics
                Kd_pinv, Zd = _idle.kd_split_cached(ws, Kd, self.n_idle)
            else:
                Kd_pinv = solve(Kd.T @ Kd, Kd.T)  # (m, nc) left inverse
            E = ws.E
            E[idx_d, :] = -Kd_pinv @ K_a
            a_c[idx_d] = -Kd_pinv @ (ws.Kx @ xdd + ws.gamma)
            if self.n_idle:
                Z = np.zeros((self.nv, self.n_idle))
                Z[idx_d] = Zd
                a_new, E_new = _idle.idle_consistent(Mt, ws.h, Z, a_c, E)
                a_c[:], E[:] = a_new, E_new
            P_d = -K_a.T @ Kd_pinv.T  # (n, m): w_b = f_a + P_d f_d
            MtE = Mt @ E
            f_c = Mt @ a_c + ws.h
            np.add(MtE[idx_a], P_d @ MtE[idx_d], out=ws.Mq)
            np.add(f_c[idx_a], P_d @ f_c[idx_d], out=ws.cq)
            if platform:
                P_x = -ws.Kx.T @ Kd_pinv.T  # (n, m): w_p = f_x + P_x f_d
                idx_x = self.idx_x
                np.add(MtE[idx_x], P_x @ MtE[idx_d], out=ws.Mp)
                np.add(f_c[idx_x], P_x @ f_c[idx_d], out=ws.cp)
        else:
            MtE = Mt @ ws.E
            f_c = Mt @ a_c + ws.h
            np.add(MtE[idx_a], np.zeros((self.n, 0)) @ MtE[idx_d], out=ws.Mq)
            np.add(f_c[idx_a], np.zeros((self.n, 0)) @ f_c[idx_d], out=ws.cq)
            if platform:
                ws.Mp[:] = MtE[self.idx_x]
                ws.cp[:] = f_c[self.idx_x]

    # ------------------------------------------------------------------ G
    def _svd_h(self, eps, alpha, J_inv):
        """(J_h, s, U, g) of section 3.3: ``J_h = S_a J_inv S_x^-1`` (homogenised), s (n,) and U (n, n)
        the singular values and right singular vectors of J_h^T (left of J_h), g_i the attenuations
        transition(s_i / s_max, eps, alpha)."""
        s_a = self.s_a
        J_h = (s_a[:, None] * J_inv) * self.s_x_inv[None, :]
        s, U = svd_small(J_h.T)
        smax = s[0]
        g = np.array([transition(si / smax if smax > 0 else 0.0, eps, alpha) for si in s])
        return J_h, s, U, g

    def projector_G(self, ws, delta, eps, alpha):
        """G of section 3.3 into ws.G from ws.J_inv; returns True when G = I (every g_i = 1).

        The SVD it computes stays in ``ws.svd_G`` (None on the fast path far from singularity) for
        :meth:`platform_pinv` with ``reuse``."""
        G = ws.G
        if abs(delta) >= alpha * eps and eps > 0 and alpha > 1:
            ws.svd_G = None
            np.copyto(G, self.eye_n)
            return True
        svd = ws.svd_G = self._svd_h(eps, alpha, ws.J_inv)
        _, s, U, g = svd
        s_a = self.s_a
        if np.all(g == 1.0):
            np.copyto(G, self.eye_n)
            return True
        G_h = (U * g[None, :]) @ U.T
        G[:] = (G_h / s_a[None, :]) * s_a[:, None] if not self.s_a_uniform else G_h
        return False

    def platform_pinv(self, ws, y, delta, eps, alpha, reuse=False):
        """``J^{T+}_g y`` (n,): the attenuated pseudo-inverse of J_inv^T (section 3.3) applied to a
        platform wrench y (n,), N or N m -> actuator torques (n,), N m or N.

        ``J^{T+}_g = S_a U diag(g_i / s_i^2) U^T J_h S_x^-1`` with the SVD and the weights g_i of G
        (:meth:`_svd_h`): bounded through a Type-2 singularity (g_i = 0 where s_i / s_max < eps),
        ``J_inv^T J^{T+}_g = S_x^-1 V diag(g) V^T S_x`` and, far from singularity (every g_i = 1),
        exactly J_inv^-T (solved directly where |delta| >= alpha eps, as G = I there). ``reuse``:
        the SVD of the last :meth:`projector_G` on ``ws`` (same delta, eps, alpha, same J_inv)."""
        if abs(delta) >= alpha * eps and eps > 0 and alpha > 1:
            return solve(ws.J_inv.T, y)
        svd = ws.svd_G if reuse and ws.svd_G is not None else None
        if svd is None:
            svd = ws.svd_G = self._svd_h(eps, alpha, ws.J_inv)
        J_h, s, U, g = svd
        coef = np.where(s > 0, g / np.where(s > 0, s * s, 1.0), 0.0)
        return self.s_a * (U @ (coef * (U.T @ (J_h @ (self.s_x_inv * y)))))

    # ------------------------------------------------------------------ (4)-(6)
    def wrenches(self, ws, q, v, a):
        """f, lambda_d, w_b, w_p (eqs. 4, 5) into ws at the state of the last analyze."""
        f = ws.f = _rnea(self.model, ws.pin_data, q, v, a)  # a new array (Pinocchio's binding copies)
        self.friction_into(v, f)
        fp = f.take(self.adx)  # [f_a f_d f_x]
        n, m = self.n, self.m
        lam = ws.lam
        f_d = fp[n:n + m]
        if m and f_d.any() and self.n_idle:
            np.matmul(_idle.kd_split_cached(ws, ws.Kd, self.n_idle)[0].T, f_d, out=lam)  # idle part of f_d out
        elif m and f_d.any():
            Kd = ws.Kd
            np.matmul(Kd, solve(Kd.T @ Kd, f_d), out=lam)
        else:
            lam[:] = 0.0
        np.subtract(fp[:n], ws.Ka.T @ lam, out=ws.w_b)
        np.subtract(fp[n + m:], ws.Kx.T @ lam, out=ws.w_p)

    def inverse_dynamics(self, ws, q, v, a):
        """tau (6) into ws.tau (and the wrenches); 0, or 1 when A^T mu = w_p is singular / not finite."""
        self.wrenches(ws, q, v, a)
        mu = solve_or_none(ws.A.T, ws.w_p)
        if mu is None or not all(map(math.isfinite, mu.tolist())):
            return 1
        np.subtract(ws.w_b, ws.B.T @ mu, out=ws.tau)
        return 0
