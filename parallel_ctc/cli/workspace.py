"""``parallel-ctc workspace ROBOT``: a map of a workspace slice (reach, Type-1 / Type-2 loci, assembly modes)."""

from __future__ import annotations

import argparse
import math

from .common import arg_number, command


def _slice_arg(text: str):
    """``NAME=VALUE`` (VALUE a finite number, m or rad) -> (NAME, VALUE)."""
    shown = text if len(text) <= 40 else text[:40] + "..."
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"{shown!r} is not NAME=VALUE (e.g. z=0.3 or yaw=0)")
    try:
        v = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{shown!r}: {value!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{shown!r}: the value is not finite")
    return name.strip(), v


def _setup_workspace(p):
    from ..viz.workspace import MAX_RESOLUTION

    p.add_argument("robot", help="built-in robot name (fivebar, 3rrr, delta, gough_stewart) or path to a closure .yaml / .urdf")
    p.add_argument("--png", default=None, metavar="FILE", help="write the map as a PNG image")
    p.add_argument("--html", default=None, metavar="FILE",
                   help="write the map as a standalone HTML page (inline SVG, no script, no network)")
    p.add_argument("--slice", action="append", type=_slice_arg, default=[], metavar="NAME=VALUE",
                   help="hold the platform coordinate NAME at VALUE (m for a translation, rad for a rotation); "
                        "repeat for several, e.g. --slice z=0.3 --slice yaw=0. Coordinates neither mapped nor "
                        "sliced keep their reference-pose values. Names: the robot's platform coordinates "
                        "(printed by this command), and x y z roll pitch yaw for a free-flyer platform")
    p.add_argument("--axes", nargs=2, default=None, metavar=("A", "B"),
                   help="the two platform coordinates to map (default: the first two translations not sliced)")
    p.add_argument("--resolution", type=arg_number("--resolution", 3, MAX_RESOLUTION, integer=True), default=61,
                   metavar="N", help="grid points per axis (default 61: about 1-4 s for the built-in robots; the "
                                     "time grows as N^2)")


@command("workspace", "map a workspace slice: reachable region, Type-1 and Type-2 loci, assembly-mode regions "
                      "(PNG / HTML)")(_setup_workspace)
def _workspace(args) -> int:
    from .. import load_robot
    from ..errors import InvalidInputError
    from ..viz.workspace import coordinate_names, plot_workspace_map, workspace_map, write_workspace_html
    from .common import check_output_file

    png = None if args.png is None else check_output_file(args.png, "--png")
    html = None if args.html is None else check_output_file(args.html, "--html")
    if png is not None and png.suffix.lower() != ".png":
        raise InvalidInputError(f"--png '{png}': the file must end in .png")
    robot = load_robot(args.robot, backend=args.backend)
    names = dict(args.slice)
    if len(names) != len(args.slice):
        raise InvalidInputError("a coordinate is given twice in --slice; give each once")
    wmap = workspace_map(robot, slice=names, axes=args.axes, resolution=args.resolution)
    s = wmap.summary()
    print(f"{robot.name}: platform coordinates "
          + ", ".join("/".join(n) + f" [{'rad' if rot else 'm'}]"
                      for n, rot in zip(coordinate_names(robot), robot.platform_is_rotation)))
    g0, g1 = wmap.grid
    print(f"  mapped: {wmap.axes[0]} in [{g0[0]:.4g}, {g0[-1]:.4g}] {wmap.units[0]}, {wmap.axes[1]} in "
          f"[{g1[0]:.4g}, {g1[-1]:.4g}] {wmap.units[1]} ({len(g0)} x {len(g1)} grid, step "
          f"{wmap.step[0]:.3g} {wmap.units[0]}, {wmap.step[1]:.3g} {wmap.units[1]})")
    print(f"  slice: {wmap.describe_slice() or 'none (the robot has two platform coordinates)'}")
    print(f"  reachable in the reference working mode {list(wmap.working_mode)}: {s['reachable']} of "
          f"{s['grid_points']} grid points, {s['within_limits']} of them within the actuated joint limits; "
          f"assembly mode delta > 0: {s['mode_plus']}, delta < 0: {s['mode_minus']}")
    print(f"  Type-2 locus: {s['type2_pieces']} piece(s); Type-1 locus (edge of reach): {s['type1_pieces']} piece(s)")
    if png is not None:
        plot_workspace_map(wmap, png)
        print(f"wrote {png}")
    if html is not None:
        write_workspace_html(wmap, html)
        print(f"wrote {html}")
    return 0
