"""The compiled hot-path kernels of parallel_ctc: C++ on Pinocchio's C++ API, bound with nanobind.

Built at install time against the ``pin`` wheel it links (``pip install ./native`` from a
parallel_ctc checkout; docs/native-backend.md). ``parallel_ctc.hotpath.native`` imports the
extension module ``parallel_ctc_native._pctc_native``; this package only says what it was built
from: :data:`PIN_VERSION` (the ``pin`` whose libraries it links, found through its rpath
``$ORIGIN/../cmeel.prefix/lib``) and :data:`SOURCE_HASH` (of the C++ sources and CMakeLists.txt).
"""

from ._build_info import PIN_VERSION, SOURCE_HASH

__all__ = ["PIN_VERSION", "SOURCE_HASH"]
