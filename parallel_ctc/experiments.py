"""The paper's DexTAR experiment and the overconstraint study, reproduced in simulation.

Documented setting of :func:`paper_experiment` (the "demo" plant):

- trajectory: :func:`parallel_ctc.planning.paper_trajectory` (P0 = (0, 0.15) m -> Pf =
  (0, 0.02) m -> P0, 0.8 s, crossings of the Type-2 point (0, 0.0844926032) m at 0.3 s and 0.5 s);
- controllers: gains critically damped at omega = 40 rad/s (kp = 1600 1/s^2, kv = 80 1/s),
  the robot's eps = 0.03 and alpha = 4 (sigma = 1 within about 2.7 mm of the singular
  point, 0 beyond about 11 mm), eta = [-2, 2] N m for the overconstrained run;
- plant: true inertias +5 %, true Coulomb friction -10 % with respect to the controller's
  identified model (the paper's identification errors are 0.5-1.4 %; its model predicts
  the torques within 10 %), rigid closures, saturation +-8 N m, 0.1 ms step, 1 ms
  zero-order hold, no passive-joint friction unless asked.

The other robots that ship a reference crossing (``robots/<name>/reference.yaml``: the 6-UPS
``gough_stewart`` and the ``delta``) run the same four controllers through
:func:`reference_experiment` (``parallel-ctc demo ROBOT``), with the trajectory, control
period, actuator limits, eta and plant effects their file states (:func:`load_reference`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ._yaml import read_yaml, yaml_vector
from .campaign import InlineEngine, cached_robot
from .control import CONTROLLERS, PLATFORM_WRENCH, ControllerConfig, Reference, make_controller
from .description.load import robots_dir
from .errors import DescriptionError, InvalidInputError
from .planning import LIMITS, MAX_DURATION, paper_trajectory, plan_crossing
from .simulation import PlantConfig, simulate
from .validation import bounded_repr, check_choice, check_in_range, check_vector

__all__ = ["DEMO_PLANT", "demo_config", "paper_experiment", "overconstraint_study", "PAPER_TARGETS", "STUDY_KEYS",
           "ReferenceCrossing", "reference_robots", "load_reference", "reference_plan", "reference_config",
           "reference_experiment"]

from .paper import PAPER_ETA, PAPER_TARGETS, REFERENCE as _REF
#: the documented demo plant (see the module docstring)
DEMO_PLANT = PlantConfig(inertia_scale=1.05, friction_scale=0.90, control_period=float(_REF["control"]["period"]),
                         torque_limit=tuple(_REF["control"]["torque_limit"]))


def demo_config(robot, omega=40.0, eta=PAPER_ETA) -> ControllerConfig:
    return ControllerConfig.critically_damped(robot.n, omega, eta=tuple(eta),
                                              torque_limit=None if robot.actuator_limits is None else tuple(robot.actuator_limits))


def check_model(robot, model):
    """``model`` (a robot description the controllers compute with, e.g. the output of
    ``parallel-ctc identify``) checked to describe ``robot`` (the plant): the same actuated joints
    in the same order, the same number of platform coordinates and the same closures; returns
    ``model`` (``robot`` when None). Raises InvalidInputError naming the first difference."""
    if model is None:
        return robot
    for what, a, b in (("actuated joints", robot.actuated_joints, model.actuated_joints),
                       ("platform coordinates", robot.n, model.n),
                       ("closures", [c.name for c in robot.closures], [c.name for c in model.closures]),
                       ("tree joints", list(robot.model.names), list(model.model.names))):
        if a != b:
            raise InvalidInputError(f"model '{model.name}' does not describe robot '{robot.name}': its {what} are {b}, "
                                    f"the robot's {a}; give a description of the same mechanism (e.g. identify's output)")
    return model


def paper_experiment(robot, *, controllers=None, duration=0.8, plant=DEMO_PLANT, config=None, eta=PAPER_ETA,
                     plan=None, reference=None, progress=None, model=None):
    """Run the controllers on the paper's trajectory; returns (plan, reference, {name: SimulationResult}).

    ``progress``: passed to every :func:`~parallel_ctc.simulation.simulate` (control periods).
    ``model``: the robot description the controllers compute with (default ``robot``; see
    :func:`check_model`), the plant being ``robot`` under ``plant``'s model errors."""
    ctrl_robot = check_model(robot, model)
    plan = plan or paper_trajectory(robot, duration=duration)
    js = reference or plan.sample(np.arange(0.0, plan.trajectory.times[-1] + 1e-9, plant.control_period))
    ref = Reference.from_joint_trajectory(js)
    cfg = config or demo_config(robot, eta=eta)
    out = {}
    for name in controllers or list(CONTROLLERS):
        ctrl = make_controller(name, ctrl_robot, ref, cfg, q0=js.q[0])
        out[name] = simulate(robot, ctrl, js, config=plant, targets=PAPER_TARGETS(duration), progress=progress)
    return plan, js, out


#: the summary keys a study row carries (after its settings)
STUDY_KEYS = ("crossed", "plant_crossed", "returned", "assembly_modes", "max_error_deg", "max_torque", "saturated_steps",
              "peak_internal_force", "estimator_mode_mismatch_steps", "max_estimate_error", "failure")


def _study_run(robot, js, T, speed, mu, k, name, e, plant):
    """One run of the study (worker side): the paper's controller ``name`` with eta ``e`` on the
    shipped sampled plan ``js`` of duration ``T``; returns the study row (see overconstraint_study).
    ``robot``: the robot, or (its description path, its backend choice) (a worker loads it once)."""
    robot = cached_robot(*robot) if isinstance(robot, tuple) else robot
    ref = Reference.from_joint_trajectory(js)
    ctrl = make_controller(name, robot, ref, demo_config(robot, eta=e), q0=js.q[0])
    res = simulate(robot, ctrl, js, config=plant, targets=PAPER_TARGETS(T))
    s = res.summary(res.meta["targets"])
    return {"duration_s": T, "crossing_speed_m_s": speed, "passive_friction_mu": mu, "closure_stiffness": k or None,
            "controller": name, "eta": [float(v) for v in e] if name == "overconstraint_eta" else None,
            **{key: s.get(key) for key in STUDY_KEYS}}


def overconstraint_study(robot, *, durations=(0.8, 1.6, 2.4), eta_signs=(1, -1), frictions=(0.0, 0.2),
                         pin_radius=0.005, eta=PAPER_ETA, eta_scales=(1.0,), stiffnesses=(0.0,), damping_ratio=0.5,
                         progress=None, engine=None, base_plant=DEMO_PLANT):
    """Sweep (27) and (27) + (I - G) eta over eta's sign, the duration and passive friction.

    Returns a list of row dicts: duration, crossing speed, passive friction mu, controller,
    eta, crossed, plant_crossed, returned, max error (deg), max |tau|, saturated steps, peak
    internal force, estimator mode mismatch steps, max estimate error (m), failure.

    Every list is checked before the first run (InvalidInputError naming it): durations in
    [0.1, 600] s, frictions mu in [0, 10], stiffnesses k in [0, 1e12] N/m (0 = rigid),
    eta_scales and eta finite, eta_signs +1/-1, damping_ratio in [0, 100], pin_radius in (0, 1] m.

    The runs go to ``engine`` (a :class:`parallel_ctc.campaign.DaskEngine`, or by default an
    :class:`~parallel_ctc.campaign.InlineEngine` in this process): one plan per duration is
    computed here and shipped; the rows come back in the sweep's order whatever the engine,
    identical to a serial sweep. ``progress(row)`` is called as each run finishes.
    ``base_plant``: the plant settings each row modifies (default the demo plant; a
    ``parallel_ctc.mujoco_plant.MujocoConfig`` runs the study on MuJoCo).
    """

    def _list(name, values, lo, hi):
        arr = check_vector(name, values)
        if arr.size == 0:
            raise InvalidInputError(f"{name} is empty: give at least one value")
        for v in arr:
            check_in_range(name, float(v), lo, hi)
        return arr.tolist()

    durations = _list("durations", durations, 0.1, MAX_DURATION)
    frictions = _list("frictions", frictions, 0.0, 10.0)
    stiffnesses = _list("stiffnesses", stiffnesses, 0.0, 1e12)
    eta_scales = _list("eta_scales", eta_scales, -1e6, 1e6)
    eta = check_vector("eta", eta, robot.n)
    for sgn in check_vector("eta_signs", eta_signs):
        check_choice("eta_signs", float(sgn), (1.0, -1.0))
    damping_ratio = check_in_range("damping_ratio", damping_ratio, 0.0, 100.0)
    pin_radius = check_in_range("pin_radius", pin_radius, 0.0, 1.0, lo_open=True)
    if progress is not None and not callable(progress):
        raise InvalidInputError(f"progress must be a function of a row, got {type(progress).__name__}")
    if engine is not None and not all(hasattr(engine, a) for a in ("map", "share", "__enter__")):
        raise InvalidInputError(f"engine must be a DaskEngine or an InlineEngine (parallel_ctc.campaign), got "
                                f"{type(engine).__name__}")
    m_R = float(_REF["identified_model"]["m_R"]["value"])
    plans, tasks = [], []
    for T in durations:
        plan = paper_trajectory(robot, duration=T)
        js = plan.sample(np.arange(0.0, plan.trajectory.times[-1] + 1e-9, 1e-3))
        speed = float(abs(plan.info["crossing_velocity"][0][1]))
        plans.append(js)
        for mu, k in ((mu, k) for mu in frictions for k in stiffnesses):
            plant = replace(base_plant, passive_friction=mu, pin_radius=pin_radius,
                            closure_stiffness=(k or None), closure_damping=2 * damping_ratio * float(np.sqrt(k * m_R)))
            runs = [("overconstraint_free", (0.0, 0.0))] + [
                ("overconstraint_eta", tuple(ks * s * e for e in eta)) for ks in eta_scales for s in eta_signs]
            for name, e in runs:
                tasks.append((len(plans) - 1, (T, speed, mu, k, name, e, plant)))
    eng = engine if engine is not None else InlineEngine()
    rows = [None] * len(tasks)
    with eng:
        shipped = [eng.share(js) for js in plans]
        # in this process the robot itself; to a worker its description path (loaded once there)
        who = robot if isinstance(eng, InlineEngine) else (str(robot.yaml_path), robot.backend_choice)
        work = [((who, shipped[p], *args), {}) for p, args in tasks]
        for i, row, _, err in eng.map(_study_run, work):
            if row is None:  # lost twice on the engine: the row says so instead of disappearing
                T, speed, mu, k, name, e, _ = tasks[i][1]
                row = {"duration_s": T, "crossing_speed_m_s": speed, "passive_friction_mu": mu,
                       "closure_stiffness": k or None, "controller": name,
                       "eta": list(e) if name == "overconstraint_eta" else None,
                       **{key: None for key in STUDY_KEYS}, "crossed": False, "plant_crossed": False,
                       "returned": False, "failure": f"engine: {err}"}
            rows[i] = row
            if progress:
                progress(row)
    return rows


# ------------------------------------------------------------------------------ reference crossings of other robots
#: the reference file of a robot, in its folder of the robots directory
REFERENCE_FILE = "reference.yaml"
_REFERENCE_KEYS = {"robot": True, "title": True, "trajectory": True, "control": True, "plant": False,
                   "planner": False, "study": False}
_CONTROL_KEYS = ("period", "torque_limit", "eta", "omega", "platform_wrench")
_CONTROL_REQUIRED = ("period", "torque_limit", "eta", "omega")
_PLANT_KEYS = ("inertia_scale", "friction_scale", "dt", "passive_friction", "pin_radius")
#: planner limit checks a reference file may waive (``planner: {waive_limits: [...]}``)
WAIVABLE_LIMITS = ("position",)


def reference_robots() -> list:
    """Names of the built-in robots that ship a reference crossing (``robots/<name>/reference.yaml``),
    sorted: the five-bar (the paper's experiment, :func:`paper_experiment`) and the robots of
    :func:`load_reference`."""

    return sorted(p.parent.name for p in robots_dir().glob(f"*/{REFERENCE_FILE}"))


@dataclass(frozen=True)
class ReferenceCrossing:
    """A robot's reference crossing, read from ``robots/<robot>/reference.yaml`` by :func:`load_reference`.

    ``waypoints``: ((t s, x (n,) m/rad, kind), ...) of the trajectory file it names
    (docs/trajectory-format.md), planned with ``criterion``; ``plant``: the simulated true robot
    (model errors, friction, saturation at ``torque_limit``, N or N m by actuator type, with
    ``control_period`` s); ``eta`` (n,) the overconstraint of (27) + (I - G) eta (N or N m);
    ``omega`` rad/s the PD bandwidth (kp = omega^2, kv = 2 omega, eq. 19); ``platform_wrench``
    the simplified models' platform term (``"drop"``: the paper's (21)/(25); ``"keep"``: + J^{T+}_g
    w_p, eq. 13; :class:`~parallel_ctc.control.ControllerConfig`); ``waive_limits``:
    planner limit checks not applied (``"position"``: the URDF joint position limits, which the
    crossing exceeds; velocities and efforts are still checked); ``durations`` (s): the
    crossing-time study of docs/experiments.md.
    """

    robot: str
    title: str
    path: Path
    trajectory_path: Path
    waypoints: tuple
    criterion: str
    control_period: float
    torque_limit: tuple
    eta: tuple
    omega: float
    plant: PlantConfig
    waive_limits: tuple = ()
    durations: tuple = ()
    platform_wrench: str = "drop"

    @property
    def duration(self) -> float:
        """The trajectory file's own duration (s): the time of its last waypoint."""
        return float(self.waypoints[-1][0])

    def waypoints_at(self, duration=None) -> list:
        """The waypoints with every time scaled so that the trajectory lasts ``duration`` s
        (default its own): a longer duration crosses the singularity more slowly."""
        s = 1.0 if duration is None else float(duration) / self.duration
        return [(float(t) * s, list(x), kind) for t, x, kind in self.waypoints]

    def targets(self, duration=None) -> list:
        """(t s, x) of the rest waypoints: the points the platform must reach (``returned``)."""
        return [(t, x) for t, x, kind in self.waypoints_at(duration) if kind == "rest"]


def _mapping(where, spec, keys, required=()):

    if not isinstance(spec, dict):
        raise DescriptionError(f"{where} must be a mapping, got {bounded_repr(spec)}")
    bad = [k for k in spec if k not in keys]
    if bad:
        raise DescriptionError(f"{where}: unknown key {bounded_repr(bad[0])}; valid keys: {', '.join(keys)}")
    missing = [k for k in required if k not in spec]
    if missing:
        raise DescriptionError(f"{where} has no '{missing[0]}' (keys: {', '.join(required)})")
    return spec


def load_reference(name) -> ReferenceCrossing:
    """The reference crossing of the built-in robot ``name`` (``robots/<name>/reference.yaml``).

    The file names its robot, a title, a trajectory file beside it (``trajectory``,
    docs/trajectory-format.md), ``control`` (``period`` s, ``torque_limit`` N or N m per actuator,
    ``eta`` per actuator, ``omega`` rad/s, optionally ``platform_wrench``: ``drop`` (default) or
    ``keep``), optionally ``plant`` (``inertia_scale``,
    ``friction_scale``, ``dt`` s, ``passive_friction`` mu and ``pin_radius`` m: the simulated true
    robot, as :class:`~parallel_ctc.simulation.PlantConfig`), ``planner`` (``waive_limits``, a
    subset of :data:`WAIVABLE_LIMITS`) and ``study`` (``durations`` s). Read with the package's strict
    YAML reader; a missing or unknown key, a wrong length or a value out of range is a
    :class:`~parallel_ctc.errors.DescriptionError` naming the file and the key. A name without a
    reference file is an :class:`~parallel_ctc.errors.InvalidInputError` listing those that have one.
    The five-bar's file is the paper's reference instance: run it with :func:`paper_experiment`.
    """

    have = reference_robots()
    if not isinstance(name, str) or name not in have:
        raise InvalidInputError(f"robot {bounded_repr(name)} has no reference crossing; robots with one: {', '.join(have)}")
    if name == "fivebar":
        raise InvalidInputError("the five-bar's reference is the paper's experiment: run it with "
                                "parallel_ctc.experiments.paper_experiment (parallel-ctc demo fivebar)")
    path = robots_dir() / name / REFERENCE_FILE
    where = f"reference file '{name}/{REFERENCE_FILE}'"
    spec = _mapping(where, read_yaml(path, label=where, what="reference file", doc="docs/experiments.md"),
                    tuple(_REFERENCE_KEYS), [k for k, req in _REFERENCE_KEYS.items() if req])
    if spec["robot"] != name:
        raise DescriptionError(f"{where}: robot is {bounded_repr(spec['robot'])}, expected '{name}' (its folder)")
    traj_path, wps, criterion = _reference_waypoints(where, path, name, spec["trajectory"])
    period, limit, eta, omega, platform_wrench = _reference_control(where, spec["control"])
    pl = _mapping(f"{where}: plant", spec.get("plant") or {}, _PLANT_KEYS)
    try:
        plant = PlantConfig(control_period=period, torque_limit=tuple(limit.tolist()),
                            **{k: float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v
                               for k, v in pl.items()})
    except InvalidInputError as exc:
        raise DescriptionError(f"{where}: plant: {exc}") from None
    planner = _mapping(f"{where}: planner", spec.get("planner") or {}, ("waive_limits",))
    waived = planner.get("waive_limits", [])
    if not isinstance(waived, list) or any(w not in WAIVABLE_LIMITS for w in waived):
        raise DescriptionError(f"{where}: planner.waive_limits must be a list of {', '.join(WAIVABLE_LIMITS)}, "
                               f"got {bounded_repr(waived)}")
    study = _mapping(f"{where}: study", spec.get("study") or {}, ("durations",))
    durations = tuple(_num(where, "study.durations", v, 0.1, 600.0)
                      for v in _vec(where, "study.durations", study.get("durations", [])))
    return ReferenceCrossing(robot=name, title=str(spec["title"]), path=path, trajectory_path=traj_path,
                             waypoints=tuple(wps), criterion=criterion, control_period=period,
                             torque_limit=tuple(limit.tolist()), eta=tuple(eta.tolist()), omega=omega, plant=plant,
                             waive_limits=tuple(waived), durations=durations, platform_wrench=platform_wrench)


def _vec(where, key, value, n=None):
    """check_vector on a key of a reference file (YAML numbers only: no boolean, no quoted string), as a
    DescriptionError naming the file."""
    try:
        return yaml_vector(f"{where}: {key}", value, n)
    except InvalidInputError as exc:
        raise DescriptionError(str(exc)) from None


def _num(where, key, value, lo, hi, lo_open=False):
    """check_in_range on a key of a reference file, as a DescriptionError naming the file."""
    try:
        return check_in_range(f"{where}: {key}", value, lo, hi, lo_open=lo_open)
    except InvalidInputError as exc:
        raise DescriptionError(str(exc)) from None


def _reference_waypoints(where, path, name, traj_name):
    """(the trajectory file's path, its waypoints (t, x, kind), its criterion) of a reference file."""
    if not isinstance(traj_name, str) or "/" in traj_name or "\\" in traj_name or not traj_name.endswith(".yaml"):
        raise DescriptionError(f"{where}: trajectory must name a .yaml trajectory file beside it, got {bounded_repr(traj_name)}")
    traj_path = path.parent / traj_name
    tw = f"trajectory file '{name}/{traj_name}'"
    traj = _mapping(tw, read_yaml(traj_path, label=tw, what="trajectory file", doc="docs/trajectory-format.md"),
                    ("criterion", "waypoints"), ("waypoints",))
    raw = traj["waypoints"]
    if not isinstance(raw, list) or len(raw) < 2:
        raise DescriptionError(f"{tw}: 'waypoints' must be a list of at least 2 waypoints, got {bounded_repr(raw)}")
    wps = []
    for k, w in enumerate(raw, 1):
        w = _mapping(f"{tw}, waypoint #{k}", w, ("t", "x", "kind"), ("t", "x"))
        wps.append((_num(tw, f"waypoint #{k} t", w["t"], 0.0, 600.0), _vec(tw, f"waypoint #{k} x", w["x"]).tolist(),
                    w.get("kind", "rest")))  # plan_crossing checks the order, the kinds and the lengths
    return traj_path, wps, traj.get("criterion", "auto")


def _reference_control(where, control):
    """(period s, torque_limit (n,), eta (n,), omega rad/s, platform_wrench) of a reference file's ``control``."""
    ctl = _mapping(f"{where}: control", control, _CONTROL_KEYS, _CONTROL_REQUIRED)
    period = _num(where, "control.period", ctl["period"], 1e-5, 0.1, lo_open=True)
    limit = _vec(where, "control.torque_limit", ctl["torque_limit"])
    if not np.all(limit > 0):
        raise DescriptionError(f"{where}: control.torque_limit must be > 0 for every actuator, got {limit.tolist()}")
    eta = _vec(where, "control.eta", ctl["eta"], len(limit))
    omega = _num(where, "control.omega", ctl["omega"], 0.0, 1e4, lo_open=True)
    platform_wrench = ctl.get("platform_wrench", "drop")
    if not (isinstance(platform_wrench, str) and platform_wrench in PLATFORM_WRENCH):
        raise DescriptionError(f"{where}: control.platform_wrench is {bounded_repr(platform_wrench)}; expected one of "
                               f"{', '.join(repr(v) for v in PLATFORM_WRENCH)} (the simplified models (21)/(25) "
                               "as the paper, or + J^{T+}_g w_p, eq. 13)")
    return period, limit, eta, omega, platform_wrench


def reference_plan(robot, ref: ReferenceCrossing, duration=None, data=None):
    """Plan ``ref``'s crossing on ``robot`` (:func:`~parallel_ctc.planning.plan_crossing`), its
    times scaled to ``duration`` s (default the file's own).

    The planner verifies its own output (crossings, criterion (9) at the crossings, corridor,
    limits) and refuses it with a :class:`~parallel_ctc.errors.PlanningError`. A limit the file
    waives (``planner.waive_limits``, e.g. the joint position limits) is reported in
    ``plan.info["limits"]`` and ``plan.info["waived_limits"]`` but does not refuse the plan.
    """

    if duration is not None:
        duration = check_in_range("duration", duration, 0.1, MAX_DURATION, fix=f"the reference lasts {ref.duration:g} s")
    wps = ref.waypoints_at(duration)
    checked = [k for k in LIMITS if k not in ref.waive_limits]
    return plan_crossing(robot, wps, criterion=ref.criterion, data=data, check_limits=checked or False)


def reference_config(robot, ref: ReferenceCrossing, platform_wrench=None) -> ControllerConfig:
    """The controllers' config of ``ref``: kp = omega^2, kv = 2 omega (eq. 19) at ``ref.omega``,
    ``ref.eta`` (N or N m), the saturation flagged at ``ref.torque_limit`` and the platform term
    ``platform_wrench`` (default ``ref.platform_wrench``: the file's ``control.platform_wrench``)."""
    return ControllerConfig.critically_damped(robot.n, ref.omega, eta=tuple(ref.eta),
                                              torque_limit=tuple(ref.torque_limit),
                                              platform_wrench=ref.platform_wrench if platform_wrench is None
                                              else platform_wrench)


def reference_experiment(robot, ref: ReferenceCrossing, *, controllers=None, duration=None, plant=None, config=None,
                         plan=None, reference=None, progress=None, model=None):
    """Run the controllers on ``ref``'s crossing, as :func:`paper_experiment` does for the five-bar:
    returns (plan, sampled plan, {name: SimulationResult}).

    ``plant`` defaults to ``ref.plant`` (model errors, friction, saturation at the actuator
    limits); ``config`` to :func:`reference_config` (gains critically damped at ``ref.omega``,
    ``ref.eta``, the saturation ``ref.torque_limit``, ``ref.platform_wrench``); the targets of
    ``returned`` are the rest waypoints. ``model``: as in :func:`paper_experiment`."""
    ctrl_robot = check_model(robot, model)
    plant = plant or ref.plant
    plan = plan or reference_plan(robot, ref, duration)
    T = float(plan.trajectory.times[-1])
    js = reference or plan.sample(np.arange(0.0, T + 1e-9, plant.control_period))
    cfg = config or reference_config(robot, ref)
    targets = [(float(w.t), np.asarray(w.x).tolist()) for w in plan.waypoints if w.kind == "rest"]
    out = {}
    for name in controllers or list(CONTROLLERS):
        ctrl = make_controller(name, ctrl_robot, Reference.from_joint_trajectory(js), cfg, q0=js.q[0])
        out[name] = simulate(robot, ctrl, js, config=plant, targets=targets, progress=progress)
    return plan, js, out
