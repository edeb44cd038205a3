"""Criterion (9) along a plan: phi = t_s^T w_p and its first two time derivatives at a crossing.

phi depends on (x, xd, xdd), so phi' and phi'' depend on x up to its fourth derivative: they
are taken from the jet (xd, xdd, jerk, snap) at a point, along its Taylor polynomial, by
central differences in time (:func:`_criterion_jet`). The tolerance of the planner's check is
relative to the largest platform wrench along the plan and to the waypoint interval around
the crossing (:data:`CRITERION_TOL`).
"""

from __future__ import annotations

import numpy as np

from ..dynamics import wrenches
from ..geometry import inverse_geometry
from .rates import _state

__all__ = ["CRITERION_TOL", "CRITERION_STEP"]

#: relative tolerance on the criterion at a crossing: |phi^(j)| <= CRITERION_TOL * F / tau^j, j = 0, 1, 2, with F
#: the largest platform wrench |w_p| along the plan (N, N m) and tau the shorter waypoint interval around the crossing (s)
CRITERION_TOL = 1e-6

#: step of the differences in time of the criterion: this fraction of the waypoint interval around the crossing
#: (the planner's; the check of :meth:`CrossingPlan.criterion_at` uses 1.5 times it on 7 points)
CRITERION_STEP = 1e-3


def _interval_around(T, t):
    """The shorter waypoint interval adjacent to t (the one containing t if t is not a waypoint), s."""
    T = np.asarray(T, dtype=float)
    k = int(np.clip(np.searchsorted(T, t, side="right") - 1, 0, len(T) - 2))
    lens = [T[k + 1] - T[k]]
    if abs(t - T[k]) < 1e-12 and k > 0:
        lens.append(T[k] - T[k - 1])
    if abs(t - T[k + 1]) < 1e-12 and k + 2 < len(T):
        lens.append(T[k + 2] - T[k + 1])
    return float(min(lens))


def _criterion_samples(robot, data, jets, q_guess, t_ref, start=0):
    """phi = t_s^T w_p (sign of t_s aligned with ``t_ref``) at the coordinate jets (m, 3, n):
    IGM continuation outwards from sample ``start`` (solved from ``q_guess``)."""
    m = len(jets)
    out = np.empty(m)
    qs = [None] * m

    def one(i, guess):
        q = inverse_geometry(robot, data, jets[i, 0], guess, tol=1e-13)
        v, a = _state(robot, data, q, *jets[i])
        w = wrenches(robot, data, q, v, a)
        ts = w.kin.t_s if float(w.kin.t_s @ t_ref) >= 0 else -w.kin.t_s
        out[i] = float(ts @ w.w_p)
        qs[i] = q

    one(start, q_guess)
    for rng in (range(start + 1, m), range(start - 1, -1, -1)):
        g = qs[start]
        for i in rng:
            one(i, g)
            g = qs[i]
    return out


def _criterion_jet(robot, data, x_c, jet, q_c, t_ref, h, points=5):
    """(phi, phi', phi'') at a point from the jet (xd, xdd, jerk, snap) (4, n) of x there.

    phi = t_s^T w_p depends on (x, xd, xdd), so phi' and phi'' depend on x up to its fourth
    derivative only: any motion with this jet has the same three values. They are taken along the
    jet's Taylor polynomial (degree 4), by central differences of step h (s) on ``points`` = 5 or
    7 samples (the derivatives at 0 of the interpolating polynomial).
    """
    m = points // 2
    taus = h * np.arange(-m, m + 1)
    jets = np.empty((len(taus), 3, len(x_c)))
    for i, tau in enumerate(taus):
        p = [tau, tau**2 / 2, tau**3 / 6, tau**4 / 24]
        jets[i, 0] = x_c + sum(c * jet[k] for k, c in enumerate(p))
        jets[i, 1] = jet[0] + tau * jet[1] + p[1] * jet[2] + p[2] * jet[3]
        jets[i, 2] = jet[1] + tau * jet[2] + p[1] * jet[3]
    f = _criterion_samples(robot, data, jets, q_c, t_ref, start=m)
    c = np.polynomial.polynomial.polyfit(np.arange(-m, m + 1), f, 2 * m)
    return np.array([f[m], c[1] / h, 2.0 * c[2] / h**2])


def _criterion_tolerance(plan, F, t):
    """The tolerances (3,) on (phi, phi', phi'') at a crossing at t: CRITERION_TOL F / tau^j, tau the shorter
    waypoint interval around t."""
    tau = _interval_around(plan.trajectory.times, t)
    return CRITERION_TOL * F / tau ** np.arange(3)


def _phi0(robot, data, x_c, jet, q_c, t_ref):
    """phi = t_s^T w_p at the crossing itself (q_c closed at x_c) for the jet (xd, xdd, ...) (>= 2, n)."""
    v, a = _state(robot, data, q_c, x_c, jet[0], jet[1])
    w = wrenches(robot, data, q_c, v, a)
    ts = w.kin.t_s if float(w.kin.t_s @ t_ref) >= 0 else -w.kin.t_s
    return float(ts @ w.w_p)
