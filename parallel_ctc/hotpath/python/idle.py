"""Idle motions kept (``idle: keep``): the rank-revealing split of K_d and the idle dynamics.

With k idle internal motions carried (nothing locked), K_d (nc, m) has rank m - k at every
configuration: its SVD ``K_d = U S V^T`` splits the passive velocities into the range
``V_r`` (r = m - k columns) and the idle directions ``Z_d = V_k`` (the null space). The
passive closure forces use the truncated pseudo-inverse ``K_d^+ = V_r S_r^-1 U_r^T``
(lambda_d = K_d^{T+} f_d: the idle component of f_d projected out), and the accelerations
along the idle motions come from their own dynamics: with Z (nv, k) the idle directions in the
tree velocity, the unactuated idle coordinates feel no generalised force,

    Z^T (M_t a + h) = 0   ->   a <- a - Z (Z^T M_t Z)^+ Z^T (M_t a + h)

(``(Z^T M_t Z)^+``: eigenvalues below IDLE_INERTIA_TOL times max diag M_t are zero, so a motion
carrying no inertia is left as it is). The correction is exact whatever the inertia along Z.
"""

from __future__ import annotations

import numpy as np
from pinocchio import crba as pin_crba
from pinocchio import rnea as pin_rnea

#: eigenvalues of Z^T M_t Z below this fraction of max diag M_t count as no inertia
IDLE_INERTIA_TOL = 1e-12


def kd_split(K_d: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(K_d^+ (m, nc) truncated at rank m - k, Z_d (m, k) orthonormal idle directions)."""
    m = K_d.shape[1]
    U, s, Vt = np.linalg.svd(K_d, full_matrices=True)
    r = m - k
    pinv = (Vt[:r].T / _nonzero(s[:r])) @ U[:, :r].T
    return pinv, Vt[r:].T.copy()


def _nonzero(s: np.ndarray) -> np.ndarray:
    """Singular values with exact zeros (a leg singularity at its exact point) as infinity: their
    directions get zero weight in the pseudo-inverse instead of an infinite one."""
    return np.where(s > 0.0, s, np.inf)


def kd_split_cached(ws, K_d: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`kd_split` of K_d, reused from the workspace while K_d is the same (analyze stores it)."""
    cached = getattr(ws, "kd_split", None)
    if cached is not None and np.array_equal(cached[0], K_d):
        return cached[1], cached[2]
    pinv, Z = kd_split(K_d, k)
    ws.kd_split = (K_d.copy(), pinv, Z)
    return pinv, Z


def left_null_space_idle(ws, K_d: np.ndarray, n: int, k: int) -> tuple[np.ndarray, bool]:
    """(N (n, nc), leg) of K_d of rank m - k from one SVD, whose split is kept for the models."""
    nc, m = K_d.shape
    U, s, Vt = np.linalg.svd(K_d, full_matrices=True)
    r = m - k
    ws.kd_split = (K_d.copy(), (Vt[:r].T / _nonzero(s[:r])) @ U[:, :r].T, Vt[r:].T.copy())
    leg = bool(r > 0 and s[r - 1] <= 1e-9 * s[0])
    return U[:, nc - n:].T.copy(), leg


def null_split(H: np.ndarray, rank: int) -> tuple[np.ndarray, np.ndarray, float]:
    """(H^+ (cols, rows) truncated at ``rank``, the null basis (cols, cols - rank), s_rank / s_max)."""
    U, s, Vt = np.linalg.svd(H, full_matrices=True)
    pinv = (Vt[:rank].T / _nonzero(s[:rank])) @ U[:, :rank].T
    ratio = float(s[rank - 1] / s[0]) if rank and s[0] > 0 else 0.0
    return pinv, Vt[rank:].T.copy(), ratio


def inertia_pinv(Mt: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """(Z^T M_t Z)^+ (k, k) with eigenvalues below IDLE_INERTIA_TOL max diag M_t set to zero."""
    Mzz = Z.T @ Mt @ Z
    Mzz = 0.5 * (Mzz + Mzz.T)
    w, V = np.linalg.eigh(Mzz)
    top = float(np.max(np.diag(Mt))) if Mt.size else 0.0
    keep = w > IDLE_INERTIA_TOL * max(top, 1e-300)
    return (V[:, keep] / w[keep]) @ V[:, keep].T


def idle_consistent(Mt: np.ndarray, h: np.ndarray, Z: np.ndarray, a: np.ndarray, E: np.ndarray | None = None):
    """The acceleration a (nv,) (and the columns E (nv, n) of an acceleration linear in u) with the
    idle part from the idle dynamics: ``Z^T (M_t a + h) = 0`` (``Z^T M_t E = 0``). New arrays."""
    S = inertia_pinv(Mt, Z)
    a = a - Z @ (S @ (Z.T @ (Mt @ a + h)))
    if E is None:
        return a
    return a, E - Z @ (S @ (Z.T @ (Mt @ E)))


def closed_state(kern, ws, q, K, known, other, rate, acc, v_idle=None, rank_tol=1e-9):
    """(v, a) (nv,) with the ``known`` coordinates at (rate, acc) and K v = 0, K a + Kdot v = 0: the
    minimum-norm rates of the ``other`` ones (K[:, other] has k more columns than rows) plus
    ``v_idle`` (nv,) along the idle motions, the idle accelerations from Z^T (M_t a + h) = 0.

    Returns None where K[:, other] loses row rank (s_min / s_max <= rank_tol), False where v_idle
    is not along the idle motions."""
    Hp, Zo, ratio = null_split(K[:, other], kern.nc)
    if not ratio > rank_tol:
        return None
    nv = kern.nv
    Kk = K[:, known]
    Z = np.zeros((nv, Zo.shape[1]))
    Z[other] = Zo
    v = np.zeros(nv)
    v[known] = rate
    v[other] = Hp @ (-Kk @ rate)
    if v_idle is not None:
        size = max(float(np.abs(v_idle).max()), 1.0)
        if np.abs(v_idle[known]).max(initial=0.0) > 0.0 or np.abs(v_idle - Z @ (Z.T @ v_idle)).max() > 1e-9 * size:
            return False
        v = v + v_idle
    gamma = kern.closure_drift(ws, q, v).copy()
    a = np.zeros(nv)
    a[known] = acc
    a[other] = Hp @ (-Kk @ acc - gamma)
    d = ws.pin_data
    Mt = pin_crba(kern.model, d, q)
    Mt = np.triu(Mt) + np.triu(Mt, 1).T
    h = kern.friction_into(v, pin_rnea(kern.model, d, q, v, kern.zero_v))
    return v, idle_consistent(Mt, h, Z, a)


def drop_massless_idle(kern, model, pdata, q, K, v):
    """v (nv,) without its part along the kept idle motions that carry no inertia (the plant).

    Such a motion has no kinetic energy: its rate is undetermined by the dynamics and rounding
    forces along it would accelerate it without bound; it is held at zero rate (which changes no
    other coordinate's motion, nothing being coupled to it through M_t). Motions with inertia keep theirs.
    """
    Zm = _massless_directions(kern, model, pdata, q, K)
    return v - Zm @ (Zm.T @ v) if Zm.shape[1] else v


def _massless_directions(kern, model, pdata, q, K):
    """The kept idle directions (nv, j) at q that carry no inertia (z^T M_t z <= 1e-9 max diag M_t)."""
    _, _, Vt = np.linalg.svd(K[:, kern.idx_d])
    Z = np.zeros((kern.nv, kern.n_idle))
    Z[kern.idx_d] = Vt[kern.m - kern.n_idle:].T
    Mt = pin_crba(model, pdata, q)
    Mt = np.triu(Mt) + np.triu(Mt, 1).T
    w, V = np.linalg.eigh(Z.T @ Mt @ Z)
    return Z @ V[:, w <= 1e-9 * max(float(np.max(np.diag(Mt))), 1e-300)]


def massless_idle_armature(kern, model, pdata, q, armature, value=1e-9):
    """The plant's armature (nv,) with at least ``value`` (kg m^2 or kg) on the joints of the kept idle
    motions that carry no inertia, so that the constrained dynamics stays defined along them (the
    regularisation simulation.PlantConfig.armature gives joints without inertia)."""
    ws = kern.workspace()
    kern.jacobian_only(ws, q)
    Zm = _massless_directions(kern, model, pdata, q, ws.K)
    arm = np.array(armature, dtype=float)
    if Zm.shape[1]:
        moving = np.abs(Zm).max(axis=1) > 1e-9
        arm[moving] = np.maximum(arm[moving], value)
    return arm
