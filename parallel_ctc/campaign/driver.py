"""The campaign driver: ``runs`` draws x every controller, mapped over an engine (:func:`run_campaign`).

The driver checks the options, loads the robot, computes the plans once (one per crossing
duration) and ships them to the workers with the robot's name or path; the records come back
from the engine in any order and are put in task order (index, controller order).
"""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..control import CONTROLLERS, PLATFORM_WRENCH
from ..description import load_robot
from ..errors import InvalidInputError, ParallelCtcError
from ..progress import Progress
from ..simulation import PlantConfig
from ..validation import bounded_repr, check_choice, short_path
from ._legacy import renamed_keyword
from .draws import Perturbation, run_seeds
from .engines import ClusterLostError, DaskEngine
from .plans import sample_plans
from .run import _bounded, cached_robot, run_one
from .summary import CampaignResult

__all__ = ["run_campaign"]


@renamed_keyword("description", "robot")
def run_campaign(robot="fivebar", *, controllers=None, runs: int = 20, seed: int = 0,
                 perturbation: Perturbation = Perturbation(), trajectory=None, workers=None, scheduler=None,
                 engine=None, base_plant=None, progress=True, platform_wrench="auto",
                 backend="auto") -> CampaignResult:
    """Run a campaign: ``runs`` draws x every controller (default: all four), on ``engine`` (default
    a :class:`DaskEngine` of ``workers`` processes, or the cluster at ``scheduler``).

    ``robot``: a built-in name or a description path (shipped to the workers, which load it
    once; ``description=`` is its deprecated name); ``trajectory``: a trajectory file (default:
    the paper's, five-bar only); ``seed``: the campaign seed (:func:`run_seeds`); ``base_plant``:
    the :class:`PlantConfig` the draws modify (default: the identified model's inertias and
    friction, 0.1 ms step, 1 ms control, the robot's motor limits); ``progress``: True (stderr),
    False, or a :class:`Progress`; ``platform_wrench``: the controllers' simplified-model platform
    term, ``"auto"`` (default: keep where gravity loads the platform, else drop), ``"drop"`` (the
    paper's (21)/(25)) or ``"keep"`` ((24)/(27) + J^{T+}_g w_p, eq. 13; ControllerConfig);
    ``backend``: the hot-path kernels every run uses (``load_robot(backend=...)``,
    here and on every worker).
    """
    controllers = _check_options(perturbation, base_plant, platform_wrench, controllers)
    seeds = run_seeds(seed, runs)
    source, model = _robot_source(robot, backend)
    if trajectory is None and model.n != 2:
        raise InvalidInputError(f"robot '{model.name}' has no paper trajectory (five-bar only): give a trajectory file "
                                f"(--trajectory FILE)")
    base = base_plant if base_plant is not None else PlantConfig(inertia_scale=1.0, friction_scale=1.0)
    plans = sample_plans(model, durations=perturbation.durations, trajectory=trajectory,
                         control_period=base.control_period)
    pri = np.asarray(getattr(model, "actuated_is_prismatic", np.zeros(model.n, bool)), dtype=bool)
    unit = "m" if pri.all() else ("rad" if not pri.any() else "rad|m")
    eng = engine if engine is not None else DaskEngine(workers=workers, scheduler=scheduler)
    tasks = [((c, perturbation, s), {"base_plant": base, "index": i, "platform_wrench": platform_wrench,
                                     "backend": model.backend_choice})
             for i, s in enumerate(seeds) for c in controllers]
    prog = progress if isinstance(progress, Progress) else Progress(len(tasks), "campaign", enabled=bool(progress))
    t0 = time.perf_counter()
    lost = None
    try:
        records, retried, info, started = _run_tasks(eng, (source, model.backend_choice), plans, tasks, prog)
    except ClusterLostError as exc:  # the finished runs are kept, in task order, with the error
        lost, retried, started = exc, 0, t0
        records = [exc.results[i] for i in sorted(exc.results) if exc.results[i] is not None]
        info = {**eng.describe(), "scheduler": getattr(exc, "scheduler", None) or eng.describe().get("scheduler")}
    finally:
        prog.close()
    wall = time.perf_counter() - t0
    res = CampaignResult(robot=model.name, controllers=controllers, seed=int(seed), engine=info, runs=records,
                         error_unit=unit, retried=retried, wall_time=wall, start_time=started - t0,
                         plans=[p.describe(model) for p in plans], perturbation_ranges=asdict(perturbation),
                         platform_bodies=[str(j) for j in model.platform_joints],
                         expected_runs=None if lost is None else len(tasks))
    if lost is not None:
        lost.result = res  # the partial campaign: what the caller keeps (campaign --out writes it)
        lost.args = (f"{lost.args[0] if lost.args else 'the Dask cluster died'}; {len(records)} of {len(tasks)} runs "
                     "had finished",)
        raise lost
    return res


def _check_options(perturbation, base_plant, platform_wrench, controllers) -> list:
    """The controllers to run (a checked list); InvalidInputError for any option out of its domain."""
    if not isinstance(perturbation, Perturbation):
        raise InvalidInputError(f"perturbation must be a Perturbation, got {type(perturbation).__name__}")
    if base_plant is not None and not isinstance(base_plant, PlantConfig):
        raise InvalidInputError(f"base_plant must be a PlantConfig, got {type(base_plant).__name__}")
    if not (isinstance(platform_wrench, str) and platform_wrench in PLATFORM_WRENCH):
        raise InvalidInputError(f"platform_wrench = {bounded_repr(platform_wrench)}: expected one of "
                                f"{', '.join(repr(v) for v in PLATFORM_WRENCH)}")
    if controllers is None:
        controllers = list(CONTROLLERS)
    if isinstance(controllers, str) or not isinstance(controllers, (list, tuple)) or not controllers:
        raise InvalidInputError(f"controllers = {bounded_repr(controllers)}: expected a non-empty list of "
                                f"{sorted(CONTROLLERS)}")
    controllers = [check_choice("controllers", c, sorted(CONTROLLERS)) for c in controllers]
    if len(set(controllers)) != len(controllers):
        raise InvalidInputError(f"controllers = {bounded_repr(controllers)}: a controller is listed twice")
    return controllers


def _robot_source(robot, backend="auto"):
    """(what the workers load: the name, or the path made absolute, the robot loaded here on ``backend``)."""
    if isinstance(robot, Path):
        robot = str(robot)
    if not isinstance(robot, str):
        raise InvalidInputError(f"robot must be a robot name or a path, got {type(robot).__name__}")
    model = load_robot(robot, backend=backend)
    if Path(robot).exists():  # a path: absolute, so that a worker in another folder finds it
        robot = str(Path(robot).resolve())
    return robot, model


def _run_tasks(eng, loaded, plans, tasks, prog):
    """Map :func:`run_one` over ``tasks`` on the engine (``loaded``: what and on which backend each
    worker loads): (records in task order, tasks retried, the engine's description, the time its
    start-up ended)."""
    records, retried = [None] * len(tasks), 0
    source = loaded[0]
    if hasattr(eng, "cap"):
        eng.cap(len(tasks))  # no more local workers than runs
    with eng:
        try:
            eng.warm(cached_robot, *loaded)  # each worker loads the robot once, now
        except ParallelCtcError:
            raise
        except Exception as exc:  # e.g. the path does not exist on a remote worker
            raise InvalidInputError(f"the engine's workers cannot load robot '{short_path(source)}' "
                                    f"({_bounded(exc, 160)}); give a path that exists on every worker, "
                                    "or a built-in name") from None
        started = time.perf_counter()
        shared = (source, eng.share(plans))
        try:
            for i, out, again, err in eng.map(run_one, tasks, shared=shared, progress=prog):
                retried += bool(again)
                if out is None:  # the engine failed twice: the run is recorded with the engine's error
                    out = _engine_failure(tasks[i], err)
                records[i] = out
        except ClusterLostError as exc:
            exc.scheduler = eng.describe().get("scheduler")  # before the engine closes
            exc.results = {i: r for i, r in enumerate(records) if r is not None}
            raise
        info = eng.describe()
    return records, retried, info, started


def _engine_failure(task, err) -> dict:
    """The record of a run the engine lost twice (counted as failed: ``failure`` = ``engine: ...``)."""
    (c, _, s), kw = task
    return {"index": kw["index"], "seed": s, "controller": c, "crossed": False, "returned": False,
            "max_error": None, "saturated_steps": 0, "failure": f"engine: {err or 'the task failed on the cluster'}",
            "perturbation": {}, "elapsed_s": None}
