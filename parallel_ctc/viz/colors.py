"""Colours of the viewer's overlays, and the colour scale of the Type-2 proximity ``delta``."""

from __future__ import annotations

import numpy as np

#: colours of the overlays (RGB in [0, 1]); the robot's own colours come from its URDF
MARKER_COLORS = {
    "actuated": (0.55, 0.15, 0.65),
    "closure": (0.08, 0.08, 0.08),
    "t_s": (0.85, 0.10, 0.75),
    "t_s_angular": (0.10, 0.75, 0.85),
    "locus": (0.80, 0.05, 0.15),
    "path": (0.10, 0.10, 0.10),
    "desired": (0.55, 0.55, 0.60),
}
BACKGROUND = (1.0, 1.0, 1.0)


def _hex(rgb) -> int:
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


def delta_color(delta: float, eps: float, alpha: float) -> tuple[float, float, float]:
    """Colour (RGB in [0, 1]) of the Type-2 proximity ``delta``.

    ``s = |delta| / (alpha*eps)`` clipped to [0, 1]: red (0.85, 0.10, 0.10) for
    ``|delta| <= eps`` (s <= 1/alpha), yellow (0.95, 0.85, 0.20) at s = 0.5, light grey
    (0.78, 0.78, 0.78) for ``|delta| >= alpha*eps``; piecewise-linear in between.
    NaN (undefined delta) gives black.
    """
    if not np.isfinite(delta):
        return (0.0, 0.0, 0.0)
    s = min(abs(float(delta)) / (alpha * eps), 1.0)
    red, yellow, grey = np.array([0.85, 0.10, 0.10]), np.array([0.95, 0.85, 0.20]), np.array([0.78, 0.78, 0.78])
    s0 = 1.0 / alpha
    if s <= s0:
        c = red
    elif s <= 0.5:
        c = red + (yellow - red) * (s - s0) / (0.5 - s0)
    else:
        c = yellow + (grey - yellow) * (s - 0.5) / 0.5
    return tuple(float(v) for v in c)
