"""Sub-commands built on the dynamics, control and simulation layers (demo, dynamics, ...)."""

from __future__ import annotations

import numpy as np

from .cli import _fmt, command


def _setup_demo(p):
    p.add_argument("robot", choices=["fivebar"], help="the reference instance (fivebar)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--out", default=None, help="folder for plots and the HTML page")


@command("demo", "the reference instance: the paper's DexTAR five-bar experiment")(_setup_demo)
def _demo(args) -> int:
    from . import analyze, inverse_geometry, load_robot

    robot = load_robot("fivebar")
    data = robot.create_data()
    y_s = float(np.sqrt(0.09**2 - (0.09 - 0.059) ** 2))
    q = inverse_geometry(robot, data, [0.0, y_s])
    rep = analyze(robot, data, q)
    print(robot.summary())
    print(f"Type-2 point on the y axis: y = {y_s:.6f} m, singularity {rep.singularity}, t_s = {_fmt(rep.t_s)}")
    return 0
