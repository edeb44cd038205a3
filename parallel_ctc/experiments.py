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
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .control import CONTROLLERS, ControllerConfig, Reference, make_controller
from .errors import InvalidInputError
from .planning import paper_trajectory
from .simulation import PlantConfig, simulate

__all__ = ["DEMO_PLANT", "demo_config", "paper_experiment", "overconstraint_study", "PAPER_TARGETS", "STUDY_KEYS"]

from .paper import PAPER_ETA, PAPER_TARGETS, REFERENCE as _REF
#: the documented demo plant (see the module docstring)
DEMO_PLANT = PlantConfig(inertia_scale=1.05, friction_scale=0.90, control_period=float(_REF["control"]["period"]),
                         torque_limit=tuple(_REF["control"]["torque_limit"]))


def demo_config(robot, omega=40.0, eta=PAPER_ETA) -> ControllerConfig:
    return ControllerConfig.critically_damped(robot.n, omega, eta=tuple(eta),
                                              torque_limit=None if robot.actuator_limits is None else tuple(robot.actuator_limits))


def paper_experiment(robot, *, controllers=None, duration=0.8, plant=DEMO_PLANT, config=None, eta=PAPER_ETA,
                     plan=None, reference=None, progress=None):
    """Run the controllers on the paper's trajectory; returns (plan, reference, {name: SimulationResult}).

    ``progress``: passed to every :func:`~parallel_ctc.simulation.simulate` (control periods)."""
    plan = plan or paper_trajectory(robot, duration=duration)
    js = reference or plan.sample(np.arange(0.0, plan.trajectory.times[-1] + 1e-9, plant.control_period))
    ref = Reference.from_joint_trajectory(js)
    cfg = config or demo_config(robot, eta=eta)
    out = {}
    for name in controllers or list(CONTROLLERS):
        ctrl = make_controller(name, robot, ref, cfg, q0=js.q[0])
        out[name] = simulate(robot, ctrl, js, config=plant, targets=PAPER_TARGETS(duration), progress=progress)
    return plan, js, out


#: the summary keys a study row carries (after its settings)
STUDY_KEYS = ("crossed", "plant_crossed", "returned", "assembly_modes", "max_error_deg", "max_torque", "saturated_steps",
              "peak_internal_force", "estimator_mode_mismatch_steps", "max_estimate_error", "failure")


def _study_run(robot, js, T, speed, mu, k, name, e, plant):
    """One run of the study (worker side): the paper's controller ``name`` with eta ``e`` on the
    shipped sampled plan ``js`` of duration ``T``; returns the study row (see overconstraint_study).
    ``robot``: the robot, or its description path (a worker loads it once)."""
    from .campaign import cached_robot

    robot = cached_robot(robot) if isinstance(robot, str) else robot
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
    from .campaign import InlineEngine
    from .planning import MAX_DURATION
    from .validation import check_choice, check_in_range, check_vector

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
        who = robot if isinstance(eng, InlineEngine) else str(robot.yaml_path)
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
