"""The older call style of the mode searches and the continuation, kept for one release.

They take ``(robot, data, ...)`` like every other algorithm (Pinocchio's ``algo(model, data, ...)``;
``data`` may be None for a fresh one). The older style passed ``data`` as an optional keyword
after the other arguments, ``assembly_modes(robot, q_a, data=d)``: :func:`data_second` still
accepts it, with a DeprecationWarning.
"""

from __future__ import annotations

import functools
import warnings


def _is_data(x) -> bool:
    """True for a robot's data (``robot.create_data()``) or None (a fresh one)."""
    return x is None or hasattr(x, "pin_data")


def data_second(fn):
    """``fn(robot, data, ...)`` also callable as ``fn(robot, ..., data=d)`` (DeprecationWarning)."""

    @functools.wraps(fn)
    def call(robot, *args, **kwargs):
        if (args and _is_data(args[0])) or (not args and "data" in kwargs):
            return fn(robot, *args, **kwargs)
        warnings.warn(f"{fn.__name__}(robot, ..., data=d) is deprecated: pass data second, "
                      f"{fn.__name__}(robot, data, ...) (data may be None for a fresh one)",
                      DeprecationWarning, stacklevel=2)
        return fn(robot, kwargs.pop("data", None), *args, **kwargs)

    return call
