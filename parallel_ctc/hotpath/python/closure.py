"""Closure residual Phi(q) (nc,) and Jacobian K = dPhi/dv (nc, nv); Newton and Levenberg-Marquardt solves.

The formulas are those of :mod:`parallel_ctc.geometry` (its module notes): translation rows
``p1 - p2`` in the world frame and ``J1 - J2`` of the LOCAL_WORLD_ALIGNED frame Jacobians;
rotation rows ``log3(R2^T R1)`` and ``Jlog3(R) R1^T (J1 - J2)_angular``. What is lean here:
one kinematics pass per evaluation (``computeJointJacobians`` includes the forward
kinematics; the frame Jacobians are read from it, the closure frames placed one by one), the
rows of a point closure written into slices of preallocated buffers, the max-norm in float
arithmetic, LAPACK's dgesv called directly.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..results import ClosureEval, ClosureSolve
from .small import inf_norm, solve, solve_or_none

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_place = pin.updateFramePlacement
_frame_jacobian = pin.getFrameJacobian
_cjj = pin.computeJointJacobians
_fk = pin.forwardKinematics
_integrate = pin.integrate
_log3 = pin.log3
_Jlog3 = pin.Jlog3


def _rows_index(rows):
    """A slice for contiguous rows (a view, no gather), else an index array."""
    rows = tuple(rows)
    if rows == tuple(range(rows[0], rows[0] + len(rows))):
        return slice(rows[0], rows[0] + len(rows))
    return np.asarray(rows, dtype=np.int64)


class ClosurePlan:
    """Per-robot plan of the stacked residual: the distinct closure frames and, per closure,
    where its frames sit in that list and where its kept rows go."""

    def __init__(self, spec):
        ids: list[int] = []
        for c in spec.closures:
            for f in (c.frame1_id, c.frame2_id):
                if f not in ids:
                    ids.append(f)
        self.frames = tuple(ids)
        self.point_only = spec.point_only
        # translation rows of point closures, one (frame-1 pos, frame-2 pos, row) per stacked row
        self.rowplan = tuple((ids.index(c.frame1_id), ids.index(c.frame2_id), r) for c in spec.closures for r in c.rows)
        # per closure: (pos 1, pos 2, first row, count, kept rows (slice / index), uses rotation rows)
        self.blocks = tuple(
            (ids.index(c.frame1_id), ids.index(c.frame2_id), c.offset, len(c.rows), _rows_index(c.rows),
             c.kind == "frame" and any(r >= 3 for r in c.rows))
            for c in spec.closures)
        self.row_scale = spec.row_scale
        # many point closures: K = S [J_f1; J_f2; ...] with S (nc, 6 nf) holding +1 / -1 (one product
        # instead of a subtraction per closure; exact: two nonzeros per row, a - b rounded once)
        self.stack_sel = None
        if self.point_only and len(self.blocks) >= 3:
            S = np.zeros((sum(cnt for (_, _, _, cnt, _, _) in self.blocks), 6 * len(ids)))
            for a, b, o, cnt, sel, rot in self.blocks:
                rows = range(6)[sel] if isinstance(sel, slice) else [int(r) for r in sel]
                for k, r in enumerate(rows):
                    S[o + k, 6 * a + r] += 1.0
                    S[o + k, 6 * b + r] -= 1.0
            self.stack_sel = S


class ClosureKernels:
    """Mixin of :class:`~parallel_ctc.hotpath.python.PythonKernels`: the closure kernels."""

    # ------------------------------------------------------------------ evaluation
    def _residual(self, ws) -> float:
        """Phi into ws.phi from the joint placements of the last kinematics pass; returns max|Phi|."""
        model, d = self.model, ws.pin_data
        plan = self.cplan
        if plan.point_only:
            T = [_place(model, d, f).translation.tolist() for f in plan.frames]
            vals = [T[a][r] - T[b][r] for a, b, r in plan.rowplan]
            ws.phi[:] = vals
            if not vals:
                return 0.0
            m = max(map(abs, vals))
            if m < math.inf:
                return m
            return float(np.abs(ws.phi).max())
        Ms = [_place(model, d, f) for f in plan.frames]
        phi = ws.phi
        for a, b, o, cnt, sel, rot in plan.blocks:
            M1, M2 = Ms[a], Ms[b]
            full = np.empty(6)
            full[:3] = M1.translation - M2.translation
            if rot:
                full[3:] = _log3(M2.rotation.T @ M1.rotation)
            else:
                full[3:] = 0.0
            phi[o:o + cnt] = full[sel]
        return inf_norm(phi)

    def _jacobian(self, ws) -> None:
        """K into ws.K from the joint Jacobians of the last computeJointJacobians."""
        model, d = self.model, ws.pin_data
        plan = self.cplan
        Js = [_frame_jacobian(model, d, f, LWA) for f in plan.frames]
        if plan.stack_sel is not None:
            np.dot(plan.stack_sel, np.concatenate(Js), out=ws.K)
            return
        views = ws.K_blocks
        if plan.point_only:
            for (a, b, o, cnt, sel, rot), out in zip(plan.blocks, views):
                np.subtract(Js[a][sel], Js[b][sel], out=out)
            return
        oMf = None
        for (a, b, o, cnt, sel, rot), out in zip(plan.blocks, views):
            if not rot:
                np.subtract(Js[a][sel], Js[b][sel], out=out)
                continue
            if oMf is None:
                oMf = d.oMf
            f1, f2 = plan.frames[a], plan.frames[b]
            full = Js[a] - Js[b]
            R1 = oMf[f1].rotation
            R = oMf[f2].rotation.T @ R1
            full[3:] = _Jlog3(R) @ (R1.T @ full[3:])
            out[:] = full[sel]

    def closure_error(self, ws) -> float:
        """The closure error (max |Phi_i| times the row scale) from the last kinematics pass, without
        writing ws.phi (point closures: float arithmetic only)."""
        plan = self.cplan
        if not plan.point_only:
            return self.closure_error_scaled(ws, self._residual(ws))
        model, d = self.model, ws.pin_data
        T = [_place(model, d, f).translation.tolist() for f in plan.frames]
        vals = [abs(T[a][r] - T[b][r]) for a, b, r in plan.rowplan]
        if not vals:
            return 0.0
        m = max(vals)
        return m if m < math.inf else math.nan if any(v != v for v in vals) else m

    def closure_error_scaled(self, ws, r_inf) -> float:
        """max |Phi_i| times the row scale (1 on m rows, L on rad rows) of the Phi in ws.phi."""
        if self.cplan.row_scale is None:
            return r_inf
        return float(np.max(np.abs(ws.phi * self.cplan.row_scale))) if self.nc else 0.0

    def jacobian_only(self, ws, q):
        """One kinematics pass at q and ws.K (ws.phi untouched)."""
        _cjj(self.model, ws.pin_data, q)
        self._jacobian(ws)

    def closure(self, ws, q, jacobian):
        """One kinematics pass at q: ws.phi (and ws.K with ``jacobian``); returns a ClosureEval (max|Phi|, closure error)."""
        if jacobian:
            _cjj(self.model, ws.pin_data, q)
            r = self._residual(ws)
            self._jacobian(ws)
        else:
            _fk(self.model, ws.pin_data, q)
            r = self._residual(ws)
        return ClosureEval(r, self.closure_error_scaled(ws, r))

    # ------------------------------------------------------------------ solves
    def solve_closure(self, ws, q0, free, tol, max_iter, max_step, jac_at_solution):
        """Newton on Phi = 0 over the ``free`` coordinates (codes.FREE) from q0 (geometry.solve_closure).

        Returns a ClosureSolve (status, iterations, residual); the last iterate in ws.q (the solution when
        status is 0), Phi there in ws.phi, and K there in ws.K with ``jac_at_solution``.
        """
        model, d = self.model, ws.pin_data
        S = self.free_sel[free]
        J = ws.J_free[free]
        square = S.shape[1] == self.nc
        phi, K, dv = ws.phi, ws.K, ws.dv
        q = q0
        r = math.inf
        residual, jacobian = self._residual, self._jacobian
        for it in range(max_iter):
            _cjj(model, d, q)  # the one kinematics pass of the iteration
            r = residual(ws)
            if jac_at_solution:
                jacobian(ws)
            if r < tol:
                ws.q = q
                return ClosureSolve(0, it, r)
            if not jac_at_solution:
                jacobian(ws)
            np.dot(K, S, out=J)
            x = solve_or_none(J, phi) if square else None  # the step is -x
            s = inf_norm(x) if x is not None else math.nan
            if not math.isfinite(s):
                x = -np.linalg.lstsq(J, -phi, rcond=1e-12)[0]
                s = inf_norm(x)
            if s > max_step:
                x *= max_step / s
            np.negative(x, out=x)
            np.dot(S, x, out=dv)
            q = _integrate(model, q, dv)
        ws.q = q
        return ClosureSolve(1, max_iter, r)

    def least_squares_closure(self, ws, q0, free, max_iter=40, tol=1e-14):
        """Levenberg-Marquardt on ||Phi||^2 over ``free`` (geometry.least_squares_closure).

        Returns the max-norm residual reached; ws.q, ws.phi and ws.K at the result.
        """
        model, d = self.model, ws.pin_data
        idx = self.free_idx[free]
        q = np.array(q0, dtype=float)
        dv = np.zeros(self.nv)

        def evaluate(qq):
            _cjj(model, d, qq)
            self._residual(ws)
            self._jacobian(ws)
            return float(ws.phi @ ws.phi)

        cost = evaluate(q)
        lam = 1e-9
        for _ in range(max_iter):
            if cost <= tol * tol:
                break
            J = ws.K[:, idx]
            g = J.T @ ws.phi
            H = J.T @ J
            scale = float(np.trace(H)) / len(idx) or 1.0
            improved = False
            for _ in range(12):
                step = -solve(H + (lam * scale) * np.eye(len(idx)), g)
                dv[idx] = step
                q_try = _integrate(model, q, dv)
                c_try = evaluate(q_try)
                if c_try < cost:
                    q, cost, lam, improved = q_try, c_try, max(lam / 10.0, 1e-12), True
                    break
                lam *= 10.0
            if not improved:
                break
        evaluate(q)  # Phi and K at q
        ws.q = q
        return float(np.max(np.abs(ws.phi)))


class ClosureProbe(ClosureKernels):
    """Phi and K of given closures on a model, outside any robot (the loader's row probe).

    ``closures``: ClosureSpec-like objects (frame1_id, frame2_id, kind, rows, offset);
    ``probe(q)`` returns (Phi, K), the probe's own buffers.
    """

    def __init__(self, model, closures):
        from types import SimpleNamespace

        self.model = model
        self.nc = sum(len(c.rows) for c in closures)
        self.nv = model.nv
        point_only = not any(c.kind == "frame" and any(r >= 3 for r in c.rows) for c in closures)
        self.cplan = ClosurePlan(SimpleNamespace(closures=tuple(closures), point_only=point_only, row_scale=None))
        self.ws = SimpleNamespace(pin_data=model.createData(), phi=np.zeros(self.nc), K=np.zeros((self.nc, self.nv)))
        self.ws.K_blocks = [self.ws.K[o:o + cnt] for (_, _, o, cnt, _, _) in self.cplan.blocks]

    def __call__(self, q):
        self.closure(self.ws, q, True)
        return self.ws.phi, self.ws.K
