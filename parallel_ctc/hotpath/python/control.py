"""Platform estimator and the controller step (eqs. 19, 20, 24, 27, 12, 13) on the workspace.

The algorithms of :mod:`parallel_ctc.control` (its module notes: the FGM estimate warm-started
from the tracked pose, the attenuated pseudo-inverse of section 3.3 for the platform velocity,
the dead-reckoning along t_s; the PD law in the stable convention and the four laws). The
results stay in the objects' buffers; the step returns a status code
(:mod:`parallel_ctc.hotpath.codes`) and a few numbers, and the public layer raises.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .. import codes
from ..results import Estimate
from .analysis import COORDINATE_WEAKNESS_TOL, coordinate_weakness
from .models import transition
from . import idle as _idle
from .small import solve, svd_small

_integrate = pin.integrate
_difference = pin.difference



def _passive_solve(kern, Kd, rhs):
    """K_d^+ rhs (m,): least squares, truncated at rank m - k with k idle motions kept (the idle rates
    zero: the estimator measures no idle motion)."""
    if kern.n_idle:
        return _idle.kd_split(Kd, kern.n_idle)[0] @ rhs
    return solve(Kd.T @ Kd, Kd.T @ rhs)

class Estimator:
    """Closed tree state (q, v) from the actuated measurements (control.PlatformEstimator).

    Buffers/state: ``q`` (nq,), ``v`` (nv,), ``q_track``, ``v_track``, ``bias`` (n,),
    ``t_last`` (None before the first timed call), ``observed``, ``residual``,
    ``assembly_mode``, ``flags``/``delta``/``beta`` of the analyze at q, ``ws`` (analyze results at q).
    """

    def __init__(self, kern, eps, alpha, attenuate, accept_residual, tol, bias_time, band_scale):
        self.kern = kern
        self.eps, self.alpha = float(eps), float(alpha)
        self.attenuate = bool(attenuate)
        self.accept_residual = float(accept_residual)
        self.tol = float(tol)
        self.bias_time = float(bias_time)
        self.band_scale = float(band_scale)
        self.ws = kern.workspace()
        self._ws2 = None  # for the analyze at the tracked pose (beyond the fold)
        self.residual = 0.0
        self.flags = 0
        self.delta = self.beta = 0.0
        self.rank_loss = 0
        self.conds = (math.inf, math.inf, math.inf)

    def reset(self, q0, v0=None):
        kern = self.kern
        self.q = np.array(q0, dtype=float)
        self.q_track = self.q.copy()
        self.v_track = np.zeros(kern.nv) if v0 is None else np.array(v0, dtype=float)
        self.v = np.zeros(kern.nv)
        self.t_last = None
        self.observed = 1.0
        self.assembly_mode = 0
        self.bias = np.zeros(kern.n)

    # ------------------------------------------------------------------ pieces
    def _attenuated(self, scale):
        """(J_h, s, V, g) of the homogenised J_inv, or None far from singularity (every g_i = 1)."""
        kern, ws = self.kern, self.ws
        eps = scale * self.eps
        alpha = self.alpha
        sv = ws.sv
        if abs(self.delta) >= alpha * eps and sv[-1] >= alpha * eps * sv[0]:
            return None
        J_h = (kern.s_a[:, None] * ws.J_inv) * kern.s_x_inv[None, :]
        s, V = svd_small(J_h)
        s0 = s[0]
        g = np.array([transition(si / s0, eps, alpha) for si in s])
        return J_h, s, V, g

    def _platform_velocity(self, att, qd_a, xd_des):
        """xd = J_g^+ qd_a + (I - J_g^+ J_inv) xd_des (n,): attenuated pseudo-inverse (section 3.3)."""
        kern = self.kern
        if att is None:
            return solve(self.ws.J_inv, qd_a)
        J_h, s, V, g = att
        Us = J_h @ V
        coef = np.where(s > 0, g / np.where(s > 0, s * s, 1.0), 0.0)
        Jp_h = (V * coef[None, :]) @ Us.T
        xd_h = Jp_h @ (kern.s_a * qd_a) + (kern.eye_n - Jp_h @ J_h) @ (xd_des / kern.s_x_inv)
        return xd_h * kern.s_x_inv

    def _tree_velocity(self, qd_a, xd, out):
        kern, ws = self.kern, self.ws
        out[kern.idx_a] = qd_a
        out[kern.idx_x] = xd
        if kern.m:
            Kd = ws.Kd
            out[kern.idx_d] = -_passive_solve(kern, Kd, ws.Ka @ qd_a + ws.Kx @ xd)
        return out

    # ------------------------------------------------------------------ estimate
    def estimate(self, q_a, qd_a, xd_des, t):
        """An Estimate (status, residual, assembly_mode) at time t (None: no time); q, v and ws at the estimate."""
        kern, ws = self.kern, self.ws
        model = kern.model
        dt = 0.0
        if t is not None:
            if self.t_last is not None and t > self.t_last:
                dt = t - self.t_last
            self.t_last = t
        guess = _integrate(model, self.q_track, dt * self.v_track) if dt > 0 else self.q_track.copy()
        guess[kern.idx_qa] = q_a
        if kern.solve_closure(ws, guess, 0, self.tol, 25, 0.5, True).status == 0:
            self.residual = 0.0
        else:
            # no exact FGM solution near the prediction (beyond the fold): the closest configuration
            self.residual = kern.least_squares_closure(ws, guess, 0)
            if self.residual > self.accept_residual:
                return Estimate(codes.EST_INCONSISTENT, self.residual, self.assembly_mode)
        q = ws.q
        flags, delta, rank_loss, beta, cA, cB, cJ, _ = kern.analyze(ws, q, 0.0, True)
        self.flags, self.delta, self.beta, self.rank_loss, self.conds = flags, delta, beta, rank_loss, (cA, cB, cJ)
        if flags & codes.TYPE1_EXACT:
            return Estimate(codes.EST_TYPE1, self.residual, self.assembly_mode)
        # the velocity handed to the controller: attenuated in the controller's band (section 3.3)
        att_c = self._attenuated(1.0)
        xd_c = self._platform_velocity(att_c, qd_a, xd_des)
        xd = xd_c if (self.attenuate or att_c is None) else solve(ws.J_inv, qd_a)
        v = self._tree_velocity(qd_a, xd, np.zeros(kern.nv))
        # the tracking (steps 3-4) uses the estimator's wider band (band_scale)
        att = self._attenuated(self.band_scale)
        xd_att = self._platform_velocity(att, qd_a, xd_des)
        lam = min(1.0, dt / self.bias_time) if dt > 0 else 0.0
        e = xd_att - xd_des - self.bias
        s_x_inv = kern.s_x_inv
        if att is not None:
            _, _, V, g = att
            e = ((V * g[None, :]) @ (V.T @ (e / s_x_inv))) * s_x_inv
        self.bias = self.bias + lam * e
        if att is None and att_c is None:  # far: the prediction's velocity is J_inv^-1 qd_a = xd
            v_pred = v
        else:
            v_pred = self._tree_velocity(qd_a, self._platform_velocity(att, qd_a, xd_des + self.bias), np.zeros(kern.nv))
        if att is None:
            self.q_track = q
            self.observed = 1.0
        else:
            _, _, V, g = att
            dx_h = _difference(model, q, guess)[kern.idx_x] / s_x_inv
            corr = np.zeros(kern.nv)
            dx = ((V * (1.0 - g)[None, :]) @ (V.T @ dx_h)) * s_x_inv
            corr[kern.idx_x] = dx
            if kern.m:  # passive joints moved with the platform at fixed q_a (first order)
                Kd = ws.Kd
                corr[kern.idx_d] = -_passive_solve(kern, Kd, ws.Kx @ dx)
            self.q_track = _integrate(model, q, corr)
            self.observed = float(g[-1])
        self.v_track = v_pred
        self.q = q
        self.v = v
        # the side the estimator is on: that of q, except beyond the fold (least-squares fallback),
        # where it is the tracked pose's
        self.assembly_mode = 1 if delta > 0 else (-1 if delta < 0 else 0)
        if self.residual > 0.0 and att is not None:
            if self._ws2 is None:
                self._ws2 = kern.workspace()
            d2 = kern.analyze(self._ws2, self.q_track, 0.0, False).delta
            mode_track = 1 if d2 > 0 else (-1 if d2 < 0 else 0)
            if mode_track:
                self.assembly_mode = mode_track
        return Estimate(codes.OK, self.residual, self.assembly_mode)


class ControllerKernel:
    """One controller law with its estimator (control.Controller.step); see codes for the statuses.

    Buffers after a step: ``tau`` (n,), ``u``, ``e``, ``q_d``, ``qd_d`` (n,), ``sigma``, ``delta``;
    ``estimator`` holds q, v and the analyze at q. ``keep_platform`` (laws 1-3; ignored by CTC):
    the simplified torque gets ``+ J^{T+}_g w_p(u)``, (24) ``tau' = w_b + J^{T+}_g w_p`` and (27)
    ``tau* = G w_b + J^{T+}_g w_p`` (eq. 13 with the attenuated pseudo-inverse of section 3.3).
    """

    def __init__(self, kern, law, kp, kv, eps, alpha, eta, ref, estimator_params, sigma_fn=None,
                 keep_platform=False):
        self.kern = kern
        self.law_code = int(law)
        self.uses_simplified = self.law_code >= 1
        self.uses_G = self.law_code >= 2
        self.uses_eta = self.law_code == 3
        self.keep_platform = bool(keep_platform) and self.uses_simplified
        self.kp = np.asarray(kp, dtype=float)
        self.kv = np.asarray(kv, dtype=float)
        self.eps, self.alpha = float(eps), float(alpha)
        self.eta = np.asarray(eta, dtype=float)
        self.sigma_fn = sigma_fn
        time, q_a, qd_a, qdd_a, xd, xdd = ref
        self.T = np.asarray(time, dtype=float)
        self.T_list = self.T.tolist()
        self.ref = (q_a, qd_a, qdd_a, xd, xdd)
        self.inv_dt = (len(self.T) - 1) / (self.T_list[-1] - self.T_list[0]) if len(self.T) > 1 and self.T_list[-1] > self.T_list[0] else 0.0
        self.estimator = Estimator(kern, eps, alpha, self.uses_simplified, **estimator_params)
        self.ws = self.estimator.ws
        self.tau = np.zeros(kern.n)
        self.sigma = 0.0
        self.delta = 0.0
        self.bad_sigma = math.nan

    def reset(self, q0, v0=None):
        self.estimator.reset(q0, v0)

    def reference_at(self, t):
        """(q_a, qd_a, qdd_a, xd, xdd) at t: linear interpolation, held at the ends (control.Reference.at)."""
        T = self.T_list
        q_a, qd_a, qdd_a, xd, xdd = self.ref
        if t <= T[0]:
            k, w = 0, 0.0
        elif t >= T[-1]:
            return q_a[-1], np.zeros_like(qd_a[-1]), np.zeros_like(qdd_a[-1]), np.zeros_like(xd[-1]), np.zeros_like(xdd[-1])
        else:
            k = int((t - T[0]) * self.inv_dt)
            nT = len(T)
            # the k of searchsorted(T, t, "right") - 1, from a guess on a uniform grid
            if not (0 <= k < nT and T[k] <= t and (k + 1 >= nT or t < T[k + 1])):
                k = int(np.searchsorted(self.T, t, side="right") - 1)
            k = min(k, nT - 2)
            w = (t - T[k]) / (T[k + 1] - T[k])
            if w < 1e-9:
                return q_a[k], qd_a[k], qdd_a[k], xd[k], xdd[k]

        def lerp(a):
            return a[k] + w * (a[k + 1] - a[k])

        return lerp(q_a), lerp(qd_a), lerp(qdd_a), lerp(xd), lerp(xdd)

    def sigma_of(self, delta):
        if not self.uses_simplified:
            return 0.0
        if self.sigma_fn is None:
            return 1.0 - transition(abs(delta), self.eps, self.alpha)
        val = float(self.sigma_fn(delta, self.eps, self.alpha))
        if not (0.0 <= val <= 1.0):
            self.bad_sigma = val
            return None
        return val

    def step(self, t, q_a, qd_a):
        """Torques into ``tau`` from the measured q_a, qd_a (n,) at time t; returns the status."""
        kern = self.kern
        est = self.estimator
        q_d, qd_d, qdd_d, xd_d, xdd_d = self.reference_at(t)
        self.q_d, self.qd_d = q_d, qd_d
        status = est.estimate(q_a, qd_a, xd_d, t).status
        if status:
            return status
        flags, delta = est.flags, est.delta
        self.delta = delta
        ws = self.ws
        q, v = est.q, est.v
        # stops at a Type-1 or a coordinate singularity (control.Controller._stop_at_singularity)
        if flags & codes.COORDINATES:
            return codes.STOP_COORDINATES
        if (abs(delta) < self.alpha * self.eps and kern.has_angle_chain
                and coordinate_weakness(kern, ws.pin_data, q, ws.Ka, ws.Kd, ws.Kx) < COORDINATE_WEAKNESS_TOL):
            return codes.STOP_NEAR_COORDINATES
        if flags & codes.TYPE1 and not flags & codes.TYPE2:
            return codes.STOP_TYPE1
        return self.law(ws, q, v, flags, delta, q_a, qd_a, q_d, qd_d, qdd_d, xdd_d)

    def law(self, ws, q, v, flags, delta, q_a, qd_a, q_d, qd_d, qdd_d, xdd_d):
        """The PD law (19) and the model of the controller at the estimated (q, v), whose analyze is in
        ``ws`` (flags, delta): torques into ``tau``; returns the status."""
        kern = self.kern
        e = q_a - q_d
        ed = qd_a - qd_d
        u = qdd_d - self.kv * ed - self.kp * e
        self.e, self.u = e, u
        self.delta = delta
        sig = self.sigma_of(delta)
        if sig is None:
            return codes.BAD_SIGMA
        self.sigma = sig
        tau = np.zeros(kern.n)
        G_done = False
        kern.tree_terms(ws, q, v)  # shared by both models in the switching band
        if sig < 1.0:
            if flags & (codes.TYPE2 | codes.COORDINATES | codes.TYPE1 | codes.TYPE1_EXACT):
                return codes.MODEL_SINGULAR  # (17) is undefined there
            if kern.general_model(ws, v):
                return codes.MODEL_SINGULAR
            tau += (1.0 - sig) * (ws.M @ u + ws.c)
        if sig > 0.0:
            keep = self.keep_platform
            if keep:
                kern.simplified_model(ws, xdd_d, True)
            else:
                kern.simplified_model(ws, xdd_d)
            tau_s = ws.Mq @ u + ws.cq
            if self.uses_G:
                kern.projector_G(ws, delta, self.eps, self.alpha)
                G_done = True
                tau_s = ws.G @ tau_s
            if keep:  # (24)/(27) + J^{T+}_g w_p (eq. 13)
                tau_s = tau_s + kern.platform_pinv(ws, ws.Mp @ u + ws.cp, delta, self.eps, self.alpha, G_done)
            tau += sig * tau_s
        if self.uses_eta:
            if not G_done:
                kern.projector_G(ws, delta, self.eps, self.alpha)
            tau += (kern.eye_n - ws.G) @ self.eta
        self.tau = tau
        if not np.isfinite(tau).all():
            return codes.NONFINITE_TORQUE
        return codes.OK
