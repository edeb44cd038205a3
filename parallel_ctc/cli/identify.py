"""``identify ROBOT --log FILE``: dynamic identification from a run log (docs/identification.md)."""

from __future__ import annotations

from .common import _print_json, arg_number, check_output_dir, command, publish, staging

_FRICTION = ("coulomb", "viscous")


def _friction_list(text: str):
    if text.strip().lower() in ("", "none"):
        return ()
    items = tuple(s.strip().lower() for s in text.split(","))
    bad = [s for s in items if s not in _FRICTION]
    if bad or len(set(items)) != len(items):
        import argparse

        raise argparse.ArgumentTypeError(f"--friction: {text!r}; give a comma list of coulomb, viscous (or none)")
    return items


def _setup(p):
    p.add_argument("robot", help="robot name or path (its URDF + closure YAML: the nominal model)")
    p.add_argument("--log", required=True, metavar="FILE", help="identification log (.csv or .npz with t, q:, tau: "
                                                                "per actuated joint; docs/logs.md)")
    p.add_argument("--validate", metavar="FILE", default=None, help="a second log: the identified model's torques "
                                                                    "are compared with its measured ones")
    p.add_argument("--friction", type=_friction_list, default=_FRICTION, metavar="LAWS",
                   help="friction laws identified on every actuated joint: coulomb,viscous (default), coulomb, viscous or none")
    p.add_argument("--passive-friction", action="store_true", help="identify the friction of the passive joints too")
    p.add_argument("--bodies", choices=["massive", "all"], default="massive",
                   help="bodies identified: the ones with mass or inertia in the URDF (massless links stay massless), or all")
    p.add_argument("--consistent", action="store_true",
                   help="physically consistent estimate (positive masses, PSD inertias; needs cvxpy: pip install "
                        "'parallel_ctc[identify]')")
    p.add_argument("--essential", type=arg_number("--essential", 0.0, 1e6, lo_open=True), default=None, metavar="PCT",
                   help="keep the essential parameters only: those identified within PCT %% relative standard deviation "
                        "(the others fixed at their nominal values, one at a time, worst first)")
    p.add_argument("--cutoff", type=arg_number("--cutoff", 0.0, 1e6, lo_open=True), default=50.0,
                   help="cut-off frequency of the zero-phase Butterworth filter, Hz")
    p.add_argument("--decimation", type=arg_number("--decimation", 1, 10000, integer=True), default=None,
                   help="keep one sample in N after filtering (default: sampling rate / (2.5 cut-off))")
    p.add_argument("--torque-lag", type=arg_number("--torque-lag", 0.0, 1.0), default=0.5,
                   help="torque timing in sample periods: 0.5 for torques held over each period (a controller's "
                        "commands, simulate --log), 0 for torques sampled with the positions")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write DIR/<robot>_identified.yaml + .urdf, DIR/identification.json and DIR/identification.png")
    p.add_argument("--json", action="store_true", help="print the report as JSON (with units)")


def _pct(x) -> str:
    return "inf" if x is None else f"{x:.3g}"


def _print_report(ident) -> None:
    d = ident.as_dict()
    r = ident.robot
    s = d["samples"]
    print(f"identified {r.name}: {d['rank']} base parameters of {d['standard_parameters']} standard ones, "
          f"condition number {d['condition_number']:.4g} (unit-norm columns)")
    print(f"samples: {s['used']} used of {s['after_decimation']} ({s['excluded_type2_band']} excluded in the Type-2 band "
          f"|delta| < {s['type2_band_delta']:g}); {s['equations']} equations ({s['excluded_slow_equations']} of slow "
          "joints excluded)")
    width = min(60, max(len(row["name"]) for row in d["base_parameters"]))
    print(f"  {'base parameter':{width}s}  {'value':>12s}  {'%sigma':>8s}  {'nominal':>12s}  unit")
    for row in d["base_parameters"]:
        name = row["name"] if len(row["name"]) <= width else row["name"][:width - 3] + "..."
        pct = _pct(row["rel_std_percent"]) if row["identified"] else "fixed"
        print(f"  {name:{width}s}  {row['value']:12.6g}  {pct:>8s}  {row['nominal']:12.6g}  {row['unit']}")
    print("residual torque RMS: " + ", ".join(f"{j} {v['value']:.4g} {v['unit']}" for j, v in d["residual_rms"].items()))
    if "validation" in d:
        v = d["validation"]
        print("validation RMS: " + ", ".join(f"{j} {x['value']:.4g} {x['unit']} ({v['relative_rms'][j]['value']:.3g} %)"
                                             for j, x in v["rms"].items())
              + "; joints moving: " + ", ".join(f"{v['relative_rms_moving'][j]['value']:.3g} %" for j in v["rms"]))
    if d["inconsistent_bodies"]:
        print(f"note: not physically consistent: {', '.join(d['inconsistent_bodies'])} (use --consistent)")


@command("identify", "dynamic identification from a log: base parameters, %sigma, the identified model")(_setup)
def _identify(args) -> int:
    from .. import load_robot
    from ..identification import FilterConfig, identify
    from ..identification.writer import copy_meshes, identified_texts
    from ..logs import read_log

    robot = load_robot(args.robot, backend=args.backend)
    out = None if args.out is None else check_output_dir(args.out)
    log = read_log(args.log, robot, require=("q", "tau"))
    val = None if args.validate is None else read_log(args.validate, robot, require=("q", "tau"))
    config = FilterConfig(cutoff=args.cutoff, decimation=args.decimation, torque_lag=args.torque_lag)
    ident = identify(robot, log, friction=args.friction, bodies=args.bodies, passive_friction=args.passive_friction,
                     consistent=args.consistent, essential=args.essential, config=config, validation_log=val)
    report = ident.as_dict()
    if out is not None:
        urdf_name, urdf_text, yaml_name, yaml_text, meshes, notes = identified_texts(robot, ident.base.params,
                                                                                     ident.estimate.pi)
        report["model_notes"] = notes
        with staging(out) as stage:
            (stage / urdf_name).write_text(urdf_text, encoding="utf-8")
            (stage / yaml_name).write_text(yaml_text, encoding="utf-8")
            import json

            from .._json import jsonable

            (stage / "identification.json").write_text(json.dumps(jsonable(report), indent=2, allow_nan=False))
            ident.plot(stage / "identification.png")
            copy_meshes(meshes, out)
            written = publish(stage, out)
        if not args.json:
            print("wrote " + ", ".join(str(p) for p in written))
            for note in notes:
                print(f"note: {note}")
    if args.json:
        _print_json(report)
    else:
        _print_report(ident)
    return 0

