"""Validation of the dynamic identification on simulated robots (issue 21): prints the figures.

    python scripts/identification_validation.py [--robots fivebar,3rrr,gough_stewart] [--duration 10]

Per robot: a true robot (the plant with every body's mass and inertia and every motor's friction
scaled by its own factor in [0.7, 1.3], 16-bit encoders (per motor turn; a 10 mm screw lead on the
6-UPS's prismatic actuators), 1 % torque noise;
identification.simulated), an identification log along an optimised excitation
(plan_excitation, seed 0) and a validation log along another one (seed 1), both tracked by the
computed-torque controller on the nominal model at 1 kHz. Printed:

- the base parameters: estimate, true value (the base combination of the true model), %sigma and
  z = (estimate - true) / sigma; how many are within 3 sigma; for the plain IDIM-WLS and for the
  essential parameters (``--essential``, %sigma <= 10 %: the others fixed at their nominal values);
- the validation torque error per joint, relative RMS (%): the identified model's torque against the
  true model's at the validation log's states (the parameters' error alone); the identified model
  against the true applied torque (filtered alike; the noise-free log) on the equations of moving
  joints and on every sample (where a joint sticks the friction is static: no model of the form
  fs sign(qd) predicts it), with the true parameters' figure beside it (the floor the encoder
  processing puts under that comparison); and against the noisy log;
- the controller (27) (overconstraint_free) on the identified model (written as URDF + YAML and
  loaded back) on the robot's reference crossing (the five-bar: the paper's experiment), the true
  robot as the plant: whether it crosses and returns (the planned assembly-mode sequence), its
  maximum tracking error, and the same for the nominal model (the essential-parameter model is the
  one written);
- the identification time (s).
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

import parallel_ctc as pc
from parallel_ctc.experiments import load_reference, reference_config, reference_plan, reference_robots
from parallel_ctc.identification import FilterConfig, identify, plan_excitation, validate, write_identified
from parallel_ctc.identification.simulated import simulated_log, true_plant_config, true_robot
from parallel_ctc.identification.regressor import parameter_set
from parallel_ctc.logs import log_from_result
from parallel_ctc.simulation import PlantConfig

EXCITATION = {  # duration per period (s), waypoints per period, optimiser budget
    "fivebar": (1.0, 4, 150),
    "3rrr": (1.0, 4, 150),
    "gough_stewart": (2.0, 3, 80),
    "delta": (1.0, 3, 100),
}
#: the filter's cut-off (Hz) per robot: the default 50 Hz except the delta, whose 16-bit encoders
#: differentiated twice at 50 Hz biased its 40 base parameters (22 within 3 sigma; 40 at 20 Hz)
CUTOFF = {"delta": 20.0}


def _crossing(robot_ctrl, robot_true, name):
    """(crossed and returned, max error, modes) of (27) on robot_ctrl's model, the true robot as the plant."""
    if name == "fivebar":
        plan = pc.paper_trajectory(robot_ctrl)
        js = plan.sample(np.arange(0.0, 0.8 + 1e-9, 1e-3))
        cfg = pc.ControllerConfig.critically_damped(robot_ctrl.n, omega=40.0)
        planned = [-1, 1, -1]
    else:
        ref = load_reference(name)
        plan = reference_plan(robot_ctrl, ref)
        js = plan.sample(np.arange(0.0, plan.trajectory.times[-1] + 1e-9, ref.control_period))
        cfg = reference_config(robot_ctrl, ref)
        planned = None
    ctrl = pc.make_controller("overconstraint_free", robot_ctrl, pc.Reference.from_joint_trajectory(js), cfg)
    plant = PlantConfig(inertia_scale=1.0, friction_scale=1.0)
    res = pc.simulate(robot_true, ctrl, js, config=plant)
    s = res.summary()
    modes = list(s["assembly_modes"])
    ok = bool(s["crossed"]) and res.failure is None and (planned is None or modes == planned)
    return ok, float(s["max_error"]), s["max_error_unit"], modes


def _report(name, ident, beta_true, label):
    base, est = ident.base, ident.estimate
    free = est.free
    sigma = est.rel_std / 100.0 * np.abs(est.beta)
    z = np.where(free, (est.beta - beta_true) / np.where(free, sigma, 1.0), np.nan)
    print(f"-- {label}: samples used {est.n_samples} of {est.n_total} (Type-2 band {est.excluded_singular}, "
          f"slow {est.excluded_slow}); {int(free.sum())} of {base.rank} base parameters identified")
    print(f"  {'base parameter':48s} {'estimate':>12s} {'true':>12s} {'%sigma':>8s} {'z':>7s}")
    for nm, b, bt, rs, zz, f in zip(base.names, est.beta, beta_true, est.rel_std, z, free):
        nm = nm if len(nm) <= 48 else nm[:45] + "..."
        tail = f"{rs:8.3g} {zz:7.2f}" if f else f"{'fixed':>8s} {'':>7s}"
        print(f"  {nm:48s} {b:12.5g} {bt:12.5g} {tail}")
    within = int(np.sum(np.abs(z[free]) <= 3.0))
    print(f"within 3 sigma: {within} of {int(free.sum())} identified (max |z| {np.nanmax(np.abs(z)):.2f})")
    return within, int(free.sum())


def run(name, duration, seed=0, essential=10.0):
    robot = pc.load_robot(name)
    period, n_wp, budget = EXCITATION[name]
    cfg = true_plant_config(robot, spread=0.3, bits=16, seed=seed)
    truth = true_robot(robot, cfg)
    t0 = time.time()
    ex_id = plan_excitation(robot, duration=duration, period=period, n_waypoints=n_wp, max_evaluations=budget, seed=0)
    ex_va = plan_excitation(robot, duration=duration, period=period, n_waypoints=n_wp, max_evaluations=budget, seed=1,
                            base=ex_id.base)
    t_plan = time.time() - t0
    ts = np.arange(0.0, duration + 1e-9, 1e-3)
    log_id, res_id = simulated_log(robot, ex_id.plan.sample(ts), cfg, seed=seed)
    log_va, res_va = simulated_log(robot, ex_va.plan.sample(ts), cfg, seed=seed + 1)
    for res in (res_id, res_va):
        if res.failure:
            raise SystemExit(f"{name}: the excitation run failed: {res.failure}")
    t0 = time.time()
    fc = FilterConfig(cutoff=CUTOFF.get(name, 50.0))
    plain = identify(robot, log_id, validation_log=log_va, config=fc)
    t_ident = time.time() - t0
    ident = identify(robot, log_id, validation_log=log_va, essential=essential, config=fc)
    beta_true = plain.base.from_standard(parameter_set(truth).nominal)
    print(f"\n== {name}: {plain.base.rank} base parameters of {plain.base.params.size} standard; excitation cond "
          f"{ex_id.initial_condition_number:.3g} -> {ex_id.condition_number:.3g} (planned in {t_plan:.1f} s); "
          f"log cond {plain.condition_number:.3g}; identification {t_ident:.1f} s for {duration:g} s at 1 kHz "
          f"(cut-off {fc.cutoff:g} Hz)")
    results = {}
    for label, idt in (("IDIM-WLS, every base parameter", plain), (f"essential parameters (%sigma <= {essential:g})", ident)):
        within, count = _report(name, idt, beta_true, label)
        clean = validate(robot, idt.base, idt.estimate.beta, log_from_result(robot, res_va), config=fc)
        ref = validate(robot, idt.base, beta_true, log_from_result(robot, res_va), config=fc)
        model_err = 100.0 * np.sqrt(np.mean((clean.predicted - ref.predicted) ** 2, axis=0)) / np.sqrt(
            np.mean(ref.predicted ** 2, axis=0))
        print("validation: identified vs true model's torque on the validation states (RMS %): "
              + ", ".join(f"{j} {v:.2f}" for j, v in zip(robot.actuated_joints, model_err))
              + "; the true parameters vs the measured true torque (moving joints, the processing floor): "
              + ", ".join(f"{v:.2f}" for v in ref.relative_rms_moving))
        print("validation torque error vs the true torque (RMS %), every sample: "
              + ", ".join(f"{j} {v:.2f}" for j, v in zip(robot.actuated_joints, clean.relative_rms))
              + "; the joints moving (the slow-joint rule): "
              + ", ".join(f"{v:.2f}" for v in clean.relative_rms_moving)
              + "; vs the noisy log, every sample: " + ", ".join(f"{v:.2f}" for v in idt.validation.relative_rms))
        results[label] = (within, count, model_err, clean.relative_rms_moving)
    base, est = ident.base, ident.estimate
    if name != "fivebar" and name not in reference_robots():
        print(f"controller (27): robot '{name}' has no reference crossing (robots/<name>/reference.yaml): not run")
        return dict(robot=name, results=results, crossed_identified=None, time=t_ident)
    with tempfile.TemporaryDirectory() as d:
        _, yaml = write_identified(robot, base.params, est.pi, d)  # a negative friction written as 0
        robot_id = pc.load_robot(yaml)
        ok_id, err_id, unit, modes_id = _crossing(robot_id, truth, name)
    ok_nom, err_nom, _, modes_nom = _crossing(robot, truth, name)
    print(f"controller (27) on the identified model: crossed and returned {ok_id} (modes {modes_id}), max error "
          f"{err_id:.4g} {unit}; on the nominal model: {ok_nom} (modes {modes_nom}), max error {err_nom:.4g} {unit}")
    return dict(robot=name, results=results, crossed_identified=ok_id, time=t_ident)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="fivebar,3rrr,gough_stewart")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--essential", type=float, default=10.0, help="%%sigma threshold of the essential parameters")
    args = ap.parse_args(argv)
    for name in args.robots.split(","):
        run(name.strip(), args.duration, args.seed, args.essential)


if __name__ == "__main__":
    main()
