"""Continuation: the FGM or the IGM solved along a path, each solve warm-started from the last two.

A first-order predictor on the configuration manifold, ``q_k + (q_k - q_{k-1})``, starts each
Newton solve, so the solution follows its branch: its assembly mode along an actuated path (also
through a Type-2 crossing, where two FGM branches meet), its working mode along a platform path.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError
from ._legacy import data_second
from .closure import _close_platform, close_actuated

__all__ = ["continuation"]


@data_second
def continuation(robot, data, path, q0, *, kind="fgm", tol=1e-11):
    """Solve the FGM (``kind="fgm"``, path of q_a, shape (N, n)) or the IGM (``"igm"``, path of x).

    Starts from the closed configuration ``q0`` and warm-starts each solve with the
    first-order predictor ``q_k + (q_k - q_{k-1})`` (on the manifold), so the solution
    stays on its branch; returns an (N, nq) array. ``data``: the robot's data, or None for a
    fresh one.
    """
    if kind not in ("fgm", "igm"):
        raise InvalidInputError(f"kind must be 'fgm' or 'igm', got {kind!r}")
    path = np.atleast_2d(np.asarray(path, dtype=float))
    data = robot.create_data() if data is None else data
    out = np.empty((len(path), robot.model.nq))
    prev = None
    cur = np.asarray(q0, dtype=float)
    for k, p in enumerate(path):
        guess = cur if prev is None else pin.integrate(robot.model, cur, pin.difference(robot.model, prev, cur))
        if kind == "fgm":
            q = close_actuated(robot, data, p, guess, tol=tol)
        else:
            q = _close_platform(robot, data, p, guess, tol=tol)
        prev, cur = cur, q
        out[k] = q
    return out
