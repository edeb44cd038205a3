"""``parallel-ctc export ROBOT --urdf DIR``: a robot as URDF + closure YAML (docs/robot-format.md, "Export")."""

from __future__ import annotations

from ..description.urdf_write import export_urdf


def add_arguments(p):
    g = p.add_argument_group("URDF (--urdf) and SDF (--sdf)",
                             "--no-sidecar (above) also leaves out the YAML beside an .sdf file")
    g.add_argument("--allow-external-meshes", action="store_true",
                   help="read and copy meshes outside the description's folder (they are refused otherwise)")


def _robot_with_meshes(robot, allowed: bool):
    """The robot, loaded again with its external meshes when they were left out and are allowed; a robot
    whose meshes were left out is refused otherwise (its export would lack them)."""
    from .. import load_robot
    from ..errors import InvalidInputError

    if not robot.external_meshes:
        return robot
    if not allowed:
        raise InvalidInputError(
            f"robot '{robot.name}': {len(robot.external_meshes)} mesh file(s) outside the description's folder were "
            f"not read ({robot.external_meshes[0]}...), so the export would lack them: pass --allow-external-meshes "
            "to read and copy them")
    return load_robot(robot.yaml_path, allow_external_meshes=True, backend=robot.backend_choice)


def export(robot, path, args) -> int:
    robot = _robot_with_meshes(robot, args.allow_external_meshes)
    out = export_urdf(robot, path, allow_external_meshes=args.allow_external_meshes)
    print(f"wrote {out.urdf} and {out.yaml}" + (f" and {len(out.meshes)} mesh file(s) under "
                                                   f"{out.urdf.parent / 'meshes'}" if out.meshes else ""))
    locked = [m.locked_joint for m in robot.idle_motions if not getattr(m, "kept", False)]
    print(f"  {robot.model.njoints - 1} joints, {len(robot.closures)} closures, {robot.n} actuated"
          + (f"; idle motions locked as loaded: {', '.join(locked)}" if locked else ""))
    for note in out.notes:
        print(f"  note: {note}")
    return 0
