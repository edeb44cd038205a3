"""The ``campaign`` sub-command: a Monte Carlo ensemble on the Dask engine (parallel_ctc.campaign)."""

from __future__ import annotations

import json
from pathlib import Path

import sys

from .common import EXIT_ENGINE_FAILED, EXIT_OK, _print_json, add_plant_choice, add_platform_wrench_arg, arg_number, command, jsonable, select_plant

#: exit status of a campaign the engine did not run whole: its cluster died mid-way (the runs that
#: had finished are printed and kept, marked incomplete), or a run's task failed on the engine
#: twice (recorded, ``failure`` = ``engine: ...``); docs/cli.md


def add_engine_args(p):
    """--workers K | --scheduler ADDRESS (shared by campaign and study)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=arg_number("--workers", 1, 1024, integer=True), default=None, metavar="K",
                   help="worker processes of a local Dask cluster, one thread each (default: the machine's cores)")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of an existing Dask scheduler, e.g. tcp://127.0.0.1:8786 (from 'dask scheduler')")


def _setup_campaign(p):
    from ..control import CONTROLLERS

    spread = arg_number("spread", 0.0, 0.99)
    p.add_argument("robot", help="robot name (fivebar, ...) or path to a closure .yaml / .urdf")
    p.add_argument("--controllers", nargs="+", choices=sorted(CONTROLLERS), default=list(CONTROLLERS), metavar="NAME",
                   help=f"controllers run on the same draws; any of {', '.join(sorted(CONTROLLERS))}")
    p.add_argument("--runs", type=arg_number("--runs", 1, 100000, integer=True), default=20,
                   help="number of perturbation draws; each is simulated with every controller")
    p.add_argument("--seed", type=arg_number("--seed", 0, 2**63 - 1, integer=True), default=0,
                   help="campaign seed; run i's seed is SeedSequence(seed).spawn(runs)[i]")
    p.add_argument("--trajectory", default=None, metavar="FILE",
                   help="trajectory file (docs/trajectory-format.md); default the paper's (five-bar)")
    p.add_argument("--durations", nargs="+", type=arg_number("--durations", 0.1, 600.0), default=None, metavar="S",
                   help="trajectory durations (s) drawn among (default: 0.8 for the paper's, the file's own)")
    p.add_argument("--mass-spread", type=spread, default=0.1, help="each body's mass x U(1-s, 1+s)")
    p.add_argument("--inertia-spread", type=spread, default=0.1,
                   help="each body's rotational inertia about its centre of mass x U(1-s, 1+s)")
    p.add_argument("--motor-friction-spread", type=spread, default=0.1,
                   help="each motor's Coulomb and viscous friction x U(1-s, 1+s)")
    p.add_argument("--passive-friction", nargs=2, type=arg_number("--passive-friction", 0.0, 10.0), default=[0.0, 0.1],
                   metavar=("LO", "HI"), help="passive-joint Coulomb coefficient mu ~ U(LO, HI)")
    p.add_argument("--pin-radius", nargs=2, type=arg_number("--pin-radius", 0.0, 1.0, lo_open=True),
                   default=[0.005, 0.005], metavar=("LO", "HI"), help="pin radius r (m) ~ U(LO, HI)")
    p.add_argument("--encoder-resolution", type=arg_number("--encoder-resolution", 0.0, 1.0, lo_open=True), default=None,
                   help="encoder quantum (rad, m for a prismatic motor); default ideal encoders")
    p.add_argument("--encoder-noise", type=arg_number("--encoder-noise", 0.0, 1.0), default=0.0,
                   help="standard deviation of the encoder noise, added to q_a (rad on a revolute motor, m on a prismatic one)")
    p.add_argument("--closure-stiffness", nargs=2, type=arg_number("--closure-stiffness", 0.0, 1e12, lo_open=True),
                   default=None, metavar=("LO", "HI"), help="elastic closures, k (N/m) log-uniform in [LO, HI]; default rigid")
    p.add_argument("--closure-damping", type=arg_number("--closure-damping", 0.0, 1e9), default=0.0,
                   help="damping c (N s/m) of the elastic closures")
    p.add_argument("--omega", nargs=2, type=arg_number("--omega", 0.0, 1e4, lo_open=True), default=[40.0, 40.0],
                   metavar=("LO", "HI"), help="PD bandwidth omega (rad/s) ~ U(LO, HI): kp = omega^2, kv = 2 omega")
    add_platform_wrench_arg(p)
    add_plant_choice(p)
    add_engine_args(p)
    p.add_argument("--connect-timeout", type=arg_number("--connect-timeout", 0.0, 3600.0, lo_open=True), default=30.0,
                   metavar="S", help="with --scheduler: how long to wait for the connection (s)")
    p.add_argument("--json", action="store_true",
                   help="print JSON: robot, controllers, seed, engine, runs, summary (and files with --out)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="folder for runs.csv, campaign.json and the plots (success_vs_*.png, errors.png)")
    p.add_argument("--quiet", action="store_true", help="no progress output on stderr")


def _table(rows) -> str:
    keys = list(rows[0])
    cells = [keys] + [[(f"{r[k]:.3g}" if isinstance(r[k], float) else str(r[k])) for k in keys] for r in rows]
    w = [max(len(c[i]) for c in cells) for i in range(len(keys))]
    return "\n".join("  ".join(c[i].ljust(w[i]) for i in range(len(keys))).rstrip() for c in cells)


def plan_line(p) -> str:
    """The printed line of one sampled plan (``CampaignResult.plans``): its Type-2 points with their
    units, the translational crossing speed in m/s and, for a platform with angles, the angular rate
    in rad/s (:func:`~parallel_ctc.kinematics.platform_speed`)."""
    units = ", ".join(p["coordinate_units"])
    pts = ", ".join(str([round(v, 10) for v in x]) for x in p["crossing_points"])

    def vals(key, unit):
        v = p[key]
        return None if not v or v[0] is None else f"{', '.join(f'{x:.3f}' for x in v)} {unit}"

    lin, ang = vals("crossing_speed_m_s", "m/s"), vals("crossing_angular_rate_rad_s", "rad/s")
    speeds = ", ".join(s for s in (lin and f"speed {lin}", ang and f"angular rate {ang}") if s) or "speed -"
    return f"  plan {p['duration']:g} s: crossings at {pts or 'none'} ({units}), {speeds}"


@command("campaign", "Monte Carlo campaign: controllers on the same perturbation draws, on a Dask cluster")(_setup_campaign)
def _campaign(args) -> int:
    from ..campaign import DaskEngine, Perturbation, run_campaign
    from .common import check_output_dir

    out = check_output_dir(args.out) if args.out else None  # before any run
    pert = Perturbation(mass_spread=args.mass_spread, inertia_spread=args.inertia_spread,
                        motor_friction_spread=args.motor_friction_spread, passive_friction=tuple(args.passive_friction),
                        pin_radius=tuple(args.pin_radius), encoder_resolution=args.encoder_resolution,
                        encoder_noise=args.encoder_noise,
                        closure_stiffness=None if args.closure_stiffness is None else tuple(args.closure_stiffness),
                        closure_damping=args.closure_damping, omega=tuple(args.omega),
                        durations=None if args.durations is None else tuple(args.durations))
    from ..simulation import PlantConfig

    base = select_plant(args, PlantConfig(inertia_scale=1.0, friction_scale=1.0))  # run_campaign's own default
    from ..campaign import ClusterLostError

    engine = DaskEngine(workers=args.workers, scheduler=args.scheduler, timeout=args.connect_timeout)
    try:
        res = run_campaign(args.robot, controllers=args.controllers, runs=args.runs, seed=args.seed, perturbation=pert,
                           trajectory=args.trajectory, engine=engine, progress=not args.quiet, base_plant=base,
                           platform_wrench=args.platform_wrench, backend=args.backend)
        lost = None
    except ClusterLostError as exc:
        if getattr(exc, "result", None) is None:
            raise
        res, lost = exc.result, exc
    files = _write_outputs(res, out) if out is not None and res.runs else []  # a cluster that died: what finished
    status = EXIT_OK
    if lost is not None or res.engine_failures():
        status = EXIT_ENGINE_FAILED
    if args.json:
        _print_json(res.to_json() | ({"files": [str(f) for f in files]} if out is not None else {}))
    else:
        _print_summary(args, res, files)
    if lost is not None:
        kept = "" if not res.runs else (f"; the finished runs are kept, marked incomplete, in {args.out}" if files
                                        else " (give --out DIR to keep the finished runs)")
        print(f"parallel-ctc campaign: error: {_one_line(lost)}{kept}", file=sys.stderr)
    elif res.engine_failures():
        print(f"parallel-ctc campaign: error: {res.engine_failures()} of {len(res.runs)} runs failed on the engine "
              f"(their task failed twice on the cluster; recorded with failure 'engine: ...')", file=sys.stderr)
    return status


def _one_line(exc, limit=300) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= limit else text[:limit] + "..."


def _write_outputs(res, out) -> list:
    """runs.csv, campaign.json and the plots of ``res`` into ``out`` (staged, then moved into place)."""
    from .common import publish, staging

    with staging(out) as stage:
        res.write_csv(stage / "runs.csv")
        (stage / "campaign.json").write_text(json.dumps(jsonable(res.to_json()), indent=2, allow_nan=False),
                                             encoding="utf-8")
        if res.runs:
            res.plot(stage)
        return publish(stage, Path(out))


def _print_summary(args, res, files) -> None:
    eng = res.engine
    done = "" if res.complete else f" of {res.expected_runs} (incomplete: the cluster died)"
    print(f"{res.robot}: {args.runs} draws x {len(res.controllers)} controller{'' if len(res.controllers) == 1 else 's'} = {len(res.runs)} runs{done}, seed {res.seed}, "
          f"on dask ({eng['workers']} worker{'' if eng['workers'] == 1 else 's'}, scheduler {eng['scheduler']}) in {res.wall_time:.1f} s"
          + (f"; {res.retried} task(s) retried after an engine failure" if res.retried else ""))
    for p in res.plans:
        print(plan_line(p))
    print(f"success = crossed the singularity and returned (reached every rest point, estimator agreeing); "
          f"errors in {res.error_unit}")
    if res.runs:
        print(_table(res.table_rows()))
    for f in files:
        print(f"wrote {f}")
