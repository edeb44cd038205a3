"""Workspace maps: the reachable region, the Type-1 and Type-2 loci and the assembly-mode regions of a
slice of a robot's platform coordinates, as a matplotlib figure or a standalone HTML page.

Two platform coordinates (the map's *axes*) span a grid over the robot's workspace box (YAML
``workspace``); every other platform coordinate is held at a *slice* value (default: its value at the
reference pose). Each grid point is closed with the inverse geometric model in the reference working
mode, warm-started from a solved neighbour (the grid is grown outward from the reference pose, as
:func:`~parallel_ctc.viz.type2_locus` does), and analysed with :func:`~parallel_ctc.kinematics.analyze`:

- *reachable*: the IGM closes the point in the reference working mode;
- *within the joint limits*: a reachable point whose actuated joint positions lie in the ranges the
  description gives (as the planner checks them: a revolute range of a full turn or more is no limit);
- *assembly mode*: the sign of ``delta`` (of det J_inv, :attr:`KinematicsReport.assembly_mode`);
- *Type-2 locus*: ``delta = 0``, contoured between grid points of opposite signs;
- *Type-1 locus*: the edge of the reachable region inside the workspace box (a leg stretched or
  folded: beyond it the IGM has no solution in this working mode), contoured between the last
  reachable and the first unreachable grid point where the Type-1 proximity beta, squared,
  extrapolates to 0 (:func:`_reach_field`).

Positions are within one grid step of the true curves (the grid step is ``(upper - lower) /
(resolution - 1)`` per axis). Axes are in the platform coordinates' units: m for a translation, rad for
a rotation (``robot.platform_is_rotation``).
"""

from __future__ import annotations

import html as _html
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from contourpy import contour_generator

from .._files import write_atomically
from ..errors import InvalidInputError
from ..geometry import working_mode
from .locus import _slice_grid
from .plots import _plt

__all__ = ["WorkspaceMap", "workspace_map", "plot_workspace_map", "write_workspace_html", "coordinate_names",
           "coordinate_index", "MAX_RESOLUTION", "FREE_FLYER_NAMES"]

#: the largest grid (points per axis) :func:`workspace_map` accepts (401 x 401 closures take minutes)
MAX_RESOLUTION = 401
#: names a free-flyer platform's six coordinates answer to, besides the robot's own (m, m, m, rad, rad, rad)
FREE_FLYER_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")
#: colours of the two assembly modes (delta > 0, delta < 0) and of the loci
MODE_COLORS = {1: "#cfe3f7", -1: "#fbe0c4"}
TYPE2_COLOR = "#c0101e"
TYPE1_COLOR = "#1f3f9f"


def coordinate_names(robot) -> list[tuple[str, ...]]:
    """Per platform coordinate, the names it answers to: the robot's own
    (``robot.platform_coordinate_names_v``) and, for a free-flyer, x y z roll pitch yaw; a name with
    underscores also answers to its last part when that is unique (the Delta's ``platform_z``: ``z``)."""
    own = list(robot.platform_coordinate_names_v)
    out = [(name,) for name in own]
    if robot.free_flyer and len(own) >= 6:
        out[:6] = [(own[k], FREE_FLYER_NAMES[k]) for k in range(6)]
        return out
    # "platform_x" also answers to "x" when no other coordinate is called that
    short = [n.split("_")[-1] if "_" in n else None for n in own]
    for k, sh in enumerate(short):
        if sh and short.count(sh) == 1 and sh not in own:
            out[k] = (own[k], sh)
    return out


def coordinate_index(robot, name: str) -> int:
    """Index of the platform coordinate called ``name`` (see :func:`coordinate_names`); InvalidInputError
    naming the valid names otherwise."""
    for k, names in enumerate(coordinate_names(robot)):
        if name in names:
            return k
    valid = ", ".join("/".join(n) for n in coordinate_names(robot))
    raise InvalidInputError(f"robot '{robot.name}' has no platform coordinate '{name}'; valid names: {valid}")


def _display(robot, k: int) -> str:
    """The name a coordinate is shown with: x y z roll pitch yaw for a free-flyer's, else the robot's own."""
    return coordinate_names(robot)[k][-1]


def _unit(robot, k: int) -> str:
    return "rad" if bool(robot.platform_is_rotation[k]) else "m"


@dataclass(frozen=True)
class WorkspaceMap:
    """A slice of a robot's workspace on a grid (see the module docstring).

    ``axes`` the two gridded coordinates' names, ``units`` their units ("m" / "rad"), ``grid`` their
    values (r,) each; ``fixed`` {name: value} the sliced coordinates (in ``fixed_units``). Grids indexed
    [j (second axis), i (first axis)], shape (r, r): ``reachable`` bool, ``delta`` (NaN where not
    reachable), ``beta`` the Type-1 proximity in [0, 1] (NaN where not reachable). ``type2`` and
    ``type1`` are polylines (k, 2) in the axes' coordinates. ``working_mode`` is the reference working
    mode's label (one +1/-1 per leg).
    """

    robot_name: str
    axes: tuple[str, str]
    units: tuple[str, str]
    grid: tuple[np.ndarray, np.ndarray]
    fixed: dict = field(default_factory=dict)
    fixed_units: dict = field(default_factory=dict)
    reachable: np.ndarray = None
    delta: np.ndarray = None
    beta: np.ndarray = None
    type2: list = field(default_factory=list)
    type1: list = field(default_factory=list)
    within_limits: np.ndarray = None
    working_mode: tuple = ()
    reference: tuple | None = None  # the reference pose's axes values when it lies in the slice

    @property
    def mode(self) -> np.ndarray:
        """(r, r) int: the assembly mode (sign of delta, +1 / -1), 0 where not reachable or delta = 0."""
        d = np.where(self.reachable, self.delta, 0.0)
        return np.sign(np.nan_to_num(d)).astype(int)

    @property
    def step(self) -> tuple[float, float]:
        """The grid step along each axis (in the axes' units)."""
        return tuple(float(g[1] - g[0]) for g in self.grid)

    def describe_slice(self) -> str:
        """The sliced coordinates with their values and units, e.g. ``theta = 0 rad`` ("" for none)."""
        return ", ".join(f"{n} = {v:.4g} {self.fixed_units[n]}" for n, v in self.fixed.items())

    def summary(self) -> dict:
        """Counts of the grid: points, reachable points, per assembly mode, and the loci's pieces."""
        m = self.mode
        return {"grid_points": int(self.reachable.size), "reachable": int(self.reachable.sum()),
                "within_limits": int(self.within_limits.sum()),
                "mode_plus": int((m > 0).sum()), "mode_minus": int((m < 0).sum()),
                "type2_pieces": len(self.type2), "type1_pieces": len(self.type1)}


def actuated_limits(robot):
    """(lower, upper) (n,) each: the actuated joints' position limits (rad or m) as the planner reads them
    (``robot.position_limits``); -inf/inf for a joint without one, or a revolute range of a full turn or more."""
    lim = np.array([robot.position_limits(j) for j in robot.actuated_joints], dtype=float).reshape(-1, 2)
    lo, hi = lim[:, 0].copy(), lim[:, 1].copy()
    free = ~np.asarray(robot.actuated_is_prismatic, dtype=bool) & (hi - lo >= 2 * np.pi - 1e-9)
    lo[free | ~np.isfinite(lo)], hi[free | ~np.isfinite(hi)] = -np.inf, np.inf
    return lo, hi


def _reach_field(reachable, beta):
    """A field whose 0 level is the edge of the reachable region: beta^2 inside (the Type-1 proximity squared,
    which vanishes linearly with the distance to a fold of the IGM, where beta goes as its square root);
    outside, on a point next to the region, the linear extrapolation 2 f(p1) - f(p2) from the two reachable
    points p1, p2 inward along a grid line (-f(p1) when p2 is not reachable), averaged over the directions;
    -1 farther out. Contoured at 0, the edge falls between the last reachable point and the first
    unreachable one, where beta^2 extrapolates to 0."""
    f = np.where(reachable, np.nan_to_num(beta, nan=0.0) ** 2, -1.0)
    r0, r1 = reachable.shape
    out = f.copy()
    for j, i in zip(*np.nonzero(~reachable)):
        est = []
        for dj, di in ((0, 1), (0, -1), (1, 0), (-1, 0)):
            j1, i1, j2, i2 = j + dj, i + di, j + 2 * dj, i + 2 * di
            if not (0 <= j1 < r0 and 0 <= i1 < r1 and reachable[j1, i1]):
                continue
            if 0 <= j2 < r0 and 0 <= i2 < r1 and reachable[j2, i2]:
                est.append(2 * f[j1, i1] - f[j2, i2])
            else:
                est.append(-f[j1, i1])
        if est:
            out[j, i] = min(float(np.mean(est)), -1e-15)
    return out


def _resolve_axes(robot, axes, fixed_names):
    if axes is not None:
        if len(axes) != 2:
            raise InvalidInputError(f"give two platform coordinates to map, got {len(axes)}: {list(axes)}")
        idx = [coordinate_index(robot, a) for a in axes]
        if idx[0] == idx[1]:
            raise InvalidInputError(f"the two mapped coordinates must differ, got '{axes[0]}' twice")
        return idx
    free = [k for k in range(robot.n) if k not in fixed_names]
    trans = [k for k in free if not robot.platform_is_rotation[k]]
    idx = (trans + [k for k in free if k not in trans])[:2]
    if len(idx) < 2:
        raise InvalidInputError(f"robot '{robot.name}': {len(free)} platform coordinate(s) left to map after the "
                                "slices; slice at most n - 2 coordinates")
    return sorted(idx) if len(trans) >= 2 else idx


def workspace_map(robot, *, slice: dict | None = None, axes=None, resolution: int = 61, data=None) -> WorkspaceMap:
    """The workspace map of ``robot`` on a ``resolution`` x ``resolution`` grid (see the module docstring).

    ``slice``: {coordinate name: value} (m or rad) for coordinates held fixed; the others not mapped are
    held at the reference pose's values. ``axes``: the two coordinates to map (names, see
    :func:`coordinate_names`); default the first two translations not sliced. Raises InvalidInputError
    for an unknown name, a sliced coordinate that is also an axis, a value outside the workspace box,
    no workspace box, or a slice where the IGM closes no grid point.
    """

    if robot.workspace_lower is None or robot.workspace_upper is None:
        raise InvalidInputError(f"robot '{robot.name}' has no 'workspace' box in its closure file; add "
                                "workspace.lower/upper (the map's grid spans it)")
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or not 3 <= resolution <= MAX_RESOLUTION:
        raise InvalidInputError(f"resolution must be an integer in [3, {MAX_RESOLUTION}], got {resolution!r}")
    lo, hi = np.asarray(robot.workspace_lower, float), np.asarray(robot.workspace_upper, float)
    slice = dict(slice or {})
    fixed_idx = {}
    for name, value in slice.items():
        k = coordinate_index(robot, name)
        v = float(value)
        if not np.isfinite(v):
            raise InvalidInputError(f"slice {name} = {value!r}: the value must be finite")
        if not lo[k] <= v <= hi[k]:
            raise InvalidInputError(f"slice {name} = {v:g} {_unit(robot, k)} is outside the workspace box "
                                    f"[{lo[k]:g}, {hi[k]:g}] {_unit(robot, k)}; give a value inside it")
        if k in fixed_idx:
            raise InvalidInputError(f"coordinate '{name}' is sliced twice")
        fixed_idx[k] = v
    i0, i1 = _resolve_axes(robot, axes, fixed_idx)
    for k in (i0, i1):
        if k in fixed_idx:
            raise InvalidInputError(f"coordinate '{_display(robot, k)}' is both mapped and sliced; "
                                    "map two coordinates, slice the others")
    data = data or robot.create_data()
    x_ref = robot.platform_coordinates(robot.q_ref)
    x0 = x_ref.copy()
    for k, v in fixed_idx.items():
        x0[k] = v
    g0 = np.linspace(lo[i0], hi[i0], resolution)
    g1 = np.linspace(lo[i1], hi[i1], resolution)
    beta = np.full((resolution, resolution), np.nan)
    qa = np.full((resolution, resolution, robot.n), np.nan)
    delta, _ = _slice_grid(robot, data, x0, bool(fixed_idx), (i0, i1), (g0, g1), beta=beta, qa=qa)
    reachable = np.isfinite(delta)
    lo_q, hi_q = actuated_limits(robot)
    with np.errstate(invalid="ignore"):
        within = reachable & np.all((qa >= lo_q) & (qa <= hi_q), axis=-1)
    names = [_display(robot, k) for k in range(robot.n)]
    if not reachable.any():
        raise InvalidInputError(f"robot '{robot.name}': the IGM closes no point of the slice "
                                f"{ {names[k]: v for k, v in fixed_idx.items()} } in the reference working mode; "
                                "give slice values nearer the reference pose")
    type2 = [np.asarray(ln) for ln in contour_generator(g0, g1, np.ma.masked_invalid(delta)).lines(0.0) if len(ln) >= 2]
    type1 = [np.asarray(ln) for ln in contour_generator(g0, g1, _reach_field(reachable, beta)).lines(0.0) if len(ln) >= 2]
    others = [k for k in range(robot.n) if k not in (i0, i1)]
    in_slice = all(abs(x0[k] - x_ref[k]) <= 1e-12 for k in others)
    return WorkspaceMap(
        robot_name=robot.name, axes=(names[i0], names[i1]), units=(_unit(robot, i0), _unit(robot, i1)),
        grid=(g0, g1), fixed={names[k]: float(x0[k]) + 0.0 for k in others},
        fixed_units={names[k]: _unit(robot, k) for k in others}, reachable=reachable, delta=delta, beta=beta,
        type2=type2, type1=type1, within_limits=within, working_mode=tuple(working_mode(robot, data, robot.q_ref)),
        reference=(float(x_ref[i0]), float(x_ref[i1])) if in_slice else None)


def _write_atomically(path, write) -> Path:
    """``write(tmp)`` on a temporary file beside ``path``, then moved into place (:func:`parallel_ctc._files.write_atomically`)."""
    return write_atomically(path, lambda tmp: write(str(tmp)), "workspace output")


def title_of(wmap: WorkspaceMap) -> str:
    """The map's title: robot, what is shown, the slice."""
    sl = wmap.describe_slice()
    return f"{wmap.robot_name}: workspace map" + (f" at {sl}" if sl else "")


def plot_workspace_map(wmap: WorkspaceMap, path=None, title=None):
    """The map as a matplotlib figure (written atomically to ``path``, PNG or SVG by its suffix): the two assembly-mode
    regions shaded, the unreachable part white, the reachable part beyond the actuated joint limits
    hatched, the Type-2 locus (red) and Type-1 locus (blue) drawn,
    the reference pose marked when it lies in the slice. Legend entries only for what is drawn."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch


    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 6))
    g0, g1 = wmap.grid
    m = wmap.mode
    handles = []
    if (m != 0).any():
        ax.pcolormesh(g0, g1, np.ma.masked_equal(m, 0), shading="nearest", vmin=-1, vmax=1,
                      cmap=ListedColormap([MODE_COLORS[-1], MODE_COLORS[1]]), zorder=1)
        for sign, text in ((1, "assembly mode delta > 0"), (-1, "assembly mode delta < 0")):
            if (m == sign).any():
                handles.append(Patch(facecolor=MODE_COLORS[sign], edgecolor="0.6", label=text))
    beyond = wmap.reachable & ~wmap.within_limits
    if beyond.any():
        ax.contourf(g0, g1, beyond.astype(float), levels=[0.5, 1.5], colors="none", hatches=["////"], zorder=2)
        handles.append(Patch(facecolor="none", edgecolor="0.3", hatch="////", label="beyond the actuated joint limits"))
    if (~wmap.reachable).any():
        handles.append(Patch(facecolor="white", edgecolor="0.6", label="not reachable (reference working mode)"))
    for lines, color, label in ((wmap.type2, TYPE2_COLOR, "Type-2 locus (delta = 0)"),
                                (wmap.type1, TYPE1_COLOR, "Type-1 locus (edge of reach)")):
        for k, ln in enumerate(lines):
            ax.plot(ln[:, 0], ln[:, 1], "-", color=color, lw=1.6, zorder=3, label=label if k == 0 else "_nolegend_")
    if wmap.reference is not None:
        ax.plot(*wmap.reference, "k*", ms=10, zorder=4, label="reference pose")
    line_handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=line_handles + handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0),
              borderaxespad=0.0)
    ax.set_xlim(g0[0], g0[-1])
    ax.set_ylim(g1[0], g1[-1])
    if wmap.units[0] == wmap.units[1]:
        ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(f"{wmap.axes[0]} [{wmap.units[0]}]")
    ax.set_ylabel(f"{wmap.axes[1]} [{wmap.units[1]}]")
    r = len(g0)
    steps = ", ".join(f"{s:.3g} {u}" for s, u in zip(wmap.step, wmap.units))
    ax.set_title((title or title_of(wmap)) + f"\n{r} x {r} grid (step {steps}), reference working mode "
                 f"{list(wmap.working_mode)}", fontsize=9)
    fig.tight_layout()
    if path is not None:
        _write_atomically(path, lambda tmp: fig.savefig(tmp, dpi=110, format=Path(path).suffix.lstrip(".") or "png"))
        plt.close(fig)
    return fig


def write_workspace_html(wmap: WorkspaceMap, path, title=None) -> Path:
    """A standalone page (no script, no network; written atomically) of the map: its title, the figure as inline SVG, and the
    grid's counts. Returns the path written."""
    fig = plot_workspace_map(wmap, title=title)
    buf = io.StringIO()
    fig.savefig(buf, format="svg")

    _plt().close(fig)
    svg = buf.getvalue()
    svg = svg[svg.index("<svg"):]
    heading = _html.escape(title or title_of(wmap))
    s = wmap.summary()
    rows = "".join(f"<tr><td>{_html.escape(k)}</td><td>{v}</td></tr>" for k, v in (
        ("grid points", s["grid_points"]), ("reachable (reference working mode)", s["reachable"]),
        ("within the actuated joint limits", s["within_limits"]),
        ("assembly mode delta > 0", s["mode_plus"]), ("assembly mode delta < 0", s["mode_minus"]),
        ("Type-2 locus pieces", s["type2_pieces"]), ("Type-1 locus pieces", s["type1_pieces"])))
    page = ("<!DOCTYPE html>\n<html>\n<head><meta charset=utf-8><title>" + heading + "</title>\n"
            "<style>body {font-family: sans-serif; margin: 1em;} td {padding: 0 1em 0 0;}</style></head>\n"
            "<body>\n<h1>" + heading + "</h1>\n" + svg + "\n<table>" + rows + "</table>\n"
            "<p>Axes in the platform coordinates' units (m, rad). Each grid point is closed with the inverse "
            "geometric model in the reference working mode; colours are the sign of delta (the assembly mode); "
            "loci are within one grid step of the true curves.</p>\n</body>\n</html>\n")
    return _write_atomically(path, lambda tmp: Path(tmp).write_text(page, encoding="utf-8"))
