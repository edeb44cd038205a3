"""Loading a robot: :func:`load_robot` by built-in name or path, and the built-in robots' folder.

The argument is resolved to a closure YAML (beside a URDF, :mod:`.urdf`), to an MJCF file
(with the YAML beside it, :mod:`.mjcf_sidecar`) or to an SDF file (with the YAML beside it,
:mod:`.sdf_sidecar`); all end in :func:`.assemble._assemble`.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Sequence

from .._yaml import read_yaml
from ..errors import DescriptionError, InvalidInputError, RobotNotFoundError
from ..validation import bounded_repr, check_bool
from .mjcf_sidecar import _load_mjcf
from .model import ParallelRobot, _check_backend
from .sdf_sidecar import _load_sdf
from .urdf import _load_urdf

__all__ = ["load_robot", "builtin_robots", "robots_dir", "OPTIONAL_ROBOTS"]

#: built-in robots whose description is read from an optional package (their YAML in robots/<name>/,
#: the package that holds the model file, the pip extra that installs it)
OPTIONAL_ROBOTS = {"cassie_leg": ("example-robot-data", "robots")}


def robots_dir() -> Path:
    """Folder holding the built-in robots' ``urdf/`` and ``fivebar/`` folders.

    Installed wheels carry it as ``parallel_ctc/robots``; in a source checkout it is
    the repository's ``robots/``.
    """
    try:
        p = Path(str(resources.files("parallel_ctc") / "robots"))
        if (p / "urdf").is_dir():
            return p
    except (ModuleNotFoundError, TypeError):  # pragma: no cover
        pass
    p = Path(__file__).resolve().parents[2] / "robots"
    if (p / "urdf").is_dir():
        return p
    try:  # editable installs with a package-dir mapping
        import parallel_ctc.robots as _r  # noqa: F401

        return Path(list(_r.__path__)[0])
    except Exception as exc:  # pragma: no cover
        raise RobotNotFoundError(
            "the built-in robots folder was not found; reinstall parallel_ctc (pip install .)"
        ) from exc


def builtin_robots(optional: bool = False) -> list[str]:
    """Names of the built-in robots: those the package ships whole (closure files in ``robots/urdf/``).

    ``optional=True`` adds those read from an optional package (:data:`OPTIONAL_ROBOTS`: ``cassie_leg``
    from example-robot-data), listed whether it is installed or not: ``load_robot`` of one whose
    package is missing raises a :class:`~parallel_ctc.errors.MissingDependencyError` naming the
    ``pip install``. The default list is what the every-robot tests iterate, which must not need
    an optional package.
    """
    names = sorted(p.stem for p in (robots_dir() / "urdf").glob("*.yaml"))
    return names + sorted(OPTIONAL_ROBOTS) if optional else names


def _builtin_text() -> str:
    """The built-in robots for an error message: those shipped, then the optional ones and their package."""
    extra = "; ".join(f"{n} with {pkg} installed" for n, (pkg, _) in sorted(OPTIONAL_ROBOTS.items()))
    return ", ".join(builtin_robots()) + (f"; {extra}" if extra else "")


def _resolve(name_or_path: str | Path) -> Path:
    """The closure YAML (or MJCF .xml) a robot name, a file or a folder names."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        if not p.is_file():
            raise RobotNotFoundError(f"closure file '{p}' does not exist; give the path of an existing .yaml file")
        return p
    if p.suffix == ".xml":  # a MuJoCo model (its YAML beside it is optional)
        if not p.is_file():
            raise RobotNotFoundError(f"MJCF file '{p}' does not exist; give the path of an existing .xml file")
        return p
    if p.suffix == ".sdf":  # an SDFormat model (its YAML beside it is required: sdf_sidecar)
        if not p.is_file():
            raise RobotNotFoundError(f"SDF file '{p}' does not exist; give the path of an existing .sdf file")
        return p
    if p.suffix == ".urdf":
        y = p.with_suffix(".yaml")
        if not y.is_file():
            raise RobotNotFoundError(
                f"no closure file beside '{p}': expected '{y}' (see docs/robot-format.md)"
            )
        return y
    if p.is_dir():
        ys = sorted(p.glob("*.yaml"))
        if len(ys) == 1:
            return ys[0]
        raise RobotNotFoundError(f"folder '{p}' must hold exactly one closure .yaml, found {[y.name for y in ys]}")
    y = robots_dir() / "urdf" / f"{name_or_path}.yaml"
    if y.is_file():
        return y
    if name_or_path in OPTIONAL_ROBOTS:
        return robots_dir() / str(name_or_path) / f"{name_or_path}.yaml"
    raise RobotNotFoundError(
        f"unknown robot '{name_or_path}': not a built-in robot ({_builtin_text()}) "
        "and not a path to a .yaml, .urdf, MJCF .xml or .sdf file"
    )


def load_robot(name_or_path: str | Path, *, check: bool = True, allow_external_meshes: bool = False,
               platform: Sequence[str] | None = None, backend: str = "auto") -> ParallelRobot:
    """Load a parallel robot by built-in name (``"fivebar"``) or by path to its YAML/URDF.

    An empty or blank name is an :class:`~parallel_ctc.errors.InvalidInputError` listing the
    built-in robots (give ``"."`` or a Path for the current folder).

    The closure YAML (``docs/robot-format.md``) names the URDF, the actuated joints, the
    platform and the loop closures. Gepetto's ``joint_name``/``joint_type`` conversions
    are applied to the URDF model. Idle internal motions (a rod spinning between two ball
    joints, coaxial revolutes welded at a cut) are detected and, with ``idle: lock`` (the
    default), one joint per motion is locked at its closed value (``pin.buildReducedModel``);
    they are listed in ``robot.idle_motions``. With ``check=True`` the loader also closes the
    reference configuration and verifies the mobility (rank of the closure Jacobian);
    every problem raises a :class:`~parallel_ctc.errors.DescriptionError` subclass that
    says what is wrong and how to fix it. Unresolved meshes are left out of the visual
    model with one ``UserWarning`` (listed in ``robot.missing_meshes``). Mesh files are
    read only from the description's folders (:func:`~parallel_ctc.description.mesh_roots`: the URDF's and the
    YAML's, symbolic links followed, ``package://`` paths included) unless
    ``allow_external_meshes``; the others are never opened, left out of the visual model
    with one ``UserWarning`` naming them and the flag (listed in ``robot.external_meshes``).

    An SDFormat model (``robot.sdf`` with ``robot.yaml`` beside it, or a YAML with an ``sdf`` key) is
    read by :func:`~parallel_ctc.description.sdf_sidecar._load_sdf` (docs/robot-format.md, "SDF import"):
    its cycle-closing joints are the closures. ``"cassie_leg"`` reads example-robot-data's Cassie
    (a MissingDependencyError naming ``pip install "parallel_ctc[robots]"`` when it is absent).

    A MuJoCo model (``robot.xml``, or a YAML with an ``mjcf`` key) is read by
    :func:`~parallel_ctc.description.mjcf_sidecar._load_mjcf` (docs/mujoco.md): its
    ``connect``/``weld`` equalities are the closures, its actuators the actuated joints;
    ``platform`` (joint names) gives the platform joints when no YAML beside the file does.

    ``backend``: the hot-path kernels the robot's computations run on (:mod:`parallel_ctc.hotpath`):
    ``"auto"`` (the compiled ones when installed and able to serve this robot, else the pure-Python
    reference), ``"python"`` or ``"native"`` (InvalidInputError with the reason when unavailable).
    ``robot.backend`` says which one runs; ``robot.create_data(backend=...)`` gives data of another
    backend and ``robot.with_backend(...)`` a robot whose default is another.
    """
    allow_external_meshes = check_bool("allow_external_meshes", allow_external_meshes)
    backend = _check_backend(backend)
    robot = _load(name_or_path, check, allow_external_meshes, platform)
    return robot if backend == "auto" else robot.with_backend(backend)


def _load(name_or_path, check, allow_external_meshes, platform) -> ParallelRobot:
    """:func:`load_robot` after its argument checks."""
 # a name or path of the right type, and OS-level path errors as the package's own
    if not isinstance(name_or_path, (str, Path)):
        raise InvalidInputError(f"load_robot: name_or_path must be a robot name or a path (str or Path), got "
                                f"{type(name_or_path).__name__} {bounded_repr(name_or_path)}")
    if isinstance(name_or_path, str) and not name_or_path.strip():  # Path('') would be the current folder
        raise InvalidInputError(f"load_robot: the robot name is empty ({bounded_repr(name_or_path)}); give a built-in "
                                f"robot ({_builtin_text()}) or the path of a closure .yaml, a .urdf "
                                "with its .yaml beside it, a MuJoCo .xml, an .sdf with its .yaml beside it or a folder "
                                "holding one closure .yaml "
                                "(docs/robot-format.md)")
    try:
        ypath = _resolve(name_or_path)
    except RobotNotFoundError:
        raise
    except OSError as exc:  # e.g. a file name too long, a permission denied
        text = str(name_or_path)
        shown = text if len(text) <= 120 else text[:120] + f"... ({len(text)} chars)"
        raise RobotNotFoundError(f"robot path '{shown}' cannot be used: {exc.strerror or type(exc).__name__}") from None
    if ypath.suffix == ".xml":
        return _load_mjcf(ypath, None, check=check, platform=platform, allow_external_meshes=allow_external_meshes)
    if ypath.suffix == ".sdf" and platform is None:
        return _load_sdf(ypath, None, check=check, allow_external_meshes=allow_external_meshes)
    raw = read_yaml(ypath) if ypath.suffix != ".sdf" else {}
    if not isinstance(raw, dict):
        raise DescriptionError(f"{ypath.name}: the closure file must be a YAML mapping, got {type(raw).__name__}")
    if "mjcf" in raw:  # the YAML beside a MuJoCo model
        return _load_mjcf(None, ypath, check=check, platform=platform, allow_external_meshes=allow_external_meshes)
    if platform is not None:
        raise InvalidInputError(f"load_robot: platform= is for MJCF files; {ypath.name} names its platform itself")
    if "sdf" in raw:  # the YAML beside an SDF model
        return _load_sdf(None, ypath, check=check, allow_external_meshes=allow_external_meshes)
    return _load_urdf(ypath, raw, check=check, allow_external_meshes=allow_external_meshes)
