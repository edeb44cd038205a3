"""Logged motions to animate: the shape :func:`animate` accepts, and a kinematic five-bar crossing."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..description import load_robot
from ..geometry import continuation, inverse_geometry
from .viewer import RobotViewer


@dataclass(frozen=True)
class TrajectoryLog:
    """A logged motion in the shape :func:`animate` accepts (any object with these works).

    ``time`` (N,) s; ``q`` (N, nq) closed tree configurations; ``platform`` (N, n) and
    ``platform_desired`` (N, n) platform coordinates (optional, m and rad).
    """

    time: np.ndarray
    q: np.ndarray
    platform: np.ndarray | None = None
    platform_desired: np.ndarray | None = None


def kinematic_crossing(robot=None, *, y_start: float = 0.15, y_end: float = 0.02, duration: float = 2.0,
                       rate: float = 200.0) -> TrajectoryLog:
    """A five-bar Type-2 crossing replayed geometrically (no dynamics, no controller).

    The platform follows x(t) = (0, y(t)) with a quintic time law from ``y_start`` to
    ``y_end`` (m) in ``duration`` s, sampled at ``rate`` Hz, crossing the singular
    point y = 0.0844926032 m; q(t) comes from IGM continuation in the reference working mode
    (:func:`~parallel_ctc.geometry.continuation`). ``platform`` is the platform
    coordinates of q and ``platform_desired`` the commanded path (equal here). A
    stand-in for a simulation result, used by the tests and the docs.
    """
    robot = robot or load_robot("fivebar")
    t = np.arange(0.0, duration + 0.5 / rate, 1.0 / rate)
    s = np.clip(t / duration, 0, 1)
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    y = y_start + (y_end - y_start) * s
    path = np.column_stack([np.zeros_like(y), y])
    data = robot.create_data()
    q0 = inverse_geometry(robot, data, path[0])
    q = continuation(robot, data, path, q0, kind="igm")
    plat = np.array([robot.platform_coordinates(qk) for qk in q])
    return TrajectoryLog(time=t, q=q, platform=plat, platform_desired=path)


def animate(viewer: RobotViewer, result, *, fps: float = 30.0, play: bool = True, repetitions: int = 1000) -> Any:
    """Load a meshcat animation of ``result`` (e.g. a simulation result or a :class:`TrajectoryLog`)
    into ``viewer`` and return it: :meth:`RobotViewer.animate` (frames, what is drawn, the clock)."""
    return viewer.animate(result, fps=fps, play=play, repetitions=repetitions)
