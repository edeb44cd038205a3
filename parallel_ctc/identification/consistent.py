"""Physically consistent standard parameters (the ``identify`` extra: cvxpy).

For each identified body the pseudo-inertia matrix (Wensing, Kim and Slotine, 2017)

    J = [[Sigma, h], [h^T, m]] (4, 4),  Sigma = tr(I)/2 1 - I,  h = m c,  I about the body frame origin

is linear in the ten standard parameters and positive semi-definite exactly when the body is a
physical one (m >= 0, the inertia about the COM positive semi-definite and satisfying the triangle
inequalities); Coulomb and viscous friction coefficients are >= 0. The estimate solves the convex
problem

    min ||diag(w) (W pi - y)||^2 + mu ||D (pi - pi_nom)||^2   s.t.  J_k(pi) >= 0 (every body), friction >= 0

with w the IDIM-WLS row weights, D = diag(1 / max(|pi_nom|, s_g / 10)) per parameter (s_g the largest
nominal value of its group: masses, first moments, inertias, Coulomb, viscous; so that the term is
dimensionless) and mu = MU ||diag(w) W||_F^2 / p (MU = 1e-10):
a small pull towards the nominal values that only fixes the directions the data cannot see (the
non-identifiable combinations); it changes the identifiable ones by about mu / sigma_min^2.
Solved with Clarabel (SCS when Clarabel is not installed), both maintained conic solvers.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInputError, MissingDependencyError

__all__ = ["consistent_standard", "pseudo_inertia", "MU"]

#: relative weight of the pull towards the nominal parameters
MU = 1e-10

_HINT = 'the physically consistent estimate needs cvxpy: pip install "parallel_ctc[identify]" (or pip install cvxpy)'


def _cvxpy():
    try:
        import cvxpy as cp
    except ImportError:
        raise MissingDependencyError(_HINT) from None
    return cp


def pseudo_inertia(p10):
    """The 4x4 pseudo-inertia J of ten standard parameters (m, mx, my, mz, xx, xy, yy, xz, yz, zz) (numpy or cvxpy)."""
    m, hx, hy, hz, xx, xy, yy, xz, yz, zz = (p10[i] for i in range(10))
    half = (xx + yy + zz) / 2
    rows = [[half - xx, -xy, -xz, hx], [-xy, half - yy, -yz, hy], [-xz, -yz, half - zz, hz], [hx, hy, hz, m]]
    if isinstance(p10, np.ndarray):
        return np.array(rows, dtype=float)
    cp = _cvxpy()
    return cp.bmat(rows)


_GROUPS = {"m": "mass", "mx": "first", "my": "first", "mz": "first", "fs": "coulomb", "fv": "viscous"}


def _scales(params):
    """D (p,): 1 / max(|pi_nom|, s_g / 10), s_g the largest nominal value of the parameter's group (masses,
    first moments, inertias, Coulomb, viscous; 1 in SI units for a group that is zero throughout)."""
    nom = np.abs(params.nominal)
    groups = [_GROUPS.get(name.split(":")[0], "inertia") for name in params.names]
    floor = np.zeros_like(nom)
    for g in set(groups):
        idx = [i for i, k in enumerate(groups) if k == g]
        big = float(np.max(nom[idx]))
        floor[idx] = 0.1 * (big if big > 0 else 1.0)
    return 1.0 / np.maximum(nom, floor)


def consistent_standard(params, W, y, w) -> np.ndarray:
    """The consistent standard parameters pi (p,) (module docstring) from the standard observation matrix
    W (rows, p), the torques y (rows,) and the row weights w (rows,). InvalidInputError when the solver
    fails; MissingDependencyError without cvxpy."""
    cp = _cvxpy()
    p = params.size
    Ww, yw = W * w[:, None], y * w
    # scale the columns for the solver (the units differ by orders of magnitude)
    cs = np.linalg.norm(Ww, axis=0)
    cs[cs == 0] = 1.0
    x = cp.Variable(p)  # pi = x / cs
    pi = cp.multiply(1.0 / cs, x)
    D = _scales(params)
    mu = MU * float(np.sum(Ww ** 2)) / p
    obj = cp.sum_squares((Ww / cs) @ x - yw) + mu * cp.sum_squares(cp.multiply(D, pi - params.nominal))
    cons = []
    for b in range(len(params.bodies)):
        J = pseudo_inertia([pi[10 * b + i] for i in range(10)])
        cons.append((J + J.T) / 2 >> 0)
    nf = p - 10 * len(params.bodies)
    if nf:
        cons.append(pi[10 * len(params.bodies):] >= 0)
    prob = cp.Problem(cp.Minimize(obj), cons)
    for solver in ("CLARABEL", "SCS"):
        if solver in cp.installed_solvers():
            try:
                prob.solve(solver=solver)
            except cp.error.SolverError:
                continue
            if prob.status in ("optimal", "optimal_inaccurate") and x.value is not None:
                return np.asarray(x.value, dtype=float) / cs
    raise InvalidInputError(f"the physically consistent estimate failed (solver status {prob.status}); "
                            "identify without --consistent, or record a more exciting log")
