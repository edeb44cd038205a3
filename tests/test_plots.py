"""Plots of a run and of the workspace: labels, units by actuator type, clipped axes, the locus."""

from __future__ import annotations

import math

import numpy as np
import pytest

import parallel_ctc as pc
from parallel_ctc.viz.plots import _clip_locus, effort_axis_limit, plot_run, plot_workspace
from conftest import synthetic_result


@pytest.fixture(scope="module")
def fivebar():
    return pc.load_robot("fivebar")



# ------------------------------------------------------------------ plots
def test_run_plot_labels_and_clipped_effort_axis():
    N = 200
    tau = np.zeros((N, 2))
    tau[:, 0] = np.sin(np.linspace(0, 6, N)) * 5.0
    tau[100, 1] = 25000.0  # a commanded CTC spike
    fig = plot_run(synthetic_result(2, [False, False], np.full((N, 2), 1e-3), tau, limit=[8.0, 8.0]))
    ax = fig.axes
    assert ax[0].get_ylabel() == "torque [N m]" and ax[1].get_ylabel() == "tracking error [deg]"
    lo, hi = ax[0].get_ylim()
    assert hi == pytest.approx(8.0 * 1.15) and lo == pytest.approx(-8.0 * 1.15)  # clipped to the limit range
    notes = [t.get_text() for t in ax[0].texts]
    assert any("25000 N m off scale" in t for t in notes), notes
    styles = {ln.get_label(): ln.get_linestyle() for ln in ax[0].lines}
    assert styles["applied"] == "-" and styles["commanded"] == ":"
    # legends outside the axes (to their right)
    fig.canvas.draw()
    for a in (ax[0], ax[2]):
        leg = a.get_legend().get_window_extent()
        assert leg.x0 >= a.get_window_extent().x1
    # the error curve is drawn in degrees
    line = [ln for ln in ax[1].lines if ln.get_label() == "e_1 [deg]"][0]
    assert np.allclose(line.get_ydata(), math.degrees(1e-3))


def test_run_plot_prismatic_units():
    N = 50
    fig = plot_run(synthetic_result(6, [True] * 6, np.full((N, 6), 2e-4), np.full((N, 6), 40.0), limit=[2000.0] * 6))
    ax = fig.axes
    assert ax[0].get_ylabel() == "force [N]" and ax[1].get_ylabel() == "tracking error [mm]"
    line = [ln for ln in ax[1].lines if ln.get_label() == "e_1 [mm]"][0]
    assert np.allclose(line.get_ydata(), 0.2)
    assert ax[0].get_ylim()[1] < 2000.0  # no clipping needed: the axis follows the data, not the far limits


def test_effort_axis_without_limits_clips_only_spikes():
    t = np.linspace(0, 1, 1000)
    smooth = np.sin(6 * t)[:, None]
    assert effort_axis_limit(smooth, smooth, None)[0] is None
    spiky = smooth.copy()
    spiky[500] = 1e4
    half, peak = effort_axis_limit(smooth, spiky, None)
    assert peak == pytest.approx(1e4) and half is not None and half < 2.0


def test_locus_outside_the_box_is_dropped():
    seg = np.array([[0.0, 0.0], [0.1, 0.0], [0.3, 0.0], [0.35, 0.0], [0.1, 0.1], [0.05, 0.1]])
    out = _clip_locus([seg], [-0.2, -0.2], [0.2, 0.2])
    assert len(out) == 2 and np.allclose(out[0], seg[:2]) and np.allclose(out[1], seg[4:])
    assert all(np.all(np.abs(o) <= 0.2) for o in out)


def test_workspace_view_ignores_a_far_locus_piece_and_handles_narrow_paths(fivebar):
    class Run:
        controller = "ctc"

    run = Run()
    run.time = np.arange(100)
    run.platform = np.column_stack([np.zeros(100), np.linspace(0.02, 0.15, 100)])
    run.platform_desired = run.platform
    theta = np.linspace(0, 2 * np.pi, 80)
    ring = np.column_stack([0.07 * np.cos(theta), 0.03 + 0.055 * np.sin(theta)])  # crossed by the path
    stray = np.column_stack([np.linspace(0.0, 0.035, 10), np.full(10, -0.155)])  # far from the path
    fig = plot_workspace(fivebar, [run], locus=[ring, stray])
    ax = fig.axes[0]
    assert ax.get_ylim()[0] > -0.05  # the stray piece does not stretch the view
    assert ax.get_xlim()[0] < -0.07 < 0.07 < ax.get_xlim()[1]  # the crossed locus is in view
    assert ax.get_aspect() == 1.0
    # a narrow region (no locus): axes not equal, said in the title
    run.platform = np.column_stack([np.zeros(100), np.linspace(0.0, 1.0, 100)])  # 10 times the smallest view
    fig = plot_workspace(fivebar, [run], locus=None)
    assert fig.axes[0].get_aspect() != 1.0 and "not to scale" in fig.axes[0].get_title()
    # a path that does not translate (a pure rotation): the view is a quarter of the 0.4 m box, not 1e-6 m
    run.platform = np.zeros((100, 2))
    run.platform_desired = run.platform
    ax = plot_workspace(fivebar, [run], locus=None).axes[0]
    assert ax.get_xlim()[1] - ax.get_xlim()[0] >= 0.25 * 0.4 and ax.get_aspect() == 1.0


def test_run_plot_mixed_actuators_use_a_twin_axis():
    N = 50
    err = np.column_stack([np.full(N, 1e-3), np.full(N, 2e-4)])  # 1 mrad (revolute), 0.2 mm (prismatic)
    fig = plot_run(synthetic_result(2, [False, True], err, np.full((N, 2), 3.0), limit=[8.0, 100.0]))
    labels = {a.get_ylabel(): a for a in fig.axes}
    assert "torque [N m] / force [N]" in labels
    deg, mm = labels["tracking error [deg]"], labels["tracking error [mm] (dashed)"]
    assert np.allclose(deg.lines[0].get_ydata(), math.degrees(1e-3)) and deg.lines[0].get_label() == "e_1 [deg]"
    assert np.allclose(mm.lines[0].get_ydata(), 0.2) and mm.lines[0].get_label() == "e_2 [mm]"


# ------------------------------------------------------------------ workspace plot: legend, default locus, styles
def _legend_matches_drawn(ax):
    """Every legend entry is a drawn artist of the axes with that label and data (no proxy for nothing)."""
    leg = ax.get_legend()
    labels = [t.get_text() for t in leg.get_texts()] if leg else []
    drawn = {ln.get_label() for ln in ax.lines if len(ln.get_xdata())}
    return labels, [lab for lab in labels if lab not in drawn]


def _run(x, y, controller="ctc"):
    class Run:
        pass

    run = Run()
    run.controller = controller
    run.time = np.arange(len(x))
    run.platform = np.column_stack([x, y])
    run.platform_desired = run.platform
    return run


def test_workspace_legend_lists_no_locus_it_does_not_draw(fivebar):
    run = _run(np.zeros(50), np.linspace(0.02, 0.15, 50))
    far = np.column_stack([np.linspace(0.5, 0.6, 10), np.full(10, 0.5)])  # outside the 0.4 m box: cut away
    for locus in ([], [far], None):
        labels, missing = _legend_matches_drawn(plot_workspace(fivebar, [run], locus=locus).axes[0])
        assert "Type-2 locus" not in labels and not missing, (locus, labels, missing)
    # the 3-RRR's slice at its reference theta has no Type-2 point in its box: nothing drawn, nothing listed
    rrr = pc.load_robot("3rrr")
    from parallel_ctc.viz import type2_locus

    assert type2_locus(rrr) == []
    rrr_run = _run(np.linspace(-0.02, 0.02, 50), np.zeros(50))
    for locus in ("auto", type2_locus(rrr)):
        labels, missing = _legend_matches_drawn(plot_workspace(rrr, [rrr_run], locus=locus).axes[0])
        assert "Type-2 locus" not in labels and not missing
    ring = np.column_stack([0.07 * np.cos(np.linspace(0, 6.3, 50)), 0.03 + 0.055 * np.sin(np.linspace(0, 6.3, 50))])
    labels, missing = _legend_matches_drawn(plot_workspace(fivebar, [run], locus=[ring]).axes[0])
    assert "Type-2 locus" in labels and "start" in labels and not missing


def test_workspace_default_draws_the_locus_over_the_box(fivebar):
    """plot_workspace(robot, []) shows the workspace box (m) with the computed Type-2 locus through the
    five-bar's singular point (0, Y_S), Y_S = sqrt(l^2 - (l - a)^2)."""
    ax = plot_workspace(fivebar, []).axes[0]
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    lo, hi = fivebar.workspace_lower, fivebar.workspace_upper
    assert ax.get_xlim()[0] <= lo[0] and ax.get_xlim()[1] >= hi[0] and ax.get_ylim()[0] <= lo[1] <= hi[1] <= ax.get_ylim()[1]
    pts = np.vstack([np.column_stack([ln.get_xdata(), ln.get_ydata()]) for ln in ax.lines if ln.get_color() == "k"])
    y_s = math.sqrt(0.09**2 - (0.09 - 0.059) ** 2)
    assert np.min(np.linalg.norm(pts - [0.0, y_s], axis=1)) < 0.4 / 60  # within one grid step of the 61-point grid
    labels, missing = _legend_matches_drawn(ax)
    assert labels == ["Type-2 locus"] and not missing
    # a spatial robot: no locus, no legend entry, the box as view
    gs = pc.load_robot("gough_stewart")
    ax = plot_workspace(gs, []).axes[0]
    assert ax.get_legend() is None and not ax.lines and ax.get_xlim()[0] <= gs.workspace_lower[0]


def test_workspace_paths_do_not_hide_each_other(fivebar):
    y = np.linspace(0.02, 0.15, 50)
    runs = [_run(np.zeros(50), y, c) for c in ("ctc", "ctc_switching", "pd", "overconstraint_free")]
    ax = plot_workspace(fivebar, runs, locus=None).axes[0]
    paths = [ln for ln in ax.lines if ln.get_label() in {r.controller for r in runs}]
    styles = {(str(ln.get_linestyle()), ln.get_linewidth()) for ln in paths}
    assert len(paths) == 4 and len(styles) == 4  # identical paths drawn with distinct styles
    assert all(ln.get_alpha() is not None and ln.get_alpha() < 1 for ln in paths)
    widths = [ln.get_linewidth() for ln in paths]
    assert widths[0] == max(widths)  # the first (bottom) path is the widest: it shows around the others
    labels, missing = _legend_matches_drawn(ax)
    assert "start" in labels and not missing


# ------------------------------------------------------------------ run plot: switching panel, overlay
def _crossing_run(controller="ctc", n=2, prismatic=(False, False), shift=0.0):
    import dataclasses

    N = 401
    res = synthetic_result(n, list(prismatic), np.full((N, n), 1e-3), np.full((N, n), 2.0))
    delta = np.linspace(-2.0, 2.0, N) + shift  # crosses 0 at t = (0.2 - shift / 10) s (t = N periods of 1 ms)
    meta = dict(res.meta, eps=0.03, alpha=4.0)
    return dataclasses.replace(res, controller=controller, delta=delta, sigma=(np.abs(delta) < 0.12).astype(float),
                               meta=meta)


def _legend_is_drawn(ax):
    """Each legend label names a drawn artist of the axes (a line with data, or a patch such as a band)."""
    leg = ax.get_legend()
    drawn = {a.get_label() for a in list(ax.lines) + list(ax.patches)
             if not hasattr(a, "get_xdata") or len(a.get_xdata())}
    return [t.get_text() for t in leg.get_texts() if t.get_text() not in drawn] if leg else []


def test_switching_panel_has_units_the_band_the_crossing_and_no_silent_clip():
    res = _crossing_run()
    ax = plot_run(res).axes
    sw = ax[2]
    assert "dimensionless" in sw.get_ylabel()
    line = [ln for ln in sw.lines if ln.get_label() == "delta (true)"][0]
    assert np.allclose(line.get_ydata(), res.delta)  # the data is not clipped...
    assert sw.get_ylim() == (-1.5, 1.5)  # ...the axis is, and the plot says so with delta's range
    assert any("delta spans [-2, 2]" in t.get_text() for t in sw.texts)
    band = [p for p in sw.patches if p.get_label().startswith("|delta| < eps")]
    assert len(band) == 1 and "0.03" in band[0].get_label()
    t_cross = 0.2  # delta = -2 + 4 t / 0.4 s vanishes at t = 0.2 s
    for a in ax[:3]:
        vlines = [ln for ln in a.lines if ln.get_linestyle() == "-." and np.ptp(ln.get_xdata()) == 0]
        assert len(vlines) == 1 and vlines[0].get_xdata()[0] == pytest.approx(t_cross), a.get_ylabel()
    assert not _legend_is_drawn(sw)
    from parallel_ctc.viz.plots import crossing_times

    assert np.allclose(crossing_times(res.time, res.delta), [t_cross])


def test_overlay_compares_the_controllers_with_units_per_actuator_type():
    from parallel_ctc.viz.plots import plot_overlay

    names = ["ctc", "multi_model", "overconstraint_free", "overconstraint_eta"]
    runs = [_crossing_run(c, shift=0.1 * k) for k, c in enumerate(names)]
    fig = plot_overlay(runs)
    ax = fig.axes
    assert [a.get_ylabel().split("\n")[0] for a in ax] == ["max |error| [deg]", "max |effort| [N m]", "delta (true)"]
    for a in ax:
        lines = [ln for ln in a.lines if ln.get_label() in names]
        assert [ln.get_label() for ln in lines] == names
        assert len({(str(ln.get_linestyle()), ln.get_linewidth()) for ln in lines}) == 4
        assert not _legend_is_drawn(a)
    err = [ln for ln in ax[0].lines if ln.get_label() == "ctc"][0]
    assert np.allclose(err.get_ydata(), math.degrees(1e-3))
    # one crossing per run, at its own instant
    crossings = sorted(ln.get_xdata()[0] for ln in ax[2].lines if ln.get_linestyle() == "-." and np.ptp(ln.get_xdata()) == 0)
    assert np.allclose(crossings, [0.2 - 0.01 * k for k in range(4)][::-1])
    # mixed actuators: separate panels in deg and mm, never one norm over both
    mixed = plot_overlay([_crossing_run("ctc", prismatic=(False, True))])
    labels = [a.get_ylabel().split("\n")[0] for a in mixed.axes]
    assert labels == ["max |error| [deg]", "max |effort| [N m]", "max |error| [mm]", "max |effort| [N]", "delta (true)"]
    mm = mixed.axes[2].lines[0]
    assert np.allclose(mm.get_ydata(), 1.0)  # 1e-3 m on the prismatic actuator
