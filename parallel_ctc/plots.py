"""The matplotlib figures of simulation results: :mod:`parallel_ctc.viz.plots`, re-exported here."""

from .viz.plots import *  # noqa: F401,F403
from .viz.plots import __all__  # noqa: F401
