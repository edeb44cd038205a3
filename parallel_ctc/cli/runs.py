"""Commands that run closed-loop experiments: demo, simulate, study."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..errors import InvalidInputError
from ..planning import MAX_DURATION
from ..trajectory_file import load_trajectory_file
from .common import (EXIT_OK, EXIT_RUN_FAILED, _print_json, add_plant_choice, add_platform_wrench_arg, arg_number, check_output_dir, check_output_file, command,
                     publish, select_plant, staging)

RUN_KEYS = ("controller", "crossed", "returned", "assembly_modes", "max_error_deg", "max_torque",
            "saturated_steps", "peak_internal_force")
#: extra keys of each ``demo --json`` run: the error in SI with its unit, the effort unit, the plan check
DEMO_EXTRA_KEYS = ("followed_plan", "plant_crossed", "desired_assembly_modes", "max_error", "max_error_unit",
                   "max_commanded_torque", "effort_unit", "saturated_time_s")
#: columns of the demo table (the five-bar: revolute actuators, so deg and N m)
DEMO_COLUMNS = ("controller", "followed_plan", "crossed", "returned", "assembly_modes", "max_error_deg", "max_torque",
                "max_commanded_torque", "saturated_steps", "saturated_time_s", "peak_internal_force")
#: table headers with units (keys not listed are shown as they are)
HEADERS = {"max_error_deg": "max_error[deg]", "max_torque": "max_torque[N m]",
           "max_commanded_torque": "max_commanded[N m]", "saturated_time_s": "saturated_time[s]",
           "peak_internal_force": "peak_internal_force[N]", "duration_s": "duration[s]",
           "crossing_speed_m_s": "crossing_speed[m/s]", "closure_stiffness": "closure_stiffness[N/m]",
           "eta": "eta[N m]"}
#: what the outcome columns of the demo table mean (printed under it)
DEMO_LEGEND = (
    "followed_plan: the plant went through the planned assembly-mode sequence {planned} and the run did not stop;\n"
    "crossed: followed_plan and the controller's estimated assembly mode agreed with the plant's outside the\n"
    "  singular band (a run blocked after one crossing, modes [-1, 1], has followed_plan False, so crossed False);\n"
    "returned: crossed and every rest point (Pf, P0) reached within 2 mm; saturated_time: time at the +-8 N m limits.")


def _table(rows, keys, fmt=None, headers=None) -> str:
    fmt = fmt or {}
    headers = HEADERS if headers is None else headers
    cells = [[headers.get(k, str(k)) for k in keys]]
    for r in rows:
        line = []
        for k in keys:
            v = r.get(k)
            if isinstance(v, float):
                line.append(fmt.get(k, "{:.3g}").format(v))
            else:
                line.append(str(v))
        cells.append(line)
    w = [max(len(c[i]) for c in cells) for i in range(len(keys))]
    return "\n".join("  ".join(c[i].ljust(w[i]) for i in range(len(keys))) for c in cells)


def _write_outputs(robot, results, plan, out: Path, html=True, allow_external_meshes=False):
    """Plots (.png), logs (.npz + .json) and HTML pages of ``results`` into ``out``.

    Everything is first written into a staging folder inside ``out`` and then moved
    into place file by file with ``os.replace``, so a failure while producing them
    leaves the previous files untouched. Returns every file written.
    """
    with staging(out) as stage:
        _produce_outputs(robot, results, stage, html=html, allow_external_meshes=allow_external_meshes)
        return publish(stage, Path(out))


def _produce_outputs(robot, results, out: Path, html=True, allow_external_meshes=False):
    from ..viz.plots import plot_overlay, plot_workspace

    for name, res in results.items():
        res.plot(out / f"{name}.png", title=f"{robot.name}, {name}: torques and tracking errors")
        res.save(out / f"{name}.npz")  # writes {name}.npz and {name}.json
    if robot.n >= 2 and not robot.free_flyer:
        from ..errors import ParallelCtcError
        from ..viz.locus import _cached_locus

        try:  # the Type-2 locus of the workspace slice through the start pose (world x, y)
            locus = [seg[:, :2] for seg in _cached_locus(robot, robot.platform_coordinates(next(iter(results.values())).q[0]), 61)]
        except ParallelCtcError:  # no workspace box in the closure file: no locus drawn
            locus = None
        plot_workspace(robot, list(results.values()), out / "workspace.png", locus=locus)
    if len(results) > 1:  # the controllers on one figure, to compare them
        plot_overlay(list(results.values()), out / "overlay.png")
    if html:
        try:
            from ..viz import write_demo_page

            key = "overconstraint_free" if "overconstraint_free" in results else next(iter(results))
            ext = dict(allow_external_meshes=allow_external_meshes)
            write_demo_page(out, results[key], robot=robot, **ext)  # crossing.html
            if len(results) > 1:  # one page per controller, to compare them in the browser
                for name, res in results.items():
                    if len(res.time):
                        write_demo_page(out, res, robot=robot, name=f"crossing_{name}.html", **ext)
        except ImportError as exc:
            print(f"note: no HTML page ({exc})", file=sys.stderr)


def _note_long_run(duration: float, runs: int = 1, label: str = "simulate", control_period: float = 1e-3, *,
                   with_progress: bool = True):
    """For a long simulation (more than 10 s of simulated time in all; about 0.5-1.5 s of computing per
    simulated second): a line on stderr before it, and a :class:`~parallel_ctc.progress.Progress` over its
    control periods (a bar on a terminal, a line every 10 s otherwise). None for a short one."""
    if duration * runs <= 10.0:
        return None
    from ..progress import Progress

    print(f"note: simulating {runs} x {duration:g} s at a {control_period * 1e3:g} ms control period; this takes "
          "minutes (Ctrl-C stops it)", file=sys.stderr, flush=True)
    if not with_progress:  # the caller reports progress by runs
        return None
    periods = int(round(duration / control_period)) + 1
    return Progress(runs * periods, label, unit="period")


# ------------------------------------------------------------------------------ demo
#: the paper trajectory's duration (s): below 0.1 s the accelerations are meaningless for any motor
DURATION = arg_number("--duration", 0.1, MAX_DURATION)


def add_plant_args(p):
    """The plant options shared by demo and simulate (ranges as in PlantConfig)."""
    add_plant_choice(p)
    p.add_argument("--plant-friction", type=arg_number("--plant-friction", 0.0, 10.0), default=0.0,
                   help="passive-joint friction coefficient mu of the plant (mu r |F|), default 0 (rigid, frictionless joints)")
    p.add_argument("--pin-radius", type=arg_number("--pin-radius", 0.0, 1.0, lo_open=True), default=0.005,
                   help="joint pin radius r (m) of mu r |F|")
    p.add_argument("--closure-stiffness", type=arg_number("--closure-stiffness", 0.0, 1e12, lo_open=True), default=None,
                   help="elastic closures: stiffness k (N/m); default rigid")
    p.add_argument("--closure-damping", type=arg_number("--closure-damping", 0.0, 1e9), default=0.0,
                   help="damping c (N s/m) of the elastic closures")


class _Unset(float):
    """A default the user did not give: ``demo`` replaces it by the robot's reference value (the
    five-bar's is this value itself, so its runs and tables are unchanged)."""


def _setup_demo(p):
    from ..experiments import reference_robots

    p.add_argument("robot", choices=reference_robots(),
                   help="a robot with a reference crossing: fivebar (the paper's DexTAR experiment), gough_stewart "
                        "(6-UPS), delta (robots/<name>/reference.yaml)")
    p.add_argument("--json", action="store_true", help="print JSON (key 'runs', one entry per controller)")
    p.add_argument("--out", default=None, help="folder for the PNG plots, logs and the HTML page")
    p.add_argument("--model", default=None, metavar="FILE",
                   help="robot description the controllers compute with (e.g. identify's ROBOT_identified.yaml); "
                        "the plant stays the built-in robot")
    p.add_argument("--duration", type=DURATION, default=_Unset(0.8),
                   help="trajectory duration (s), default the paper's 0.8 for the five-bar, the reference file's for "
                        "the others (their times scaled)")
    add_platform_wrench_arg(p, default=None, default_text="the reference file's control.platform_wrench (keep on "
                                                         "gough_stewart and delta), auto on fivebar (there: drop, the paper)")
    add_plant_args(p)
    # passive-joint friction: default none on the five-bar, the reference file's plant on the others
    p.set_defaults(plant_friction=_Unset(0.0), pin_radius=_Unset(0.005))


@command("demo", "a reference crossing (the paper's DexTAR experiment, the 6-UPS, the Delta): four controllers "
                 "through the Type-2 singularity")(_setup_demo)
def _demo(args) -> int:
    if args.robot != "fivebar":
        return _demo_reference(args)
    from .. import load_robot
    from ..experiments import demo_config, paper_experiment

    from dataclasses import replace

    from ..experiments import DEMO_PLANT

    out = check_output_dir(args.out) if args.out else None  # before any simulation
    robot = load_robot("fivebar", backend=args.backend)
    model = _demo_model(args, robot)
    plant = select_plant(args, replace(DEMO_PLANT, passive_friction=args.plant_friction, pin_radius=args.pin_radius,
                                       closure_stiffness=args.closure_stiffness, closure_damping=args.closure_damping))
    progress = _note_long_run(args.duration, 4, "demo", plant.control_period)
    if not args.json:
        engine = ("MuJoCo (soft closures, solref " + " ".join(f"{v:g}" for v in plant.solref) + f", {plant.integrator})"
                  if args.plant == "mujoco" else "Pinocchio (rigid closures)")
        print("DexTAR five-bar (paper section 4): P0=(0, 0.15) -> Pf=(0, 0.02) -> P0 in "
              f"{args.duration} s, Type-2 crossings at 3/8 and 5/8 of it; plant: {engine}, inertia +5 %, friction -10 %, "
              f"saturation +-8 N m, {plant.dt * 1e3:g} ms step, 1 ms control"
              + (f", passive-joint friction mu={args.plant_friction} r={args.pin_radius} m" if args.plant_friction else "")
              + (f", elastic closures k={args.closure_stiffness:g} N/m c={args.closure_damping:g} N s/m" if args.closure_stiffness else ""))
    config = None if args.platform_wrench is None else replace(demo_config(robot), platform_wrench=args.platform_wrench)
    plan, js, results = paper_experiment(robot, duration=args.duration, plant=plant, config=config, progress=progress,
                                         model=model)
    if progress is not None:
        progress.close()
    runs = _demo_rows(results, lambda s: {"reached_Pf_and_P0": s["reached_targets"], "failure": s["failure"]})
    files = _write_outputs(robot, results, plan, out) if out is not None else []
    if args.json:
        c0 = crossing_info(robot, plan)[0]
        _print_json({"robot": robot.name, "crossing_point": plan.info["crossing_points"][0],
                     "crossing_velocity": c0["velocity"], "crossing_speed_m_s": c0["speed_m_s"],
                     **peak_keys(plan.info), "runs": runs, "files": [str(f) for f in files]})
        return 0
    from .. import analyze, inverse_geometry

    data = robot.create_data()
    rep = analyze(robot, data, inverse_geometry(robot, data, plan.info["crossing_points"][0]))
    print(robot.summary())
    print(f"Type-2 point on the path: {_coords(plan.info['crossing_points'][0])} m, singularity {rep.singularity}, "
          f"t_s = {np.round(rep.t_s, 6).tolist()}, rank loss {rep.rank_loss}")
    for line in crossing_lines(robot, plan):
        print(line)
    print(f"peak platform acceleration {plan.info['peak_acceleration']:.1f} m/s^2")
    print(_table(runs, list(DEMO_COLUMNS)))
    print(DEMO_LEGEND.format(planned=runs[0]["desired_assembly_modes"] if runs else "[]"))
    for f in files:
        print(f"wrote {f}")
    return 0


#: columns of the demo table of a robot with a reference file (the error in deg or mm by actuator type)
REFERENCE_COLUMNS = ("controller", "followed_plan", "crossed", "returned", "assembly_modes", "mode_mismatch_steps",
                     "max_error_table", "max_torque", "max_commanded_torque", "saturated_steps", "saturated_time_s",
                     "peak_internal_force")


#: the legend of that table
REFERENCE_LEGEND = (
    "followed_plan: the plant went through the planned assembly-mode sequence {planned} and the run did not stop;\n"
    "crossed: followed_plan and the controller's estimated assembly mode agreed with the plant's outside the\n"
    "  singular band (mode_mismatch: control periods where they disagreed there); returned: crossed and every\n"
    "  rest waypoint reached within 2 mm and 2 mrad (positions and angles tested apart);\n"
    "saturated_time: time at the {limit} actuator limits; peak_internal_force: largest overconstraint force\n"
    "  in the closures while |delta| < eps.")


def reference_headers(effort_unit: str, error_unit: str) -> dict:
    """Headers of :data:`REFERENCE_COLUMNS` with the units of the robot's actuators."""
    shown = {"rad": "deg", "m": "mm"}.get(error_unit, error_unit)
    return HEADERS | {"max_error_table": f"max_error[{shown}]", "max_torque": f"max_torque[{effort_unit}]",
                      "max_commanded_torque": f"max_commanded[{effort_unit}]", "mode_mismatch_steps": "mode_mismatch"}


def _demo_model(args, robot):
    """``--model FILE`` loaded and checked to describe ``robot`` (experiments.check_model), or None."""
    if args.model is None:
        return None
    from .. import load_robot
    from ..experiments import check_model

    model = check_model(robot, load_robot(args.model, backend=args.backend))
    if not args.json:
        print(f"controllers compute with the model of '{args.model}' ({model.name}); the plant is the built-in "
              f"'{robot.name}'", flush=True)
    return model


def _print_reference_header(args, ref, robot, plant, duration, mu, r_pin) -> None:
    """The line ``demo`` prints before a reference crossing: the file, the plant, the saturation, eta."""
    unit = _effort_unit(robot)
    engine = ("MuJoCo (soft closures, solref " + " ".join(f"{v:g}" for v in plant.solref) + f", {plant.integrator})"
              if args.plant == "mujoco" else "Pinocchio (rigid closures)")
    lim = sorted(set(ref.torque_limit))
    print(f"{ref.title}; {duration:g} s (reference file {args.robot}/{ref.path.name}, trajectory "
          f"{ref.trajectory_path.name}); plant: {engine}, inertia x{plant.inertia_scale:g}, friction x"
          f"{plant.friction_scale:g}, saturation +-{'/'.join(f'{v:g}' for v in lim)} {unit}, "
          f"{plant.dt * 1e3:g} ms step, {plant.control_period * 1e3:g} ms control"
          + (f", passive-joint friction mu={mu:g} r={r_pin:g} m" if mu else "")
          + (f", elastic closures k={args.closure_stiffness:g} N/m c={args.closure_damping:g} N s/m"
             if args.closure_stiffness else "")
          + f"; eta = {list(ref.eta)} {unit}, omega = {ref.omega:g} rad/s"
          + f", platform wrench {args.platform_wrench or ref.platform_wrench}", flush=True)


def _effort_unit(robot) -> str:
    """N m, N, or N m|N: the unit of the robot's actuator efforts."""
    return "N" if all(robot.actuated_is_prismatic) else ("N m" if not any(robot.actuated_is_prismatic) else "N m|N")


def _demo_reference(args) -> int:
    """``demo ROBOT`` for a robot with a reference file (experiments.load_reference)."""
    from dataclasses import replace

    from .. import load_robot
    from ..experiments import load_reference, reference_experiment

    out = check_output_dir(args.out) if args.out else None  # before any simulation
    ref = load_reference(args.robot)
    robot = load_robot(args.robot, backend=args.backend)
    model = _demo_model(args, robot)
    duration = ref.duration if isinstance(args.duration, _Unset) else float(args.duration)
    mu = ref.plant.passive_friction if isinstance(args.plant_friction, _Unset) else float(args.plant_friction)
    r_pin = ref.plant.pin_radius if isinstance(args.pin_radius, _Unset) else float(args.pin_radius)
    plant = select_plant(args, replace(ref.plant, passive_friction=mu, pin_radius=r_pin,
                                       closure_stiffness=args.closure_stiffness, closure_damping=args.closure_damping))
    if not args.json:
        _print_reference_header(args, ref, robot, plant, duration, mu, r_pin)
    plan = None
    if not args.json:
        print("planning the crossing ...", flush=True)
    from ..experiments import reference_plan

    plan = reference_plan(robot, ref, duration)
    progress = _note_long_run(float(plan.trajectory.times[-1]), 4, "demo", plant.control_period)
    from ..experiments import reference_config

    config = reference_config(robot, ref, args.platform_wrench)
    plan, js, results = reference_experiment(robot, ref, plant=plant, plan=plan, config=config, progress=progress,
                                             model=model)
    if progress is not None:
        progress.close()
    runs = _demo_rows(results, lambda s: {
        "reached_targets": s["reached_targets"], "final_error_m": s["final_error_m"],
        "final_error_rad": s["final_error_rad"],
        "mode_mismatch_steps": s["estimator_mode_mismatch_steps"], "failure": s["failure"]})
    files = _write_outputs(robot, results, plan, out) if out is not None else []
    info = plan.info
    if args.json:
        _print_json({"robot": robot.name, "duration": float(plan.trajectory.times[-1]),
                     "crossings": crossing_info(robot, plan), **peak_keys(info),
                     "criterion_at_crossings": info.get("criterion_at_crossings"),
                     "locus_crossings": info.get("locus_crossings"), "runs": runs, "files": [str(f) for f in files]})
        return 0
    from .. import analyze, inverse_geometry

    data = robot.create_data()
    print(robot.summary())
    for x in info["crossing_points"]:
        rep = analyze(robot, data, inverse_geometry(robot, data, x))
        print(f"Type-2 point on the path: {_coords(x)}, singularity {rep.singularity}, "
              f"t_s = {np.round(rep.t_s, 6).tolist()}, rank loss {rep.rank_loss}")
    for line in crossing_lines(robot, plan):
        print(line)
    print(f"planned: {info.get('locus_crossings')} locus crossing(s), {peak_text(info)}"
          + "".join(f"; waived {v['limit']}: {v['value']:.4g} {v['unit']} at '{v['joint']}' against {v['bound']:.4g}"
                    for v in info.get("waived_limits", {}).values() if v["excess"] > 0))
    err_unit, unit = (runs[0]["max_error_unit"] if runs else "rad"), _effort_unit(robot)
    rows = []
    for r in runs:
        e = r["max_error"]
        rows.append(r | {"max_error_table": None if e is None else (float(np.degrees(e)) if err_unit == "rad" else 1e3 * e)})
    print(_table(rows, list(REFERENCE_COLUMNS), fmt={"max_torque": "{:.4g}"},
                 headers=reference_headers(runs[0]["effort_unit"] if runs else unit, err_unit)))
    lim = "/".join(f"{v:g}" for v in sorted(set(ref.torque_limit)))
    print(REFERENCE_LEGEND.format(planned=runs[0]["desired_assembly_modes"] if runs else "[]", limit=f"+-{lim} {unit}"))
    for f in files:
        print(f"wrote {f}")
    return 0


# ------------------------------------------------------------------------------ simulate
def _coords(x, digits=10) -> str:
    return "[" + ", ".join(f"{float(v):.{digits}g}" for v in np.asarray(x).ravel()) + "]"


#: the planner's peak figures in the JSON of demo (their units in the keys, or a ``*_unit`` key beside them)
PEAK_KEYS = ("peak_speed_m_s", "peak_acceleration_m_s2", "peak_angular_rate_rad_s", "peak_angular_acceleration_rad_s2",
             "peak_speed", "peak_speed_unit", "peak_acceleration", "peak_acceleration_unit")


def peak_keys(info) -> dict:
    """The PEAK_KEYS of a plan's ``info`` (``peak_speed``/``peak_acceleration`` only where the planner
    gave them: a platform whose coordinates are all lengths or all angles)."""
    return {k: info[k] for k in PEAK_KEYS if k in info}


def peak_text(info) -> str:
    """The planner's peaks with their units: translational (m/s, m/s^2) and rotational (rad/s, rad/s^2)
    apart, the ones the platform has."""
    parts = []
    for key, what, unit in (("peak_speed_m_s", "peak speed", "m/s"), ("peak_acceleration_m_s2", "peak acceleration", "m/s^2"),
                            ("peak_angular_rate_rad_s", "peak angular rate", "rad/s"),
                            ("peak_angular_acceleration_rad_s2", "peak angular acceleration", "rad/s^2")):
        if info.get(key) is not None:
            parts.append(f"{what} {info[key]:.3g} {unit}")
    return ", ".join(parts)


def _demo_rows(results, extra):
    """One row per controller of a demo: the summary's RUN_KEYS + DEMO_EXTRA_KEYS and ``extra(summary)``."""
    rows = []
    for res in results.values():
        s = res.summary(res.meta["targets"])
        rows.append({k: s[k] for k in RUN_KEYS + DEMO_EXTRA_KEYS} | extra(s))
    return rows


def crossing_info(robot, plan) -> list[dict]:
    """The planned crossings: time ``t`` (s), snapped point ``x`` (n,), crossing velocity
    ``velocity`` xd (n,), and its speed split by unit (:func:`~parallel_ctc.kinematics.platform_speed`):
    ``speed_m_s`` over the translational coordinates (m/s) and ``angular_rate_rad_s`` over the
    angles (rad/s); either is None when the platform has no such coordinate."""
    from ..kinematics import platform_speed

    out = []
    for t, x, v in zip(plan.crossing_times, plan.info["crossing_points"], plan.info["crossing_velocity"]):
        lin, ang = platform_speed(robot, v)
        out.append({"t": float(t), "x": list(map(float, x)), "velocity": np.asarray(v, dtype=float).tolist(),
                    "speed_m_s": lin, "angular_rate_rad_s": ang})
    return out


def crossing_lines(robot, plan) -> list[str]:
    """One printed line per planned crossing (snapped point, translational speed in m/s and, for a
    platform with angles, angular rate in rad/s)."""
    units = ", ".join("rad" if r else "m" for r in robot.platform_is_rotation)
    lines = []
    for k, c in enumerate(crossing_info(robot, plan), 1):
        speeds = [f"crossing speed {c['speed_m_s']:.4g} m/s"] if c["speed_m_s"] is not None else []
        if c["angular_rate_rad_s"] is not None:
            speeds.append(f"angular rate {c['angular_rate_rad_s']:.4g} rad/s")
        lines.append(f"crossing {k} at t = {c['t']:.4g} s: Type-2 point x = {_coords(c['x'])} ({units}), "
                     + ", ".join(speeds))
    if not lines:
        lines.append("no planned Type-2 crossing (no 'cross' waypoint)")
    return lines


def _setup_sim(p):
    from ..control import CONTROLLERS

    p.add_argument("robot", help="robot name or path (closure .yaml / .urdf / MuJoCo .xml)")
    p.add_argument("--platform-joints", nargs="+", metavar="J", default=None,
                   help="MJCF robot without a YAML beside it: the joints that carry the platform (docs/mujoco.md)")
    p.add_argument("--controller", required=True, choices=sorted(CONTROLLERS))
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--trajectory", help="trajectory file (YAML, see docs/trajectory-format.md)")
    g.add_argument("--paper", action="store_true", help="the paper's trajectory (five-bar)")
    p.add_argument("--duration", type=DURATION, default=0.8, help="duration of the paper's trajectory (s)")
    p.add_argument("--eta", nargs="+", type=arg_number("--eta", -1e6, 1e6), default=None,
                   help="overconstraint eta, one per actuator, for overconstraint_eta: N m on a revolute actuator, "
                        "N on a prismatic one (default: [-2, 2] on a two-actuator robot, zeros otherwise)")
    p.add_argument("--omega", type=arg_number("--omega", 0.0, 1e4, lo_open=True), default=40.0,
                   help="PD bandwidth: kp = omega^2, kv = 2 omega (rad/s)")
    add_platform_wrench_arg(p)
    add_plant_args(p)
    p.add_argument("--inertia-scale", type=arg_number("--inertia-scale", 0.0, 100.0, lo_open=True), default=1.05,
                   help="true / model inertia ratio")
    p.add_argument("--friction-scale", type=arg_number("--friction-scale", 0.0, 100.0), default=0.90,
                   help="true / model joint friction ratio")
    p.add_argument("--json", action="store_true", help="print JSON (keys robot, run, files, exit_status)")
    p.add_argument("--out", default=None, help="folder for plots, logs and the HTML page")
    p.add_argument("--log", default=None, metavar="FILE",
                   help="write the run log (.csv or .npz: t, q:, tau:, qd: per actuated joint; docs/logs.md), "
                        "the file a real robot's loop writes")
    p.add_argument("--allow-external-meshes", action="store_true",
                   help="with --out: let the HTML page embed mesh files the URDF names outside its own folder")


def run_status(summary) -> int:
    """Exit status of ``simulate`` for a run summary: 3 when the run failed (plant failure,
    controller stopped) or its assembly-mode sequence differs from the planned one, else 0."""
    if summary.get("failure") or summary.get("assembly_modes") != summary.get("desired_assembly_modes"):
        return EXIT_RUN_FAILED
    return EXIT_OK


@command("simulate", "simulate a controller on a planned trajectory (any robot)")(_setup_sim)
def _simulate(args) -> int:
    from dataclasses import replace

    from .. import load_robot
    from ..control import ControllerConfig, Reference, make_controller
    from ..experiments import DEMO_PLANT
    from ..planning import paper_trajectory
    from ..simulation import simulate

    out = check_output_dir(args.out) if args.out else None  # before any simulation
    log = check_output_file(args.log, flag="--log") if args.log else None
    if log is not None and log.suffix.lower() not in (".csv", ".npz"):
        raise InvalidInputError(f"--log '{log}': a run log is a .csv or .npz file (docs/logs.md)")
    robot = load_robot(args.robot, backend=args.backend, allow_external_meshes=args.allow_external_meshes, # meshes read only with the flag
                       platform=args.platform_joints)
    if out is not None:  # the page would refuse an external mesh after the run: refuse it now
        from ..viz import check_mesh_paths

        check_mesh_paths(robot, robot.visual_model, allow_external=args.allow_external_meshes)
    plan = paper_trajectory(robot, duration=args.duration) if args.paper else load_trajectory_file(robot, args.trajectory)
    # the robot's own actuator limits (its YAML 'actuator_limits'), not the DexTAR's
    plant = select_plant(args, replace(DEMO_PLANT, passive_friction=args.plant_friction, pin_radius=args.pin_radius,
                                       inertia_scale=args.inertia_scale, friction_scale=args.friction_scale,
                                       torque_limit=None, closure_stiffness=args.closure_stiffness,
                                       closure_damping=args.closure_damping))
    progress = _note_long_run(float(plan.trajectory.times[-1]), 1, "simulate", plant.control_period)
    js = plan.sample(np.arange(0.0, plan.trajectory.times[-1] + 1e-9, plant.control_period))
    if args.eta is not None and len(args.eta) != robot.n:
        raise InvalidInputError(f"--eta needs {robot.n} values (one per actuator of '{robot.name}'), got {len(args.eta)}")
    eta = tuple(args.eta) if args.eta is not None else ((-2.0, 2.0) if robot.n == 2 else (0.0,) * robot.n)
    cfg = ControllerConfig.critically_damped(robot.n, args.omega, eta=eta, platform_wrench=args.platform_wrench)
    ctrl = make_controller(args.controller, robot, Reference.from_joint_trajectory(js), cfg, q0=js.q[0])
    targets = [(w.t, w.x.tolist()) for w in plan.waypoints if w.kind == "rest"]
    res = simulate(robot, ctrl, js, config=plant, targets=targets, progress=progress)
    if progress is not None:
        progress.close()
    s = res.summary(targets)
    files = _write_outputs(robot, {ctrl.name: res}, plan, out, allow_external_meshes=args.allow_external_meshes) \
        if out is not None else []
    if log is not None:  # the run's log, failed runs included (what happened is what a lab would have logged)
        from ..logs import log_from_result

        files.append(log_from_result(robot, res).write(log))
    status = run_status(s)
    if args.json:
        _print_json({"robot": robot.name, "crossings": crossing_info(robot, plan), "run": s,
                     "files": [str(f) for f in files], "exit_status": status})
    else:
        for line in crossing_lines(robot, plan):
            print(line)
        for k, v in s.items():
            print(f"{k}: {v}")
        for f in files:
            print(f"wrote {f}")
    if status != EXIT_OK:
        why = s["failure"] or (f"assembly modes {s['assembly_modes']} differ from the planned {s['desired_assembly_modes']}")
        print(f"parallel-ctc simulate: run failed: {' '.join(str(why).split())[:300]}", file=sys.stderr)
    return status


# ------------------------------------------------------------------------------ study
def _setup_study(p):
    p.add_argument("what", choices=["overconstraint"], help="which study")
    p.add_argument("--durations", nargs="+", type=DURATION, default=[0.8, 1.6, 2.4], help="trajectory durations (s)")
    p.add_argument("--frictions", nargs="+", type=arg_number("--frictions", 0.0, 10.0), default=[0.0, 0.2],
                   help="passive-joint friction coefficients mu")
    p.add_argument("--pin-radius", type=arg_number("--pin-radius", 0.0, 1.0, lo_open=True), default=0.005, help="pin radius r (m)")
    p.add_argument("--eta-scales", nargs="+", type=arg_number("--eta-scales", -1e6, 1e6), default=[1.0],
                   help="multiples of the paper's eta = [-2, 2] N m")
    p.add_argument("--stiffnesses", nargs="+", type=arg_number("--stiffnesses", 0.0, 1e12), default=[0.0],
                   help="closure stiffnesses k (N/m) to sweep; 0 = rigid closures (default)")
    p.add_argument("--damping-ratio", type=arg_number("--damping-ratio", 0.0, 100.0), default=0.5,
                   help="damping of the elastic closures as a ratio of 2 sqrt(k m_R) (default 0.5)")
    add_plant_choice(p)
    p.add_argument("--json", action="store_true", help="print JSON (key rows)")
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    from .campaign import add_engine_args # --workers K | --scheduler ADDRESS: the campaign engine

    add_engine_args(p)


@command("study", "parameter studies (overconstraint: eta sign x crossing duration x passive friction)")(_setup_study)
def _study(args) -> int:
    from .. import load_robot
    from ..experiments import DEMO_PLANT, overconstraint_study

    base = select_plant(args, DEMO_PLANT)
    robot = load_robot("fivebar", backend=args.backend)
    n_runs = len(args.frictions) * len(args.stiffnesses) * (1 + 2 * len(args.eta_scales))
    _note_long_run(max(args.durations), len(args.durations) * n_runs, with_progress=False)
    from ..campaign import DaskEngine, Progress # the runs go to the campaign engine; progress on stderr

    engine = DaskEngine(workers=args.workers, scheduler=args.scheduler)
    prog = Progress(len(args.durations) * n_runs, "study")
    try:
        rows = overconstraint_study(robot, durations=args.durations, frictions=args.frictions, pin_radius=args.pin_radius,
                                    eta_scales=args.eta_scales, stiffnesses=args.stiffnesses,
                                    damping_ratio=args.damping_ratio, progress=lambda r: prog.update(), engine=engine,
                                    base_plant=base)
    finally:
        prog.close()
    if args.json:
        _print_json({"rows": rows})
        return 0
    keys = ["duration_s", "crossing_speed_m_s", "passive_friction_mu", "closure_stiffness", "controller", "eta",
            "plant_crossed", "crossed", "returned", "max_error_deg", "max_torque", "saturated_steps", "peak_internal_force"]
    print()
    if args.markdown:
        print("| " + " | ".join(HEADERS.get(k, k) for k in keys) + " |")
        print("|" + "---|" * len(keys))
        for r in rows:
            print("| " + " | ".join(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k]) for k in keys) + " |")
    else:
        print(_table(rows, keys))
    print("plant_crossed: the plant followed the planned assembly modes [-1, 1, -1] and the run did not stop; crossed: "
          "that and the estimated mode agreed with the plant's; returned: crossed and back at Pf and P0 within 2 mm",
          file=sys.stderr if args.markdown else sys.stdout)
    return 0
