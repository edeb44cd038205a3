"""``parallel-ctc workspace``: the five-bar's map against its closed forms (Type-2 locus, reach, modes)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.spatial import cKDTree

import parallel_ctc as pc
from parallel_ctc.cli import main
from parallel_ctc.errors import InvalidInputError
from parallel_ctc.viz.workspace import plot_workspace_map, workspace_map
from conftest import frame_xy

L_5, A_5 = 0.090, 0.118  # five-bar: every link L_5 long, motor axes A_5 apart
Y_S = math.sqrt(L_5**2 - (L_5 - A_5 / 2) ** 2)  # the Type-2 point on the symmetry axis


@pytest.fixture(scope="module")
def fivebar():
    return pc.load_robot("fivebar")


@pytest.fixture(scope="module")
def fmap(fivebar):
    return workspace_map(fivebar, resolution=41)


def _motors(fivebar):
    data = fivebar.create_data()
    return [frame_xy(fivebar, data, fivebar.q_ref, f"proximal_{k}") for k in (1, 2)]


def _elbows(A, C, side):
    """Closed form: the elbow B of a leg from motor A to point C (links L_5), on side ``side`` (+1/-1) of AC."""
    d = C - A
    dist = np.linalg.norm(d, axis=-1, keepdims=True)
    h = np.sqrt(np.maximum(L_5**2 - (dist / 2) ** 2, 0.0))
    perp = np.stack([-d[..., 1], d[..., 0]], axis=-1) / dist
    return A + d / 2 + side * h * perp


def _closed_form_type2(A1, A2, n=200_000):
    """Points C where the distal links B_1 C and B_2 C are collinear. Aligned: C the midpoint of B_1 B_2,
    |B_1 B_2| = 2 L (B_1 runs over its circle, B_2 is where the circle of radius 2 L about B_1 meets B_2's
    circle). Folded: B_1 = B_2 (a point both proximal circles pass through), C on the circle of radius L
    about it."""
    phi = np.linspace(0, 2 * np.pi, n)
    B1 = A1 + L_5 * np.column_stack([np.cos(phi), np.sin(phi)])
    d = A2 - B1
    dist = np.linalg.norm(d, axis=1)
    r1, r2 = 2 * L_5, L_5
    ok = (dist <= r1 + r2) & (dist >= abs(r1 - r2))
    a = (r1**2 - r2**2 + dist**2) / (2 * dist)
    h = np.sqrt(np.maximum(r1**2 - a**2, 0.0))
    u = d / dist[:, None]
    perp = np.column_stack([-u[:, 1], u[:, 0]])
    pts = []
    for s in (1, -1):
        B2 = B1 + a[:, None] * u + s * h[:, None] * perp
        pts.append(((B1 + B2) / 2)[ok])
    mid, half = (A1 + A2) / 2, np.linalg.norm(A2 - A1) / 2
    normal = np.array([-(A2 - A1)[1], (A2 - A1)[0]]) / (2 * half)
    for s in (1, -1):
        B = mid + s * math.sqrt(L_5**2 - half**2) * normal
        pts.append(B + L_5 * np.column_stack([np.cos(phi), np.sin(phi)]))
    return np.vstack(pts)


def test_fivebar_type2_locus_matches_the_closed_form(fivebar, fmap):
    """Every contoured point lies within one grid step of the closed-form locus (its grid edge brackets a sign
    change of delta), and the known singular point (0, Y_S) is on the contour."""
    h = max(fmap.step)
    A1, A2 = _motors(fivebar)
    tree = cKDTree(_closed_form_type2(A1, A2))
    pts = np.vstack(fmap.type2)
    dist, _ = tree.query(pts)
    assert dist.max() < h, dist.max()
    assert np.min(np.linalg.norm(pts - [0.0, Y_S], axis=1)) < h
    assert fmap.units == ("m", "m") and fmap.axes == ("x", "y")


def test_fivebar_reach_matches_the_leg_length(fivebar, fmap):
    """A point C is reachable iff it is within 2 L of both motor axes (each leg's reach); away from that
    boundary by more than a grid step the map agrees point by point, and the drawn Type-1 locus lies within a
    grid step of the circles |C - A_i| = 2 L."""
    h = max(fmap.step)
    A1, A2 = _motors(fivebar)
    X, Y = np.meshgrid(*fmap.grid)
    C = np.stack([X, Y], axis=-1)
    d1, d2 = np.linalg.norm(C - A1, axis=-1), np.linalg.norm(C - A2, axis=-1)
    inside = (d1 <= 2 * L_5) & (d2 <= 2 * L_5)
    clear = np.minimum(np.abs(d1 - 2 * L_5), np.abs(d2 - 2 * L_5)) > h
    clear &= np.minimum(d1, d2) > h  # C on a motor axis: the leg folds onto itself (a Type-1 point too)
    assert np.array_equal(fmap.reachable[clear], inside[clear])
    assert inside[clear].sum() > 0.2 * clear.sum()
    edge = np.vstack(fmap.type1)
    e1, e2 = np.linalg.norm(edge - A1, axis=1), np.linalg.norm(edge - A2, axis=1)
    gap = np.minimum(np.abs(e1 - 2 * L_5), np.abs(e2 - 2 * L_5))
    assert gap.max() < h, gap.max()


def test_fivebar_mode_regions_are_the_signs_of_the_distal_cross_product(fivebar, fmap):
    """The assembly mode of a point is the side of C B_1 on which B_2 lies (sign of the cross product of the
    distal links), the elbows on the reference working mode's sides: one global sign relates the two."""
    A1, A2 = _motors(fivebar)
    data = fivebar.create_data()
    C0 = fivebar.platform_coordinates(fivebar.q_ref)
    sides = []
    for k, A in enumerate((A1, A2)):
        B = frame_xy(fivebar, data, fivebar.q_ref, f"distal_{k + 1}")
        sides.append(1 if np.isclose(_elbows(A, C0, 1), B, atol=1e-9).all() else -1)
        assert np.allclose(_elbows(A, C0, sides[-1]), B, atol=1e-9)
    X, Y = np.meshgrid(*fmap.grid)
    C = np.stack([X, Y], axis=-1)
    B1, B2 = _elbows(A1, C, sides[0]), _elbows(A2, C, sides[1])
    u, v = B1 - C, B2 - C
    cross = (u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]) / L_5**2
    m = fmap.mode
    sure = fmap.reachable & (np.abs(cross) > 1e-6)
    ratio = m[sure] * np.sign(cross[sure])
    assert set(ratio.tolist()) in ({1}, {-1})
    assert {1, -1} <= set(m[fmap.reachable].tolist())  # both modes appear in the five-bar's slice


def test_map_figure_legend_and_units(fmap):
    fig = plot_workspace_map(fmap)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    lines = {ln.get_label() for ln in ax.lines if len(ln.get_xdata())}
    for lab in labels:
        assert lab in lines or lab.startswith(("assembly mode", "not reachable")), lab
    assert {"Type-2 locus (delta = 0)", "Type-1 locus (edge of reach)", "assembly mode delta > 0",
            "assembly mode delta < 0"} <= set(labels)
    assert "fivebar" in ax.get_title() and "grid" in ax.get_title()


def test_cli_workspace_png_and_html(tmp_path, capsys):
    png, page = tmp_path / "ws.png", tmp_path / "ws.html"
    assert main(["workspace", "fivebar", "--resolution", "21", "--png", str(png), "--html", str(page)]) == 0
    out = capsys.readouterr().out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import os

    umask = os.umask(0)
    os.umask(umask)
    assert png.stat().st_mode & 0o777 == 0o666 & ~umask  # as open() would make it, not mkstemp's 0600
    text = page.read_text()
    assert re.search(r"<title>fivebar: workspace map</title>", text) and "<svg" in text and "<script" not in text
    assert "x in [-0.2, 0.2] m" in out and "of 441 grid points" in out


def test_cli_workspace_slices_of_spatial_and_rotating_robots(capsys):
    assert main(["workspace", "gough_stewart", "--slice", "z=0.7", "--slice", "yaw=0.1", "--resolution", "5"]) == 0
    out = capsys.readouterr().out
    assert "slice: z = 0.7 m, roll = 0 rad, pitch = 0 rad, yaw = 0.1 rad" in out
    assert main(["workspace", "delta", "--slice", "z=0.3", "--resolution", "5"]) == 0
    assert "slice: z = 0.3 m" in capsys.readouterr().out  # the Delta's platform_z answers to z
    assert main(["workspace", "3rrr", "--axes", "x", "theta", "--resolution", "5"]) == 0
    assert "mapped: x in [-0.15, 0.15] m, theta in [-3.142, 3.142] rad" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["fivebar", "--slice", "x=0"], "left to map after the slices"),
    (["3rrr", "--slice", "phi=1"], "no platform coordinate 'phi'; valid names: x, y, theta"),
    (["3rrr", "--slice", "theta=9"], "outside the workspace box"),
    (["3rrr", "--axes", "x", "theta", "--slice", "theta=0"], "both mapped and sliced"),
    (["3rrr", "--slice", "theta"], "is not NAME=VALUE"),
])
def test_cli_workspace_bad_input(argv, message, capsys):
    assert main(["workspace", *argv]) == 2
    assert message in capsys.readouterr().err


def test_workspace_map_rejects_bad_resolution(fivebar):
    with pytest.raises(InvalidInputError, match="resolution must be an integer"):
        workspace_map(fivebar, resolution=2)


def test_gough_stewart_joint_limit_region_matches_the_leg_lengths():
    """6-UPS, slice z = 0.7 m, no rotation: leg i's length is |p + b_i - u_i| (b_i the platform attachment in
    the platform frame, u_i the base one), and a point is within the limits iff every length is in its stroke.
    With leg 1's stroke cut to 0.8 m the map's region must be exactly that set, and it is hatched."""
    import pinocchio as pin

    gs = pc.load_robot("gough_stewart")  # a fresh copy: its limits may be changed here
    rho = [gs.model.joints[gs.model.getJointId(f"rho{k}")].idx_q for k in range(1, 7)]
    gs.model.upperPositionLimit[rho[0]] = 0.8
    wmap = workspace_map(gs, resolution=21)
    assert wmap.fixed == {"z": 0.7, "roll": 0.0, "pitch": 0.0, "yaw": 0.0}
    d = gs.model.createData()
    pin.framesForwardKinematics(gs.model, d, gs.q_ref)
    plat = d.oMf[gs.model.getFrameId("platform")]
    X, Y = np.meshgrid(*wmap.grid)
    ok = np.ones(X.shape, bool)
    for k in range(1, 7):
        u = d.oMi[gs.model.getJointId(f"u{k}_x")].translation
        b = (plat.inverse() * d.oMf[gs.model.getFrameId(f"platform_b{k}")]).translation
        length = np.linalg.norm(np.stack([X, Y, np.full_like(X, 0.7)], axis=-1) + b - u, axis=-1)
        lo, hi = gs.model.lowerPositionLimit[rho[k - 1]], gs.model.upperPositionLimit[rho[k - 1]]
        ok &= (length >= lo) & (length <= hi)
        if k == 1:
            margin = np.abs(length - hi) > 1e-9
    assert wmap.reachable.all() and 0 < ok.sum() < ok.size  # the cut stroke leaves part of the slice
    assert np.array_equal(wmap.within_limits[margin], ok[margin])
    ax = plot_workspace_map(wmap).axes[0]
    assert "beyond the actuated joint limits" in [t.get_text() for t in ax.get_legend().get_texts()]
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
