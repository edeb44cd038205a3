"""The paper's experiment as data: the DexTAR reference instance (robots/fivebar/reference.yaml).

Constants shared by :mod:`parallel_ctc.experiments` (the demo and the studies) and
:mod:`parallel_ctc.campaign` (the Monte Carlo scenarios): the overconstraint eta of
(27) + eta and the points the crossing trajectory must reach.
"""

from __future__ import annotations

from .planning import MAX_DURATION, reference_instance
from .validation import check_in_range

__all__ = ["REFERENCE", "PAPER_ETA", "PAPER_TARGETS"]

#: the parsed reference instance (trajectory, control period, torque limit, eta)
REFERENCE = reference_instance()
_REF = REFERENCE
#: the paper's overconstraint eta (N m), [-2, 2]
PAPER_ETA = tuple(float(e) for e in REFERENCE["control"]["eta"])


def PAPER_TARGETS(duration=0.8):
    """(time, platform point) pairs the paper's trajectory must reach: Pf at half time, P0 at the end."""
    duration = check_in_range("duration", duration, 0.1, MAX_DURATION, fix="the paper's trajectory lasts 0.8 s")
    tr = _REF["trajectory"]
    s = duration / float(tr["duration"])
    t_half = 0.5 * sum(tr["crossing_times"]) * s
    return [(t_half, list(tr["Pf"])), (float(tr["duration"]) * s, list(tr["P0"]))]
