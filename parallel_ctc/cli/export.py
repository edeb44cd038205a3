"""``parallel-ctc export ROBOT --mjcf FILE``: a robot description as a MuJoCo model (docs/mujoco.md)."""

from __future__ import annotations

from .common import arg_number, check_output_file, command


def _setup_export(p):
    from ..mjcf import DEFAULT_INTEGRATOR, DEFAULT_SOLIMP, DEFAULT_SOLREF, DEFAULT_TIMESTEP, INTEGRATORS

    p.add_argument("robot", help="built-in robot name or path to a closure .yaml / .urdf / MJCF .xml")
    p.add_argument("--mjcf", required=True, metavar="FILE",
                   help="MJCF file to write (.xml); the platform, reference and thresholds go to FILE's stem + .yaml")
    p.add_argument("--solref", nargs=2, type=arg_number("--solref", 0.0, None, lo_open=True), default=list(DEFAULT_SOLREF),
                   metavar=("TIMECONST", "DAMPRATIO"), help="closure solref: time constant (s) and damping ratio")
    p.add_argument("--solimp", nargs=5, type=arg_number("--solimp", 0.0, None, lo_open=True), default=list(DEFAULT_SOLIMP),
                   metavar=("D0", "DWIDTH", "WIDTH", "MID", "POWER"), help="closure solimp (impedance)")
    p.add_argument("--timestep", type=arg_number("--timestep", 1e-7, 1e-2), default=DEFAULT_TIMESTEP, metavar="S",
                   help="MuJoCo time step (s)")
    p.add_argument("--integrator", choices=INTEGRATORS, default=DEFAULT_INTEGRATOR, help="MuJoCo integrator")
    p.add_argument("--no-sidecar", action="store_true",
                   help="do not write the YAML beside the file (load_robot then needs the platform given)")
    p.add_argument("--no-visuals", action="store_true", help="leave the visual geometries out")


@command("export", "write a robot as a MuJoCo MJCF model (closures as connect/weld equalities)")(_setup_export)
def _export(args) -> int:
    from .. import load_robot
    from ..errors import InvalidInputError
    from ..mjcf import export_mjcf

    out = check_output_file(args.mjcf, flag="--mjcf")
    if out.suffix != ".xml":
        raise InvalidInputError(f"--mjcf '{out}': the MJCF file must end in .xml")
    robot = load_robot(args.robot, backend=args.backend)
    export_mjcf(robot, out, solref=tuple(args.solref), solimp=tuple(args.solimp), timestep=args.timestep,
                integrator=args.integrator, sidecar=not args.no_sidecar, visuals=not args.no_visuals)
    print(f"wrote {out}" + ("" if args.no_sidecar else f" and {out.with_suffix('.yaml')}"))
    print(f"  {len(robot.closures)} closures as connect/weld (solref {args.solref[0]:g} {args.solref[1]:g}), "
          f"{robot.n} motors, time step {args.timestep:g} s, {args.integrator}")
    return 0
