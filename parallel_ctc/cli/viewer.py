"""``parallel-ctc view ROBOT``: a Meshcat view of a robot (live server or static HTML page)."""

from __future__ import annotations

import signal
import sys
import time

from .common import _coordinate, _fmt, arg_number, command


def _setup_view(p):
    p.add_argument("robot", help="built-in robot name (fivebar, 3rrr, gough_stewart) or path to a closure .yaml / .urdf")
    p.add_argument("--platform", nargs="+", type=_coordinate("--platform"), default=None, metavar="X",
                   help="platform coordinates x of the pose to show (m, rad; default: the reference pose)")
    p.add_argument("--html", default=None, metavar="FILE",
                   help="write a self-contained HTML page to FILE and exit (no server)")
    p.add_argument("--no-locus", action="store_true", help="do not draw the Type-2 locus of planar robots")
    p.add_argument("--timeout", type=arg_number("--timeout", 0.0, 1e7, lo_open=True), default=None, metavar="S",
                   help="live server: stop after S seconds (default: run until Ctrl-C / SIGTERM)")
    p.add_argument("--allow-external-meshes", action="store_true",
                   help="read mesh files the URDF names outside the description's folder (not read by default: a page embeds them)")


@command("view", "show a robot in Meshcat: a live server (Ctrl-C stops it) or, with --html, a static page")(_setup_view)
def _view(args) -> int:
    from .. import load_robot
    from ..viz import RobotViewer
    from ..viz.offline import _require_meshcat

    _require_meshcat()  # the install hint before any work
    if args.html is not None:
        from .common import check_output_file

        check_output_file(args.html, "--html")  # before loading or drawing anything
    robot = load_robot(args.robot, backend=args.backend, allow_external_meshes=args.allow_external_meshes)  # meshes read only with the flag
    if args.html is not None:
        from ..viz import write_html

        path = write_html(robot, args.html, platform=args.platform, locus=not args.no_locus,
                          allow_external_meshes=args.allow_external_meshes)
        print(f"wrote {path}")
        return 0

    def _stop(signum, frame):  # SIGTERM (and SIGHUP) end the wait like Ctrl-C does
        raise KeyboardInterrupt

    old = {s: signal.signal(s, _stop) for s in (signal.SIGTERM, signal.SIGHUP)}
    viewer = None
    try:
        viewer = RobotViewer(robot, server=True, locus=not args.no_locus, allow_external_meshes=args.allow_external_meshes)
        if args.platform is not None:
            rep = viewer.show_platform(args.platform)
        else:
            rep = viewer.display(robot.q_ref)
        print(f"{robot.name} at platform {_fmt(robot.platform_coordinates(viewer.q))}: "
              f"singularity {rep.singularity}, delta = {rep.delta:.4f}")
        print(f"Meshcat server: {viewer.url}  (Ctrl-C to stop)", flush=True)
        t_end = None if args.timeout is None else time.monotonic() + args.timeout
        while t_end is None or time.monotonic() < t_end:
            time.sleep(0.2 if t_end is None else min(0.2, max(t_end - time.monotonic(), 0.0)))
    except KeyboardInterrupt:
        print("stopping the Meshcat server", file=sys.stderr)
    finally:
        if viewer is not None:
            viewer.close()
        for s, h in old.items():
            signal.signal(s, h)
    return 0
