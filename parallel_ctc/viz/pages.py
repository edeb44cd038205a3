"""Self-contained HTML pages (no server): a robot at a pose, an animation, the demo's crossing page."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from ..description import load_robot
from ..errors import InvalidInputError
from .viewer import RobotViewer


def write_html(robot, path, q=None, *, platform: Sequence[float] | None = None, locus: bool = True,
               camera: str | None = "auto", allow_external_meshes: bool = False) -> Path:
    """Write a self-contained page of ``robot`` at q (default: the reference pose), titled with the robot
    and the pose (:func:`pose_title`), with a legend of the colours.

    ``platform``: close the robot at these platform coordinates instead (IGM, reference
    working mode). No server is started. Returns the path written. Meshes outside the
    description's folder are refused unless ``allow_external_meshes`` (see
    :func:`~parallel_ctc.viz.check_mesh_paths`).
    """
    if q is not None and platform is not None:
        raise InvalidInputError("give q or platform, not both")
    with RobotViewer(robot, locus=locus, camera=camera, allow_external_meshes=allow_external_meshes) as v:
        if platform is not None:
            rep = v.show_platform(platform)
        elif q is not None:
            rep = v.display(q)
        else:
            rep = v.display(robot.q_ref)
        v.set_page(pose_title(robot, robot.platform_coordinates(v.q), rep, reference=q is None and platform is None))
        return v.write_html(path)


def _coords(robot, x) -> str:
    units = ["rad" if r else "m" for r in robot.platform_is_rotation]
    return ", ".join(f"{n} = {v:.4g} {u}" for n, v, u in zip(robot.platform_coordinate_names_v, x, units))


def pose_title(robot, x, rep, reference=False) -> str:
    """The title of a pose page: the robot, the pose (platform coordinates with units), delta, the singularity."""
    what = "reference pose" if reference else "pose"
    return f"{robot.name}: {what} {_coords(robot, x)} (delta = {rep.delta:.3g}, {rep.singularity})"


def animation_title(robot, result) -> str:
    """The title of an animation page: the robot, what moves (the controller's run, or a replay), its duration."""
    t = result.time
    ctrl = getattr(result, "controller", None)
    what = f"{ctrl} controller" if ctrl else "kinematic replay (no controller)"
    return f"{robot.name}: {what}, {float(t[-1] - t[0]):.3g} s animation"


def write_animation_html(robot, result, path, *, fps: float = 30.0, allow_external_meshes: bool = False,
                         title: str | None = None) -> Path:
    """Write a self-contained page playing the animation of ``result`` (see :meth:`RobotViewer.animate`).

    The page is titled ``title`` (default :func:`animation_title`: the robot, the controller, the
    duration), shows a legend of the colours and a time readout (s, with delta when ``result`` has it)
    that follows the playback."""
    with RobotViewer(robot, allow_external_meshes=allow_external_meshes) as v:
        v.animate(result, fps=fps)
        v.set_page(title or animation_title(robot, result))
        return v.write_html(path)


def write_demo_page(out_dir, result, *, robot=None, fps: float = 30.0, name: str = "crossing.html",
                    allow_external_meshes: bool = False) -> Path:
    """Write ``out_dir/crossing.html``: the animated five-bar crossing of ``result``.

    ``result`` is duck-typed as in :meth:`RobotViewer.animate` (time, q, optional platform and
    platform_desired); ``robot`` defaults to the built-in five-bar. Returns the path.
    """
    robot = robot or load_robot("fivebar")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return write_animation_html(robot, result, out / name, fps=fps, allow_external_meshes=allow_external_meshes)
