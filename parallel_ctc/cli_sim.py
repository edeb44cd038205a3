"""Sub-commands of the control and simulation layers: demo, simulate, study."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .cli import _print_json, command

RUN_KEYS = ("controller", "crossed", "returned", "assembly_modes", "max_error_deg", "max_torque",
            "saturated_steps", "peak_internal_force")


def _table(rows, keys, fmt=None) -> str:
    fmt = fmt or {}
    cells = [[str(k) for k in keys]]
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


def _write_outputs(robot, results, plan, out: Path, html=True):
    from .plots import plot_workspace

    out.mkdir(parents=True, exist_ok=True)
    files = []
    for name, res in results.items():
        files.append(out / f"{name}.png")
        res.plot(files[-1], title=f"{robot.name}, {name}: torques and tracking errors")
        res.save(out / f"{name}.npz")
    if robot.n >= 2 and not robot.free_flyer:
        from .errors import ParallelCtcError
        from .viz import _cached_locus

        try:  # the Type-2 locus of the workspace slice through the start pose (world x, y)
            locus = [seg[:, :2] for seg in _cached_locus(robot, robot.platform_coordinates(next(iter(results.values())).q[0]), 61)]
        except ParallelCtcError:  # no workspace box in the closure file: no locus drawn
            locus = None
        files.append(out / "workspace.png")
        plot_workspace(robot, list(results.values()), files[-1], locus=locus)
    if html:
        try:
            from .viz import write_demo_page

            key = "overconstraint_free" if "overconstraint_free" in results else next(iter(results))
            files.append(Path(write_demo_page(out, results[key], robot=robot)))  # crossing.html
            if len(results) > 1:  # one page per controller, to compare them in the browser
                for name, res in results.items():
                    if len(res.time):
                        files.append(Path(write_demo_page(out, res, robot=robot, name=f"crossing_{name}.html")))
        except ImportError as exc:
            print(f"note: no HTML page ({exc})", file=sys.stderr)
    return files


# ------------------------------------------------------------------------------ demo
def _setup_demo(p):
    p.add_argument("robot", choices=["fivebar"], help="the reference instance (fivebar)")
    p.add_argument("--json", action="store_true", help="print JSON (key 'runs', one entry per controller)")
    p.add_argument("--out", default=None, help="folder for the PNG plots, logs and the HTML page")
    p.add_argument("--duration", type=float, default=0.8, help="trajectory duration (s), default the paper's 0.8")
    p.add_argument("--plant-friction", type=float, default=0.0,
                   help="passive-joint friction coefficient mu of the plant (mu r |F|), default 0 (rigid, frictionless joints)")
    p.add_argument("--pin-radius", type=float, default=0.005, help="joint pin radius r (m) of mu r |F|")
    p.add_argument("--closure-stiffness", type=float, default=None, help="elastic closures: stiffness k (N/m); default rigid")
    p.add_argument("--closure-damping", type=float, default=0.0, help="damping c (N s/m) of the elastic closures")


@command("demo", "the paper's DexTAR experiment: four controllers crossing the Type-2 singularity and back")(_setup_demo)
def _demo(args) -> int:
    from . import load_robot
    from .experiments import paper_experiment

    from dataclasses import replace

    from .experiments import DEMO_PLANT

    robot = load_robot("fivebar")
    plant = replace(DEMO_PLANT, passive_friction=args.plant_friction, pin_radius=args.pin_radius,
                    closure_stiffness=args.closure_stiffness, closure_damping=args.closure_damping)
    if not args.json:
        print("DexTAR five-bar (paper section 4): P0=(0, 0.15) -> Pf=(0, 0.02) -> P0 in "
              f"{args.duration} s, Type-2 crossings at 3/8 and 5/8 of it; plant: inertia +5 %, friction -10 %, "
              "saturation +-8 N m, 0.1 ms step, 1 ms control"
              + (f", passive-joint friction mu={args.plant_friction} r={args.pin_radius} m" if args.plant_friction else "")
              + (f", elastic closures k={args.closure_stiffness:g} N/m c={args.closure_damping:g} N s/m" if args.closure_stiffness else ""))
    plan, js, results = paper_experiment(robot, duration=args.duration, plant=plant)
    runs = []
    for name, res in results.items():
        s = res.summary(res.meta["targets"])
        runs.append({k: s[k] for k in RUN_KEYS} | {"saturated_time_s": s["saturated_time_s"],
                    "reached_Pf_and_P0": s["reached_targets"], "failure": s["failure"]})
    files = _write_outputs(robot, results, plan, Path(args.out)) if args.out else []
    if args.json:
        _print_json({"robot": robot.name, "crossing_point": plan.info["crossing_points"][0],
                     "crossing_speed": plan.info["crossing_velocity"][0], "peak_acceleration": plan.info["peak_acceleration"],
                     "runs": runs, "files": [str(f) for f in files]})
        return 0
    from . import analyze, inverse_geometry

    data = robot.create_data()
    rep = analyze(robot, data, inverse_geometry(robot, data, plan.info["crossing_points"][0]))
    print(robot.summary())
    print(f"Type-2 point on the path: {np.round(plan.info['crossing_points'][0], 6).tolist()} m, singularity {rep.singularity}, "
          f"t_s = {np.round(rep.t_s, 6).tolist()}, rank loss {rep.rank_loss}")
    print(f"crossing point {np.round(plan.info['crossing_points'][0], 6).tolist()} m at "
          f"{np.linalg.norm(plan.info['crossing_velocity'][0]):.3f} m/s, peak platform acceleration {plan.info['peak_acceleration']:.1f} m/s^2")
    print(_table(runs, list(RUN_KEYS) + ["saturated_time_s"]))
    for f in files:
        print(f"wrote {f}")
    return 0


# ------------------------------------------------------------------------------ simulate
def _setup_sim(p):
    from .control import CONTROLLERS

    p.add_argument("robot", help="robot name or path")
    p.add_argument("--controller", required=True, choices=sorted(CONTROLLERS))
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--trajectory", help="trajectory file (YAML, see docs/trajectory-format.md)")
    g.add_argument("--paper", action="store_true", help="the paper's trajectory (five-bar)")
    p.add_argument("--duration", type=float, default=0.8, help="duration of the paper's trajectory (s)")
    p.add_argument("--eta", nargs="+", type=float, default=None, help="overconstraint eta (N m), for overconstraint_eta")
    p.add_argument("--omega", type=float, default=40.0, help="PD bandwidth: kp = omega^2, kv = 2 omega (rad/s)")
    p.add_argument("--plant-friction", type=float, default=0.0, help="passive-joint friction coefficient mu (-)")
    p.add_argument("--pin-radius", type=float, default=0.005, help="joint pin radius r (m) of mu r |F|")
    p.add_argument("--closure-stiffness", type=float, default=None, help="elastic closures: stiffness k (N/m); default rigid")
    p.add_argument("--closure-damping", type=float, default=0.0, help="damping c (N s/m) of the elastic closures")
    p.add_argument("--inertia-scale", type=float, default=1.05, help="true / model inertia ratio")
    p.add_argument("--friction-scale", type=float, default=0.90, help="true / model joint friction ratio")
    p.add_argument("--json", action="store_true")
    p.add_argument("--out", default=None, help="folder for plots, logs and the HTML page")


def load_trajectory_file(robot, path):
    """Read a trajectory YAML (docs/trajectory-format.md) and plan it."""
    import yaml

    from .errors import InvalidInputError
    from .planning import plan_crossing

    try:
        spec = yaml.safe_load(Path(path).read_text())
    except FileNotFoundError:
        raise InvalidInputError(f"trajectory file '{path}' does not exist") from None
    except yaml.YAMLError as exc:
        raise InvalidInputError(f"trajectory file '{path}': malformed YAML ({exc})") from None
    if not isinstance(spec, dict) or "waypoints" not in spec:
        raise InvalidInputError(f"trajectory file '{path}' needs a 'waypoints' list (docs/trajectory-format.md)")
    wps = []
    for k, w in enumerate(spec["waypoints"]):
        try:
            wps.append((float(w["t"]), np.asarray(w["x"], dtype=float), str(w.get("kind", "rest"))))
        except (KeyError, TypeError, ValueError):
            raise InvalidInputError(f"waypoint #{k + 1} needs 't' (s), 'x' (list) and optionally 'kind' (rest|cross): {w}") from None
    return plan_crossing(robot, wps, criterion=spec.get("criterion", "auto"))


@command("simulate", "simulate a controller on a planned trajectory (any robot)")(_setup_sim)
def _simulate(args) -> int:
    from dataclasses import replace

    from . import load_robot
    from .control import ControllerConfig, Reference, make_controller
    from .experiments import DEMO_PLANT
    from .planning import paper_trajectory
    from .simulation import simulate

    robot = load_robot(args.robot)
    plan = paper_trajectory(robot, duration=args.duration) if args.paper else load_trajectory_file(robot, args.trajectory)
    # the robot's own actuator limits (its YAML 'actuator_limits'), not the DexTAR's
    plant = replace(DEMO_PLANT, passive_friction=args.plant_friction, pin_radius=args.pin_radius,
                    inertia_scale=args.inertia_scale, friction_scale=args.friction_scale, torque_limit=None,
                    closure_stiffness=args.closure_stiffness, closure_damping=args.closure_damping)
    js = plan.sample(np.arange(0.0, plan.trajectory.times[-1] + 1e-9, plant.control_period))
    eta = tuple(args.eta) if args.eta is not None else ((-2.0, 2.0) if robot.n == 2 else (0.0,) * robot.n)
    cfg = ControllerConfig.critically_damped(robot.n, args.omega, eta=eta)
    ctrl = make_controller(args.controller, robot, Reference.from_joint_trajectory(js), cfg, q0=js.q[0])
    targets = [(w.t, w.x.tolist()) for w in plan.waypoints if w.kind == "rest"]
    res = simulate(robot, ctrl, js, config=plant, targets=targets)
    s = res.summary(targets)
    files = _write_outputs(robot, {ctrl.name: res}, plan, Path(args.out)) if args.out else []
    if args.json:
        _print_json({"robot": robot.name, "run": s, "files": [str(f) for f in files]})
    else:
        for k, v in s.items():
            print(f"{k}: {v}")
        for f in files:
            print(f"wrote {f}")
    return 0


# ------------------------------------------------------------------------------ study
def _setup_study(p):
    p.add_argument("what", choices=["overconstraint"], help="which study")
    p.add_argument("--durations", nargs="+", type=float, default=[0.8, 1.6, 2.4], help="trajectory durations (s)")
    p.add_argument("--frictions", nargs="+", type=float, default=[0.0, 0.2], help="passive-joint friction coefficients mu")
    p.add_argument("--pin-radius", type=float, default=0.005, help="pin radius r (m)")
    p.add_argument("--eta-scales", nargs="+", type=float, default=[1.0], help="multiples of the paper's eta = [-2, 2] N m")
    p.add_argument("--stiffnesses", nargs="+", type=float, default=[0.0],
                   help="closure stiffnesses k (N/m) to sweep; 0 = rigid closures (default)")
    p.add_argument("--damping-ratio", type=float, default=0.5,
                   help="damping of the elastic closures as a ratio of 2 sqrt(k m_R) (default 0.5)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")


@command("study", "parameter studies (overconstraint: eta sign x crossing duration x passive friction)")(_setup_study)
def _study(args) -> int:
    from . import load_robot
    from .experiments import overconstraint_study

    robot = load_robot("fivebar")
    rows = overconstraint_study(robot, durations=args.durations, frictions=args.frictions, pin_radius=args.pin_radius,
                                eta_scales=args.eta_scales, stiffnesses=args.stiffnesses, damping_ratio=args.damping_ratio,
                                progress=None if args.json else (lambda r: print(".", end="", flush=True, file=sys.stderr)))
    if args.json:
        _print_json({"rows": rows})
        return 0
    keys = ["duration_s", "crossing_speed_m_s", "passive_friction_mu", "closure_stiffness", "controller", "eta", "crossed", "returned",
            "max_error_deg", "max_torque", "saturated_steps", "peak_internal_force"]
    print()
    if args.markdown:
        print("| " + " | ".join(keys) + " |")
        print("|" + "---|" * len(keys))
        for r in rows:
            print("| " + " | ".join(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k]) for k in keys) + " |")
    else:
        print(_table(rows, keys))
    return 0
