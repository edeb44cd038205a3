"""A robot from a URDF and its closure YAML (``docs/robot-format.md``).

The YAML's keys are checked (Gepetto's convention translated, :mod:`.gepetto`), the URDF is
read by Pinocchio with its meshes restricted to the description's folders (:mod:`.meshes`),
the joint conversions are applied and the robot is assembled (:func:`.assemble._assemble`).
"""

from __future__ import annotations

from pathlib import Path

import pinocchio as pin

from ..errors import DescriptionError, RobotNotFoundError
from ..validation import bounded_repr
from .assemble import _assemble
from .gepetto import GEPETTO_KEYS, _convert_joints, _normalise
from .meshes import _build_visual, _warn_left_out, mesh_roots
from .model import ParallelRobot
from .schema import NESTED_KEYS, TOP_KEYS, _check_keys, _idle_policy, _mapping, _text


def _load_urdf(ypath: Path, raw: dict, *, check: bool, allow_external_meshes: bool) -> ParallelRobot:
    """The robot of the closure file ``ypath`` (read into the mapping ``raw``) and the URDF it names."""
    _check_keys(raw, TOP_KEYS + GEPETTO_KEYS, "", ypath)
    raw, conversions = _normalise(raw, ypath)
    _check_keys(raw, TOP_KEYS, "", ypath)
    for key, valid in NESTED_KEYS.items():
        _check_keys(_mapping(raw, key, ypath), valid, f" in '{key}'", ypath)
    idle_policy = _idle_policy(raw, ypath)
    default_name = ypath.parent.name if ypath.stem == "robot" and ypath.parent.name else ypath.stem
    robot_name = _text(raw.get("name", default_name), "name", ypath)
    urdf_name = _text(raw.get("urdf", ypath.with_suffix(".urdf").name), "urdf", ypath)
    upath = (ypath.parent / urdf_name).resolve()
    if not upath.is_file():
        raise RobotNotFoundError(f"{ypath.name}: URDF file '{bounded_repr(str(upath), 200)}' does not exist; fix the 'urdf' key")
    try:
        model = pin.buildModelFromUrdf(str(upath))
    except Exception as exc:
        raise DescriptionError(f"{upath.name}: Pinocchio could not parse the URDF: {bounded_repr(str(exc), 200)}") from exc
    roots = None if allow_external_meshes else mesh_roots(upath, ypath)
    visual, missing, external, urdf_text = _build_visual(model, upath, roots)
    _warn_left_out(upath, missing, external, roots)
    if conversions:
        model, visual = _convert_joints(model, conversions, upath, urdf_text, ypath)
    return _assemble(robot_name, raw, ypath, upath, model, visual, missing, external, urdf_text, conversions,
                     idle_policy, check)
