"""A robot from an SDFormat model and the YAML beside it (docs/robot-format.md, "SDF import").

The SDF file gives the links, joints, poses, limits and loops (:func:`.sdf_read.read_sdf`); the
YAML (its ``sdf`` key names the file) gives what SDF cannot say: ``actuated`` and ``platform``
(required), and optionally ``links`` (the links kept), ``rigid`` (joints held at 0),
``tilting_hinges`` (rod hinges that also tilt), ``reference``, ``singularity``, ``workspace``,
``actuator_limits`` (default: the actuated joints' SDF effort limits, when all have one), ``idle``,
``name``, ``description``. ``sdf`` is a path relative to the YAML, or ``{package: DIST, path: FILE}``:
the file ``FILE`` among the installed files of the Python distribution ``DIST``
(``importlib.metadata``: example-robot-data installs its robots as data files, with no module).
"""

from __future__ import annotations

from importlib import metadata
from pathlib import Path

from .._yaml import read_yaml
from ..errors import DescriptionError, MissingDependencyError, MobilityError, RobotNotFoundError
from ..validation import bounded_repr
from .assemble import _assemble
from .model import ParallelRobot
from .schema import NESTED_KEYS, _check_keys, _idle_policy, _mapping, _names, _text, sidecar_model_file
from .sdf_read import SdfContent, read_sdf

__all__ = ["SDF_SIDECAR_KEYS", "package_file"]

#: keys of the YAML beside an SDF file
SDF_SIDECAR_KEYS = ("sdf", "name", "actuated", "platform", "links", "rigid", "tilting_hinges", "reference",
                    "singularity", "workspace", "description", "actuator_limits", "idle")
#: the optional dependencies a built-in robot's ``sdf: {package: ...}`` may name, and their pip extra
EXTRAS = {"example-robot-data": "robots"}


def package_file(dist: str, rel: str, ypath: Path) -> Path:
    """The installed file ``rel`` (a path ending) of the Python distribution ``dist``.

    Found through the distribution's own record of its files (``importlib.metadata``), wherever
    the installer put them (example-robot-data: ``site-packages/cmeel.prefix/share/...``). A
    missing distribution is a :class:`~parallel_ctc.errors.MissingDependencyError` naming the
    ``pip install``; a missing file a :class:`~parallel_ctc.errors.RobotNotFoundError`.
    """
    try:
        d = metadata.distribution(dist)
    except metadata.PackageNotFoundError:
        extra = EXTRAS.get(dist)
        how = f'pip install "parallel_ctc[{extra}]" (or pip install {dist})' if extra else f"pip install {dist}"
        raise MissingDependencyError(f"{ypath.name}: the SDF file is part of the Python package '{dist}', which is "
                                     f"not installed: {how}") from None
    rel = rel.strip("/")
    for f in d.files or ():
        text = str(f).replace("\\", "/")
        if text == rel or text.endswith("/" + rel):
            return Path(d.locate_file(f)).resolve()
    raise RobotNotFoundError(f"{ypath.name}: the package '{dist}' {d.version} has no file ending in '{rel}'; fix the "
                             "'sdf' key (path: a file of that package)")


def _load_sdf(spath: Path | None, ypath: Path | None, *, check: bool, allow_external_meshes: bool) -> ParallelRobot:
    """A robot from an SDF file ``spath`` (its YAML, same stem, beside it) or from the YAML ``ypath``
    whose ``sdf`` key names the file. Visual geometry is not read (``allow_external_meshes`` unused)."""
    spath, ypath, side = _read_sidecar(spath, ypath)
    actuated = _names(side.get("actuated", []), "actuated", ypath)
    sdf = read_sdf(spath, links=_optional_names(side, "links", ypath),
                   rigid=_optional_names(side, "rigid", ypath) or (),
                   actuated=actuated, tilting_hinges=_optional_names(side, "tilting_hinges", ypath) or ())
    raw = {k: v for k, v in side.items() if k not in ("sdf", "links", "rigid", "tilting_hinges")}
    raw["closures"] = list(sdf.closures)
    raw["actuator_limits"] = _actuator_limits(side, sdf, actuated, spath)
    idle_policy = _idle_policy(raw, ypath)
    robot_name = _text(raw.get("name", sdf.name), "name", ypath)  # default: the SDF model's name
    try:
        robot = _assemble(robot_name, raw, ypath, spath.resolve(), sdf.model, None, [], [], None, {}, idle_policy,
                          check)
    except MobilityError as exc:
        if not sdf.cuts:
            raise
        raise MobilityError(f"{exc} (SDF loops closed at {bounded_repr(sdf.cuts, 200)}: a loop of parallel hinges "
                            "closed by one ball joint keeps a redundant out-of-plane row, and a loop of hinges that are not "
                            "parallel cannot move; let the rod's hinge tilt (tilting_hinges) or free a joint "
                            "held rigid, docs/robot-format.md 'SDF import')") from None
    robot.yaml_path = ypath  # what load_robot reads back (campaign workers)
    return robot


def _optional_names(side: dict, key: str, ypath: Path):
    return None if side.get(key) is None else _names(side[key], key, ypath)


def _read_sidecar(spath: Path | None, ypath: Path | None) -> tuple[Path, Path, dict]:
    """``(SDF path, YAML path, YAML mapping)``: the YAML beside ``spath``, or the SDF file the YAML names."""
    if ypath is None:
        ypath = spath.with_suffix(".yaml")
        if not ypath.is_file():
            raise RobotNotFoundError(
                f"{spath.name}: no YAML beside it ({ypath.name}): SDF cannot say which joints are actuated nor which "
                f"frame is the platform; write {ypath.name} with 'sdf: {spath.name}', 'actuated: [...]' and "
                "'platform: {frame: ..., coordinates: [...]}' (docs/robot-format.md, 'SDF import')")
    side = read_yaml(ypath)
    if not isinstance(side, dict):
        raise DescriptionError(f"{ypath.name}: the YAML of an SDF model must be a mapping, got {type(side).__name__}")
    if "sdf" not in side:
        raise DescriptionError(f"{ypath.name} beside {spath.name} has no 'sdf' key: it is not the YAML of this SDF "
                               f"file; add 'sdf: {spath.name}' to it")
    _check_keys(side, SDF_SIDECAR_KEYS, "", ypath)
    for key in ("platform", "reference", "singularity", "workspace"):
        _check_keys(_mapping(side, key, ypath), NESTED_KEYS[key], f" in '{key}'", ypath)
    return sidecar_model_file(_target(side["sdf"], ypath), spath, "sdf", ".sdf", ypath), ypath, side


def _target(value, ypath: Path) -> Path:
    """The SDF file the ``sdf`` key names: a path relative to the YAML, or ``{package, path}``."""
    if isinstance(value, dict):
        _check_keys(value, ("package", "path"), " in 'sdf'", ypath)
        if "package" not in value or "path" not in value:
            raise DescriptionError(f"{ypath.name}: 'sdf' as a mapping needs 'package' (a Python distribution) and "
                                   f"'path' (its file), got {bounded_repr(value)}")
        return package_file(_text(value["package"], "sdf.package", ypath), _text(value["path"], "sdf.path", ypath),
                            ypath)
    return (ypath.parent / _text(value, "sdf", ypath)).resolve()


def _actuator_limits(side: dict, sdf: SdfContent, actuated: list, spath: Path):
    """The YAML's ``actuator_limits``, else the actuated joints' SDF effort limits when every one has one."""
    limits = side.get("actuator_limits")
    if limits is None:
        efforts = [sdf.efforts.get(j) for j in actuated]
        if efforts and all(e is not None for e in efforts):
            limits = efforts
    return limits
