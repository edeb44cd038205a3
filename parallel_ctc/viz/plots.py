"""Matplotlib figures of simulation results (headless: the Agg backend).

Units follow the actuator type (``SimulationResult.actuated_is_prismatic``): a revolute
actuator's tracking error is drawn in deg and its effort in N m, a prismatic one's in mm
and N. The effort axis is clipped to the actuator limits (a commanded spike beyond them,
e.g. computed torque next to a Type-2 singularity, would otherwise flatten the applied
curves); the off-scale peak is written on the plot.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InvalidInputError, ParallelCtcError
from .locus import _cached_locus, _is_planar

__all__ = ["LIMIT_MARGIN", "SPIKE_RATIO", "MIN_VIEW", "MAX_ASPECT", "effort_label", "effort_axis_limit", "plot_run",
           "inside_box", "plot_workspace", "crossing_times", "DELTA_VIEW", "plot_overlay",
           "PATH_STYLES", "PATH_ALPHA", "draw_switching_band"]

#: effort axis: the limit range times this margin
LIMIT_MARGIN = 1.15
#: without actuator limits, clip the effort axis when the peak exceeds this multiple of the 99th percentile
SPIKE_RATIO = 5.0


def draw_switching_band(ax, eps, alpha) -> None:
    """The switching band of the multi-model laws on a delta-over-time axis: |delta| < eps shaded,
    |delta| = alpha eps dotted (eps None: nothing; alpha None: the shading only)."""
    if eps is None:
        return
    ax.axhspan(-eps, eps, color="r", alpha=0.12, lw=0, label=f"|delta| < eps = {eps:.3g}")
    if alpha is not None:
        for sgn in (1, -1):
            ax.axhline(sgn * alpha * eps, color="r", ls=":", lw=0.8,
                       label=f"|delta| = alpha eps = {alpha * eps:.3g}" if sgn > 0 else "_nolegend_")


def _plt():
    """pyplot on the Agg backend, imported when a figure is drawn (importing this module must not
    switch the backend of a session that never plots)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def effort_label(prismatic) -> str:
    """Axis label of the actuator effort for the actuator types ``prismatic`` (n,) bool."""
    kinds = {bool(p) for p in np.atleast_1d(prismatic)}
    if kinds == {True}:
        return "force [N]"
    if kinds == {False}:
        return "torque [N m]"
    return "torque [N m] / force [N]"


def effort_axis_limit(tau_applied, tau_commanded, torque_limit=None):
    """Half-range of the effort axis and whether commanded/applied values fall off it.

    With actuator limits (n,) the axis spans +-LIMIT_MARGIN max(limit); without, the full
    range unless the peak exceeds SPIKE_RATIO times the 99th percentile of |tau| (a spike),
    in which case 1.3 times that percentile. Returns (half_range or None for automatic, peak).
    """
    both = np.abs(np.concatenate([np.ravel(tau_applied), np.ravel(tau_commanded)]))
    both = both[np.isfinite(both)]
    if both.size == 0:
        return None, 0.0
    peak = float(both.max())
    if torque_limit is not None:
        half = LIMIT_MARGIN * float(np.max(torque_limit))
        return (half if peak > half else None), peak
    p99 = float(np.percentile(both, 99))
    if p99 > 0 and peak > SPIKE_RATIO * p99:
        return 1.3 * p99, peak
    return None, peak


def plot_run(res, path=None, title=None):
    """Actuator efforts and joint tracking errors vs time (the paper's Figs. 6 and 7).

    Top: applied (solid) and commanded (dotted) effort per actuator, one colour each,
    the axis clipped to the actuator limits (dashed grey lines) with the off-scale
    commanded peak noted; middle: tracking errors q_a - q_a_desired in deg (revolute) or
    mm (prismatic; a twin axis when a robot has both); bottom: sigma (in [0, 1]) and the true
    delta (dimensionless, not clipped; the axis is clipped to +-DELTA_VIEW only when delta
    leaves it, and the plot says so with delta's range), the band |delta| < eps (shaded) and
    +-alpha eps (dotted) when ``res.meta`` has ``eps`` and ``alpha``. Vertical dash-dotted lines
    mark the Type-2 crossings (sign changes of the true delta, :func:`crossing_times`) on every panel.
    Legends sit right of the axes, outside the curves.
    """
    plt = _plt()
    fig, ax = plt.subplots(3, 1, figsize=(9.5, 8), sharex=True)
    t = res.time
    n = res.tau_applied.shape[1] if len(t) else 0
    pri = np.asarray(res.actuated_is_prismatic, dtype=bool)
    if pri.shape != (n,):
        pri = np.zeros(n, bool)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    _draw_efforts(ax[0], res, n, pri, colors)
    rev_ax, pri_ax = _draw_errors(ax[1], res, n, pri, colors)
    _draw_switching(ax[2], res)
    for tc in crossing_times(t, res.delta):
        for a in ax[:2]:
            a.axvline(tc, color="m", ls="-.", lw=0.8, zorder=0)
    ax[2].set_xlabel("time [s]")
    _place_legends(ax, rev_ax, pri_ax)
    fig.suptitle(title or f"{res.robot_name}: {res.controller}" + (f" (stopped: {res.failure[:60]})" if res.failure else ""))
    return _finish(plt, fig, path)


def _finish(plt, fig, path):
    """Lay the figure out; with ``path``, save it there (PNG, its folder created) and close it."""
    fig.tight_layout()
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


#: switching panel: above this |delta| the axis is clipped to +-DELTA_VIEW (said on the plot)
DELTA_VIEW = 1.5


def crossing_times(t, delta) -> np.ndarray:
    """Instants (s) where the true ``delta`` (N,) changes sign (a Type-2 crossing), by linear
    interpolation between the two nonzero samples around each change (samples exactly 0 are
    skipped: a touch without a sign change is no crossing); (k,)."""
    t, d = np.asarray(t, dtype=float), np.asarray(delta, dtype=float)
    ok = np.isfinite(d) & (d != 0)
    t, d = t[ok], d[ok]
    if len(d) < 2:
        return np.zeros(0)
    k = np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)
    return t[k] + (t[k + 1] - t[k]) * d[k] / (d[k] - d[k + 1])


def _draw_switching(ax, res) -> None:
    """The bottom axes of :func:`plot_run`: sigma (in [0, 1]) and the true delta (dimensionless), the singular
    band |delta| < eps and alpha eps when the run's meta has them, the crossing instants; an axis clipped to
    +-DELTA_VIEW says so with delta's range."""
    t = res.time
    meta = getattr(res, "meta", {}) or {}
    eps, alpha = meta.get("eps"), meta.get("alpha")
    draw_switching_band(ax, eps, alpha)
    ax.plot(t, res.sigma, label="sigma (0: general model, 1: simplified)")
    ax.plot(t, res.delta, label="delta (true)")
    times = crossing_times(t, res.delta)
    for k, tc in enumerate(times):
        ax.axvline(tc, color="m", ls="-.", lw=0.8, label="Type-2 crossing" if k == 0 else "_nolegend_")
    d = np.asarray(res.delta, dtype=float)
    d = d[np.isfinite(d)]
    if d.size and np.max(np.abs(d)) > DELTA_VIEW:
        ax.set_ylim(-DELTA_VIEW, DELTA_VIEW)
        ax.text(0.01, 0.97, f"axis clipped at +-{DELTA_VIEW:g}: delta spans [{d.min():.3g}, {d.max():.3g}]",
                transform=ax.transAxes, va="top", fontsize=7, bbox=dict(facecolor="white", edgecolor="0.7", alpha=0.9))
    ax.set_ylabel("sigma, delta [dimensionless]")


def _draw_efforts(ax, res, n, pri, colors) -> None:
    """The top axes of :func:`plot_run`: applied and commanded efforts, the limits, the clipped range."""
    t = res.time
    limit = res.meta.get("torque_limit")
    for j in range(n):
        c = colors[j % len(colors)]
        ax.plot(t, res.tau_commanded[:, j], ":", color=c, lw=1.4)
        ax.plot(t, res.tau_applied[:, j], "-", color=c, lw=1.1, label=f"actuator {j + 1}")
    ax.plot([], [], "k-", lw=1.1, label="applied")
    ax.plot([], [], "k:", lw=1.4, label="commanded")
    if n:
        half, peak = effort_axis_limit(res.tau_applied, res.tau_commanded, limit)
        unit = effort_label(pri).split("[")[-1].rstrip("]") if len(set(pri.tolist())) == 1 else "N m or N"
        both = np.concatenate([res.tau_applied.ravel(), res.tau_commanded.ravel()])
        both = both[np.isfinite(both)]
        if half is not None:
            lo_y, hi_y = -half, half
            ax.text(0.01, 0.97, f"axis clipped: commanded peak {peak:.5g} {unit} off scale",
                    transform=ax.transAxes, va="top", fontsize=7,
                    bbox=dict(facecolor="white", edgecolor="0.7", alpha=0.9))
        else:
            lo_y, hi_y = (float(both.min()), float(both.max())) if both.size else (-1.0, 1.0)
            pad = 0.08 * max(hi_y - lo_y, 1e-9)
            lo_y, hi_y = lo_y - pad, hi_y + pad
        if limit is not None:
            lim = float(np.max(limit))
            seen = lo_y <= lim <= hi_y or lo_y <= -lim <= hi_y
            for sgn in (1, -1):
                ax.axhline(sgn * lim, color="0.5", ls="--", lw=0.8)
            ax.plot([], [], "--", color="0.5", lw=0.8,
                    label=f"limit +-{lim:.4g} {unit}" + ("" if seen else " (off view)"))
        ax.set_ylim(lo_y, hi_y)
    ax.set_ylabel(effort_label(pri) if n else "torque [N m]")


def _draw_errors(ax, res, n, pri, colors):
    """The middle axes of :func:`plot_run`: tracking errors in deg (revolute) and mm (prismatic, on a
    twin axis when the robot has both). Returns the (revolute, prismatic) axes."""
    t = res.time
    rev_ax, pri_ax = ax, ax
    if np.any(pri) and not np.all(pri):
        pri_ax = ax.twinx()
    for j in range(n):
        c = colors[j % len(colors)]
        if pri[j]:
            pri_ax.plot(t, 1e3 * res.error[:, j], "-" if np.all(pri) else "--", color=c, label=f"e_{j + 1} [mm]")
        else:
            rev_ax.plot(t, np.degrees(res.error[:, j]), color=c, label=f"e_{j + 1} [deg]")
    if n and np.all(pri):
        ax.set_ylabel("tracking error [mm]")
    else:
        ax.set_ylabel("tracking error [deg]")
        if pri_ax is not rev_ax:
            pri_ax.set_ylabel("tracking error [mm] (dashed)")
    return rev_ax, pri_ax


def _place_legends(ax, rev_ax, pri_ax) -> None:
    """One legend right of each axes of :func:`plot_run` (the errors' twin axes share one)."""
    handles, labels = [], []
    for a in {id(rev_ax): rev_ax, id(pri_ax): pri_ax}.values():
        h, lab = a.get_legend_handles_labels()
        handles += h
        labels += lab
    for a, (h, lab) in ((ax[0], ax[0].get_legend_handles_labels()), (ax[1], (handles, labels)),
                        (ax[2], ax[2].get_legend_handles_labels())):
        if h:
            a.legend(h, lab, fontsize=7, loc="upper left", bbox_to_anchor=(1.01 if a is not ax[1] or pri_ax is rev_ax else 1.09, 1.0),
                     borderaxespad=0.0)


def inside_box(points, lower, upper, margin=1e-9):
    """(k,) bool: which rows of ``points`` (k, 2) lie inside the box [lower, upper] (2,) (m)."""
    p = np.asarray(points, dtype=float)
    return np.all((p >= np.asarray(lower) - margin) & (p <= np.asarray(upper) + margin), axis=1)


def _clip_locus(locus, lower, upper):
    """The locus polylines cut to the points inside the box: pieces outside it are dropped,
    a polyline leaving and re-entering it is split."""
    out = []
    for seg in locus:
        seg = np.asarray(seg, dtype=float)
        keep = inside_box(seg[:, :2], lower, upper)
        start = None
        for k, kept in enumerate(np.append(keep, False)):
            if kept and start is None:
                start = k
            elif not kept and start is not None:
                if k - start >= 2:
                    out.append(seg[start:k, :2])
                start = None
    return out


#: workspace plot: smallest view, as a fraction of the workspace box's larger side
MIN_VIEW = 0.25
#: workspace plot: above this height/width (or width/height) ratio of the drawn region, the axes are not equal
MAX_ASPECT = 4.0


def _near(seg, path_pts, reach):
    """Whether some point of polyline ``seg`` (k, 2) is within ``reach`` (m) of ``path_pts`` (p, 2)."""
    a = seg[:: max(1, len(seg) // 200)]
    b = path_pts[:: max(1, len(path_pts) // 400)]
    d = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2))
    return bool(d.min() <= reach)


#: workspace plot: line styles and widths of successive paths (drawn widest first, so none hides another)
PATH_STYLES = (("-", 2.6), ("--", 2.0), ("-.", 1.6), (":", 1.8), ((0, (5, 1, 1, 1, 1, 1)), 1.3))
#: workspace plot: opacity of the paths (a path under another stays visible)
PATH_ALPHA = 0.8


def _default_locus(robot, results):
    """The Type-2 locus for :func:`plot_workspace`'s default ``locus="auto"``: the slice through the first
    run's start pose (else the reference pose) of a planar robot with a workspace box; None otherwise
    (a spatial robot, no box, or no locus found)."""

    if not _is_planar(robot) or robot.workspace_lower is None or robot.workspace_upper is None:
        return None
    x = None
    for res in results:
        if len(res.time) and getattr(res, "q", None) is not None:
            x = robot.platform_coordinates(res.q[0])
            break
    try:
        return [seg[:, :2] for seg in _cached_locus(robot, x, 61)]
    except ParallelCtcError:
        return None


def plot_workspace(robot, results, path=None, locus="auto", title=None):
    """Platform paths (actual and desired) over the workspace with the Type-2 locus (planar robots).

    ``results``: simulation results (``time`` (N,) s, ``platform`` and ``platform_desired`` (N, n) m and
    rad, ``controller``), possibly none. ``locus``: ``"auto"`` (default) computes the Type-2 locus of a
    planar robot (:func:`~parallel_ctc.viz.type2_locus`, the slice through the first run's start pose,
    else the reference pose; nothing for a spatial robot); a list of polylines (k, >=2) of world
    x, y (m) draws those; None draws no locus. The legend lists "Type-2 locus" only when a piece of
    it is drawn. Each path has its own line style and width (widest first, partly transparent), so
    paths that coincide stay visible; a circle marks each path's start ("start" in the legend).

    The locus is cut to the robot's workspace box (YAML ``workspace``, platform x y in m).
    The view spans the paths and the locus pieces within a quarter of the paths' extent (at
    least a tenth of the box) of them, and at least MIN_VIEW of the box (a path that barely
    translates); a separate locus piece elsewhere in the box is still drawn where it falls
    in the view but does not widen it. Without paths the view is the workspace box. Equal axes
    unless that region is more than MAX_ASPECT times longer one way than the other (a narrow
    workspace), where each axis is scaled on its own (said in the title).
    """
    plt = _plt()
    if isinstance(locus, str):
        if locus != "auto":
            raise InvalidInputError(f"plot_workspace: locus={locus!r}; give 'auto', None or a list of polylines")
        locus = _default_locus(robot, results)
    fig, ax = plt.subplots(figsize=(7.5, 6))
    lo = None if robot.workspace_lower is None else np.asarray(robot.workspace_lower, dtype=float)[:2]
    hi = None if robot.workspace_upper is None else np.asarray(robot.workspace_upper, dtype=float)[:2]
    box_size = float(np.max(hi - lo)) if lo is not None and hi is not None else 0.0
    paths = []
    drawn = [res for res in results if len(res.time)]
    for k, res in enumerate(drawn):
        ls, lw = PATH_STYLES[k % len(PATH_STYLES)]
        (line,) = ax.plot(res.platform[:, 0], res.platform[:, 1], ls=ls, lw=lw, alpha=PATH_ALPHA,
                          label=res.controller, zorder=3 + 0.01 * k)
        ax.plot(res.platform[0, 0], res.platform[0, 1], "o", ms=7, mfc=line.get_color(), mec="k", mew=0.8,
                ls="none", zorder=5, label="start" if k == 0 else "_nolegend_")
        paths.append(res.platform[:, :2])
    if drawn:
        ax.plot(drawn[0].platform_desired[:, 0], drawn[0].platform_desired[:, 1], color="0.2", ls=(0, (2, 2)),
                lw=0.9, label="desired", zorder=4)
        paths.append(drawn[0].platform_desired[:, :2])
    path_pts = np.vstack(paths) if paths else np.zeros((0, 2))
    path_pts = path_pts[np.all(np.isfinite(path_pts), axis=1)]
    view = [path_pts]
    if not len(path_pts) and lo is not None and hi is not None:
        view.append(np.array([lo, hi]))  # nothing drawn yet: the view is the workspace box
    if locus is not None:
        segs = _clip_locus(locus, lo, hi) if lo is not None and hi is not None else [np.asarray(s)[:, :2] for s in locus]
        reach = max(0.25 * float(np.max(np.ptp(path_pts, axis=0))), 0.1 * box_size) if len(path_pts) else np.inf
        for k, seg in enumerate(segs):
            ax.plot(seg[:, 0], seg[:, 1], "k-", lw=1.0, label="Type-2 locus" if k == 0 else "_nolegend_", zorder=2)
            if not len(path_pts) or _near(seg, path_pts, max(reach, 1e-3)):
                view.append(seg)
    note = ""
    allp = np.vstack(view) if view else np.zeros((0, 2))
    if len(allp):
        lo_v, hi_v = allp.min(axis=0), allp.max(axis=0)
        # at least a quarter of the workspace box (a path that barely moves, e.g. a pure rotation)
        grow = np.maximum(MIN_VIEW * box_size - (hi_v - lo_v), 0.0)
        lo_v, hi_v = lo_v - grow / 2, hi_v + grow / 2
        span = np.maximum(hi_v - lo_v, 1e-6)
        pad = 0.06 * span.max()
        ax.set_xlim(lo_v[0] - pad, hi_v[0] + pad)
        ax.set_ylim(lo_v[1] - pad, hi_v[1] + pad)
        ratio = (span[1] + 2 * pad) / (span[0] + 2 * pad)
        if 1.0 / MAX_ASPECT <= ratio <= MAX_ASPECT:
            ax.set_aspect("equal", adjustable="box")
        else:
            note = " (axes not to scale)"
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    ax.set_title((title or f"{robot.name}: platform paths" + ("" if drawn else " (none): workspace box")) + note)
    return _finish(plt, fig, path)


def _per_type(res):
    """(revolute mask, prismatic mask) of the run's actuators (n,) bool each."""
    n = res.tau_applied.shape[1] if len(res.time) else 0
    pri = np.asarray(getattr(res, "actuated_is_prismatic", np.zeros(n, bool)), dtype=bool)
    if pri.shape != (n,):
        pri = np.zeros(n, bool)
    return ~pri, pri


def plot_overlay(results, path=None, title=None):
    """The runs of several controllers on one figure, to compare them (``demo``'s ``overlay.png``).

    ``results``: simulation results of the same robot and trajectory. Panels, one line per
    controller (its own style, as in :func:`plot_workspace`): the largest tracking error over the
    actuators, per actuator type (deg for revolute, mm for prismatic: never one norm over both),
    the largest |applied effort| per type (N m, N), and the true delta (dimensionless) with the
    band |delta| < eps when the runs' meta has eps. Crossing instants of each run are marked on the
    delta panel with its colour. Returns the figure (PNG at ``path``).
    """
    plt = _plt()
    drawn = [r for r in results if len(r.time)]
    rev_any = any(_per_type(r)[0].any() for r in drawn)
    pri_any = any(_per_type(r)[1].any() for r in drawn)
    kinds = [(k, u, f, lab) for k, u, f, lab, on in (
        ("rev", "deg", np.degrees, "revolute", rev_any), ("pri", "mm", lambda e: 1e3 * e, "prismatic", pri_any)) if on]
    rows = 2 * max(len(kinds), 1) + 1
    fig, ax = plt.subplots(rows, 1, figsize=(9.5, 2.2 * rows + 0.6), sharex=True)
    ax = np.atleast_1d(ax)
    crossed = False
    for k, r in enumerate(drawn):
        ls, lw = PATH_STYLES[k % len(PATH_STYLES)]
        style = dict(ls=ls, lw=lw * 0.6, alpha=PATH_ALPHA)
        masks = dict(zip(("rev", "pri"), _per_type(r)))
        color = None
        for row, (kind, unit, conv, lab) in enumerate(kinds):
            mask = masks[kind]
            if not mask.any():
                continue
            (line,) = ax[2 * row].plot(r.time, conv(np.max(np.abs(r.error[:, mask]), axis=1)), label=r.controller,
                                       color=color, **style)
            color = line.get_color()
            ax[2 * row + 1].plot(r.time, np.max(np.abs(r.tau_applied[:, mask]), axis=1), label=r.controller,
                                 color=color, **style)
        (line,) = ax[-1].plot(r.time, r.delta, label=r.controller, color=color, **style)
        for tc in crossing_times(r.time, r.delta):
            ax[-1].axvline(tc, color=line.get_color(), ls="-.", lw=0.7, alpha=0.8,
                           label="_nolegend_" if crossed else "Type-2 crossing (run's colour)")
            crossed = True
    for row, (kind, unit, conv, lab) in enumerate(kinds):
        ax[2 * row].set_ylabel(f"max |error| [{unit}]\n({lab})")
        ax[2 * row + 1].set_ylabel(f"max |effort| [{'N m' if kind == 'rev' else 'N'}]\n({lab})")
    eps = next((r.meta.get("eps") for r in drawn if (getattr(r, "meta", None) or {}).get("eps") is not None), None)
    if eps is not None:
        ax[-1].axhspan(-eps, eps, color="r", alpha=0.12, lw=0, label=f"|delta| < eps = {eps:.3g}")
    d = np.concatenate([np.asarray(r.delta, float) for r in drawn]) if drawn else np.zeros(0)
    d = d[np.isfinite(d)]
    if d.size and np.max(np.abs(d)) > DELTA_VIEW:
        ax[-1].set_ylim(-DELTA_VIEW, DELTA_VIEW)
        ax[-1].text(0.01, 0.97, f"axis clipped at +-{DELTA_VIEW:g}: delta spans [{d.min():.3g}, {d.max():.3g}]",
                    transform=ax[-1].transAxes, va="top", fontsize=7,
                    bbox=dict(facecolor="white", edgecolor="0.7", alpha=0.9))
    ax[-1].set_ylabel("delta (true)\n[dimensionless]")
    ax[-1].set_xlabel("time [s]")
    for a in ax:
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    name = drawn[0].robot_name if drawn else ""
    fig.suptitle(title or f"{name}: {len(drawn)} controllers compared")
    return _finish(plt, fig, path)
