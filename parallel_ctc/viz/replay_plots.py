"""Figures of a replayed run (:class:`parallel_ctc.replay.ReplayResult`): the estimated platform path over
the workspace with the Type-2 locus, and delta over time with the switching band (headless, Agg)."""

from __future__ import annotations

import numpy as np

from ..errors import ParallelCtcError
from .locus import _cached_locus, _is_planar
from .plots import DELTA_VIEW, _clip_locus, _finish, _plt, draw_switching_band

__all__ = ["plot_replay_path", "plot_replay_delta"]


def _locus(robot, x0):
    """The Type-2 locus polylines (k, 2) of the slice through x0 (m, rad), cut to the workspace box; None
    for a spatial robot or one without a workspace box."""
    if not _is_planar(robot) or robot.workspace_lower is None or robot.workspace_upper is None:
        return None
    try:
        segs = [seg[:, :2] for seg in _cached_locus(robot, x0, 61)]
    except ParallelCtcError:
        return None
    lo = np.asarray(robot.workspace_lower, dtype=float)[:2]
    hi = np.asarray(robot.workspace_upper, dtype=float)[:2]
    return _clip_locus(segs, lo, hi)


def _translations(res):
    """Indices of the first two translational platform coordinates (m), or None."""
    rot = np.asarray(res.meta.get("platform_is_rotation", [False] * res.platform.shape[1]), dtype=bool)
    idx = np.flatnonzero(~rot)
    return (int(idx[0]), int(idx[1])) if len(idx) >= 2 else None


def plot_replay_path(robot, res, path=None, title=None):
    """The estimated platform path (first two translational coordinates, m) coloured by assembly mode,
    the samples where the estimator lost confidence (``res.confident`` False) marked, the crossings as
    stars, and the Type-2 locus of a planar robot's slice through the first sample (black; none for a
    spatial robot, whose path is then the projection on those two coordinates). Returns the figure
    (PNG at ``path``)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 6))
    axes = _translations(res)
    names = res.meta.get("platform_names") or [f"x{k}" for k in range(res.platform.shape[1])]
    if axes is None:  # no two lengths to draw a path in: the coordinates against time instead
        for k in range(res.platform.shape[1]):
            ax.plot(res.time, res.platform[:, k], label=names[k])
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=7)
        ax.set_title(title or f"{res.robot_name}: replayed platform coordinates")
        return _finish(plt, fig, path)
    i, j = axes
    P = res.platform
    locus = _locus(robot, P[0])
    for k, seg in enumerate(locus or []):
        ax.plot(seg[:, 0], seg[:, 1], "k-", lw=1.0, label="Type-2 locus" if k == 0 else "_nolegend_", zorder=2)
    for m, color in ((1, "tab:blue"), (-1, "tab:orange")):
        pts = np.where((res.assembly_mode == m)[:, None], P[:, [i, j]], np.nan)
        ax.plot(pts[:, 0], pts[:, 1], "-", color=color, lw=2.0, label=f"assembly mode {m:+d}", zorder=3)
    lost = ~res.confident
    if np.any(lost):
        ax.plot(P[lost, i], P[lost, j], ".", color="r", ms=3, label="estimator lost confidence", zorder=4)
    ax.plot(P[0, i], P[0, j], "o", ms=7, mfc="w", mec="k", label="start", zorder=5)
    for k, c in enumerate(res.crossings()):  # at the crossing instant, between its two samples
        xi, xj = (np.interp(c["t"], res.time, P[:, a]) for a in (i, j))
        ax.plot(xi, xj, "*", ms=12, color="m", mec="k", label="crossing" if k == 0 else "_nolegend_", zorder=6)
    pts = P[:, [i, j]]
    span = float(np.max(np.ptp(pts, axis=0))) if len(pts) else 0.0
    pad = max(0.25 * span, 0.01)
    ax.set_xlim(pts[:, 0].min() - pad, pts[:, 0].max() + pad)
    ax.set_ylim(pts[:, 1].min() - pad, pts[:, 1].max() + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(f"{names[i]} [m]")
    ax.set_ylabel(f"{names[j]} [m]")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    ax.set_title(title or f"{res.robot_name}: replayed platform path, modes {res.mode_sequence()}")
    return _finish(plt, fig, path)


def plot_replay_delta(res, path=None, title=None):
    """The estimated delta (dimensionless) and sigma against time (s): the band |delta| < eps shaded, the
    lines |delta| = alpha eps dotted, the intervals where the estimator lost confidence shaded grey, the
    crossing instants dash-dotted. The axis is clipped to +-DELTA_VIEW when delta leaves it (said on
    the plot). Returns the figure (PNG at ``path``)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9.5, 4.2))
    eps, alpha = res.meta.get("eps"), res.meta.get("alpha")
    draw_switching_band(ax, eps, alpha)
    for k, iv in enumerate(res.lost_confidence()):
        ax.axvspan(iv["start"], iv["end"], color="0.6", alpha=0.3, lw=0,
                   label="estimator lost confidence" if k == 0 else "_nolegend_")
    ax.plot(res.time, res.delta, label="delta (estimated)")
    ax.plot(res.time, res.sigma, lw=1.0, label="sigma (0: general model, 1: simplified)")
    for k, c in enumerate(res.crossings()):
        ax.axvline(c["t"], color="m", ls="-.", lw=0.8, label="crossing" if k == 0 else "_nolegend_")
    d = res.delta[np.isfinite(res.delta)]
    if d.size and np.max(np.abs(d)) > DELTA_VIEW:
        ax.set_ylim(-DELTA_VIEW, DELTA_VIEW)
        ax.text(0.01, 0.97, f"axis clipped at +-{DELTA_VIEW:g}: delta spans [{d.min():.3g}, {d.max():.3g}]",
                transform=ax.transAxes, va="top", fontsize=7, bbox=dict(facecolor="white", edgecolor="0.7", alpha=0.9))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("delta, sigma [dimensionless]")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    ax.set_title(title or f"{res.robot_name}: replayed delta, modes {res.mode_sequence()}")
    return _finish(plt, fig, path)
