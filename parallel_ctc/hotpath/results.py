"""The named results of the hot-path kernels, the same on both backends.

Every kernel that returns more than one value returns one of these NamedTuples (so a caller reads
``out.flags`` and ``out.closure_error``, not ``out[0]`` and ``out[7]``); they are tuples, so they
unpack as before. The Python kernels build them directly; the native adapter wraps the C++ tuple
(:mod:`parallel_ctc.hotpath.native`). Status and flag values are those of :mod:`.codes`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["Analysis", "ClosureEval", "ClosureSolve", "Estimate", "Periods"]


class Analysis(NamedTuple):
    """``analyze(ws, q, closure_tol, use_K, N=None)``: the singularity analysis at q.

    ``flags``: bit set of :mod:`.codes` (OPEN, TYPE1, TYPE2, ...); ``delta``: the proximity
    metric (eq. 7, dimensionless, signed: the assembly mode); ``rank_loss``: rank loss of A;
    ``beta``: the Type-1 proximity; ``cond_A``, ``cond_B``, ``cond_J``: condition numbers of A, B
    and J_inv (inf where singular); ``closure_error``: the largest closure residual at q (m; rotation
    rows times the characteristic length). The matrices are in the workspace (ws.A, ws.B, ...).
    """

    flags: int
    delta: float
    rank_loss: int
    beta: float
    cond_A: float
    cond_B: float
    cond_J: float
    closure_error: float


class ClosureEval(NamedTuple):
    """``closure(ws, q, jacobian)``: ``residual`` max |Phi(q)| (m or rad) and ``scaled_error`` the same
    with rotation rows times the characteristic length (m); Phi (and K) are in ws.phi (ws.K)."""

    residual: float
    scaled_error: float


class ClosureSolve(NamedTuple):
    """``solve_closure(ws, q0, free, tol, max_iter, max_step, jac_at_solution)``: ``status`` 0 when
    converged (1 otherwise), ``iterations`` Gauss-Newton steps taken, ``residual`` max |Phi| at the
    end (m or rad); the configuration is ws.q."""

    status: int
    iterations: int
    residual: float


class Estimate(NamedTuple):
    """``estimator.estimate(q_a, qd_a, xd_des, t)``: ``status`` (:mod:`.codes`, 0 ok), ``residual``
    closure residual of the estimate (m), ``assembly_mode`` sign of delta at the estimate."""

    status: int
    residual: float
    assembly_mode: int


class Periods(NamedTuple):
    """``run_periods(controller, plant, dtc, k0, k1, torque_limit, last_is_final)``: a run of control
    periods with no caller code in between.

    ``rows``: periods logged; ``controller_status``: the controller's status at row ``rows`` where it
    stopped (0 none, :data:`.codes.NONFINITE_MEASUREMENT` for a non-finite encoder reading);
    ``plant_status``: 0, or 1 for a non-finite state after the period of row ``rows - 1``; ``log``: a
    dict of arrays with ``rows`` rows (see :func:`parallel_ctc.hotpath.python.loop.run_periods`).
    """

    rows: int
    controller_status: int
    plant_status: int
    log: dict


def empty_log(rows: int, n: int, nq: int, nlam: int) -> dict:
    """The log of :class:`Periods` with room for ``rows`` rows (float arrays, int mode_est / sat)."""
    log = {k: np.zeros((rows, nq)) for k in ("q", "q_est")}
    log.update({k: np.zeros((rows, n)) for k in ("q_a", "qd_a", "q_a_d", "qd_a_d", "tau_c", "tau_a")})
    log["lam"] = np.zeros((rows, nlam))
    log.update({k: np.zeros(rows) for k in ("sigma", "delta_est", "est_res", "res")})
    log["mode_est"] = np.zeros(rows, dtype=np.int32)
    log["sat"] = np.zeros(rows, dtype=np.int32)
    return log
