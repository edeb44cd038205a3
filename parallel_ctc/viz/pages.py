"""Self-contained HTML pages (no server): a robot at a pose, an animation, the demo's crossing page."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from ..description import load_robot
from ..errors import InvalidInputError
from .viewer import RobotViewer


def write_html(robot, path, q=None, *, platform: Sequence[float] | None = None, locus: bool = True,
               camera: str | None = "auto", allow_external_meshes: bool = False) -> Path:
    """Write a self-contained page of ``robot`` at q (default: the reference pose).

    ``platform``: close the robot at these platform coordinates instead (IGM, reference
    working mode). No server is started. Returns the path written. Meshes outside the
    description's folder are refused unless ``allow_external_meshes`` (see
    :func:`~parallel_ctc.viz.check_mesh_paths`).
    """
    if q is not None and platform is not None:
        raise InvalidInputError("give q or platform, not both")
    with RobotViewer(robot, locus=locus, camera=camera, allow_external_meshes=allow_external_meshes) as v:
        if platform is not None:
            v.show_platform(platform)
        elif q is not None:
            v.display(q)
        return v.write_html(path)


def write_animation_html(robot, result, path, *, fps: float = 30.0, allow_external_meshes: bool = False) -> Path:
    """Write a self-contained page playing the animation of ``result`` (see :meth:`RobotViewer.animate`)."""
    with RobotViewer(robot, allow_external_meshes=allow_external_meshes) as v:
        v.animate(result, fps=fps)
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
