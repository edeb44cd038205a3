"""``parallel-ctc export ROBOT --sdf FILE``: a robot as an SDFormat model for Gazebo (docs/robot-format.md, "Export")."""

from __future__ import annotations

from ..description.sdf_write import export_sdf
from .common import check_output_file


def add_arguments(p):
    """No options of its own: ``--no-sidecar`` (the MJCF group's) leaves the YAML out here too."""


def export(robot, path, args) -> int:
    out = check_output_file(path, flag="--sdf")
    written = export_sdf(robot, out, sidecar=not getattr(args, "no_sidecar", False))
    print("wrote " + " and ".join(str(p) for p in written))
    print(f"  {len(robot.closures)} closures as closing joints, {robot.n} actuated joints (in the YAML), poses at the "
          "closed reference configuration (joint values 0 there); primitive visuals only")
    return 0
