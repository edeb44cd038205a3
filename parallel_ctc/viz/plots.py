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

__all__ = ["LIMIT_MARGIN", "SPIKE_RATIO", "MIN_VIEW", "MAX_ASPECT", "effort_label", "effort_axis_limit", "plot_run",
           "inside_box", "plot_workspace",
           "PATH_STYLES", "PATH_ALPHA"]

#: effort axis: the limit range times this margin
LIMIT_MARGIN = 1.15
#: without actuator limits, clip the effort axis when the peak exceeds this multiple of the 99th percentile
SPIKE_RATIO = 5.0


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
    mm (prismatic; a twin axis when a robot has both); bottom: sigma and the true delta.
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
    ax[2].plot(t, res.sigma, label="sigma")
    ax[2].plot(t, np.clip(res.delta, -1, 1), label="delta (true)")
    ax[2].set_ylabel("switching")
    ax[2].set_xlabel("time [s]")
    _place_legends(ax, rev_ax, pri_ax)
    fig.suptitle(title or f"{res.robot_name}: {res.controller}" + (f" (stopped: {res.failure[:60]})" if res.failure else ""))
    fig.tight_layout()
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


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
    from ..errors import ParallelCtcError
    from .locus import _cached_locus, _is_planar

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
            from ..errors import InvalidInputError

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
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
