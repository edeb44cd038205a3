"""The paper's DexTAR crossing (section 4.2): the reference instance and its trajectory."""

from __future__ import annotations

import numpy as np
import yaml

from ..description import robots_dir
from ..errors import InvalidInputError
from ..validation import check_in_range
from .crossing import plan_crossing
from .trajectory import MAX_DURATION, CrossingPlan

__all__ = ["reference_instance", "paper_trajectory"]


def reference_instance() -> dict:
    """The reference instance ``robots/fivebar/reference.yaml`` (what the paper specifies)."""
    return yaml.safe_load((robots_dir() / "fivebar" / "reference.yaml").read_text())


def paper_trajectory(robot, *, duration=0.8, data=None, dwell=0.0, check_limits=False) -> CrossingPlan:
    """The paper's DexTAR trajectory (section 4.2): P0 = (0, 0.15) m -> Pf = (0, 0.02) m and back,
    crossing the Type-2 point on the y axis at 3/8 and 5/8 of ``duration`` (0.3 s and 0.5 s
    for the paper's 0.8 s), Pf reached at rest at half time. Longer durations scale all
    times (1.6 s, 2.4 s: slower crossings).

    The corridor keeps the path within [Pf, P0] on the y axis: leaving P0 at rest at t = 0
    and reaching the crossing speed (about 1.2 m/s, forced by the 0.1 s crossing-to-Pf leg)
    at 0.3 s, the minimum-jerk motion waits near P0 and then accelerates, instead of backing
    up beyond P0 (a degree-9 polynomial per segment did, by 10 to 35 mm, to the workspace
    boundary y_max = 0.1700 m). ``dwell`` (fraction of the 0.8 s reference duration, default
    0) adds a rest at P0 of that length at both ends. ``check_limits`` (default False: the studies
    run this path on purpose at durations where the +-8 N m saturate; ``info["limits"]`` reports
    the planned efforts): see :func:`plan_crossing`.
    """
    if robot.n != 2:
        raise InvalidInputError(f"the paper's trajectory is for the five-bar (n=2), robot '{robot.name}' has n={robot.n}")
    duration = check_in_range("duration", duration, 0.1, MAX_DURATION, fix="the paper's trajectory lasts 0.8 s")
    dwell = check_in_range("dwell", dwell, 0.0, 0.3, fix="a fraction of the 0.8 s reference duration, default 0")
    spec = reference_instance()["trajectory"]
    T0 = float(spec["duration"])
    s = duration / T0
    dw = dwell * s
    P0, Ps, Pf = (np.asarray(spec[k], dtype=float) for k in ("P0", "Ps", "Pf"))
    t1, t2 = (float(t) * s for t in spec["crossing_times"])
    wps = [(0.0, P0, "rest")]
    if dw > 0:
        wps.append((dw, P0, "rest"))
    wps += [(t1, Ps, "cross"), (0.5 * (t1 + t2), Pf, "rest"), (t2, Ps, "cross"), (T0 * s - dw, P0, "rest")]
    if dw > 0:
        wps.append((T0 * s, P0, "rest"))
    return plan_crossing(robot, wps, criterion="acceleration", data=data, check_limits=check_limits)
