"""One control period of the simulated true robot (simulation.Plant): constrained dynamics, projection.

Semi-implicit Euler at the step dt of Pinocchio's ``constraintDynamics`` with the motor torques
held, the regularised Coulomb and viscous joint friction integrated linearly implicitly (its
velocity derivative times dt added to the joint armature for the step), optional Coulomb
friction in the passive and cut joints, then the projection of q and v onto the closure
manifold; or, with elastic closures, the linearly implicit spring-damper step. Formulas of
:mod:`parallel_ctc.simulation`; the friction of the joints that have none is not evaluated
(it adds exactly zero), the closure forces are copied once per period.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from . import idle as _idle
from .small import solve

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_constraint_dynamics = pin.constraintDynamics
_integrate = pin.integrate
_crba = pin.crba


class PlantKernel:
    """State ``q`` (nq,), ``v`` (nv,), ``lam`` (constraint forces, Pinocchio's layout), ``t``,
    ``max_residual``; :meth:`period` advances one control period."""

    def __init__(self, kern, model, cms, cds, *, dt, nsub, coulomb_velocity, passive_friction, pin_radius,
                 closure_stiffness, closure_damping, lam_rows, leg_passive):
        self.kern = kern  # the robot's kernels (closure residual and Jacobian on the nominal geometry)
        self.kws = kern.workspace()
        self.model = model
        self.pdata = model.createData()
        self.cms, self.cds = cms, cds
        pin.initConstraintDynamics(model, self.pdata, cms, cds)
        self.prox = pin.ProximalSettings(1e-12, 1e-10, 20)
        self.dt = float(dt)
        self.nsub = int(nsub)
        self.vs2 = float(coulomb_velocity) ** 2
        self.passive = float(passive_friction) > 0
        self.mu_r = float(passive_friction) * float(pin_radius)
        self.vs = float(coulomb_velocity)
        self.k = None if closure_stiffness is None else float(closure_stiffness)
        self.c = float(closure_damping)
        self.arm0 = model.armature.copy()
        self.fs = model.friction.copy()  # Pinocchio returns a copy on every access
        self.fv = model.damping.copy()
        nv = model.nv
        self.nv = nv
        fs, fv, a0 = self.fs.tolist(), self.fv.tolist(), self.arm0.tolist()
        self.fric = tuple((i, fs[i], fv[i], a0[i]) for i in range(nv) if fs[i] != 0.0 or fv[i] != 0.0)
        self.arm = self.arm0.copy()
        self.tau_buf = np.zeros(nv)
        self.lam_rows = lam_rows
        self.leg_passive = leg_passive
        self.lam = np.zeros(sum(cm.residualSize() for cm in cms))
        self.q = None
        self.v = None
        self.t = 0.0
        self.max_residual = 0.0

    def reset(self, q0, v0=None):
        self.q = np.array(q0, dtype=float)
        self.v = np.zeros(self.nv) if v0 is None else np.array(v0, dtype=float)
        self.lam = np.zeros(sum(cm.residualSize() for cm in self.cms))
        self.t = 0.0
        self.max_residual = 0.0

    # ------------------------------------------------------------------ pieces
    def _friction(self, v, tau_motor):
        """tau = tau_motor - fs v / sqrt(v^2 + vs^2) - fv v, and the armature of the implicit step."""
        if not self.fric:  # no joint friction: tau = tau_motor, the armature stays arm0 (set in period)
            return tau_motor
        tau = self.tau_buf
        np.copyto(tau, tau_motor)
        arm = self.arm
        if self.fric:
            vl = v.tolist()
            vs2, dt = self.vs2, self.dt
            for i, fs, fv, a0 in self.fric:
                vi = vl[i]
                root = math.sqrt(vi * vi + vs2)
                tau[i] = tau_motor[i] - fs * vi / root - fv * vi
                arm[i] = a0 + dt * (fs * vs2 / (root * root * root) + fv)
        self.model.armature = arm
        return tau

    def _passive_friction(self, q, v):
        """Coulomb friction mu r |F| in the passive and cut joints, opposing their rates (simulation)."""
        model, d = self.model, self.pdata
        f = np.zeros(self.nv)
        vs = self.vs
        pin.computeJointJacobians(model, d, q)
        for k, c in enumerate(self.kern.closures):
            F = float(np.linalg.norm(self.lam[self.lam_rows[k]][:3]))
            mag = self.mu_r * F
            if mag == 0:
                continue
            js = self.leg_passive[k]
            if len(js):
                w = v[js]
                f[js] -= mag * w / np.sqrt(w * w + vs * vs)
            J1 = pin.getFrameJacobian(model, d, c.frame1_id, LWA)[3:]
            J2 = pin.getFrameJacobian(model, d, c.frame2_id, LWA)[3:]
            Jr = J1 - J2
            w = Jr @ v
            m = -mag * w / math.sqrt(float(w @ w) + vs * vs)
            f += Jr.T @ m
        return f

    def project(self):
        """Project q, then v, onto the closure manifold (minimum-norm Gauss-Newton); track the drift."""
        kern, ws = self.kern, self.kws
        r, _ = kern.closure(ws, self.q, True)
        self.max_residual = max(self.max_residual, r)
        K, phi = ws.K, ws.phi
        if r > 1e-13:
            dq = -K.T @ solve(K @ K.T, phi)
            self.q = _integrate(self.model, self.q, dq)
            kern.jacobian_only(ws, self.q)  # K at the projected q (its residual is not used)
        self.v = self.v - K.T @ solve(K @ K.T, K @ self.v)
        if kern.n_idle:
            self.v = _idle.drop_massless_idle(kern, self.model, self.pdata, self.q, K, self.v)

    # ------------------------------------------------------------------ periods
    def period(self, tau_applied):
        """Advance one control period with the (saturated) torques (n,) held; returns 0, or 1 for a
        non-finite state."""
        if self.k is not None:
            return self._period_compliant(tau_applied)
        model, d, cms, cds, prox = self.model, self.pdata, self.cms, self.cds, self.prox
        dt = self.dt
        tau_motor = np.zeros(self.nv)
        tau_motor[self.kern.idx_a] = tau_applied
        passive = self.passive
        q, v = self.q, self.v
        if self.kern.n_idle and not getattr(self, "_idle_armature", False):
            self.arm0 = _idle.massless_idle_armature(self.kern, model, self.pdata, q, self.arm0)
            self.arm = self.arm0.copy()
            self._idle_armature = True
        if not self.fric:
            model.armature = self.arm0
        for _ in range(self.nsub):
            tau = self._friction(v, tau_motor)
            if passive:
                tau = tau + self._passive_friction(q, v)
            a = _constraint_dynamics(model, d, q, v, tau, cms, cds, prox)
            if passive:
                self.lam = d.lambda_c.copy()
            v = v + dt * a
            q = _integrate(model, q, dt * v)
        if not passive:
            self.lam = d.lambda_c.copy()
        self.t += self.nsub * dt
        if not (np.isfinite(v).all() and np.isfinite(q).all()):
            return 1
        self.q, self.v = q, v
        self.project()
        return 0

    def _period_compliant(self, tau_applied):
        """One period with elastic closures, lambda = -(k Phi + c dPhi/dt), linearly implicit."""
        kern, ws = self.kern, self.kws
        model, d = self.model, self.pdata
        k, c = self.k, self.c
        dt = self.dt
        vs2 = self.vs2
        fs, fv, arm0 = self.fs, self.fv, self.arm0
        tau_motor = np.zeros(self.nv)
        tau_motor[kern.idx_a] = tau_applied
        kc = k * dt + c
        q, v = self.q, self.v
        rows = kern.closure_rows
        for _ in range(self.nsub):
            root = np.sqrt(v * v + vs2)
            tau = tau_motor - fs * v / root - fv * v
            if self.passive:
                tau += self._passive_friction(q, v)
            r, _ = kern.closure(ws, q, True)
            phi, K = ws.phi, ws.K
            self.max_residual = max(self.max_residual, r)
            model.armature = arm0 + dt * (fs * vs2 / (root * root * root) + fv)
            M = _crba(model, d, q)
            M = np.triu(M) + np.triu(M, 1).T
            h = pin.nonLinearEffects(model, d, q, v)
            Kv = K @ v
            rhs = dt * (tau - h - K.T @ (k * phi + kc * Kv))
            v = v + solve(M + (dt * kc) * (K.T @ K), rhs)
            lam = -(k * (phi + dt * (K @ v)) + c * (K @ v))
            for kk, (cl, sl) in enumerate(zip(kern.closures, self.lam_rows)):
                self.lam[sl] = 0.0
                self.lam[sl][list(cl.rows)] = lam[rows[kk]]
            q = _integrate(model, q, dt * v)
        self.t += self.nsub * dt
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(q))):
            return 1
        self.q, self.v = q, v
        return 0
