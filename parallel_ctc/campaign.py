"""Monte Carlo campaigns: how often a controller crosses a Type-2 singularity and returns, when the
model is wrong, the sensors are noisy and the joints rub (the paper, section 4, repeated over draws).

Model (engine-agnostic): a **run** is a pure function of (robot description, sampled plan,
perturbation ranges, seed) returning a flat record (:func:`run_one`); a **campaign** maps it over
seeds derived from one campaign seed (``numpy.random.SeedSequence(seed).spawn(runs)``), every
controller on the **same draws** (a draw depends on its seed only, never on the controller, the
engine or the number of workers); the **engine** only schedules (:class:`DaskEngine`:
``dask.distributed``, a LocalCluster of K single-threaded processes or an existing scheduler).
Records go into a table; the summary (rate with a 95 % Wilson interval) and the plots read the
table. The plan is computed once per crossing duration in the driver and shipped to the workers
(``Client.scatter(broadcast=True)``); each worker process loads the robot once (cached by
description). A task that fails on the engine (a worker lost) is retried once and counted in
``retried``; a run that raises inside the simulation is recorded with its error in ``failure``.

Perturbations (:class:`Perturbation`, docs/campaigns.md): per-body mass and rotational inertia,
per-motor friction, passive-joint friction mu and pin radius r, encoder resolution and noise,
closure stiffness, PD bandwidth (gains) and crossing duration.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import InvalidInputError, ParallelCtcError
from .progress import Progress

__all__ = ["Perturbation", "SampledPlan", "CampaignResult", "DaskEngine", "InlineEngine", "Progress",
           "run_campaign", "run_one", "draw", "run_seeds", "wilson_interval", "sample_plans", "summary_error",
           "BLAS_ENV", "RUN_KEYS"]

#: environment of every worker process: one BLAS/OpenMP thread (the engine gives each worker one core),
#: and Dask's statistical profiler off: it samples the task thread's stack every 10 ms under the GIL,
#: which slowed these Python-heavy runs on a worker: one (27) paper run took 1.09-1.48 s on a
#: one-thread worker with it on, 0.81-0.85 s with it off, 0.95-1.04 s in the client process
BLAS_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "VECLIB_MAXIMUM_THREADS": "1", "NUMEXPR_NUM_THREADS": "1",
            "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False"}

#: keys of a run record (the JSON contract of ``campaign --json``), in order
RUN_KEYS = ("index", "seed", "controller", "crossed", "returned", "max_error", "saturated_steps", "failure",
            "perturbation")

Z95 = 1.959963984540054  # standard normal quantile of 0.975


def summary_error(summary: dict):
    """The run's peak tracking error from a :meth:`SimulationResult.summary` (rad or m by actuator
    type). The one place that reads the summary's error key, so a rename is one edit here."""
    if summary.get("max_error") is not None or "max_error_unit" in summary:
        return summary.get("max_error")
    deg = summary.get("max_error_deg")  # summaries before the units-by-actuator-type change
    return None if deg is None else math.radians(deg)


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95 % Wilson score interval (lo, hi) of a success rate k/n (z = 1.96); (0, 1) when n = 0.

    (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), p = k/n.
    """
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    # at k = 0 (k = n) the low (high) bound is exactly 0 (1); the formula leaves a rounding residue
    return (0.0 if k == 0 else max(0.0, c - h)), (1.0 if k == n else min(1.0, c + h))


# ------------------------------------------------------------------------------ perturbations
def _range(name, value, lo, hi, *, lo_open=False, fix=""):
    from .validation import check_in_range, check_vector

    arr = check_vector(name, value, 2, fix=fix or "a range (low, high)")
    a = check_in_range(name, float(arr[0]), lo, hi, lo_open=lo_open, fix=fix)
    b = check_in_range(name, float(arr[1]), lo, hi, lo_open=lo_open, fix=fix)
    if b < a:
        raise InvalidInputError(f"{name} = ({a:g}, {b:g}): the high end is below the low end; give (low, high)")
    return (a, b)


@dataclass(frozen=True)
class Perturbation:
    """What is drawn for each run (ranges are uniform unless stated; SI units).

    - ``mass_spread`` s_m: each body's mass (kg) times U(1 - s_m, 1 + s_m), centre of mass unchanged
      (identification error of the masses, payload); massless bodies stay massless;
    - ``inertia_spread`` s_I: each body's rotational inertia about its centre of mass (kg m^2)
      times U(1 - s_I, 1 + s_I), drawn independently of the mass;
    - ``motor_friction_spread`` s_f: each motor's Coulomb friction and viscous damping times
      U(1 - s_f, 1 + s_f) (temperature, wear, lubrication of the gearbox);
    - ``passive_friction`` (lo, hi): Coulomb coefficient mu of every passive and cut joint
      (torque mu r |F|, F the closure force of the leg; dry pins 0.1-0.3, bearings ~0.002);
    - ``pin_radius`` (lo, hi) m: the radius r of those pins;
    - ``encoder_resolution`` (rad, m for a prismatic motor, or None: ideal) and
      ``encoder_noise`` (rad, standard deviation of a Gaussian reading noise): fixed values, the
      noise sequence drawn from the run's seed;
    - ``closure_stiffness`` (lo, hi) N/m, log-uniform, or None for rigid closures (the cut
      joints' and links' compliance lumped at the closures), with ``closure_damping`` N s/m;
    - ``omega`` (lo, hi) rad/s: the PD bandwidth (kp = omega^2, kv = 2 omega, eq. 19);
    - ``durations``: trajectory durations (s) drawn uniformly among these choices (a longer
      duration crosses the singularity more slowly); for a trajectory file its times are scaled
      so that it lasts the drawn duration. One plan per duration is computed by the driver.
    """

    mass_spread: float = 0.0
    inertia_spread: float = 0.0
    motor_friction_spread: float = 0.0
    passive_friction: tuple = (0.0, 0.0)
    pin_radius: tuple = (0.005, 0.005)
    encoder_resolution: float | None = None
    encoder_noise: float = 0.0
    closure_stiffness: tuple | None = None
    closure_damping: float = 0.0
    omega: tuple = (40.0, 40.0)
    durations: tuple | None = None  # None: the paper's 0.8 s, or the trajectory file's own duration

    def __post_init__(self):
        from .planning import MAX_DURATION
        from .validation import check_in_range, check_nonnegative, check_vector

        def put(name, value):
            object.__setattr__(self, name, value)

        for name in ("mass_spread", "inertia_spread", "motor_friction_spread"):
            put(name, check_in_range(name, getattr(self, name), 0.0, 0.99,
                                     fix="a relative half-width in [0, 0.99], e.g. 0.1 for x U(0.9, 1.1)"))
        put("passive_friction", _range("passive_friction", self.passive_friction, 0.0, 10.0,
                                       fix="a range of Coulomb coefficients mu in [0, 10], e.g. (0, 0.1)"))
        put("pin_radius", _range("pin_radius", self.pin_radius, 0.0, 1.0, lo_open=True,
                                 fix="a range of radii in m in (0, 1], e.g. (0.004, 0.006)"))
        if self.encoder_resolution is not None:
            put("encoder_resolution", check_in_range("encoder_resolution", self.encoder_resolution, 0.0, 1.0,
                                                     lo_open=True, fix="a quantum in rad (2 pi / 2^16 for 16 bits), or None"))
        put("encoder_noise", check_in_range("encoder_noise", self.encoder_noise, 0.0, 1.0,
                                            fix="a standard deviation in rad >= 0"))
        if self.closure_stiffness is not None:
            put("closure_stiffness", _range("closure_stiffness", self.closure_stiffness, 0.0, 1e12, lo_open=True,
                                            fix="a range of stiffnesses in N/m in (0, 1e12], or None for rigid closures"))
        put("closure_damping", check_nonnegative("closure_damping", self.closure_damping, fix="a damping in N s/m"))
        put("omega", _range("omega", self.omega, 0.0, 1e4, lo_open=True, fix="a range of PD bandwidths in rad/s, e.g. (30, 50)"))
        if self.durations is not None:
            arr = check_vector("durations", self.durations, fix="trajectory durations in s")
            if arr.size == 0 or arr.size > 32:
                raise InvalidInputError(f"durations has {arr.size} values: give 1 to 32 durations in s, or None")
            put("durations", tuple(check_in_range("durations", float(v), 0.1, MAX_DURATION, fix="a duration in s")
                                   for v in arr))


@dataclass
class SampledPlan:
    """A plan sampled on the control grid, what a worker needs (picklable, no Pinocchio objects).

    ``trajectory``: :class:`~parallel_ctc.planning.JointTrajectory`; ``targets``: [(t s, x)] rest
    points the platform must reach; ``duration`` s; ``crossing_points`` (m and rad); per crossing,
    ``crossing_speed_m_s`` the translational speed (m/s) and ``crossing_angular_rate_rad_s`` the
    angular rate (rad/s) of the planned crossing velocity (:func:`~parallel_ctc.kinematics.platform_speed`;
    None where the platform has no such coordinate).
    """

    duration: float
    trajectory: object
    targets: list
    crossing_points: list = field(default_factory=list)
    crossing_speed_m_s: list = field(default_factory=list)
    crossing_angular_rate_rad_s: list = field(default_factory=list)

    def describe(self, robot) -> dict:
        """The plan's entry of ``CampaignResult.plans``: ``duration`` (s), ``crossing_points``,
        ``coordinate_units`` ("m" or "rad" per platform coordinate), ``crossing_speed_m_s`` (m/s)
        and ``crossing_angular_rate_rad_s`` (rad/s), one value per crossing."""
        return {"duration": self.duration, "crossing_points": self.crossing_points,
                "coordinate_units": ["rad" if r else "m" for r in robot.platform_is_rotation],
                "crossing_speed_m_s": self.crossing_speed_m_s,
                "crossing_angular_rate_rad_s": self.crossing_angular_rate_rad_s}


def _scaled_plan(robot, plan, duration):
    from .planning import plan_crossing

    T = float(plan.trajectory.times[-1])
    if abs(duration - T) <= 1e-12 * max(1.0, T):
        return plan
    s = duration / T
    wps = [(w.t * s, np.asarray(w.x), w.kind) for w in plan.waypoints]
    return plan_crossing(robot, wps, criterion=plan.criterion_mode if plan.criterion_mode in
                         ("acceleration", "wrench") else "auto")


def sample_plans(robot, *, durations=None, trajectory=None, control_period=1e-3) -> list:
    """One :class:`SampledPlan` per duration: the paper's trajectory (``trajectory=None``, five-bar)
    or a trajectory file (docs/trajectory-format.md) with its times scaled to each duration."""
    from .paper import PAPER_TARGETS
    from .planning import paper_trajectory

    out = []
    if trajectory is None:
        for T in (durations or (0.8,)):
            plan = paper_trajectory(robot, duration=T)
            out.append((plan, PAPER_TARGETS(T)))
    else:
        from .trajectory_file import load_trajectory_file

        base = load_trajectory_file(robot, trajectory)
        for T in (durations or (float(base.trajectory.times[-1]),)):
            plan = _scaled_plan(robot, base, T)
            out.append((plan, [(float(w.t), np.asarray(w.x).tolist()) for w in plan.waypoints if w.kind == "rest"]))
    from .kinematics import platform_speed

    plans = []
    for plan, targets in out:
        T = float(plan.trajectory.times[-1])
        js = plan.sample(np.arange(0.0, T + 1e-9, control_period))
        speeds = [platform_speed(robot, v) for v in plan.info.get("crossing_velocity", [])]
        plans.append(SampledPlan(duration=T, trajectory=js, targets=targets,
                                 crossing_points=[np.asarray(p).tolist() for p in plan.info.get("crossing_points", [])],
                                 crossing_speed_m_s=[lin for lin, _ in speeds],
                                 crossing_angular_rate_rad_s=[ang for _, ang in speeds]))
    return plans


def run_seeds(seed: int, runs: int) -> list[int]:
    """The runs' seeds: ``SeedSequence(seed).spawn(runs)``, each child as one 63-bit integer.
    Run i's seed depends on (seed, i) only."""
    from .validation import check_int

    seed = check_int("seed", seed, 0, 2**63 - 1, fix="a non-negative integer")
    runs = check_int("runs", runs, 1, 100000, fix="the number of draws, 1 to 100000")
    return [int(c.generate_state(1, np.uint64)[0] >> np.uint64(1)) for c in np.random.SeedSequence(seed).spawn(runs)]


def draw(robot, perturbation: Perturbation, seed: int, n_plans: int = 1) -> dict:
    """The concrete values of one run, from its seed only (same for every controller).

    Returns ``{"plant": {PlantConfig fields}, "omega": rad/s, "plan": index into the plans,
    "public": flat dict of the drawn values (the record's ``perturbation``)}``. Keys of
    ``public``: ``duration`` s, ``omega`` rad/s, ``passive_friction`` mu, ``pin_radius`` m,
    ``closure_stiffness`` N/m (None: rigid), ``encoder_noise`` rad, ``encoder_resolution``,
    and one ``mass_scale.BODY`` / ``inertia_scale.BODY`` per body with a mass / inertia, one
    ``motor_friction_scale.JOINT`` per motor.
    """
    from .simulation import body_names

    p = perturbation
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    nb = robot.model.njoints - 1

    def spread(s, size):  # drawn even when s = 0 so that every later draw keeps its place in the stream
        u = rng.uniform(-1.0, 1.0, size)
        return 1.0 + s * u

    ms, ins, mf = spread(p.mass_spread, nb), spread(p.inertia_spread, nb), spread(p.motor_friction_spread, robot.n)
    mu = float(rng.uniform(*p.passive_friction)) if p.passive_friction[1] > p.passive_friction[0] else p.passive_friction[0]
    r = float(rng.uniform(*p.pin_radius)) if p.pin_radius[1] > p.pin_radius[0] else p.pin_radius[0]
    u_k = rng.uniform()
    k = None if p.closure_stiffness is None else float(math.exp(math.log(p.closure_stiffness[0]) + u_k * (
        math.log(p.closure_stiffness[1]) - math.log(p.closure_stiffness[0]))))
    omega = float(rng.uniform(*p.omega)) if p.omega[1] > p.omega[0] else p.omega[0]
    plan_index = int(rng.integers(n_plans)) if n_plans > 1 else 0
    plant_seed = int(rng.integers(0, 2**63 - 1))
    plant = {"mass_scales": tuple(ms.tolist()), "inertia_scales": tuple(ins.tolist()),
             "motor_friction_scales": tuple(mf.tolist()), "passive_friction": mu, "pin_radius": r,
             "closure_stiffness": k, "closure_damping": p.closure_damping if k is not None else 0.0,
             "encoder_resolution": p.encoder_resolution, "encoder_noise": p.encoder_noise, "seed": plant_seed}
    names = body_names(robot)
    public = {"omega": omega, "passive_friction": mu, "pin_radius": r, "closure_stiffness": k,
              "encoder_noise": p.encoder_noise, "encoder_resolution": p.encoder_resolution}
    for j, name in enumerate(names):
        inert = robot.model.inertias[j + 1]
        if inert.mass > 0:
            public[f"mass_scale.{name}"] = float(ms[j])
        if np.any(np.abs(inert.inertia) > 0):
            public[f"inertia_scale.{name}"] = float(ins[j])
    for j, name in enumerate(robot.actuated_joints):
        public[f"motor_friction_scale.{name}"] = float(mf[j])
    return {"plant": plant, "omega": omega, "plan": plan_index, "public": public}


# ------------------------------------------------------------------------------ one run (worker side)
_ROBOTS: dict = {}


def cached_robot(description):
    """The robot of ``description`` (a built-in name or a path), loaded once per process."""
    from .description import load_robot

    key = str(description)
    if key not in _ROBOTS:
        _ROBOTS[key] = load_robot(description)
    return _ROBOTS[key]


def _bounded(text, limit=300):
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit] + "..."


def run_one(description, plans, controller: str, perturbation: Perturbation, seed: int, *,
            base_plant=None, index: int = 0, platform_wrench: str = "drop") -> dict:
    """One run: draw the perturbation of ``seed``, simulate ``controller`` on the drawn plan, and
    return the flat record (keys :data:`RUN_KEYS`; ``max_error`` rad or m by actuator type; plus
    ``elapsed_s``, the run's time on its worker, which only the benchmark and the CSV use).

    Pure: the record depends on the arguments only. An exception inside the simulation is
    recorded in ``failure`` (``crossed``/``returned`` False), never raised. ``platform_wrench``:
    :class:`~parallel_ctc.control.ControllerConfig`'s (``"drop"``, the paper, or ``"keep"``, eq. 13).
    """
    from .control import ControllerConfig, Reference, make_controller
    from .paper import PAPER_ETA
    from .simulation import PlantConfig, simulate

    t0 = time.perf_counter()
    record = {"index": int(index), "seed": int(seed), "controller": controller, "crossed": False, "returned": False,
              "max_error": None, "saturated_steps": 0, "failure": None, "perturbation": {}, "elapsed_s": 0.0}
    try:
        robot = cached_robot(description)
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


# ------------------------------------------------------------------------------ engines
class InlineEngine:
    """Runs the tasks one after the other in this process (debugging, and the engine-overhead
    baseline of benchmarks/bench_campaign.py). Same interface as :class:`DaskEngine`."""

    kind = "inline"
    scheduler = None
    workers = 1

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def describe(self) -> dict:
        return {"kind": self.kind, "scheduler": None, "workers": 1}

    def share(self, value):
        return value

    def warm(self, fn, *args):
        """Call fn(*args) once here (the workers' one-off set-up, e.g. loading the robot)."""
        fn(*args)

    def map(self, fn, tasks, shared=(), progress=None):
        """Yield (i, result, retried, error) for each task i = (args, kwargs): fn(*shared, *args, **kwargs)."""
        for i, (args, kwargs) in enumerate(tasks):
            try:
                out, err = fn(*shared, *args, **kwargs), None
            except Exception as exc:  # noqa: BLE001 - reported per task
                out, err = None, _bounded(f"{type(exc).__name__}: {exc}")
            if progress:
                progress.update()
            yield i, out, False, err


class DaskEngine:
    """``dask.distributed`` engine: a LocalCluster of ``workers`` processes with one thread each
    (default: the machine's cores), or the existing cluster at ``scheduler`` (``tcp://HOST:PORT``).

    Workers of a LocalCluster start with :data:`BLAS_ENV` (one BLAS thread each, Dask's profiler off);
    start the workers of your own cluster the same way (``OPENBLAS_NUM_THREADS=1
    DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False dask worker ... --nthreads 1``).
    A task that fails on the engine (worker lost, KilledWorker) is resubmitted once.
    ``timeout`` s bounds the connection to the scheduler.
    """

    kind = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None, *, timeout: float = 30.0):
        from .validation import bounded_repr, check_in_range, check_int

        try:
            import distributed  # noqa: F401
        except ImportError as exc:  # pragma: no cover - a hard dependency
            raise InvalidInputError(f"the campaign engine needs dask.distributed ({exc}); "
                                    "pip install 'dask[distributed]'") from None
        if scheduler is not None and workers is not None:
            raise InvalidInputError("give either workers (a LocalCluster) or scheduler (an existing cluster), not both")
        if scheduler is not None:
            if not isinstance(scheduler, str) or not scheduler or len(scheduler) > 200 or any(c.isspace() for c in scheduler):
                raise InvalidInputError(f"scheduler = {bounded_repr(scheduler)}: expected an address such as "
                                        "tcp://127.0.0.1:8786 (what 'dask scheduler' prints)")
        self.workers = None if workers is None else check_int("workers", workers, 1, 1024,
                                                               fix="a number of worker processes, 1 to 1024")
        self.scheduler = scheduler
        self.timeout = check_in_range("timeout", timeout, 0.0, 3600.0, lo_open=True, fix="seconds")
        self.client = self.cluster = None

    def __enter__(self):
        import dask
        from distributed import Client, LocalCluster

        if self.scheduler is not None:
            try:
                self.client = Client(self.scheduler, timeout=self.timeout)
            except (OSError, TimeoutError) as exc:
                raise InvalidInputError(f"scheduler '{self.scheduler[:120]}': cannot connect within {self.timeout:g} s "
                                        f"({_bounded(exc, 160)}); start one with 'dask scheduler' or check the address") from None
            self.workers = len(self.client.scheduler_info().get("workers", {}))
            return self
        n = self.workers or os.cpu_count() or 1
        self.workers = n
        saved = {k: os.environ.get(k) for k in BLAS_ENV}
        os.environ.update(BLAS_ENV)  # inherited by the worker processes spawned below
        try:
            with dask.config.set({"distributed.scheduler.allowed-failures": 0,  # we retry once ourselves
                                  "distributed.worker.profile.enabled": False}):
                self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                            dashboard_address="127.0.0.1:0", host="127.0.0.1", silence_logs=50)
                self.client = Client(self.cluster, timeout=self.timeout)
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        return self

    def __exit__(self, *exc):
        for obj in (self.client, self.cluster):
            if obj is not None:
                try:
                    obj.close()
                except Exception:  # pragma: no cover - best effort at shutdown
                    pass
        self.client = self.cluster = None
        return False

    def describe(self) -> dict:
        addr = self.scheduler
        if addr is None and self.cluster is not None:
            addr = self.cluster.scheduler_address
        return {"kind": self.kind, "scheduler": addr, "workers": self.workers}

    def share(self, value):
        """Ship ``value`` once to every worker; pass the result as a task argument."""
        return self.client.scatter(value, broadcast=True, hash=False)

    def warm(self, fn, *args):
        """Call fn(*args) once on every worker (their one-off set-up: imports, loading the robot),
        so that it is counted as the engine's start-up and not as the first runs' time."""
        self.client.run(fn, *args)

    def map(self, fn, tasks, shared=(), progress=None):
        from distributed import as_completed

        futures = {}
        for i, (args, kwargs) in enumerate(tasks):
            futures[self.client.submit(fn, *shared, *args, pure=False, **kwargs)] = (i, False)
        ac = as_completed(list(futures))
        for fut in ac:
            i, retried = futures.pop(fut)
            if fut.status == "finished":
                out, err = fut.result(), None
            else:
                try:
                    exc = fut.exception()
                except Exception as e:  # cancelled futures raise here
                    exc = e
                if not retried:  # a worker lost or a task error on the engine: once more
                    args, kwargs = tasks[i]
                    again = self.client.submit(fn, *shared, *args, pure=False, **kwargs)
                    futures[again] = (i, True)
                    ac.add(again)
                    continue
                out, err = None, _bounded(f"{type(exc).__name__}: {exc}")
            if progress:
                progress.update()
            yield i, out, retried, err


# ------------------------------------------------------------------------------ campaign
@dataclass
class CampaignResult:
    """A campaign's table and its summaries. ``runs``: records (:data:`RUN_KEYS`) sorted by
    (index, controller order); ``error_unit``: unit of ``max_error`` (rad or m); ``retried``:
    tasks the engine had to run twice; ``wall_time`` s (from the engine's start to the last record, plans
    excluded); ``start_time`` s: its part spent starting the engine; ``plans``: the sampled plans' info,
    one :meth:`SampledPlan.describe` dict per plan."""

    robot: str
    controllers: list
    seed: int
    engine: dict
    runs: list
    error_unit: str
    retried: int = 0
    wall_time: float = 0.0
    plans: list = field(default_factory=list)
    start_time: float = 0.0  # s of wall_time spent starting the engine (cluster, connection)

    def summary(self) -> dict:
        """Per controller: runs, crossed_and_returned (count), rate, rate_low, rate_high (95 % Wilson)."""
        out = {}
        for c in self.controllers:
            rows = [r for r in self.runs if r["controller"] == c]
            k = sum(1 for r in rows if r["crossed"] and r["returned"])
            lo, hi = wilson_interval(k, len(rows))
            out[c] = {"runs": len(rows), "crossed_and_returned": k, "rate": k / len(rows) if rows else 0.0,
                      "rate_low": lo, "rate_high": hi}
        return out

    def table_rows(self) -> list:
        """The human table: the summary plus worst error, runs that saturated, runs that failed."""
        rows = []
        for c, s in self.summary().items():
            mine = [r for r in self.runs if r["controller"] == c]
            errs = [r["max_error"] for r in mine if r["max_error"] is not None]
            rows.append({"controller": c, "runs": s["runs"], "crossed_and_returned": s["crossed_and_returned"],
                         "rate": s["rate"], "rate_95%": f"[{s['rate_low']:.3f}, {s['rate_high']:.3f}]",
                         f"worst_error_{self.error_unit}": max(errs) if errs else None,
                         "saturated_runs": sum(1 for r in mine if r["saturated_steps"] > 0),
                         "failed_runs": sum(1 for r in mine if r["failure"])})
        return rows

    def to_json(self) -> dict:
        """Exactly the contract of ``campaign --json`` (docs/campaigns.md)."""
        return {"robot": self.robot, "controllers": list(self.controllers), "seed": self.seed,
                "engine": dict(self.engine), "runs": [{k: r[k] for k in RUN_KEYS} for r in self.runs],
                "summary": self.summary()}

    def perturbation_keys(self) -> list:
        keys = []
        for r in self.runs:
            for k in r["perturbation"]:
                if k not in keys:
                    keys.append(k)
        return keys

    def write_csv(self, path) -> Path:
        """The per-run table as CSV: the record's keys, then one column per perturbation key."""
        import csv

        keys = self.perturbation_keys()
        path = Path(path)
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            cols = [k for k in RUN_KEYS if k != "perturbation"] + ["elapsed_s"]
            w.writerow(cols + keys)
            for r in self.runs:
                w.writerow([("" if r.get(k) is None else r[k]) for k in cols]
                           + [("" if r["perturbation"].get(k) is None else r["perturbation"].get(k)) for k in keys])
        return path

    def plot(self, folder) -> list:
        """PNG plots into ``folder``: ``success_vs_KEY.png`` (rate per controller with its Wilson
        interval in bins of each perturbation that varies) and ``errors.png`` (max_error per controller)."""
        return _plot_campaign(self, Path(folder))


def _plot_campaign(res: CampaignResult, folder: Path) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    keys = [k for k in res.perturbation_keys()
            if len({r["perturbation"].get(k) for r in res.runs if r["perturbation"]}) > 1]
    for key in keys:
        vals = np.array([r["perturbation"].get(key) for r in res.runs if r["perturbation"].get(key) is not None], float)
        nb = int(min(5, max(1, len(np.unique(vals)))))
        edges = np.unique(np.quantile(vals, np.linspace(0, 1, nb + 1)))
        if len(edges) < 2:
            continue
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        width = (edges[-1] - edges[0]) / (len(edges) - 1) / (2.5 * max(1, len(res.controllers)))
        for ci, c in enumerate(res.controllers):
            xs, ps, lo, hi = [], [], [], []
            for b in range(len(edges) - 1):
                a, z = edges[b], edges[b + 1]
                sel = [r for r in res.runs if r["controller"] == c and r["perturbation"].get(key) is not None
                       and (a <= r["perturbation"][key] < z or (b == len(edges) - 2 and r["perturbation"][key] == z))]
                if not sel:
                    continue
                k = sum(1 for r in sel if r["crossed"] and r["returned"])
                l, h = wilson_interval(k, len(sel))
                xs.append(0.5 * (a + z) + (ci - 0.5 * (len(res.controllers) - 1)) * width)
                ps.append(k / len(sel))
                lo.append(k / len(sel) - l)
                hi.append(h - k / len(sel))
            ax.errorbar(xs, ps, yerr=[lo, hi], fmt="o-", capsize=3, label=c)
        ax.set_xlabel(key)
        ax.set_ylabel("crossed and returned (rate, 95 % Wilson)")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        ax.set_title(f"{res.robot}: success against {key}", fontsize=10)
        fig.tight_layout()
        path = folder / f"success_vs_{key}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    data = [[r["max_error"] for r in res.runs if r["controller"] == c and r["max_error"] is not None]
            for c in res.controllers]
    if any(data):
        ax.boxplot([d if d else [np.nan] for d in data], showfliers=True)
        ax.set_xticks(range(1, len(res.controllers) + 1), res.controllers, fontsize=8)
        if all(min(d) > 0 for d in data if d):
            ax.set_yscale("log")
    ax.set_ylabel(f"max tracking error [{res.error_unit}]")
    ax.set_title(f"{res.robot}: tracking-error distribution over {len(res.runs)} runs", fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = folder / "errors.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written


def run_campaign(description="fivebar", *, controllers=None, runs: int = 20, seed: int = 0,
                 perturbation: Perturbation = Perturbation(), trajectory=None, workers=None, scheduler=None,
                 engine=None, base_plant=None, progress=True, platform_wrench="drop") -> CampaignResult:
    """Run a campaign: ``runs`` draws x every controller (default: all four), on ``engine`` (default
    a :class:`DaskEngine` of ``workers`` processes, or the cluster at ``scheduler``).

    ``description``: a built-in name or a description path (shipped to the workers, which load it
    once); ``trajectory``: a trajectory file (default: the paper's, five-bar only); ``seed``: the
    campaign seed (:func:`run_seeds`); ``base_plant``: the :class:`PlantConfig` the draws modify
    (default: the identified model's inertias and friction, 0.1 ms step, 1 ms control, the
    robot's motor limits); ``progress``: True (stderr), False, or a :class:`Progress`;
    ``platform_wrench``: the controllers' simplified-model platform term, ``"drop"`` (the paper's
    (21)/(25)) or ``"keep"`` ((24)/(27) + J^{T+}_g w_p, eq. 13; ControllerConfig).
    """
    from .control import CONTROLLERS
    from .description import load_robot
    from .simulation import PlantConfig
    from .validation import bounded_repr, check_choice, short_path

    if not isinstance(perturbation, Perturbation):
        raise InvalidInputError(f"perturbation must be a Perturbation, got {type(perturbation).__name__}")
    if base_plant is not None and not isinstance(base_plant, PlantConfig):
        raise InvalidInputError(f"base_plant must be a PlantConfig, got {type(base_plant).__name__}")
    from .control import PLATFORM_WRENCH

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
    seeds = run_seeds(seed, runs)
    if isinstance(description, Path):
        description = str(description)
    if not isinstance(description, str):
        raise InvalidInputError(f"description must be a robot name or a path, got {type(description).__name__}")
    robot = load_robot(description)
    if Path(description).exists():  # a path: absolute, so that a worker in another folder finds it
        description = str(Path(description).resolve())
    if trajectory is None and robot.n != 2:
        raise InvalidInputError(f"robot '{robot.name}' has no paper trajectory (five-bar only): give a trajectory file "
                                f"(--trajectory FILE)")
    base = base_plant if base_plant is not None else PlantConfig(inertia_scale=1.0, friction_scale=1.0)
    plans = sample_plans(robot, durations=perturbation.durations, trajectory=trajectory,
                         control_period=base.control_period)
    pri = np.asarray(getattr(robot, "actuated_is_prismatic", np.zeros(robot.n, bool)), dtype=bool)
    unit = "m" if pri.all() else ("rad" if not pri.any() else "rad|m")
    eng = engine if engine is not None else DaskEngine(workers=workers, scheduler=scheduler)
    tasks = [((c, perturbation, s), {"base_plant": base, "index": i, "platform_wrench": platform_wrench})
             for i, s in enumerate(seeds) for c in controllers]
    prog = progress if isinstance(progress, Progress) else Progress(len(tasks), "campaign", enabled=bool(progress))
    records, retried = [None] * len(tasks), 0
    t0 = time.perf_counter()
    try:
        with eng:
            try:
                eng.warm(cached_robot, description)  # each worker loads the robot once, now
            except ParallelCtcError:
                raise
            except Exception as exc:  # e.g. the path does not exist on a remote worker
                raise InvalidInputError(f"the engine's workers cannot load robot '{short_path(description)}' "
                                        f"({_bounded(exc, 160)}); give a path that exists on every worker, "
                                        "or a built-in name") from None
            started = time.perf_counter()
            shared = (description, eng.share(plans))
            for i, out, again, err in eng.map(run_one, tasks, shared=shared, progress=prog):
                retried += bool(again)
                if out is None:  # the engine failed twice: the run is recorded with the engine's error
                    (c, _, s), kw = tasks[i]
                    out = {"index": kw["index"], "seed": s, "controller": c, "crossed": False, "returned": False,
                           "max_error": None, "saturated_steps": 0, "failure": f"engine: {err}", "perturbation": {},
                           "elapsed_s": None}
                records[i] = out
            info = eng.describe()
    finally:
        prog.close()
    wall = time.perf_counter() - t0
    return CampaignResult(robot=robot.name, controllers=controllers, seed=int(seed), engine=info, runs=records,
                          error_unit=unit, retried=retried, wall_time=wall, start_time=started - t0,
                          plans=[p.describe(robot) for p in plans])
