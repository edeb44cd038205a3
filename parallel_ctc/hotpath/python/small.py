"""Small dense linear algebra with low call overhead (2x2 closed forms, LAPACK called directly).

Every function here gives the results of the formulas it replaces bit for bit (the 2x2 closed
forms are those of :mod:`parallel_ctc.kinematics`; :func:`solve` is LAPACK's dgesv, the LU with
partial pivoting of ``numpy.linalg.solve``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import lapack

__all__ = ["solve", "solve_or_none", "sv2", "svd2", "svd_small", "svd_values", "svd_full", "det_sign", "inf_norm"]

_dgesv = lapack.dgesv
_dgesdd = lapack.dgesdd
_dgetrf = lapack.dgetrf


def solve(A, b):
    """x with A x = b, A square (numpy.linalg.LinAlgError if A is exactly singular)."""
    lu, piv, x, info = _dgesv(A, b)
    if info > 0:
        raise np.linalg.LinAlgError("singular matrix")
    if info < 0:  # pragma: no cover - argument error
        raise ValueError(f"dgesv: illegal argument {-info}")
    return x


def solve_or_none(A, b):
    """x with A x = b, or None when A is exactly singular (LAPACK info > 0)."""
    lu, piv, x, info = _dgesv(A, b)
    return x if info == 0 else None


def inf_norm(x) -> float:
    """max |x_i| of a small 1-D array (0.0 for an empty one); NaN propagates as in numpy."""
    vals = x.tolist()
    if not vals:
        return 0.0
    m = max(map(abs, vals))
    s = sum(vals)
    if s != s or m == math.inf:  # a NaN somewhere (Python's max would not propagate it), or inf
        return float(np.abs(x).max())
    return m


def sv2(a, b, c, d):
    """Singular values (s_max, s_min) of the 2x2 matrix [[a, b], [c, d]] (closed form)."""
    p, r, t = a * a + c * c, a * b + c * d, b * b + d * d
    half = 0.5 * (p + t)
    disc = math.sqrt(max(0.25 * (p - t) ** 2 + r * r, 0.0))
    s_max = math.sqrt(half + disc)
    det = abs(a * d - b * c)
    s_min = det / s_max if s_max > 0 else 0.0  # s_max s_min = |det|, exact near rank loss
    return s_max, s_min


def svd2(a, b, c, d):
    """(s1, s2, V) of [[a, b], [c, d]]: singular values (descending) and right singular vectors
    (columns of V as a nested list), the closed form of ``kinematics._svd_small``."""
    p, r, s = a * a + c * c, a * b + c * d, b * b + d * d
    tr = p + s
    disc = math.sqrt(max(0.25 * (p - s) ** 2 + r * r, 0.0))
    l1 = tr / 2 + disc
    # smallest eigenvalue from det(M)^2 / l1 (no cancellation near rank loss)
    dm = a * d - b * c
    l2 = dm * dm / l1 if l1 > 0 else 0.0
    if abs(r) > 1e-300 * max(tr, 1e-300):
        x, y = (r, l2 - p) if abs(l2 - p) > abs(l2 - s) else (l2 - s, r)
    else:
        x, y = (1.0, 0.0) if p <= s else (0.0, 1.0)
    nv2 = math.sqrt(x * x + y * y)
    x, y = x / nv2, y / nv2
    return math.sqrt(l1), math.sqrt(l2), ((-y, x), (x, y))


def svd_values(A):
    """Singular values (descending) of A: LAPACK's dgesdd, as ``numpy.linalg.svd(A, compute_uv=False)``."""
    _, s, _, info = _dgesdd(A, compute_uv=0)
    if info != 0:
        return np.linalg.svd(A, compute_uv=False)  # raises numpy's LinAlgError
    return s


def svd_full(A):
    """(U, s, Vt) of A with full U and Vt (dgesdd), as ``numpy.linalg.svd(A)``."""
    U, s, Vt, info = _dgesdd(A, compute_uv=1, full_matrices=1)
    if info != 0:
        return np.linalg.svd(A)
    return U, s, Vt


def det_sign(A) -> float:
    """The determinant of a small square A up to its magnitude's rounding: the product of the LU
    diagonal with the permutation's sign (what ``numpy.linalg.det`` computes); used for its sign."""
    lu, piv, info = _dgetrf(A)
    d = 1.0
    diag = lu.diagonal().tolist()
    for i, p in enumerate(piv.tolist()):
        d *= diag[i] if p == i else -diag[i]
    return d


def svd_small(M):
    """Singular values (descending, (n,)) and right singular vectors (columns, (n, n)) of a small
    square M; the 2x2 closed form of :func:`svd2`, else LAPACK through numpy."""
    if M.shape == (2, 2):
        a, b, c, d = M.ravel().tolist()
        s1, s2, V = svd2(a, b, c, d)
        return np.array([s1, s2]), np.array(V)
    _, s, Vt = svd_full(M)
    return s, Vt.T
