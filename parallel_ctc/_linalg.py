"""Small dense linear algebra with low call overhead (the hot paths solve 2x2 to 42x42 systems).

``solve`` calls LAPACK's dgesv through scipy directly: the same LU with partial pivoting as
``numpy.linalg.solve`` (bit-identical results here) at about half the Python overhead.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

_dgesv = lapack.dgesv


def solve(A, b):
    """x with A x = b for a square A (raises numpy.linalg.LinAlgError if A is exactly singular)."""
    lu, piv, x, info = _dgesv(A, b)
    if info > 0:
        raise np.linalg.LinAlgError("singular matrix")
    if info < 0:  # pragma: no cover - argument error
        raise ValueError(f"dgesv: illegal argument {-info}")
    return x
