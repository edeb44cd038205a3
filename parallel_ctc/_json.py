"""JSON conversion of results (numpy arrays and scalars), shared by the result files and the CLI."""

from __future__ import annotations

import numpy as np


def jsonable(obj):
    """Convert numpy arrays / scalars (recursively) to JSON types; non-finite floats become null."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if np.isfinite(f) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
