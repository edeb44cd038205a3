"""Small dense linear algebra with low call overhead (the hot paths solve 2x2 to 42x42 systems).

``solve`` calls LAPACK's dgesv through scipy directly: the same LU with partial pivoting as
``numpy.linalg.solve`` (bit-identical results here) at about half the Python overhead. It is the
hot-path layer's own (:mod:`parallel_ctc.hotpath.python.small`), shared by the public modules.
"""

from __future__ import annotations

from .hotpath.python.small import solve

__all__ = ["solve"]
