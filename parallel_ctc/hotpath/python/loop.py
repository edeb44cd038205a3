"""A run of control periods on the kernels: the loop of :func:`parallel_ctc.simulation.simulate`.

The reference implementation of the native ``run_periods`` (same arguments, same order of
operations, same log): per period k (t = k dtc), exact encoder readings from the plant kernel
(q_a = q[idx_qa], qd_a = v[idx_a]), the controller kernel's step (estimate + law), the torques
clipped to +-torque_limit, one log row, then the plant kernel's period with the clipped torques.
"""

from __future__ import annotations

import math

import numpy as np

from .. import codes
from ..results import Periods, empty_log

__all__ = ["run_periods"]


def run_periods(kern, ctl, pl, dtc, k0, k1, torque_limit=None, last_is_final=True) -> Periods:
    """Control periods k0 <= k < k1 of controller kernel ``ctl`` on plant kernel ``pl``.

    ``dtc`` the control period (s); ``torque_limit`` (n,) N m or N, None for no limit;
    ``last_is_final``: no plant period after the row of k1 - 1 (the last period of a run).
    Returns :class:`~parallel_ctc.hotpath.results.Periods`; its log rows hold q (plant q before
    the step, nq), q_a, qd_a, q_a_d, qd_a_d, tau_c (commanded), tau_a (applied) (n), sigma,
    delta_est, mode_est, est_res, q_est (estimated q, nq), lam (the plant's closure forces,
    Pinocchio's layout), res (max closure residual so far, m), sat (0/1).
    """
    n = kern.n
    rows = max(0, int(k1) - int(k0))
    log = empty_log(rows, n, kern.nq, len(pl.lam))
    idx_qa, idx_a = kern.idx_qa, kern.idx_a
    lim = None if torque_limit is None else np.asarray(torque_limit, dtype=float)
    lims = None if lim is None else lim.tolist()
    isfinite = math.isfinite
    est = ctl.estimator
    for k in range(int(k0), int(k1)):
        r = k - k0
        t = k * dtc
        q_a = pl.q[idx_qa]
        qd_a = pl.v[idx_a]
        if not all(map(isfinite, q_a.tolist() + qd_a.tolist())):
            return Periods(r, codes.NONFINITE_MEASUREMENT, 0, _head(log, r))
        log["q"][r] = pl.q
        status = ctl.step(t, q_a, qd_a)
        if status:
            return Periods(r, status, 0, _head(log, r))
        tau = ctl.tau
        if lims is None:
            tau_a, sat = np.array(tau, dtype=float), False
        else:
            vals = tau.tolist()
            tau_a = np.array([-h if x < -h else (h if x > h else x) for x, h in zip(vals, lims)])
            sat = any(abs(x) > h for x, h in zip(vals, lims))
        log["q_a"][r] = q_a
        log["qd_a"][r] = qd_a
        log["q_a_d"][r] = ctl.q_d
        log["qd_a_d"][r] = ctl.qd_d
        log["tau_c"][r] = tau
        log["tau_a"][r] = tau_a
        log["sigma"][r] = ctl.sigma
        log["delta_est"][r] = ctl.delta
        log["mode_est"][r] = est.assembly_mode
        log["est_res"][r] = est.residual
        log["q_est"][r] = est.q
        log["lam"][r] = pl.lam
        log["res"][r] = pl.max_residual
        log["sat"][r] = 1 if sat else 0
        if last_is_final and k == k1 - 1:
            break
        ps = pl.period(tau_a)
        if ps:
            return Periods(r + 1, 0, ps, _head(log, r + 1))
    return Periods(rows, 0, 0, log)


def _head(log: dict, rows: int) -> dict:
    return {k: v[:rows] for k, v in log.items()}
