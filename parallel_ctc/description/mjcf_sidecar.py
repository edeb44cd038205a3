"""A robot from a MuJoCo MJCF file and the YAML beside it (``docs/mujoco.md``).

The MJCF file gives the tree, the closures (connect/weld equalities), the actuated joints and
their limits (:func:`.mjcf_read.read_mjcf`); the YAML beside it (its ``mjcf`` key names the file)
gives what MJCF cannot say: ``platform`` (required, unless ``load_robot(platform=...)`` names
the joints), ``reference``, ``singularity``, ``workspace``, ``name``, ``description``;
``actuator_limits`` there replaces the actuators' ranges.
"""

from __future__ import annotations

from pathlib import Path

from .._yaml import read_yaml
from ..errors import DescriptionError, InvalidInputError
from ..validation import bounded_repr
from .assemble import _assemble
from .mjcf_read import MjcfContent, read_mjcf
from .model import ParallelRobot
from .schema import NESTED_KEYS, _check_keys, _idle_policy, _mapping, _text, sidecar_model_file

#: keys of the YAML beside an MJCF file (docs/mujoco.md); closures, actuators and limits come from the MJCF
MJCF_SIDECAR_KEYS = ("mjcf", "name", "platform", "reference", "singularity", "workspace", "description",
                     "actuator_limits", "idle")


def _load_mjcf(xpath: Path | None, ypath: Path | None, *, check: bool, platform, allow_external_meshes: bool) -> ParallelRobot:
    """A robot from a MuJoCo MJCF file (read by :func:`.mjcf_read.read_mjcf`) and the YAML beside it.

    ``xpath``: the .xml (its YAML, same stem, is read when it exists); ``ypath``: a YAML whose
    ``mjcf`` key names the .xml. ``platform`` (joint names, or None) replaces the YAML's platform.
    """
    xpath, ypath, side = _read_sidecar(xpath, ypath)
    if platform is not None:
        names = platform if isinstance(platform, (list, tuple)) else None
        if not names or not all(isinstance(j, str) and j for j in names):
            raise InvalidInputError(f"load_robot: platform must be a list of joint names, got {bounded_repr(platform)}")
        side = {**side, "platform": {"joints": list(names)}}
    if "platform" not in side:
        raise DescriptionError(
            f"{xpath.name}: no platform given (MJCF cannot say which joints carry the platform coordinates): write "
            f"{xpath.with_suffix('.yaml').name} beside it with 'mjcf: {xpath.name}' and 'platform: {{joints: [...]}}' "
            "(docs/mujoco.md), or pass platform=[joint names] (--platform-joints on the command line)")
    mj = read_mjcf(xpath, allow_external_meshes=allow_external_meshes)
    raw = {k: v for k, v in side.items() if k != "mjcf"}
    raw.update(actuated=list(mj.actuated), closures=list(mj.closures),
               actuator_limits=_actuator_limits(side, mj, xpath))
    idle_policy = _idle_policy(raw, ypath or xpath)
    robot_name = _text(raw.get("name", mj.name), "name", ypath or xpath)
    robot = _assemble(robot_name, raw, xpath, xpath.resolve(), mj.model, mj.visual, mj.missing_meshes,
                      mj.external_meshes, None, {}, idle_policy, check)
    robot.yaml_path = ypath if ypath is not None else xpath  # what load_robot reads back (campaign workers)
    return robot


def _read_sidecar(xpath: Path | None, ypath: Path | None) -> tuple[Path, Path | None, dict]:
    """``(MJCF path, YAML path or None, YAML mapping or {})``: the YAML beside ``xpath`` when there is
    one, or the MJCF file the YAML ``ypath`` names; its keys checked."""
    if ypath is None and xpath.with_suffix(".yaml").is_file():
        ypath = xpath.with_suffix(".yaml")
    if ypath is None:
        return xpath, None, {}
    side = read_yaml(ypath)
    if not isinstance(side, dict):
        raise DescriptionError(f"{ypath.name}: the YAML beside an MJCF file must be a mapping, got {type(side).__name__}")
    if "mjcf" not in side:
        raise DescriptionError(
            f"{ypath.name} beside {xpath.name} has no 'mjcf' key: it is not the YAML of this MJCF file (a URDF "
            f"closure file?); add 'mjcf: {xpath.name}' to it, or keep the MJCF file in another folder")
    _check_keys(side, MJCF_SIDECAR_KEYS, "", ypath)
    for key in ("platform", "reference", "singularity", "workspace"):
        _check_keys(_mapping(side, key, ypath), NESTED_KEYS[key], f" in '{key}'", ypath)
    target = (ypath.parent / _text(side["mjcf"], "mjcf", ypath)).resolve()
    return sidecar_model_file(target, xpath, "mjcf", ".xml", ypath), ypath, side


def _actuator_limits(side: dict, mj: MjcfContent, xpath: Path):
    """The YAML's ``actuator_limits``, else the MJCF actuators' ranges (all of them or none), else None."""
    limits = side.get("actuator_limits")
    if limits is None and any(v is not None for v in mj.limits):
        if any(v is None for v in mj.limits):
            free = [j for j, v in zip(mj.actuated, mj.limits) if v is None]
            raise DescriptionError(
                f"{xpath.name}: the actuators of joints {bounded_repr(free, 200)} have no force range (or motor control "
                "range) while the others have one; give every actuator a range, or actuator_limits in the YAML")
        limits = list(mj.limits)
    return limits
