"""User-facing defects of issue 11 (item 4): planner checks, units by actuator type, plots,
the README snippet and the declared dependencies."""

from __future__ import annotations

import contextlib
import io
import math
import re
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

import parallel_ctc as pc
from parallel_ctc.errors import InvalidInputError
from parallel_ctc.planning import UnplannedCrossingWarning, check_path_crossings, plan_crossing
from parallel_ctc.plots import _clip_locus, effort_axis_limit, plot_run, plot_workspace
from parallel_ctc.simulation import SimulationResult

ROOT = Path(__file__).resolve().parents[1]
Y_S = math.sqrt(0.09**2 - 0.031**2)  # the five-bar's Type-2 point on the y axis (m)


@pytest.fixture(scope="module")
def fivebar():
    return pc.load_robot("fivebar")


# ------------------------------------------------------------------ planner
def test_cross_snapped_beyond_its_neighbour_is_refused(fivebar):
    # the nearest Type-2 point to (0, 0.095) along the y axis is y_s = 0.08449 m, beyond the next rest point y = 0.09
    wps = [(0.0, [0, 0.15], "rest"), (0.3, [0, 0.095], "cross"), (0.6, [0, 0.09], "rest")]
    with pytest.raises(InvalidInputError) as e:
        plan_crossing(fivebar, wps)
    msg = str(e.value)
    assert "waypoint #2 (cross" in msg and "not between its neighbours" in msg and "beyond #3" in msg
    assert "0.0844926" in msg  # the snapped point is named


def test_rest_point_on_the_locus_is_refused(fivebar):
    for y in (Y_S, Y_S + 1e-4):  # on it, and within eps of it
        with pytest.raises(InvalidInputError) as e:
            plan_crossing(fivebar, [(0.0, [0, 0.15], "rest"), (0.5, [0, 0.13], "rest"), (1.0, [0, y], "rest")])
        msg = str(e.value)
        assert "waypoint #3 (rest" in msg and "on the Type-2 locus" in msg and "eps = 0.03" in msg


def test_unplanned_crossing_is_an_error_or_a_warning(fivebar):
    wps = [(0.0, [0, 0.15], "rest"), (0.5, [0, 0.02], "rest")]  # straight through y_s, no 'cross'
    with pytest.raises(InvalidInputError) as e:
        plan_crossing(fivebar, wps)
    msg = str(e.value)
    assert "segment #1 (waypoint #1 at t = 0 s -> #2 at t = 0.5 s) crosses the Type-2 locus" in msg
    # the crossing is located: the rest-to-rest polynomial is symmetric, so it passes y_s near 0.25 s
    t_c = float(re.search(r"near t = ([0-9.]+) s", msg).group(1))
    assert abs(t_c - 0.25) < 0.02
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        plan = plan_crossing(fivebar, wps, allow_unplanned_crossings=True)
    assert [w.category for w in rec] == [UnplannedCrossingWarning]
    assert plan.crossing_times == []


def test_planned_paths_keep_delta_sign_inside_segments(fivebar):
    from parallel_ctc.planning import paper_trajectory

    plan = paper_trajectory(fivebar)
    times, dl = check_path_crossings(plan)
    flips = times[np.flatnonzero(np.sign(dl[:-1]) != np.sign(dl[1:]))]
    # delta changes sign only at the two crossing waypoints (0.3 s and 0.5 s)
    for tf in flips:
        assert min(abs(tf - 0.3), abs(tf - 0.5)) < 0.01, flips
    assert len(plan.info["crossing_points"]) == 2
    assert abs(plan.info["crossing_points"][0][1] - Y_S) < 1e-9


def test_cross_waypoint_that_only_touches_is_refused(fivebar):
    # going to y_s and back: the snapped point is between the neighbours but the path does not cross
    wps = [(0.0, [0, 0.15], "rest"), (0.3, [0, 0.0845], "cross"), (0.6, [0, 0.1499], "rest")]
    with pytest.raises(InvalidInputError, match=r"waypoint #2 .*(touches the Type-2 locus|not between)"):
        plan_crossing(fivebar, wps)


def test_trajectory_file_without_kind_on_the_locus_names_the_default(tmp_path, fivebar):
    from parallel_ctc.trajectory_file import load_trajectory_file

    f = tmp_path / "t.yaml"
    f.write_text(f"waypoints:\n  - {{t: 0.0, x: [0, 0.15]}}\n  - {{t: 0.5, x: [0, {Y_S!r}]}}\n")
    with pytest.raises(InvalidInputError) as e:
        load_trajectory_file(fivebar, f)
    msg = str(e.value)
    assert "waypoint #2 (rest" in msg and "a waypoint without 'kind' is 'rest'" in msg and "t.yaml" in msg
    # a forgotten 'kind: cross' between two rest points: the unplanned crossing names the defaulted waypoint
    f.write_text("waypoints:\n  - {t: 0.0, x: [0, 0.15], kind: rest}\n  - {t: 0.3, x: [0, 0.06]}\n"
                 "  - {t: 0.6, x: [0, 0.02], kind: rest}\n")
    with pytest.raises(InvalidInputError) as e:
        load_trajectory_file(fivebar, f)
    msg = str(e.value)
    assert "crosses the Type-2 locus" in msg and "(waypoint #2 has no 'kind', so it is 'rest')" in msg


# ------------------------------------------------------------------ units
def _result(n, prismatic, error, tau_c=None, limit=None):
    N = len(error)
    z = np.zeros((N, n))
    tau = np.zeros((N, n)) if tau_c is None else np.asarray(tau_c, dtype=float)
    lim = None if limit is None else np.asarray(limit, dtype=float)
    applied = tau if lim is None else np.clip(tau, -lim, lim)
    return SimulationResult(
        robot_name="test", controller="ctc", time=np.arange(N) * 1e-3, q=np.zeros((N, n)), q_a=z, qd_a=z,
        q_a_desired=z, qd_a_desired=z, error=np.asarray(error, dtype=float), platform=z, platform_desired=z,
        tau_commanded=tau, tau_applied=applied, sigma=np.zeros(N), delta=-np.ones(N), delta_estimated=-np.ones(N),
        assembly_mode=-np.ones(N, int), assembly_mode_estimated=-np.ones(N, int), closure_force=np.zeros(N),
        internal_force=np.zeros(N), closure_residual=np.zeros(N), saturated=np.zeros(N, bool),
        meta={"actuated_is_prismatic": list(prismatic), "torque_limit": None if lim is None else lim.tolist()})


def test_summary_units_follow_the_actuator_type():
    err = np.array([[0.0, 0.0], [0.002, -0.003], [0.001, 0.0]])
    pri = _result(2, [True, True], err).summary()
    assert pri["max_error"] == pytest.approx(0.003) and pri["max_error_unit"] == "m"
    assert pri["max_error_m"] == pytest.approx(0.003) and pri["max_error_rad"] is None
    assert pri["max_error_deg"] is None  # never degrees of metres
    assert pri["effort_unit"] == "N"
    rev = _result(2, [False, False], err).summary()
    assert rev["max_error_unit"] == "rad" and rev["max_error_m"] is None and rev["effort_unit"] == "N m"
    assert rev["max_error_deg"] == pytest.approx(math.degrees(0.003))
    mixed = _result(2, [False, True], err).summary()  # 2 mrad on the revolute joint, 3 mm on the prismatic one
    assert mixed["max_error_rad"] == pytest.approx(0.002) and mixed["max_error_m"] == pytest.approx(0.003)
    assert mixed["max_error_deg"] == pytest.approx(math.degrees(0.002))
    assert mixed["max_error_unit"] == "rad|m" and mixed["effort_unit"] == "N m|N"


def test_real_prismatic_robot_records_its_actuator_type():
    gs = pc.load_robot("gough_stewart")
    assert np.all(gs.actuated_is_prismatic)  # the 6-UPS: units m and N


# ------------------------------------------------------------------ plots
def test_run_plot_labels_and_clipped_effort_axis():
    N = 200
    tau = np.zeros((N, 2))
    tau[:, 0] = np.sin(np.linspace(0, 6, N)) * 5.0
    tau[100, 1] = 25000.0  # a commanded CTC spike
    fig = plot_run(_result(2, [False, False], np.full((N, 2), 1e-3), tau, limit=[8.0, 8.0]))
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
    fig = plot_run(_result(6, [True] * 6, np.full((N, 6), 2e-4), np.full((N, 6), 40.0), limit=[2000.0] * 6))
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


# ------------------------------------------------------------------ README and dependencies
@pytest.mark.slow
def test_readme_python_snippet_prints_what_it_promises(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Use it from Python\n\n```python\n(.*?)```", text, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(compile(block, "README.md", "exec"), {})
    lines = buf.getvalue().splitlines()
    assert lines[0] == "type2 [0. 1.]", lines[0]  # the comment in the README
    assert lines[1].startswith("True [-1, 1, -1] ") and lines[1].endswith(" rad")
    assert (tmp_path / "run.png").is_file()


def test_readme_names_the_viz_extra_and_no_outside_files():
    text = (ROOT / "README.md").read_text()
    assert 'pip install ".[viz]"' in text and "crossing.html" in text and "`view`" in text
    assert "../" not in text and "/work/" not in text


#: import name of each declared distribution
IMPORT_NAME = {"pin": "pinocchio", "pyyaml": "yaml", "distributed": r"dask\.distributed|distributed"}


def test_every_declared_dependency_is_imported():
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    names = [re.match(r"[A-Za-z0-9_.\-]+", d).group(0).lower() for d in deps]
    assert "yourdfpy" not in names
    source = "\n".join(p.read_text() for p in (ROOT / "parallel_ctc").glob("*.py"))
    for name in names:
        mod = IMPORT_NAME.get(name, name.replace("-", "_"))
        assert re.search(rf"^\s*(import|from) ({mod})\b", source, re.M), f"{name} ({mod}) is never imported"


#: imported only lazily behind an extra, or brought by a declared dependency (pin brings coal/hppfcl, meshcat umsgpack)
OPTIONAL_IMPORTS = {"meshcat": "viz extra", "umsgpack": "meshcat's", "coal": "pin's", "hppfcl": "pin's (older)",
                    "mujoco": "mujoco extra"}


def test_every_third_party_import_is_declared():
    import sys

    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    declared = {re.match(r"[A-Za-z0-9_.\-]+", d).group(0).lower() for d in deps}
    to_dist = {"pinocchio": "pin", "yaml": "pyyaml", "distributed": "dask"}
    source = "\n".join(p.read_text() for p in (ROOT / "parallel_ctc").glob("*.py"))
    imported = set(re.findall(r"^\s*(?:import|from) ([A-Za-z_]\w*)(?:\.\w+)*(?: import |\s*$| as )", source, re.M))
    third = imported - set(sys.stdlib_module_names) - {"parallel_ctc"} - set(OPTIONAL_IMPORTS)
    missing = sorted(m for m in third if to_dist.get(m, m) not in declared)
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"
    assert {"numpy", "scipy", "pinocchio", "yaml", "matplotlib", "contourpy"} <= third


def test_run_plot_mixed_actuators_use_a_twin_axis():
    N = 50
    err = np.column_stack([np.full(N, 1e-3), np.full(N, 2e-4)])  # 1 mrad (revolute), 0.2 mm (prismatic)
    fig = plot_run(_result(2, [False, True], err, np.full((N, 2), 3.0), limit=[8.0, 100.0]))
    labels = {a.get_ylabel(): a for a in fig.axes}
    assert "torque [N m] / force [N]" in labels
    deg, mm = labels["tracking error [deg]"], labels["tracking error [mm] (dashed)"]
    assert np.allclose(deg.lines[0].get_ydata(), math.degrees(1e-3)) and deg.lines[0].get_label() == "e_1 [deg]"
    assert np.allclose(mm.lines[0].get_ydata(), 0.2) and mm.lines[0].get_label() == "e_2 [mm]"
