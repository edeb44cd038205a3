"""A loaded robot's closure YAML in this package's format (``docs/robot-format.md``), beside its exported URDF.

:func:`closure_mapping` gives the keys :func:`~.load.load_robot` reads (``name``, ``urdf``,
``actuated``, ``platform``, ``closures`` with their kept ``rows``, ``reference``, ``singularity``,
``actuator_limits``, ``workspace``, and ``joint_name``/``joint_type`` for the spherical joints URDF
cannot say); :func:`closure_yaml` the text. Whatever the robot was loaded from (URDF + YAML,
Gepetto's keys, MJCF, SDF), the closures are written with explicit rows (Gepetto's and MJCF's
rows found by sampling are written as found) and the idle motions stay locked (the tree
written is the reduced one, so the file has nothing left to lock).

The reference configuration is the robot's ``q_ref``: its platform coordinates (m, rad) and a
seed of every 1-DoF joint that is not a platform joint (rad or m; a continuous joint's angle in
rad), at full precision, so that the loader closes the same configuration again.
"""

from __future__ import annotations

import math
from typing import Any

import yaml

from .model import FRAME_ROWS, POINT_ROWS

__all__ = ["closure_mapping", "closure_yaml"]


def _seed(robot) -> dict[str, float]:
    """Joint values of ``robot.q_ref`` for the 1-DoF joints that are not platform joints (rad or m)."""
    q = robot.q_ref
    model = robot.model
    seed = {}
    if q is None:
        return seed
    plat = set(robot.platform_joint_ids)
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        if jm.nv != 1 or jid in plat:
            continue
        qq = q[jm.idx_q : jm.idx_q + jm.nq]
        seed[model.names[jid]] = float(math.atan2(qq[1], qq[0]) if jm.nq == 2 else qq[0])
    return seed


def closure_mapping(robot, urdf_name: str, *, spherical=(), virtual=None) -> dict[str, Any]:
    """The closure file of ``robot`` as a mapping (the keys of docs/robot-format.md).

    ``urdf_name``: the URDF file name, relative to the YAML; ``spherical``: joints the URDF writes as
    ``continuous`` and the loader converts back (``joint_type: SPHERICAL``); ``virtual``: the virtual
    platform ``(frame, coordinates)`` left out of the URDF (:func:`.urdf_write.virtual_platform`),
    written as ``platform: {frame, coordinates}`` without its closure.
    """
    out: dict[str, Any] = {"name": str(robot.name), "urdf": urdf_name, "actuated": list(robot.actuated_joints)}
    if virtual is not None:
        out["platform"] = {"frame": virtual[0], "coordinates": list(virtual[1])}
    else:
        out["platform"] = {"joints": list(robot.platform_joints)}
    closures = []
    for c in robot.closures:
        if virtual is not None and c.name == "virtual_platform" and c.frame2 == "virtual_platform":
            continue
        names = POINT_ROWS if c.kind == "point" else FRAME_ROWS
        closures.append({"name": c.name, "frames": [c.frame1, c.frame2], "kind": c.kind,
                         "rows": [names[r] for r in c.rows]})
    out["closures"] = closures
    ref: dict[str, Any] = {}
    if robot.q_ref is not None:
        ref["platform"] = [float(v) for v in robot.platform_coordinates(robot.q_ref)]
        ref["seed"] = _seed(robot)
    ref["characteristic_length"] = float(robot.characteristic_length)
    out["reference"] = ref
    out["singularity"] = {"eps": float(robot.eps), "alpha": float(robot.alpha)}
    if robot.actuator_limits is not None:
        out["actuator_limits"] = [float(v) for v in robot.actuator_limits]
    if robot.workspace_lower is not None:
        out["workspace"] = {"lower": [float(v) for v in robot.workspace_lower],
                            "upper": [float(v) for v in robot.workspace_upper]}
    if robot.options.get("idle") == "keep":  # the motions were kept, not locked: the tree written has them
        out["idle"] = "keep"
    if spherical:
        out["joint_name"] = list(spherical)
        out["joint_type"] = ["SPHERICAL"] * len(spherical)
    return out


def closure_yaml(robot, urdf_name: str, *, spherical=(), virtual=None) -> str:
    """:func:`closure_mapping` as YAML text, with a header saying where it comes from."""
    data = closure_mapping(robot, urdf_name, spherical=spherical, virtual=virtual)
    source = robot.yaml_path.name if robot.yaml_path is not None else "memory"
    head = [f"# written by parallel_ctc (the export command, urdf format) from {source}: the loop closures of {urdf_name}",
            "# (docs/robot-format.md). Rows are explicit; the reference seeds every 1-DoF joint at full precision."]
    if robot.idle_motions and robot.options.get("idle") != "keep":
        head.append(f"# {len(robot.idle_motions)} idle motion(s) were locked at load: "
                    + ", ".join(f"{m.locked_joint}" for m in robot.idle_motions) + " (not in the URDF)")
    if spherical:
        head.append("# spherical joints are continuous joints in the URDF, converted back by joint_name/joint_type")
    return "\n".join(head) + "\n" + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
