"""``parallel-ctc export ROBOT --mjcf FILE``: a robot description as a MuJoCo model (docs/mujoco.md)."""

from __future__ import annotations

from .common import arg_number, check_output_file


def add_arguments(p):
    from ..mjcf import DEFAULT_INTEGRATOR, DEFAULT_SOLIMP, DEFAULT_SOLREF, DEFAULT_TIMESTEP, INTEGRATORS

    g = p.add_argument_group("MJCF (--mjcf)")
    g.add_argument("--solref", nargs=2, type=arg_number("--solref", 0.0, None, lo_open=True), default=list(DEFAULT_SOLREF),
                   metavar=("TIMECONST", "DAMPRATIO"), help="closure solref: time constant (s) and damping ratio")
    g.add_argument("--solimp", nargs=5, type=arg_number("--solimp", 0.0, None, lo_open=True), default=list(DEFAULT_SOLIMP),
                   metavar=("D0", "DWIDTH", "WIDTH", "MID", "POWER"), help="closure solimp (impedance)")
    g.add_argument("--timestep", type=arg_number("--timestep", 1e-7, 1e-2), default=DEFAULT_TIMESTEP, metavar="S",
                   help="MuJoCo time step (s)")
    g.add_argument("--integrator", choices=INTEGRATORS, default=DEFAULT_INTEGRATOR, help="MuJoCo integrator")
    g.add_argument("--no-sidecar", action="store_true",
                   help="do not write the YAML beside the file (load_robot then needs the platform given)")
    g.add_argument("--no-visuals", action="store_true", help="leave the visual geometries out")


def export(robot, path, args) -> int:
    from ..errors import InvalidInputError
    from ..mjcf import export_mjcf

    out = check_output_file(path, flag="--mjcf")
    if out.suffix != ".xml":
        raise InvalidInputError(f"--mjcf '{out}': the MJCF file must end in .xml")
    export_mjcf(robot, out, solref=tuple(args.solref), solimp=tuple(args.solimp), timestep=args.timestep,
                integrator=args.integrator, sidecar=not args.no_sidecar, visuals=not args.no_visuals)
    print(f"wrote {out}" + ("" if args.no_sidecar else f" and {out.with_suffix('.yaml')}"))
    print(f"  {len(robot.closures)} closures as connect/weld (solref {args.solref[0]:g} {args.solref[1]:g}), "
          f"{robot.n} motors, time step {args.timestep:g} s, {args.integrator}")
    return 0
