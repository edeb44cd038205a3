"""The pure-Python kernels: the reference implementation of the hot path, always available.

:class:`PythonKernels` (one per robot, built from its :class:`~parallel_ctc.hotpath.spec.RobotSpec`)
holds the per-robot plan (closure frames and rows, permutation and selection matrices, scales);
:class:`Workspace` (one per ``RobotData``) the preallocated buffers every kernel writes. The
interface (method names, arguments, buffers, return codes) is the one every backend implements;
see :mod:`parallel_ctc.hotpath`.
"""

from __future__ import annotations

import numpy as np

from .analysis import AnalysisKernels, null_plan
from .closure import ClosurePlan, ClosureKernels
from .control import ControllerKernel, Estimator
from .loop import run_periods as _run_periods
from .models import ModelKernels
from .plant import PlantKernel

__all__ = ["PythonKernels", "Workspace"]


def _permutation(nv, cols):
    """(nv, len(cols)) 0/1 matrix S with (K S)[:, j] = K[:, cols[j]] (exact: one nonzero per column)."""
    S = np.zeros((nv, len(cols)))
    S[np.asarray(cols, dtype=np.int64), np.arange(len(cols))] = 1.0
    return S


class Workspace:
    """Preallocated buffers of one user of the kernels (float64, C-contiguous; see the attribute list
    in :mod:`parallel_ctc.hotpath`). ``pin_data``, ``K`` and ``phi`` may be given to share them
    with a ``RobotData``."""

    def __init__(self, kern, pin_data=None, K=None, phi=None):
        n, m, nc, nv = kern.n, kern.m, kern.nc, kern.nv
        self.pin_data = kern.model.createData() if pin_data is None else pin_data
        self.K = np.zeros((nc, nv)) if K is None else K
        self.phi = np.zeros(nc) if phi is None else phi
        self.K_blocks = [self.K[o:o + cnt] for (_, _, o, cnt, _, _) in kern.cplan.blocks]
        self.Kp = np.zeros((nc, nv))  # [K_a K_d K_x]
        self.Ka, self.Kd, self.Kx = self.Kp[:, :n], self.Kp[:, n:n + m], self.Kp[:, n + m:]
        self.N = np.zeros((n, nc))
        self.A = np.zeros((n, n))
        self.B = np.zeros((n, n))
        self.J_inv = np.zeros((n, n))
        self.t_s = np.zeros(n)
        self.sv = np.zeros(n)
        self.t_1 = np.zeros(n)
        self.J_free = {k: np.zeros((nc, S.shape[1])) for k, S in kern.free_sel.items()}
        self.dv = np.zeros(nv)
        self.q = None
        self.gamma = np.zeros(nc)
        self.Mt = np.zeros((nv, nv))
        self.h = np.zeros(nv)
        self.v = np.zeros(nv)
        self.W = np.zeros((nv, n))
        self.Wp = np.zeros((nv, n))
        self.Wp[:n] = np.eye(n)
        self.a0 = np.zeros(nv)
        self.a0p = np.zeros(nv)
        self.rhs_g = np.zeros((nc, n + 1))
        self.M = np.zeros((n, n))
        self.c = np.zeros(n)
        self.E = np.zeros((nv, n))
        self.E[kern.idx_a, :] = np.eye(n)
        self.a_c = np.zeros(nv)
        self.Mq = np.zeros((n, n))
        self.cq = np.zeros(n)
        self.G = np.zeros((n, n))
        self.svd_G = None  # (J_h, s, U, g) of the last projector_G (models.ModelKernels._svd_h)
        self.Mp = np.zeros((n, n))  # w_p(u) = Mp u + cp at the accelerations of (21)
        self.cp = np.zeros(n)
        self.f = np.zeros(nv)
        self.lam = np.zeros(nc)
        self.w_b = np.zeros(n)
        self.w_p = np.zeros(n)
        self.tau = np.zeros(n)


class PythonKernels(ClosureKernels, AnalysisKernels, ModelKernels):
    """The hot-path kernels in Python on Pinocchio's bindings (one per robot)."""

    backend = "python"
    reason = ""

    def __init__(self, spec):
        self.spec = spec
        self.model = spec.model
        self.n, self.m, self.nc, self.nq, self.nv = spec.n, spec.m, spec.nc, spec.nq, spec.nv
        self.idx_a, self.idx_d, self.idx_x, self.idx_qa = spec.idx_a, spec.idx_d, spec.idx_x, spec.idx_qa
        self.L, self.eps, self.alpha = spec.L, spec.eps, spec.alpha
        self.closures = spec.closures
        self.closure_rows = spec.closure_rows
        self.row_scale = spec.row_scale
        self.has_angle_chain = spec.has_angle_chain
        self.b_monomial = spec.b_monomial
        # with a monomial B: the flat index (row * n + column) of column j's nonzero, the N row of the
        # closure whose leg holds actuator j
        self.b_diag = None
        if spec.b_monomial:
            rows = [next(k for k, c in enumerate(spec.closures) if int(v) in c.leg_joints) for v in spec.idx_a]
            self.b_diag = np.array([rows[j] * spec.n + j for j in range(spec.n)], dtype=np.int64)
        self.body_joint_ids = spec.body_joint_ids
        self.n_idle = spec.n_idle  # idle motions kept: the kernels of hotpath/python/idle.py
        self.s_a, self.s_x_inv = spec.s_a, spec.s_x_inv
        self.s_a_col, self.s_x_row = spec.s_a[:, None].copy(), spec.s_x_inv[None, :].copy()
        self.s_a_list, self.s_x_inv_list = tuple(spec.s_a.tolist()), tuple(spec.s_x_inv.tolist())
        self.s_a_uniform = bool(np.all(spec.s_a == spec.s_a[0])) if spec.n else True
        self.eye_n = np.eye(spec.n)
        self.zero_v = np.zeros(spec.nv)
        self.cplan = ClosurePlan(spec)
        self.nplan = null_plan(spec)
        adx = np.concatenate([spec.idx_a, spec.idx_d, spec.idx_x]).astype(np.int64)
        self.adx = adx  # f.take(adx) = [f_a f_d f_x]
        self.perm_P = _permutation(spec.nv, adx)  # K @ P = [K_a K_d K_x]; P @ [w_a; w_d; w_x] = w
        self.dx_cols = np.concatenate([spec.idx_d, spec.idx_x]).astype(np.int64)
        free = {0: (spec.idx_d, spec.idx_x), 1: (spec.idx_a, spec.idx_d), 2: (spec.idx_d,),
                3: (spec.idx_a, spec.idx_d, spec.idx_x)}
        self.free_idx = {k: np.concatenate(v).astype(np.int64) for k, v in free.items()}
        self.free_sel = {k: _permutation(spec.nv, v) for k, v in self.free_idx.items()}
        lower = np.tril(np.ones((spec.nv, spec.nv), dtype=bool), -1)
        self.lower_mask = lower

    # ------------------------------------------------------------------ objects
    def workspace(self, pin_data=None, K=None, phi=None) -> Workspace:
        """A fresh workspace (buffers) for this robot."""
        return Workspace(self, pin_data, K, phi)

    def supports(self, feature: str) -> bool:
        """Every feature of the public modules is covered by the Python kernels."""
        return True

    def estimator(self, eps, alpha, attenuate, accept_residual, tol, bias_time, band_scale) -> Estimator:
        return Estimator(self, eps, alpha, attenuate, accept_residual, tol, bias_time, band_scale)

    def controller(self, law, kp, kv, eps, alpha, eta, ref, estimator_params, sigma_fn=None,
                   keep_platform=False) -> ControllerKernel:
        """``ref`` = (time, q_a, qd_a, qdd_a, xd, xdd) arrays of the reference; ``keep_platform``:
        the simplified models (24)/(27) keep the platform wrench, ``+ J^{T+}_g w_p`` (eq. 13)."""
        return ControllerKernel(self, law, kp, kv, eps, alpha, eta, ref, estimator_params, sigma_fn, keep_platform)

    def plant(self, model, cms, cds, **settings) -> PlantKernel:
        return PlantKernel(self, model, cms, cds, **settings)

    def run_periods(self, ctl, pl, dtc, k0, k1, torque_limit=None, last_is_final=True):
        """Control periods k0 <= k < k1 with the controller kernel ``ctl`` on the plant kernel ``pl``
        (:func:`parallel_ctc.hotpath.python.loop.run_periods`; the native kernels' loop has the same
        contract). Returns a :class:`~parallel_ctc.hotpath.results.Periods`."""
        return _run_periods(self, ctl, pl, dtc, k0, k1, torque_limit, last_is_final)
