"""One run of a campaign, on a worker: a pure function of (robot, sampled plan, perturbation
ranges, seed) returning a flat record (:func:`run_one`, keys :data:`RUN_KEYS`).

A run that raises inside the simulation is recorded with its error in ``failure``, never raised.
Each worker process loads the robot once (:func:`cached_robot`).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

from ..control import ControllerConfig, Reference, make_controller
from ..description import load_robot
from ..errors import ParallelCtcError
from ..paper import PAPER_ETA
from ..simulation import PlantConfig, simulate
from ._legacy import renamed_keyword
from .draws import Perturbation, draw

__all__ = ["RUN_KEYS", "cached_robot", "run_one", "summary_error"]

#: keys of a run record (the JSON contract of ``campaign --json``), in order
RUN_KEYS = ("index", "seed", "controller", "crossed", "returned", "max_error", "saturated_steps", "failure",
            "perturbation")


def summary_error(summary: dict):
    """The run's peak tracking error from a :meth:`SimulationResult.summary` (rad or m by actuator
    type). The one place that reads the summary's error key, so a rename is one edit here."""
    if summary.get("max_error") is not None or "max_error_unit" in summary:
        return summary.get("max_error")
    deg = summary.get("max_error_deg")  # summaries before the units-by-actuator-type change
    return None if deg is None else math.radians(deg)


_robot_cache: dict = {}


def cached_robot(robot, backend: str = "auto"):
    """The robot named by ``robot`` (a built-in name or a path) on ``backend``, loaded once per process."""
    key = (str(robot), backend)
    if key not in _robot_cache:
        _robot_cache[key] = load_robot(robot, backend=backend)
    return _robot_cache[key]


def _bounded(text, limit=300):
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit] + "..."


@renamed_keyword("description", "robot")
def run_one(robot, plans, controller: str, perturbation: Perturbation, seed: int, *,
            base_plant=None, index: int = 0, platform_wrench: str = "auto", backend: str = "auto") -> dict:
    """One run: draw the perturbation of ``seed``, simulate ``controller`` on the drawn plan, and
    return the flat record (keys :data:`RUN_KEYS`; ``max_error`` rad or m by actuator type; plus
    ``elapsed_s``, the run's time on its worker, which only the benchmark and the CSV use).

    ``robot``: a built-in name or a description path (``description=`` is its deprecated name).
    Pure: the record depends on the arguments only. An exception inside the simulation is
    recorded in ``failure`` (``crossed``/``returned`` False), never raised. ``platform_wrench``:
    :class:`~parallel_ctc.control.ControllerConfig`'s (``"auto"``, the default: keep where gravity
    loads the platform, else drop; ``"drop"``, the paper; ``"keep"``, eq. 13);
    ``backend``: the hot-path kernels the worker loads the robot with (``load_robot(backend=...)``).
    """
    t0 = time.perf_counter()
    record = {"index": int(index), "seed": int(seed), "controller": controller, "crossed": False, "returned": False,
              "max_error": None, "saturated_steps": 0, "failure": None, "perturbation": {}, "elapsed_s": 0.0}
    try:
        robot = cached_robot(robot, backend)
        d = draw(robot, perturbation, seed, len(plans))
        plan = plans[d["plan"]]
        record["perturbation"] = {"duration": plan.duration, **d["public"]}
        base = base_plant if base_plant is not None else PlantConfig(inertia_scale=1.0, friction_scale=1.0)
        plant = replace(base, **d["plant"])
        js = plan.trajectory
        eta = PAPER_ETA if robot.n == 2 else (0.0,) * robot.n
        cfg = ControllerConfig.critically_damped(
            robot.n, d["omega"], eta=tuple(eta),
            torque_limit=None if robot.actuator_limits is None else tuple(robot.actuator_limits),
            platform_wrench=platform_wrench)
        ctrl = make_controller(controller, robot, Reference.from_joint_trajectory(js), cfg, q0=js.q[0])
        res = simulate(robot, ctrl, js, config=plant, targets=plan.targets)
        s = res.summary(plan.targets)
        record.update(crossed=bool(s["crossed"]), returned=bool(s["returned"]), max_error=summary_error(s),
                      saturated_steps=int(s["saturated_steps"]), failure=s["failure"])
    except Exception as exc:  # recorded, not lost (the campaign goes on)
        kind = "" if isinstance(exc, ParallelCtcError) else f"{type(exc).__name__}: "
        record["failure"] = _bounded(f"run raised {kind}{exc}")
    record["elapsed_s"] = time.perf_counter() - t0  # the run's own time on its worker (not in the JSON contract)
    return record
