"""Base parameters: the identifiable combinations of the standard ones, by QR with column pivoting.

On a stacked observation matrix W (r_s, p) of the closed-loop regressor at random regular closed
states, ``scipy.linalg.qr(W, pivoting=True)`` gives ``W P = Q R`` with ``|R_11| >= |R_22| >= ...``.
The rank r is the number of diagonal entries with ``|R_kk| > tol`` where

    tol = RANK_RTOL * max(r_s, p) * |R_11|,   RANK_RTOL = 1e-10

(the classical ``max(shape) eps |R_11|`` of numerical rank, raised to 1e-10 relative because the
columns are dynamic quantities computed to about 1e-12 and differ in scale by their units). The
first r pivoted columns are the base columns (indices ``independent``), the others ``dependent``;
with ``R = [R1 R2]`` the base parameters are

    beta = pi_b + K_d pi_d,   K_d = R1^-1 R2   (r, p - r),  and  W pi = W_b beta

A coefficient whose term ``K_d[i, j] w_j`` is below COEFF_TOL = 1e-8 of the base column ``w_i`` (column
norms of W) is rounded to 0 (sampling noise of an exact zero). Each base parameter is named after its combination, e.g.
``zz:proximal_1 + 0.0081 m:distal_1``. Pivoting puts the column of largest norm first, so a
parameter regroups onto the one whose effect is largest (an inertia zz absorbs the masses of the
bodies it carries, weighted by the squared lengths, for links shorter than 1 m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..errors import ClosureError, InvalidInputError, SingularityError
from ..dynamics import state_from_platform
from ..geometry import inverse_geometry
from ..kinematics import analyze
from .regressor import ParameterSet, closed_loop_regressor

__all__ = ["BaseParameters", "base_parameters", "random_states", "RANK_RTOL", "COEFF_TOL", "rank_split"]

#: relative tolerance of the numerical rank (times max(shape) |R_11|)
RANK_RTOL = 1e-10
#: relative size below which a regrouping coefficient is an exact zero
COEFF_TOL = 1e-8


@dataclass(frozen=True)
class BaseParameters:
    """The base parameters beta = K pi (r,) of a :class:`~.regressor.ParameterSet` (module docstring).

    ``independent`` (r,) and ``dependent`` (p - r,) index the standard parameters; ``K`` (r, p);
    ``names`` (r,) the combinations; ``units`` (r,) the unit of the base column's parameter;
    ``rank``; ``tol`` the rank threshold used; ``column_rms`` (p,) the RMS of each standard column over
    the random states (the scale of a typical motion, to judge a log's excitation); ``unidentifiable`` the standard parameters that enter
    no base parameter (their columns vanish: they have no effect on the actuated torques).
    """

    params: ParameterSet
    independent: np.ndarray
    dependent: np.ndarray
    K: np.ndarray
    names: tuple
    units: tuple
    tol: float
    column_rms: np.ndarray | None = None

    @property
    def rank(self) -> int:
        return len(self.independent)

    @property
    def unidentifiable(self) -> tuple:
        used = np.any(self.K != 0.0, axis=0)
        return tuple(n for n, u in zip(self.params.names, used) if not u)

    def from_standard(self, pi) -> np.ndarray:
        """beta (r,) of the standard parameters pi (p,)."""
        return self.K @ np.asarray(pi, dtype=float)

    def to_standard(self, beta, reference=None) -> np.ndarray:
        """A standard set pi (p,) with ``from_standard(pi) == beta`` exactly: the dependent parameters at
        ``reference`` (default: the nominal ones), the base ones solved for."""
        ref = self.params.nominal if reference is None else np.asarray(reference, dtype=float)
        pi = ref.copy()
        Kd = self.K[:, self.dependent]
        pi[self.independent] = np.asarray(beta, dtype=float) - Kd @ ref[self.dependent]
        return pi

    def columns(self, W) -> np.ndarray:
        """The base observation matrix W_b (rows, r) from a standard one W (rows, p)."""
        return W[:, self.independent]


def random_states(robot, data, k, *, seed=0, margin=None):
    """k random regular closed states (q, v, a) near the reference pose (same working mode).

    Platform poses ``x_ref + u * box`` (u uniform in [-1, 1], box a tenth of the workspace box, or
    0.05 m / 0.1 rad without one), random unit-scale rates; poses whose IGM fails or with
    ``|delta| < margin`` (default alpha eps of the robot) are skipped."""
    rng = np.random.default_rng(seed)
    margin = robot.alpha * robot.eps if margin is None else margin
    x0 = robot.platform_coordinates(robot.q_ref)
    if robot.workspace_lower is not None:
        box = 0.1 * (robot.workspace_upper - robot.workspace_lower)
    else:
        box = np.where(robot.platform_is_rotation, 0.1, 0.05)
    out = []
    for _ in range(20 * k):
        try:
            q = inverse_geometry(robot, data, x0 + rng.uniform(-1, 1, robot.n) * box)
            if abs(analyze(robot, data, q).delta) < margin:
                continue
            v, a = state_from_platform(robot, data, q, rng.standard_normal(robot.n), rng.standard_normal(robot.n))
        except (ClosureError, SingularityError):
            continue
        out.append((q, v, a))
        if len(out) == k:
            return out
    raise InvalidInputError(f"random_states: only {len(out)} of {k} regular closed states found near the "
                            f"reference pose of '{robot.name}'; check its reference and workspace")


def rank_split(W):
    """(perm, R, rank, tol) of the pivoted QR of W (rows, p) with the module's rank rule."""
    R, perm = scipy.linalg.qr(W, mode="r", pivoting=True)
    d = np.abs(np.diag(R))
    if d.size == 0 or d[0] == 0.0:
        return perm, R, 0, 0.0
    tol = RANK_RTOL * max(W.shape) * d[0]
    return perm, R, int(np.sum(d > tol)), tol


def _name(params, j, coeffs, dep):
    terms = [params.names[j]]
    for c, i in zip(coeffs, dep):
        if c != 0.0:
            terms.append(f"{'-' if c < 0 else '+'} {abs(c):.4g} {params.names[i]}")
    return " ".join(terms)


def base_parameters(robot, params: ParameterSet, *, n_samples=None, seed=0, data=None) -> BaseParameters:
    """The base parameters of ``params`` from the regressor at ``n_samples`` random regular closed
    states (default: enough for 3 p rows). Deterministic for a given seed."""
    data = robot.create_data() if data is None else data
    p = params.size
    k = n_samples or max(8, int(np.ceil(3 * p / robot.n)))
    rows = [closed_loop_regressor(robot, data, q, v, a, params)[0] for q, v, a in random_states(robot, data, k, seed=seed)]
    W = np.vstack(rows)
    perm, R, r, tol = rank_split(W)
    ind, dep = perm[:r], perm[r:]
    Kd = scipy.linalg.solve_triangular(R[:r, :r], R[:r, r:]) if r else np.zeros((0, p))
    if Kd.size:  # a coefficient whose column adds less than COEFF_TOL of the base column is sampling noise
        norms = np.linalg.norm(W, axis=0)
        Kd[np.abs(Kd) * norms[dep][None, :] < COEFF_TOL * norms[ind][:, None]] = 0.0
    # base parameters in the standard order of their base column (a stable table)
    order = np.argsort(ind, kind="stable")
    ind, Kd = ind[order], Kd[order]
    K = np.zeros((r, p))
    K[np.arange(r), ind] = 1.0
    K[:, dep] = Kd
    names = tuple(_name(params, j, Kd[i], dep) for i, j in enumerate(ind))
    units = tuple(params.units[j] for j in ind)
    return BaseParameters(params=params, independent=np.asarray(ind), dependent=np.asarray(dep), K=K, names=names,
                          units=units, tol=float(tol), column_rms=np.sqrt(np.mean(W ** 2, axis=0)))
