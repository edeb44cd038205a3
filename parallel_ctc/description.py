"""Robot descriptions: a URDF tree plus loop-closure constraints (a YAML file beside it).

A :class:`ParallelRobot` is immutable: the Pinocchio model of the *virtual tree*
(each leg a serial chain from the base, the platform its own body on joints whose
coordinates are the platform coordinates x), the loop closures and the index sets
that split the tree velocity ``v = (qd_a, qd_d, xd)`` into actuated, passive and
platform parts. Scratch memory lives in a :class:`RobotData` from
:meth:`ParallelRobot.create_data` (Pinocchio's Model/Data split).

The closure file format is documented in ``docs/robot-format.md``. The keys of
Gepetto's example-parallel-robots YAML (``closed_loop``, ``type``, ``name_mot`` and the
``joint_name``/``joint_type`` conversions) are accepted too. Descriptions exported from
CAD often carry *idle internal motions* (a rod between two ball joints spinning about its
axis, coaxial revolutes welded at a cut); they are detected at load time and locked
(:class:`IdleMotion`).
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pinocchio as pin

from ._yaml import read_yaml
from .errors import (
    ClosureError,
    DescriptionError,
    InvalidInputError,
    MobilityError,
    RobotNotFoundError,
    UnknownNameError,
)
from .validation import bounded_repr, check_bool, short_path

__all__ = ["Closure", "IdleMotion", "ParallelRobot", "RobotData", "load_robot", "builtin_robots", "robots_dir"]

POINT_ROWS = ("x", "y", "z")
FRAME_ROWS = ("x", "y", "z", "rx", "ry", "rz")
#: platform coordinate names accepted for a virtual platform, with the joint that provides it
VIRTUAL_COORDS = {
    "x": ("PX", 0), "y": ("PY", 1), "z": ("PZ", 2),
    "rx": ("RX", 3), "ry": ("RY", 4), "rz": ("RZ", 5), "theta": ("RZ", 5),
}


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
    p = Path(__file__).resolve().parent.parent / "robots"
    if (p / "urdf").is_dir():
        return p
    try:  # editable installs with a package-dir mapping
        import parallel_ctc.robots as _r  # noqa: F401

        return Path(list(_r.__path__)[0])
    except Exception as exc:  # pragma: no cover
        raise RobotNotFoundError(
            "the built-in robots folder was not found; reinstall parallel_ctc (pip install .)"
        ) from exc


def builtin_robots() -> list[str]:
    """Names of the built-in robots (closure files in ``robots/urdf/``)."""
    return sorted(p.stem for p in (robots_dir() / "urdf").glob("*.yaml"))


@dataclass(frozen=True)
class Closure:
    """One loop closure: frame ``frame1`` (a leg tip) coincides with ``frame2`` (on the platform).

    ``kind`` is ``"point"`` (a cut revolute/spherical joint: the frame origins coincide)
    or ``"frame"`` (a weld: origins and orientations coincide). ``rows`` are the kept
    residual rows (0-5: ``x y z`` of ``p1 - p2`` in world axes and, for frames, ``rx ry rz``
    of ``log3(R2^T R1)``, the rotation of frame 1 relative to frame 2 in frame 2's axes,
    see :mod:`parallel_ctc.geometry`); a planar robot keeps the in-plane ones. ``leg_joints`` are the v-indices of the tree joints
    that move ``frame1`` and are not platform joints.
    """

    name: str
    frame1: str
    frame2: str
    kind: str
    rows: tuple[int, ...]
    frame1_id: int
    frame2_id: int
    leg_joints: tuple[int, ...]


@dataclass
class RobotData:
    """Per-use scratch memory of a :class:`ParallelRobot` (Pinocchio ``Data`` and buffers).

    ``ws`` is the hot-path workspace of the robot's kernels (:mod:`parallel_ctc.hotpath`): the
    preallocated buffers every kernel writes (with the Python backend it shares ``pin_data``,
    ``K_full`` and ``phi``); made on first use when None.
    """

    pin_data: Any
    K_full: np.ndarray  # (nc, nv) closure Jacobian
    phi: np.ndarray  # (nc,) closure residual
    extra: dict = field(default_factory=dict)
    ws: Any = None
    ws_kernels: Any = None  # the kernels ws belongs to (a workspace of other kernels is remade)


class ParallelRobot:
    """A parallel robot: virtual-tree Pinocchio model + loop closures (immutable).

    Attributes (all read-only by convention):

    - ``model``: ``pinocchio.Model`` of the tree; ``visual_model``: its visual geometry.
    - ``n``: degrees of freedom = number of actuators = number of platform velocity
      coordinates; ``m``: number of passive tree velocity coordinates; ``nc = m + n``
      closure rows.
    - ``idx_a``, ``idx_d``, ``idx_x``: index arrays into the tree velocity ``v`` of the
      actuated, passive and platform coordinates; ``idx_qa``, ``idx_qd``: into ``q``
      (``idx_qd`` holds every q index of the passive joints: 4 for a spherical one).
    - ``closures``: tuple of :class:`Closure`.
    - ``q_ref``: a closed reference configuration in the reference working mode.
    - ``idle_motions``: tuple of :class:`IdleMotion` found (and locked) at load time;
      ``model`` is then the reduced model, without the locked joints.
    - ``missing_meshes``: mesh files of the URDF that did not resolve (left out of
      ``visual_model``); ``external_meshes``: those outside the description's folders,
      not read (left out) because ``load_robot`` was not given ``allow_external_meshes``;
      ``joint_conversions``: the Gepetto ``(joint, TYPE)`` pairs applied.
    """

    def __init__(
        self,
        name: str,
        model: "pin.Model",
        closures: Sequence[Closure],
        actuated: Sequence[str],
        platform_joints: Sequence[str],
        *,
        visual_model: Any = None,
        urdf_path: Path | None = None,
        yaml_path: Path | None = None,
        options: dict | None = None,
        idle_motions: Sequence["IdleMotion"] = (),
        missing_meshes: Sequence[str] = (),
        external_meshes: Sequence[str] = (),
        joint_conversions: Sequence[tuple[str, str]] = (),
        backend: str = "auto",
    ):
        self._backend = _check_backend(backend)
        self._kernels = None  # the hot-path kernels, made on first use (see kernels)
        self._py_kernels = None
        self.name = name
        self.model = model
        self.visual_model = visual_model
        self.urdf_path = urdf_path
        self.yaml_path = yaml_path
        self.options = dict(options or {})
        self.closures = tuple(closures)
        self.idle_motions = tuple(idle_motions)
        self.missing_meshes = tuple(missing_meshes)
        self.external_meshes = tuple(external_meshes)
        self.joint_conversions = tuple(joint_conversions)
        self.actuated_joints = tuple(actuated)
        self.platform_joints = tuple(platform_joints)

        jid = {model.names[i]: i for i in range(1, model.njoints)}
        self._joint_ids = jid
        self.actuated_joint_ids = tuple(jid[j] for j in actuated)
        self.platform_joint_ids = tuple(jid[j] for j in platform_joints)
        plat = set(self.platform_joint_ids)
        act = set(self.actuated_joint_ids)
        self.passive_joint_ids = tuple(
            i for i in range(1, model.njoints) if i not in plat and i not in act and model.joints[i].nv > 0
        )
        self.passive_joints = tuple(model.names[i] for i in self.passive_joint_ids)

        def vidx(ids):
            out = []
            for i in ids:
                j = model.joints[i]
                out.extend(range(j.idx_v, j.idx_v + j.nv))
            return np.array(out, dtype=int)

        self.idx_a = vidx(self.actuated_joint_ids)
        self.idx_d = vidx(self.passive_joint_ids)
        self.idx_x = vidx(self.platform_joint_ids)
        self.idx_qa = np.array([model.joints[i].idx_q for i in self.actuated_joint_ids], dtype=int)
        self.idx_qd = np.array(
            [k for i in self.passive_joint_ids
             for k in range(model.joints[i].idx_q, model.joints[i].idx_q + model.joints[i].nq)], dtype=int)
        #: one name per passive velocity coordinate (``joint`` or ``joint[k]`` for a multi-DoF joint)
        self.passive_joints_v = tuple(
            model.names[i] if model.joints[i].nv == 1 else f"{model.names[i]}[{k}]"
            for i in self.passive_joint_ids for k in range(model.joints[i].nv))
        self.platform_coordinate_names_v = tuple(
            model.names[i] if model.joints[i].nv == 1 else f"{model.names[i]}[{k}]"
            for i in self.platform_joint_ids for k in range(model.joints[i].nv))
        self.idx_qx = np.concatenate(
            [np.arange(model.joints[i].idx_q, model.joints[i].idx_q + model.joints[i].nq) for i in self.platform_joint_ids]
        ).astype(int)
        self.n = len(self.idx_a)
        self.m = len(self.idx_d)
        self.nc = int(sum(len(c.rows) for c in self.closures))
        self.free_flyer = any(model.joints[i].shortname() == "JointModelFreeFlyer" for i in self.platform_joint_ids)
        # whether every actuated joint is prismatic (units of q_a: m) or revolute (rad)
        self.actuated_is_prismatic = np.array(
            ["JointModelP" in model.joints[i].shortname() for i in self.actuated_joint_ids]
        )
        self.platform_is_rotation = self._platform_rotation_mask()
        self.characteristic_length = float(self.options.get("characteristic_length", 1.0))
        sing = self.options.get("singularity", {}) or {}
        self.eps = float(sing.get("eps", 0.02))
        self.alpha = float(sing.get("alpha", 4.0))
        lim = self.options.get("actuator_limits")
        self.actuator_limits = None if lim is None else np.asarray(lim, dtype=float)
        ws = self.options.get("workspace") or {}
        self.workspace_lower = None if "lower" not in ws else np.asarray(ws["lower"], dtype=float)
        self.workspace_upper = None if "upper" not in ws else np.asarray(ws["upper"], dtype=float)
        # row bookkeeping: for each closure, its rows in the stacked residual
        offs, o = [], 0
        for c in self.closures:
            offs.append(np.arange(o, o + len(c.rows)))
            o += len(c.rows)
        self.closure_rows = tuple(offs)
        self.q_ref: np.ndarray | None = None

    # ------------------------------------------------------------------ helpers
    def _platform_rotation_mask(self) -> np.ndarray:
        mask = []
        for i in self.platform_joint_ids:
            s = self.model.joints[i].shortname()
            if s == "JointModelFreeFlyer":
                mask.extend([False] * 3 + [True] * 3)
            elif s == "JointModelPlanar":
                mask.extend([False, False, True])
            elif "JointModelP" in s:
                mask.extend([False] * self.model.joints[i].nv)
            else:
                mask.extend([True] * self.model.joints[i].nv)
        return np.array(mask, dtype=bool)

    def create_data(self) -> RobotData:
        """A fresh scratch workspace (Pinocchio Data + buffers) for this robot."""
        data = RobotData(
            pin_data=self.model.createData(),
            K_full=np.zeros((self.nc, self.model.nv)),
            phi=np.zeros(self.nc),
        )
        self.workspace(data)
        return data

    # ------------------------------------------------------------------ hot-path backend
    @property
    def kernels(self):
        """The hot-path kernels of this robot (:func:`parallel_ctc.hotpath.select` for its backend)."""
        k = self._kernels
        if k is None:
            from .hotpath import BackendUnavailable, select

            try:
                k = select(self, self._backend)
            except BackendUnavailable as exc:
                raise InvalidInputError(f"robot '{self.name}': backend='native' is not available: {exc}; "
                                        "use backend='auto' or 'python' (the pure-Python kernels)") from None
            self._kernels = k
        return k

    @property
    def backend(self) -> str:
        """The backend in use: ``"python"`` or ``"native"`` (``backend_reason`` says why not native)."""
        return self.kernels.backend

    @property
    def backend_reason(self) -> str:
        """Why ``backend="auto"`` runs the Python kernels ("" when native, or when python was asked)."""
        return self.kernels.reason if self._backend == "auto" else ""

    def use_backend(self, backend: str) -> "ParallelRobot":
        """Select the hot-path backend: ``"auto"`` (native when it loads, else Python), ``"python"`` or
        ``"native"`` (InvalidInputError with the reason when unavailable). Data made before keep theirs."""
        self._backend = _check_backend(backend)
        self._kernels = self._py_kernels = None
        self.kernels  # noqa: B018 - a native backend that cannot serve this robot fails here
        return self

    @property
    def python_kernels(self):
        """The pure-Python kernels of this robot (the reference implementation), whatever its backend."""
        k = self.kernels
        if k.backend == "python":
            return k
        if self._py_kernels is None:
            from .hotpath import PythonKernels, build_spec

            self._py_kernels = PythonKernels(build_spec(self))
        return self._py_kernels

    def workspace(self, data: RobotData):
        """The hot-path workspace of ``data`` for this robot's kernels (made on first use).

        With the Python backend it shares ``data.pin_data``, ``data.K_full`` and ``data.phi``; with
        the native one ``data.K_full`` and ``data.phi`` become the native workspace's K and Phi
        (numpy views of its buffers), so that both read the closure kernel's last result."""
        k = self.kernels
        ws = data.ws
        if ws is None or data.ws_kernels is not k:
            if k.backend == "python":
                ws = k.workspace(data.pin_data, data.K_full, data.phi)
            else:
                ws = k.workspace()
                data.K_full, data.phi = ws.K, ws.phi
            data.ws, data.ws_kernels = ws, k
        return ws

    def python_workspace(self, data: RobotData):
        """A workspace of the Python kernels on ``data`` (the same as :meth:`workspace` with the Python
        backend); for the paths only the reference implementation covers. With another backend it has
        its own K and Phi (the other backend's workspace owns data.K_full and data.phi)."""
        k = self.kernels
        if k.backend == "python":
            return self.workspace(data)
        pk = self.python_kernels
        ws = data.extra.get("_python_ws")
        if ws is None or data.extra.get("_python_ws_kernels") is not pk:
            ws = data.extra["_python_ws"] = pk.workspace(data.pin_data)
            data.extra["_python_ws_kernels"] = pk
        return ws

    def model_changed(self) -> "ParallelRobot":
        """Remake the hot-path kernels after ``robot.model`` was edited in place (masses, inertias,
        friction): compiled kernels hold a copy of the model made when they were built (the Python
        kernels read it live). Data made before get new workspaces at their next use."""
        self._kernels = self._py_kernels = None
        return self

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_kernels"] = state["_py_kernels"] = None  # rebuilt on first use where unpickled
        return state

    def joint_id(self, name: str) -> int:
        try:
            return self._joint_ids[name]
        except KeyError:
            raise UnknownNameError(
                f"robot '{self.name}' has no joint '{name}'; valid joints: {sorted(self._joint_ids)}"
            ) from None

    def neutral(self) -> np.ndarray:
        return pin.neutral(self.model)

    # platform coordinates --------------------------------------------------
    def platform_coordinates(self, q: np.ndarray) -> np.ndarray:
        """Platform coordinates x (n,) of a tree configuration q.

        One value per 1-DoF platform joint; a free-flyer gives (x, y, z, roll, pitch, yaw)
        (m, rad; roll-pitch-yaw as in ``pinocchio.rpy``).
        """
        q = np.asarray(q, dtype=float)
        if not self.free_flyer:
            return q[self.idx_qx].copy()
        out = []
        for i in self.platform_joint_ids:
            j = self.model.joints[i]
            if j.shortname() == "JointModelFreeFlyer":
                qq = q[j.idx_q : j.idx_q + 7]
                R = pin.Quaternion(qq[6], qq[3], qq[4], qq[5]).normalized().matrix()
                out.extend(list(qq[:3]) + list(pin.rpy.matrixToRpy(R)))
            else:
                out.extend(list(q[j.idx_q : j.idx_q + j.nq]))
        return np.array(out)

    def set_platform(self, q: np.ndarray, x: Sequence[float]) -> np.ndarray:
        """Return a copy of q with the platform joints set to the coordinates x (n,)."""
        x = np.asarray(x, dtype=float).ravel()
        if x.shape != (self.n,):
            raise InvalidInputError(
                f"robot '{self.name}' has {self.n} platform coordinates, got {x.size}: {x.tolist()}"
            )
        if not np.all(np.isfinite(x)):
            raise InvalidInputError(f"platform coordinates must be finite, got {x.tolist()}")
        q = np.array(q, dtype=float)
        k = 0
        for i in self.platform_joint_ids:
            j = self.model.joints[i]
            if j.shortname() == "JointModelFreeFlyer":
                quat = pin.Quaternion(pin.rpy.rpyToMatrix(x[k + 3], x[k + 4], x[k + 5]))
                q[j.idx_q : j.idx_q + 3] = x[k : k + 3]
                q[j.idx_q + 3 : j.idx_q + 7] = quat.coeffs()
                k += 6
            else:
                q[j.idx_q : j.idx_q + j.nq] = x[k : k + j.nq]
                k += j.nq
        return q

    def actuated(self, q: np.ndarray) -> np.ndarray:
        """Actuated coordinates q_a (n,) of a tree configuration q."""
        return np.asarray(q, dtype=float)[self.idx_qa].copy()

    def set_actuated(self, q: np.ndarray, q_a: Sequence[float]) -> np.ndarray:
        q_a = np.asarray(q_a, dtype=float).ravel()
        if q_a.shape != (self.n,):
            raise InvalidInputError(
                f"robot '{self.name}' has {self.n} actuated joints {list(self.actuated_joints)}, "
                f"got {q_a.size} values: {q_a.tolist()}"
            )
        if not np.all(np.isfinite(q_a)):
            raise InvalidInputError(f"actuated coordinates must be finite, got {q_a.tolist()}")
        q = np.array(q, dtype=float)
        q[self.idx_qa] = q_a
        return q

    def summary(self) -> str:
        """A human-readable summary of the robot's structure."""
        lines = [
            f"robot {self.name}: {self.n} DoF, tree nq={self.model.nq} nv={self.model.nv}",
            f"  actuated joints ({self.n}): {', '.join(self.actuated_joints)}",
            f"  passive joints ({self.m}): {', '.join(self.passive_joints)}",
            f"  platform joints: {', '.join(self.platform_joints)}"
            + (" (free-flyer)" if self.free_flyer else ""),
            f"  closures ({len(self.closures)}, {self.nc} rows = m + n = {self.m} + {self.n}):",
        ]
        for c in self.closures:
            names = FRAME_ROWS if c.kind == "frame" else POINT_ROWS
            lines.append(f"    {c.name}: {c.frame1} <-> {c.frame2}, {c.kind}, rows [{' '.join(names[r] for r in c.rows)}]")
        if self.joint_conversions:
            lines.append("  joint conversions: " + ", ".join(f"{j} -> {t}" for j, t in self.joint_conversions))
        if self.idle_motions:
            lines.append(f"  idle motions ({len(self.idle_motions)}, one joint locked each):")
            lines.extend(f"    {m.describe()}" for m in self.idle_motions)
        if self.missing_meshes:
            lines.append(f"  missing meshes ({len(self.missing_meshes)}, not shown): "
                         + ", ".join(self.missing_meshes[:5]) + (" ..." if len(self.missing_meshes) > 5 else ""))
        if self.external_meshes:
            lines.append(f"  meshes outside the description's folder ({len(self.external_meshes)}, not read): "
                         + _some(self.external_meshes) + " (load with allow_external_meshes=True to read them)")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"ParallelRobot({self.name!r}, n={self.n}, m={self.m}, nc={self.nc})"


# =============================================================================== loading
def _resolve(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        if not p.is_file():
            raise RobotNotFoundError(f"closure file '{p}' does not exist; give the path of an existing .yaml file")
        return p
    if p.suffix == ".xml":  # a MuJoCo model (its YAML beside it is optional)
        if not p.is_file():
            raise RobotNotFoundError(f"MJCF file '{p}' does not exist; give the path of an existing .xml file")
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
    raise RobotNotFoundError(
        f"unknown robot '{name_or_path}': not a built-in robot ({', '.join(builtin_robots())}) "
        "and not a path to a .yaml, .urdf or MJCF .xml file"
    )


def _as_list(value, what: str, path: Path) -> list:
    if isinstance(value, str):
        return [value]
    if not isinstance(value, (list, tuple)):
        raise DescriptionError(
            f"{path.name}: '{what}' must be a list, got {type(value).__name__}: {bounded_repr(value)}"
        )
    return list(value)


# ------------------------------------------------------------------ schema of the closure file
TOP_KEYS = ("name", "urdf", "actuated", "platform", "closures", "reference", "singularity",
            "actuator_limits", "workspace", "description", "idle", "joint_name", "joint_type")
#: keys of Gepetto's example-parallel-robots convention (translated by _normalise)
GEPETTO_KEYS = ("closed_loop", "type", "name_mot", "rows")
NESTED_KEYS = {
    "platform": ("joints", "frame", "coordinates"),
    "reference": ("platform", "seed", "characteristic_length"),
    "singularity": ("eps", "alpha"),
    "workspace": ("lower", "upper"),
}
CLOSURE_KEYS = ("name", "frames", "kind", "rows")
#: what the loader does with idle internal motions (``idle:`` key); the first is the default
IDLE_POLICIES = ("lock", "keep")
#: Gepetto ``joint_type`` conversions: what each does to the joint named in ``joint_name``
JOINT_CONVERSIONS = {
    "SPHERICAL": "replaced by a spherical joint (3 DoF) at the same placement",
    "CARDAN": "replaced by two revolutes about the joint frame's x then y axes (<name>_X, <name>_Y)",
    "UJOINT": "the same as CARDAN",
    "FIXED": "removed: locked at its neutral value (0)",
}


def _text(value, what: str, path: Path) -> str:
    if not isinstance(value, str) or not value:
        raise DescriptionError(f"{path.name}: '{what}' must be a non-empty string, got {bounded_repr(value)}")
    return value


def _names(value, what: str, path: Path) -> list[str]:
    return [_text(v, f"{what}[{i}]", path) for i, v in enumerate(_as_list(value, what, path))]


def _mapping(raw: dict, key: str, path: Path) -> dict:
    value = raw.get(key)
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise DescriptionError(
            f"{path.name}: '{key}' must be a mapping ({{key: value, ...}}), got {type(value).__name__}: {bounded_repr(value)}"
        )
    return value


def _check_keys(mapping: dict, valid: Sequence[str], where: str, path: Path) -> None:
    bad = [k for k in mapping if not isinstance(k, str)]
    if bad:
        raise DescriptionError(f"{path.name}: keys must be strings{where}, got {bounded_repr(bad[0])}; valid keys: {sorted(valid)}")
    unknown = sorted(set(mapping) - set(valid))
    if unknown:
        shown = [k if len(k) <= 40 else k[:37] + "..." for k in unknown[:10]]
        raise DescriptionError(f"{path.name}: unknown keys {shown}{where}; valid keys: {sorted(valid)}")


def _value(path: Path, fn, name: str, *args, **kw):
    """Run a ``validation.check_*`` helper and report its failure as a DescriptionError of this file."""
    try:
        return fn(name, *args, **kw)
    except InvalidInputError as exc:
        raise DescriptionError(f"{path.name}: {exc}") from None


def _normalise(raw: dict, path: Path) -> tuple[dict, dict[str, str]]:
    """Translate the Gepetto keys (closed_loop/type/name_mot) to this package's schema.

    Returns the translated mapping and the joint conversions ``{joint: TYPE}`` of the
    ``joint_name`` / ``joint_type`` keys (accepted in both conventions).
    """
    conversions = _conversions(raw, path)
    raw = {k: v for k, v in raw.items() if k not in ("joint_name", "joint_type")}
    if "closed_loop" in raw or "name_mot" in raw:
        if "closures" in raw or "actuated" in raw:
            raise DescriptionError(
                f"{path.name}: mixes Gepetto keys (closed_loop/name_mot) with closures/actuated; use one convention"
            )
        loops = _as_list(raw.get("closed_loop", []), "closed_loop", path)
        types = _as_list(raw.get("type", ["6d"] * len(loops)), "type", path)
        if len(types) != len(loops):
            raise DescriptionError(
                f"{path.name}: 'type' has {len(types)} entries but 'closed_loop' has {len(loops)}; give one type per loop"
            )
        rows_all = raw.get("rows")
        if rows_all is not None and not isinstance(rows_all, list):
            raise DescriptionError(f"{path.name}: 'rows' must be a list with one list of rows per loop, got {bounded_repr(rows_all)}")
        closures = []
        for k, (pair, t) in enumerate(zip(loops, types)):
            t = str(t).lower() if isinstance(t, str) else t
            if t not in ("3d", "6d"):
                raise DescriptionError(f"{path.name}: closure type {bounded_repr(t)} is not one of 3d, 6d")
            c = {"name": f"loop{k + 1}", "frames": pair, "kind": "point" if t == "3d" else "frame"}
            if rows_all is not None and k < len(rows_all):
                c["rows"] = rows_all[k]
            else:
                # Gepetto's format cannot say which rows a planar loop keeps: drop the rows
                # that vanish identically (e.g. z of a planar 3d loop) at load time.
                c["_auto_rows"] = True
            closures.append(c)
        out = {k: v for k, v in raw.items() if k not in GEPETTO_KEYS}
        out["closures"] = closures
        out["actuated"] = _as_list(raw.get("name_mot", []), "name_mot", path)
        return out, conversions
    for k in GEPETTO_KEYS:
        if k in raw:
            raise DescriptionError(
                f"{path.name}: '{k}' is a key of Gepetto's convention, which needs 'closed_loop' and 'name_mot'; "
                "in this package's convention write the rows inside each 'closures' entry"
            )
    for k, c in enumerate(_as_list(raw.get("closures", []), "closures", path)):
        if not isinstance(c, dict):
            raise DescriptionError(f"{path.name}: closure #{k + 1} must be a mapping with 'frames' and 'kind'")
        _check_keys(c, CLOSURE_KEYS, f" in closure #{k + 1}", path)
    return raw, conversions


def _conversions(raw: dict, path: Path) -> dict[str, str]:
    if "joint_name" not in raw and "joint_type" not in raw:
        return {}
    names = _names(raw.get("joint_name", []), "joint_name", path)
    types = _as_list(raw.get("joint_type", []), "joint_type", path)
    if len(names) != len(types):
        raise DescriptionError(
            f"{path.name}: 'joint_name' has {len(names)} entries but 'joint_type' has {len(types)}; give one type per joint"
        )
    out: dict[str, str] = {}
    for j, t in zip(names, types):
        tt = t.upper() if isinstance(t, str) else None
        if tt not in JOINT_CONVERSIONS:
            raise DescriptionError(
                f"{path.name}: joint_type {bounded_repr(t)} of joint '{j}' is not supported; valid types: "
                f"{sorted(JOINT_CONVERSIONS)}"
            )
        if j in out:
            raise DescriptionError(f"{path.name}: joint_name lists '{j}' twice; give one joint_type per joint")
        out[j] = "CARDAN" if tt == "UJOINT" else tt
    return out


# ------------------------------------------------------------------ URDF, meshes, conversions
def _drop_visuals(text: str, filenames) -> str | None:
    """The URDF text without the <visual> elements whose mesh is one of ``filenames`` (None: none found)."""
    import xml.etree.ElementTree as ET

    names = {filenames} if isinstance(filenames, str) else set(filenames)
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return None
    removed = 0
    for link in root.iter("link"):
        for vis in list(link.findall("visual")):
            mesh = vis.find("geometry/mesh")
            if mesh is not None and mesh.get("filename") in names:
                link.remove(vis)
                removed += 1
    return ET.tostring(root, encoding="unicode") if removed else None


def _some(names, k: int = 5) -> str:
    """The first ``k`` names (each bounded), then how many more."""
    return ", ".join(short_path(n, 120) for n in names[:k]) + (f" and {len(names) - k} more" if len(names) > k else "")


def mesh_roots(*files) -> tuple[Path, ...]:
    """The folders mesh files may be read from: those of the description's files.

    ``files`` are the robot's URDF and closure YAML paths (``None`` ignored); each folder
    is resolved (symbolic links followed). ``package://`` paths resolve in the URDF's
    folder and its parent (:func:`load_robot`); a mesh they find is read only if it lies
    in one of these folders too. Used by :func:`load_robot` and ``viz.check_mesh_paths``:
    one rule for reading and for embedding meshes.
    """
    roots: list[Path] = []
    for f in files:
        if f is not None:
            r = Path(f).resolve().parent
            if r not in roots:
                roots.append(r)
    return tuple(roots)


def mesh_is_inside(path, roots) -> bool:
    """Whether the file ``path`` (resolved, symbolic links followed) lies in one of ``roots``."""
    real = Path(path).resolve()
    return any(real == r or r in real.parents for r in roots)


def _package_dirs(upath: Path) -> list[str]:
    """Where ``package://`` and relative mesh paths are looked up: beside the URDF, then its parent folder."""
    return [str(upath.parent), str(upath.parent.parent)]


def _mesh_file(filename: str, dirs: list[str]) -> Path | None:
    """The file a URDF mesh ``filename`` names, found as Pinocchio 4.1 finds it
    (``retrieveResourcePath``) but only in ``dirs``: ``package://``/``model://`` and
    relative paths in each of ``dirs`` in turn, ``file://`` and absolute paths as given.
    None when it is found nowhere there, or for a scheme Pinocchio does not read.
    """
    scheme, sep, rest = filename.partition("://")
    if sep and scheme == "file":
        p = Path(rest)
        return p if p.exists() else None
    if sep and scheme not in ("package", "model"):
        return None
    rel = rest if sep else filename
    if not sep and Path(rel).is_absolute():
        return Path(rel) if Path(rel).exists() else None
    for d in dirs:
        if Path(d, rel).exists():
            return Path(d, rel)
    return None


def _restrict_meshes(text: str, upath: Path, roots) -> tuple[str | None, list[str], list[str]]:
    """Left out before Pinocchio reads any mesh: the visuals whose file is outside ``roots``.

    Returns ``(URDF text without them or None when none is left out, external filenames,
    filenames found nowhere in the package folders)``; the latter are left out too (else
    Pinocchio would look for them in ``ROS_PACKAGE_PATH``, outside the description).
    """
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return None, [], []
    dirs = _package_dirs(upath)
    external: list[str] = []
    missing: list[str] = []
    for link in root.iter("link"):
        for vis in link.findall("visual"):
            mesh = vis.find("geometry/mesh")
            name = None if mesh is None else mesh.get("filename")
            if not name or name in external or name in missing:
                continue
            scheme, sep, _ = name.partition("://")
            if sep and scheme not in ("package", "model", "file"):
                continue  # Pinocchio refuses the scheme itself: no visuals (see _build_visual)
            found = _mesh_file(name, dirs)
            if found is None:
                missing.append(name)
            elif not mesh_is_inside(found, roots):
                external.append(name)
    if not external and not missing:
        return None, [], []
    return _drop_visuals(text, external + missing), external, missing


def _build_visual(model, upath: Path, roots=None):
    """Visual GeometryModel of the URDF; meshes that do not resolve, or that lie outside
    ``roots`` (:func:`mesh_roots`; ``None``: no restriction), are left out and listed.

    Returns ``(visual or None, missing mesh file names, external mesh file names, URDF
    text used or None)``; the text (the URDF without the visuals left out) rebuilds the
    geometry for a converted model. Meshes are looked up beside the URDF and in its parent
    folder (``package://``). With ``roots`` no mesh file outside them is ever opened.
    """
    dirs = _package_dirs(upath)
    text: str | None = None
    missing: list[str] = []
    external: list[str] = []
    if roots is not None:
        text, external, missing = _restrict_meshes(upath.read_text(encoding="utf-8", errors="replace"), upath, roots)
    for _ in range(1000):
        try:
            if text is None:
                geom = pin.buildGeomFromUrdf(model, str(upath), pin.GeometryType.VISUAL, package_dirs=dirs)
            else:
                geom = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL, package_dirs=dirs)
            return geom, missing, external, text
        except ValueError as exc:
            m = re.search(r"Mesh (.+?) could not be found", str(exc))
            if m is None:
                break
            missing.append(m.group(1))
            text = _drop_visuals(text if text is not None else upath.read_text(encoding="utf-8", errors="replace"), m.group(1))
            if text is None:
                break
        except Exception:  # pragma: no cover - any other geometry failure: no visuals
            break
    return None, missing, external, None


def _rebuild_visual(model, upath: Path, text: str | None):
    dirs = _package_dirs(upath)
    try:
        if text is None:
            return pin.buildGeomFromUrdf(model, str(upath), pin.GeometryType.VISUAL, package_dirs=dirs)
        return pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL, package_dirs=dirs)
    except Exception:  # pragma: no cover - the first build succeeded, so does this one
        return None


_PER_Q = ("lowerPositionLimit", "upperPositionLimit", "positionLimitMargin")
_PER_V = ("lowerEffortLimit", "upperEffortLimit", "lowerVelocityLimit", "upperVelocityLimit",
          "lowerDryFrictionLimit", "upperDryFrictionLimit", "damping", "armature", "rotorInertia", "rotorGearRatio")


def _rebuild_model(model, replace: dict[str, list]):
    """A copy of ``model`` in which each joint named in ``replace`` becomes a chain of joints.

    ``replace[name]`` is a list of ``(new name, JointModel, placement)``: the first placement
    is composed after the joint's own placement, the body (inertia) and every frame of the
    joint move to the last joint of the chain. Unchanged joints keep their limits, friction
    and damping. Returns the new model.
    """
    new = pin.Model()
    new.name = model.name
    new.gravity = model.gravity
    carried = {0: 0}  # old joint id -> new joint id that carries its body
    kept = []  # (old id, new id) of joints whose model is unchanged
    for i in range(1, model.njoints):
        name, jm, place = model.names[i], model.joints[i], model.jointPlacements[i]
        parent = carried[model.parents[i]]
        chain = replace.get(name)
        if chain:
            nid, M = parent, place
            for new_name, new_jm, placement in chain:
                nid = new.addJoint(nid, new_jm, M * placement, new_name)
                M = pin.SE3.Identity()
        else:
            nid = new.addJoint(parent, jm, place, name)
            kept.append((i, nid))
        new.appendBodyToJoint(nid, model.inertias[i], pin.SE3.Identity())
        carried[i] = nid
    for attr in _PER_Q + _PER_V:
        try:
            src, dst = np.array(getattr(model, attr)), np.array(getattr(new, attr))
        except AttributeError:  # pragma: no cover - attribute absent in this Pinocchio
            continue
        for i, nid in kept:
            a, b = model.joints[i], new.joints[nid]
            if attr in _PER_Q:
                dst[b.idx_q : b.idx_q + b.nq] = src[a.idx_q : a.idx_q + a.nq]
            else:
                dst[b.idx_v : b.idx_v + b.nv] = src[a.idx_v : a.idx_v + a.nv]
        try:
            setattr(new, attr, dst)
        except Exception:  # pragma: no cover - read-only alias
            pass
    frame_ids = {0: 0}
    for fid in range(1, len(model.frames)):
        f = model.frames[fid]
        nf = pin.Frame(f.name, carried[f.parentJoint], frame_ids.get(f.parentFrame, 0), f.placement, f.type, f.inertia)
        frame_ids[fid] = new.addFrame(nf, False)
    return new


def _convert_joints(model, conversions: dict[str, str], upath: Path, text: str | None, ypath: Path):
    """Apply Gepetto's ``joint_name``/``joint_type`` conversions (rebuild the Pinocchio model).

    Every joint keeps its placement, its body's inertia, its frames and (when its type is
    kept) its limits, friction and damping; SPHERICAL and CARDAN replace the joint model,
    FIXED joints are then locked at their neutral value with ``pin.buildReducedModel``.
    Returns ``(model, visual GeometryModel or None)``.
    """
    names = [model.names[i] for i in range(1, model.njoints)]
    unknown = [j for j in conversions if j not in names]
    if unknown:
        raise UnknownNameError(f"{ypath.name}: joint_name names unknown joint '{unknown[0]}'; valid joints: {names}")
    I = pin.SE3.Identity()
    replace = {}
    for name, kind in conversions.items():
        if kind == "SPHERICAL":
            replace[name] = [(name, pin.JointModelSpherical(), I)]
        elif kind == "CARDAN":
            replace[name] = [(name + "_X", pin.JointModelRX(), I), (name + "_Y", pin.JointModelRY(), I)]
    new = _rebuild_model(model, replace)
    visual = _rebuild_visual(new, upath, text)
    fixed = [new.getJointId(j) for j, k in conversions.items() if k == "FIXED"]
    if fixed:
        if visual is not None:
            new, visual = pin.buildReducedModel(new, visual, fixed, pin.neutral(new))
        else:
            new = pin.buildReducedModel(new, fixed, pin.neutral(new))
    return new, visual


# ------------------------------------------------------------------ idle internal motions
@dataclass(frozen=True)
class IdleMotion:
    """An idle internal motion: passive joints that move while the actuated joints and the platform stay still.

    A rod with a ball joint (three revolutes in CAD exports) at each end spins about its
    axis; two coaxial revolutes welded at a cut turn together. ``joints`` are the passive
    joints that move in it (at one of the sampled closed configurations at least),
    ``direction`` their rates along it at the reference configuration (unit norm, rad/s
    or m/s per unit, pivot component positive), ``locked_joint`` the joint locked to
    remove it (the largest component) and ``locked_value`` its value there (rad or m).
    A spin inside a spherical joint (Gepetto's SPHERICAL) is removed by replacing that
    joint with two revolutes normal to the spin axis at its closed orientation
    (``replaced_by``; ``locked_value`` is then 0).
    """

    joints: tuple[str, ...]
    direction: tuple[float, ...]
    locked_joint: str
    locked_value: float
    unit: str = "rad"
    replaced_by: tuple[str, ...] = ()

    def describe(self) -> str:
        if self.replaced_by:
            return (f"idle motion of [{', '.join(self.joints)}]: spin of spherical joint {self.locked_joint} locked at "
                    f"its closed orientation (replaced by revolutes {', '.join(self.replaced_by)})")
        return (f"idle motion of [{', '.join(self.joints)}]: locked {self.locked_joint} = "
                f"{self.locked_value:.6g} {self.unit}")


def _null_basis(M: np.ndarray, rtol: float = 1e-8) -> np.ndarray:
    """Orthonormal basis (cols, k) of the null space of M, rank by relative singular values."""
    if M.shape[1] == 0:
        return np.zeros((0, 0))
    _, s, Vt = np.linalg.svd(M, full_matrices=True)
    top = s[0] if s.size else 0.0
    rank = int(np.sum(s > rtol * max(top, 1e-300))) if top > 0 else 0
    return Vt[rank:].T.copy()


def _pivot_split(Z: np.ndarray, allowed: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """Split the null-space basis Z (m, k) into k motions, one locked coordinate each.

    Gauss-Jordan elimination of Z^T with full pivoting restricted to the ``allowed``
    columns (1-DoF joints): each pivot is the largest remaining component, so disjoint
    motions (two rods) come out separated, each with its own largest component as pivot.
    Returns the rows (k, m) (1 at their pivot, 0 at the other pivots) and the pivots.
    """
    R = Z.T.copy()
    k = R.shape[0]
    rows_left = list(range(k))
    pivots: list[int] = [-1] * k
    for _ in range(k):
        sub = np.abs(R[np.ix_(rows_left, allowed)])
        if sub.size == 0 or sub.max() < 1e-6:
            break
        a, b = np.unravel_index(int(np.argmax(sub)), sub.shape)
        i, j = rows_left[a], int(allowed[b])
        R[i] /= R[i, j]
        for i2 in range(k):
            if i2 != i:
                R[i2] -= R[i2, j] * R[i]
        rows_left.remove(i)
        pivots[i] = j
    done = [i for i in range(k) if pivots[i] >= 0]
    return R[done], [pivots[i] for i in done], R[rows_left]


def _spherical_spins(robot, rest: np.ndarray) -> list[tuple[int, np.ndarray]] | None:
    """Split motions with no 1-DoF component into spins inside single spherical joints.

    Returns ``[(joint id, unit angular velocity (3,) in the joint's child frame)]``, or None
    when ``rest`` (r, m) is not spanned by motions each inside one spherical joint.
    """
    out = []
    col = 0
    for i in robot.passive_joint_ids:
        jm = robot.model.joints[i]
        cols = np.arange(col, col + jm.nv)
        col += jm.nv
        if jm.shortname() != "JointModelSpherical":
            continue
        other = np.setdiff1d(np.arange(rest.shape[1]), cols)
        C = _null_basis(rest[:, other].T) if other.size else np.eye(rest.shape[0])
        for c in C.T:
            w = c @ rest
            out.append((i, w[cols] / np.linalg.norm(w[cols])))
    return out if len(out) == rest.shape[0] else None


def _sample_closed(robot, data, q_ref, n: int, free: str, rng) -> list[np.ndarray]:
    """Up to ``n`` closed configurations near q_ref: actuated and passive coordinates perturbed, re-closed."""
    from .geometry import solve_closure

    L = robot.characteristic_length
    scale = np.zeros(robot.model.nv)
    for ids in (robot.actuated_joint_ids, robot.passive_joint_ids):
        for i in ids:
            j = robot.model.joints[i]
            prism = "JointModelP" in j.shortname() and "Planar" not in j.shortname()
            scale[j.idx_v : j.idx_v + j.nv] = 0.1 * L if prism else 0.1
    out = []
    for _ in range(3 * n):
        if len(out) == n:
            break
        dv = rng.uniform(-1.0, 1.0, robot.model.nv) * scale
        for shrink in (1.0, 0.3, 0.1):
            try:
                q = solve_closure(robot, data, pin.integrate(robot.model, q_ref, shrink * dv), free=free, max_iter=80)
            except ClosureError:
                continue
            out.append(q)
            break
    return out


def _moving_joints(basis: np.ndarray, names, rel: float = 1e-6) -> list[str]:
    """The joints that move in the motions ``basis`` (rows: velocity coordinates named by
    ``names``; columns: motions): those with a component above ``rel`` times the largest,
    each named once, in the order of ``names``."""
    w = np.abs(basis).max(axis=1)
    return sorted({names[i] for i in np.flatnonzero(w > rel * w.max())}, key=list(names).index)


def _coupled_error(robot, ypath: Path, K: np.ndarray, idle: np.ndarray) -> MobilityError:
    """The MobilityError for motions left with the actuators locked that move the platform (not idle)."""
    cols = np.concatenate([robot.idx_d, robot.idx_x])
    W = _null_basis(K[:, cols])
    if idle.size:
        P = np.zeros((len(cols), idle.shape[1]))
        P[: robot.m] = idle
        W = W - P @ (P.T @ W)
    U, s, _ = np.linalg.svd(W, full_matrices=False) if W.size else (np.zeros((len(cols), 0)), np.zeros(0), None)
    U = U[:, s > 1e-6] if s.size else U
    names = list(robot.passive_joints_v) + list(robot.platform_coordinate_names_v)
    if U.shape[1]:
        moving = _moving_joints(U, names)
        return MobilityError(
            f"{ypath.name}: with the actuated joints locked the mechanism still moves ({U.shape[1]} DoF): "
            f"joints {bounded_repr(moving, 300)} move together with the platform, so this is not an idle motion; "
            "add closures or rows, or declare more actuated joints"
        )
    return MobilityError(
        f"{ypath.name}: mobility nv - rank(K) exceeds n = {robot.n}: with the platform fixed the actuated joints still move; "
        "check the closures and the actuated joints"
    )


def _find_idle(robot, ypath: Path, q_ref: np.ndarray) -> tuple[list[IdleMotion], list[int]]:
    """Idle internal motions of ``robot`` (closed at q_ref): the passive null space of K.

    At q_ref and at a few perturbed closed configurations, the null space of K_d (K
    restricted to the passive columns: actuated and platform velocities fixed) is
    computed. Idle motions are the directions present at every sample; a motion present
    at some samples only, or a mobility beyond n + k, is a :class:`MobilityError` naming
    the joints. Returns the motions (with the joint to lock) and the model joint ids to lock.
    """
    from .geometry import closure_jacobian

    data = robot.create_data()
    rng = np.random.default_rng(20261216)
    samples = [q_ref] + _sample_closed(robot, data, q_ref, 3, "passive_platform", rng)
    if len(samples) < 3:
        raise ClosureError(
            f"{ypath.name}: could not close configurations near the reference to check the idle motions "
            f"({len(samples) - 1} of 3); move reference.platform away from the workspace boundary"
        )
    one_dof = np.array([robot.model.joints[i].nv == 1 for i in robot.passive_joint_ids for _ in
                        range(robot.model.joints[i].nv)])
    Ks = [closure_jacobian(robot, data, q).copy() for q in samples]
    Zs = [_null_basis(K[:, robot.idx_d]) for K in Ks]
    ks = [Z.shape[1] for Z in Zs]
    names = robot.passive_joints_v
    if len(set(ks)) > 1:
        Z = Zs[int(np.argmax(ks))]
        joints = _moving_joints(Z, names)
        raise MobilityError(
            f"{ypath.name}: joints {bounded_repr(joints, 300)} move with the actuated joints and the platform still at some "
            f"sampled closed configurations but not at others (passive null-space dimensions {ks}): not an idle "
            "motion but a leg singularity or a motion coupled to the platform; move the reference away from it or fix "
            "the closures"
        )
    k = ks[0]
    for K, Z in zip(Ks, Zs):
        mob = robot.model.nv - int(np.linalg.matrix_rank(K, tol=1e-8 * max(np.linalg.norm(K, 2), 1e-300)))
        if mob > robot.n + k:
            raise _coupled_error(robot, ypath, K, Z)
    if k == 0:
        return [], [], []
    R, pivots, rest = _pivot_split(Zs[0], np.flatnonzero(one_dof))
    spins = []
    if rest.shape[0]:
        spins = _spherical_spins(robot, rest)
        if spins is None:
            joints = _moving_joints(rest.T, names)
            raise DescriptionError(
                f"{ypath.name}: an idle motion of joints {bounded_repr(joints, 300)} lies in multi-DoF joints only "
                "and not inside one spherical joint: locking whole joints cannot remove it; describe the ball "
                "joints as revolutes (or joint_type CARDAN) so that one of them can be locked"
            )
    supports = [set(np.flatnonzero(np.abs(r) > 1e-6 * np.abs(r).max())) for r in R]
    for Z in Zs[1:] if pivots else ():
        C = Z.T[:, pivots]  # (k, p): p = k unless some motions are spherical spins
        sv = np.linalg.svd(C, compute_uv=False)
        if sv[-1] < 1e-8 * sv[0]:
            raise MobilityError(
                f"{ypath.name}: the idle motions of joints {[names[p] for p in pivots]} cannot be removed by locking "
                "those joints at every sampled configuration; describe the mechanism without the duplicated joints"
            )
        Rs = np.linalg.pinv(C) @ Z.T
        for i, r in enumerate(Rs):
            supports[i] |= set(np.flatnonzero(np.abs(r) > 1e-6 * np.abs(r).max()))
    motions, lock_ids = [], []
    for i, p in enumerate(pivots):
        r = R[i] / np.linalg.norm(R[i])
        sup = sorted(supports[i])
        jname = names[p]
        jid = robot.model.getJointId(jname)
        jm = robot.model.joints[jid]
        qq = q_ref[jm.idx_q : jm.idx_q + jm.nq]
        value = float(np.arctan2(qq[1], qq[0])) if jm.nq == 2 else float(qq[0])  # continuous: (cos, sin)
        unit = "m" if "JointModelP" in jm.shortname() else "rad"
        motions.append(IdleMotion(tuple(names[j] for j in sup), tuple(float(r[j]) for j in sup), jname, value, unit))
        lock_ids.append(jid)
    order = np.argsort([robot.passive_joints_v.index(m.locked_joint) for m in motions])
    motions, lock_ids = [motions[i] for i in order], [lock_ids[i] for i in order]
    for jid, w in spins:
        jname = robot.model.names[jid]
        keep = np.abs(w) > 1e-9
        motions.append(IdleMotion(tuple(f"{jname}[{c}]" for c in np.flatnonzero(keep)), tuple(float(x) for x in w[keep]),
                                  jname, 0.0, "rad", replaced_by=(f"{jname}_u", f"{jname}_v")))
    return motions, lock_ids, spins


def _lock_spherical_spins(model, q, spins, upath: Path, text: str | None, visual):
    """Replace each spherical joint of ``spins`` by two revolutes normal to its idle spin axis.

    The joint's closed orientation R (from q) moves into the placement, so the new revolutes
    (``<name>_u``, ``<name>_v``, axes a1, a2 with a1, a2, w orthonormal in the child frame)
    are 0 at the reference. Returns ``(model, q in it, visual)``.
    """
    replace = {}
    for jid, w in spins:
        jm = model.joints[jid]
        x, y, z, qw = q[jm.idx_q : jm.idx_q + 4]
        R = pin.Quaternion(qw, x, y, z).normalized().matrix()
        a1 = np.cross(w, [1.0, 0.0, 0.0] if abs(w[0]) < 0.9 else [0.0, 1.0, 0.0])
        a1 /= np.linalg.norm(a1)
        a2 = np.cross(w, a1)
        name = model.names[jid]
        replace[name] = [(f"{name}_u", pin.JointModelRevoluteUnaligned(*a1), pin.SE3(R, np.zeros(3))),
                         (f"{name}_v", pin.JointModelRevoluteUnaligned(*a2), pin.SE3.Identity())]
    new = _rebuild_model(model, replace)
    q_new = _map_configuration(model, q, new)
    return new, q_new, (_rebuild_visual(new, upath, text) if visual is not None else None)


def _map_configuration(src_model, q, dst_model) -> np.ndarray:
    """q of ``src_model`` expressed in ``dst_model`` (joints matched by name; locked ones dropped)."""
    out = pin.neutral(dst_model)
    for i in range(1, dst_model.njoints):
        j = dst_model.joints[i]
        if not src_model.existJointName(dst_model.names[i]):
            continue  # a joint that replaces a locked spherical spin: 0 at the reference
        s = src_model.joints[src_model.getJointId(dst_model.names[i])]
        out[j.idx_q : j.idx_q + j.nq] = q[s.idx_q : s.idx_q + s.nq]
    return out


# ------------------------------------------------------------------ scope of the covered mechanisms
def _check_scope(model, actuated: list[str], platform_joints: list[str], specs: list[dict], ypath: Path) -> None:
    """Refuse mechanisms with several end-effectors (one fixed base + one platform is the covered class)."""
    plat = {model.getJointId(j) for j in platform_joints}
    floating = [i for i in range(1, model.njoints)
                if model.joints[i].shortname() == "JointModelFreeFlyer" and i not in plat]
    for i in floating:
        children = [model.names[c] for c in range(1, model.njoints) if i in model.supports[c] and c != i]
        if children:
            raise DescriptionError(
                f"{ypath.name}: joint '{model.names[i]}' is a floating joint that is not the platform and carries "
                f"joints {bounded_repr(children, 200)}: a floating base with several end-effectors (e.g. a biped with two "
                "feet) cannot be described with one platform; parallel_ctc covers one fixed base and one platform "
                "(see 'Covered mechanisms' in docs/robot-format.md)"
            )
    for j in actuated:
        jid = model.getJointId(j)
        above = [model.names[i] for i in model.supports[jid] if i in plat and i != jid]
        if above:
            raise DescriptionError(
                f"{ypath.name}: actuated joint '{j}' hangs from the platform joint '{above[0]}': the legs must start at "
                "the fixed base; a floating base carrying legs (a legged robot) is out of scope "
                "(see 'Covered mechanisms' in docs/robot-format.md)"
            )

    def branch(frame: str) -> int:
        sup = model.supports[model.frames[model.getFrameId(frame)].parentJoint]
        return int(sup[1]) if len(sup) > 1 else 0

    parent = {}

    def find(a):
        while parent.get(a, a) != a:
            a = parent[a]
        return a

    for c in specs:
        b1, b2 = branch(c["frame1"]), branch(c["frame2"])
        if b1 and b2:
            parent[find(b1)] = find(b2)
    plat_roots = {find(int(model.supports[i][1])) for i in plat}
    if not plat_roots:
        return
    for j in actuated:
        jid = model.getJointId(j)
        b = int(model.supports[jid][1])
        if find(b) not in plat_roots:
            ends = sorted({f for c in specs for f in (c["frame1"], c["frame2"])
                           if branch(f) and find(branch(f)) == find(b)})
            raise DescriptionError(
                f"{ypath.name}: the leg of actuated joint '{j}' closes on {bounded_repr(ends, 200)}, which no closure "
                "connects to the platform: several end bodies cannot be described with one platform "
                "(see 'Covered mechanisms' in docs/robot-format.md); tie every leg to the platform"
            )


# ------------------------------------------------------------------ load_robot
def _closure_specs(model, closures_raw: list, ypath: Path, need_frame) -> list[dict]:
    specs = []
    seen = set()
    for k, c in enumerate(closures_raw):
        if not isinstance(c, dict):
            raise DescriptionError(f"{ypath.name}: closure #{k + 1} must be a mapping with 'frames' and 'kind'")
        frames = _as_list(c.get("frames", []), f"closures[{k}].frames", ypath)
        if len(frames) != 2:
            raise DescriptionError(f"{ypath.name}: closure #{k + 1} needs exactly two frames, got {bounded_repr(frames)}")
        f1, f2 = (need_frame(_text(f, f"closures[{k}].frames", ypath)) for f in frames)
        if f1 == f2:
            raise DescriptionError(f"{ypath.name}: closure #{k + 1} ties frame '{f1}' to itself")
        kind = c.get("kind", "point")
        if kind not in ("point", "frame"):
            raise DescriptionError(
                f"{ypath.name}: closure #{k + 1} kind {bounded_repr(kind)} is not one of point, frame "
                "(point: a cut revolute/spherical joint; frame: a weld)"
            )
        names = POINT_ROWS if kind == "point" else FRAME_ROWS
        rows_raw = c.get("rows", list(names))
        rows = []
        for r in _as_list(rows_raw, f"closures[{k}].rows", ypath):
            if r not in names:
                raise DescriptionError(
                    f"{ypath.name}: closure #{k + 1} row {bounded_repr(r)} is not valid for a {kind} closure; "
                    f"valid rows: {list(names)}"
                )
            rows.append(names.index(r))
        if len(set(rows)) != len(rows):
            raise DescriptionError(f"{ypath.name}: closure #{k + 1} lists a row twice: {bounded_repr(rows_raw)}")
        if c.get("_auto_rows"):
            zero = _identically_zero_rows(model, f1, f2, kind)
            rows = [r for r in rows if r not in zero]
        key = frozenset((f1, f2))
        if key in seen:
            raise DescriptionError(
                f"{ypath.name}: duplicate closure between '{f1}' and '{f2}'; remove one of them"
            )
        seen.add(key)
        name = c.get("name", f"C{k + 1}")
        specs.append({"name": _text(name, f"closures[{k}].name", ypath), "frame1": f1, "frame2": f2,
                      "kind": kind, "rows": tuple(sorted(rows))})
    return specs


def _make_closures(model, specs: list[dict], platform_joints: Sequence[str]) -> list[Closure]:
    plat_ids = {model.getJointId(j) for j in platform_joints}
    out = []
    for c in specs:
        fid1, fid2 = model.getFrameId(c["frame1"]), model.getFrameId(c["frame2"])
        j1 = model.frames[fid1].parentJoint
        legv = []
        for i in model.supports[j1]:
            if i != 0 and i not in plat_ids:
                jm = model.joints[i]
                legv.extend(range(jm.idx_v, jm.idx_v + jm.nv))
        out.append(Closure(c["name"], c["frame1"], c["frame2"], c["kind"], c["rows"], fid1, fid2, tuple(legv)))
    return out


def _options(raw: dict, n: int, n_x: int, ypath: Path) -> dict:
    """Validated numeric options (type, finiteness, sign, range; messages name the key)."""
    from .validation import check_in_range, check_positive, check_vector

    ref = _mapping(raw, "reference", ypath)
    sing = _mapping(raw, "singularity", ypath)
    ws = _mapping(raw, "workspace", ypath)
    out: dict[str, Any] = {"reference": dict(ref)}
    out["characteristic_length"] = _value(
        ypath, check_positive, "reference.characteristic_length", ref.get("characteristic_length", 1.0),
        fix="give L in m, of the order of the platform size")
    eps = _value(ypath, check_positive, "singularity.eps", sing.get("eps", 0.02), fix="e.g. 0.02")
    alpha = _value(ypath, check_in_range, "singularity.alpha", sing.get("alpha", 4.0), 1.0, None, lo_open=True,
                   fix="alpha * eps is where the general model takes over, e.g. 4.0")
    if eps * alpha >= 1.0:
        raise DescriptionError(
            f"{ypath.name}: singularity.eps * alpha = {eps * alpha:.4g} must be < 1 (|delta| <= 1 always); lower eps or alpha"
        )
    out["singularity"] = {"eps": eps, "alpha": alpha}
    lim = raw.get("actuator_limits")
    if lim is not None:
        arr = _value(ypath, check_vector, "actuator_limits", _plain_numbers(lim), n,
                     fix=f"give {n} finite limits > 0 (N m or N), one per actuated joint")
        if not np.all(arr > 0):
            raise DescriptionError(
                f"{ypath.name}: actuator_limits = {bounded_repr(np.asarray(lim).tolist())}: every limit must be > 0 "
                "(N m or N); give the actuators' peak torques or forces"
            )
        out["actuator_limits"] = arr
    else:
        out["actuator_limits"] = None
    wsv = {}
    for key in ("lower", "upper"):
        if key in ws:
            wsv[key] = _value(ypath, check_vector, f"workspace.{key}", _plain_numbers(ws[key]), n_x,
                              fix=f"give {n_x} finite platform coordinates (m, rad)")
    if ("lower" in wsv) != ("upper" in wsv):
        raise DescriptionError(f"{ypath.name}: 'workspace' needs both 'lower' and 'upper' (a box of platform coordinates)")
    if wsv and not np.all(wsv["lower"] < wsv["upper"]):
        bad = int(np.flatnonzero(~(wsv["lower"] < wsv["upper"]))[0])
        raise DescriptionError(
            f"{ypath.name}: workspace.lower[{bad}] = {wsv['lower'][bad]:g} is not below workspace.upper[{bad}] = "
            f"{wsv['upper'][bad]:g}; give lower < upper on every coordinate"
        )
    out["workspace"] = wsv
    if "platform" in ref:
        out["reference"]["platform"] = _value(
            ypath, check_vector, "reference.platform", _plain_numbers(ref["platform"]), n_x,
            fix=f"give {n_x} finite platform coordinates (m, rad)")
    seed = ref.get("seed")
    if seed is not None:
        if not isinstance(seed, dict):
            raise DescriptionError(f"{ypath.name}: 'reference.seed' must map joint names to values, got {bounded_repr(seed)}")
        from .validation import check_number

        out["reference"]["seed"] = {
            _text(j, "reference.seed key", ypath): _value(ypath, check_number, f"reference.seed.{j}", v)
            for j, v in seed.items()
        }
    return out


def _plain_numbers(value):
    """``value`` unchanged unless it holds booleans (YAML ``yes``/``true``), which are not numbers."""
    if isinstance(value, bool) or (isinstance(value, list) and any(isinstance(v, bool) for v in value)):
        return "<booleans>" if not isinstance(value, list) else [str(v) if isinstance(v, bool) else v for v in value]
    return value


BACKENDS = ("auto", "python", "native")


def _check_backend(backend):
    from .validation import check_choice

    return check_choice("backend", backend, BACKENDS,
                        fix="'auto' (the compiled kernels when installed, else Python), 'python' or 'native'")


def load_robot(name_or_path: str | Path, *, check: bool = True, allow_external_meshes: bool = False,
               platform: Sequence[str] | None = None, backend: str = "auto") -> ParallelRobot:
    """Load a parallel robot by built-in name (``"fivebar"``) or by path to its YAML/URDF.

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
    read only from the description's folders (:func:`mesh_roots`: the URDF's and the
    YAML's, symbolic links followed, ``package://`` paths included) unless
    ``allow_external_meshes``; the others are never opened, left out of the visual model
    with one ``UserWarning`` naming them and the flag (listed in ``robot.external_meshes``).

    A MuJoCo model (``robot.xml``, or a YAML with an ``mjcf`` key) is read by
    :func:`_load_mjcf` (docs/mujoco.md): its ``connect``/``weld`` equalities are the closures,
    its actuators the actuated joints; ``platform`` (joint names) gives the platform joints
    when no YAML beside the file does.

    ``backend``: the hot-path kernels the robot's computations run on (:mod:`parallel_ctc.hotpath`):
    ``"auto"`` (the compiled ones when installed and able to serve this robot, else the pure-Python
    reference), ``"python"`` or ``"native"`` (InvalidInputError with the reason when unavailable).
    ``robot.backend`` says which one runs; ``robot.use_backend`` changes it.
    """
    allow_external_meshes = check_bool("allow_external_meshes", allow_external_meshes)
    backend = _check_backend(backend)
    robot = _load(name_or_path, check, allow_external_meshes, platform)
    if backend != "auto":
        robot.use_backend(backend)
    return robot


def _load(name_or_path, check, allow_external_meshes, platform) -> ParallelRobot:
    """:func:`load_robot` after its argument checks."""
    # (H5) a name or path of the right type, and OS-level path errors as the package's own
    if not isinstance(name_or_path, (str, Path)):
        raise InvalidInputError(f"load_robot: name_or_path must be a robot name or a path (str or Path), got "
                                f"{type(name_or_path).__name__} {bounded_repr(name_or_path)}")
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
    raw = read_yaml(ypath)
    if not isinstance(raw, dict):
        raise DescriptionError(f"{ypath.name}: the closure file must be a YAML mapping, got {type(raw).__name__}")
    if "mjcf" in raw:  # the YAML beside a MuJoCo model
        return _load_mjcf(None, ypath, check=check, platform=platform, allow_external_meshes=allow_external_meshes)
    if platform is not None:
        raise InvalidInputError(f"load_robot: platform= is for MJCF files; {ypath.name} names its platform itself")
    _check_keys(raw, TOP_KEYS + GEPETTO_KEYS, "", ypath)
    raw, conversions = _normalise(raw, ypath)
    _check_keys(raw, TOP_KEYS, "", ypath)
    for key, valid in NESTED_KEYS.items():
        _check_keys(_mapping(raw, key, ypath), valid, f" in '{key}'", ypath)
    idle_policy = raw.get("idle", IDLE_POLICIES[0])
    if idle_policy not in IDLE_POLICIES:
        raise DescriptionError(
            f"{ypath.name}: idle = {bounded_repr(idle_policy)} is not one of {list(IDLE_POLICIES)} "
            "(lock: lock one joint per idle internal motion, the default)"
        )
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
    if missing:
        warnings.warn(
            f"{upath.name}: {len(missing)} mesh file(s) not found, their visuals are left out: {_some(missing)} "
            f"(looked beside the URDF and in its parent folder)", UserWarning, stacklevel=2,
        )
    if external:
        warnings.warn(
            f"{upath.name}: {len(external)} mesh file(s) outside the description's folder "
            f"({', '.join(short_path(r, 80) for r in roots)}) are not read, their visuals are left out: "
            f"{_some(external)}; pass allow_external_meshes=True (--allow-external-meshes) to read them",
            UserWarning, stacklevel=2,
        )
    if conversions:
        model, visual = _convert_joints(model, conversions, upath, urdf_text, ypath)
    return _assemble(robot_name, raw, ypath, upath, model, visual, missing, external, urdf_text, conversions,
                     idle_policy, check)


def _assemble(robot_name, raw, ypath, upath, model, visual, missing, external, urdf_text, conversions, idle_policy,
              check) -> ParallelRobot:
    """The robot of a parsed description (tree + normalised closure mapping): names, platform,
    closures, scope, options, idle motions, mobility and reference (shared by URDF and MJCF)."""
    joint_names = [model.names[i] for i in range(1, model.njoints)]
    frame_names = [f.name for f in model.frames]

    def need_joint(j):
        if j not in joint_names:
            raise UnknownNameError(f"{ypath.name}: unknown joint {bounded_repr(j)}; valid joints: {joint_names}")
        return j

    def need_frame(f):
        if not model.existFrame(f):
            raise UnknownNameError(f"{ypath.name}: unknown frame {bounded_repr(f)}; valid frames: {frame_names}")
        return f

    actuated = [need_joint(j) for j in _names(raw.get("actuated", []), "actuated", ypath)]
    if not actuated:
        raise DescriptionError(f"{ypath.name}: no actuated joints; list them under 'actuated'")
    if len(set(actuated)) != len(actuated):
        raise DescriptionError(f"{ypath.name}: actuated joints listed twice: {bounded_repr(actuated)}")
    for j in actuated:
        jm = model.joints[model.getJointId(j)]
        if jm.nv != 1 or jm.nq != 1:
            raise DescriptionError(
                f"{ypath.name}: actuated joint '{j}' is a {jm.shortname()} with {jm.nv} DoF; "
                "actuated joints must be 1-DoF revolute or prismatic joints (nq = nv = 1): declare a "
                "'continuous' joint as 'revolute' with limits, and split a planar or floating joint into 1-DoF joints"
            )

    closures_raw = _as_list(raw.get("closures", []), "closures", ypath)
    plat = raw.get("platform")
    if not isinstance(plat, dict):
        raise DescriptionError(
            f"{ypath.name}: 'platform' is missing; give 'platform: {{joints: [...]}}' or "
            "'platform: {frame: NAME, coordinates: [x, y, ...]}'"
        )
    if "joints" in plat:
        if "frame" in plat or "coordinates" in plat:
            raise DescriptionError(f"{ypath.name}: 'platform' takes either 'joints' or 'frame' + 'coordinates', not both")
        platform_joints = [need_joint(j) for j in _names(plat["joints"], "platform.joints", ypath)]
    elif "frame" in plat:
        fname = need_frame(_text(plat["frame"], "platform.frame", ypath))
        coords = _names(plat.get("coordinates", []), "platform.coordinates", ypath)
        model, platform_joints, extra = _add_virtual_platform(model, fname, coords, ypath)
        closures_raw = closures_raw + [extra]
    else:
        raise DescriptionError(f"{ypath.name}: 'platform' needs 'joints' or 'frame' + 'coordinates'")
    clash = set(platform_joints) & set(actuated)
    if clash:
        raise DescriptionError(f"{ypath.name}: joints {sorted(clash)} are both actuated and platform joints")

    plat_ids = {model.getJointId(j) for j in platform_joints}
    specs = _closure_specs(model, closures_raw, ypath, need_frame)
    if not specs:
        raise DescriptionError(f"{ypath.name}: no loop closures; list them under 'closures'")
    _check_scope(model, actuated, platform_joints, specs, ypath)
    n_x = sum(model.joints[i].nv for i in plat_ids)
    options = _options(raw, len(actuated), n_x, ypath)
    options["idle"] = idle_policy
    common = dict(visual_model=visual, urdf_path=upath, yaml_path=ypath, options=options,
                  missing_meshes=tuple(missing), external_meshes=tuple(external),
                  joint_conversions=tuple(conversions.items()))
    robot = ParallelRobot(robot_name, model, _make_closures(model, specs, platform_joints), actuated,
                          platform_joints, **common)
    n_x = len(robot.idx_x)
    if n_x != robot.n:
        raise MobilityError(
            f"{ypath.name}: {robot.n} actuated joints but {n_x} platform velocity coordinates; "
            "a non-redundant parallel robot has as many actuators as platform DoF"
        )
    if robot.nc > robot.m + robot.n:
        raise MobilityError(
            f"{ypath.name}: the closures keep {robot.nc} rows but m + n = {robot.m} + {robot.n} = {robot.m + robot.n} "
            "(m passive, n actuated coordinates) are needed; "
            "remove redundant rows (e.g. keep only the in-plane rows [x, y] of a planar loop)"
        )
    if robot.nc < robot.m + robot.n:
        # fewer rows than unknowns: idle internal motions, or a mechanism that is not rigid
        # with its actuators locked; close the reference (least squares) and look
        q_full = _close_reference(robot, ypath, square=False)
        motions, lock_ids, spins = _find_idle(robot, ypath, q_full)
        if not motions:  # pragma: no cover - _find_idle raises when the mobility is too large
            raise MobilityError(f"{ypath.name}: {robot.nc} closure rows for m + n = {robot.m + robot.n} unknowns")
        if idle_policy == "keep":
            raise DescriptionError(
                f"{ypath.name}: idle: keep is not supported yet ({len(motions)} idle motion(s): "
                + "; ".join(f"[{', '.join(m.joints)}]" for m in motions)
                + "): carrying them needs a rank-revealing split of K_d through the kinematics and the dynamics; "
                "use idle: lock (the default), which locks one joint per motion and leaves the dynamics exact"
            )
        if spins:
            model, q_full, visual = _lock_spherical_spins(model, q_full, spins, upath, urdf_text, visual)
            lock_ids = [model.getJointId(robot.model.names[i]) for i in lock_ids]
        if not lock_ids:
            reduced, visual_r = model, visual
        elif visual is not None:
            reduced, visual_r = pin.buildReducedModel(model, visual, lock_ids, q_full)
        else:
            reduced, visual_r = pin.buildReducedModel(model, lock_ids, q_full), None
        common["visual_model"] = visual_r
        robot = ParallelRobot(robot_name, reduced, _make_closures(reduced, specs, platform_joints), actuated,
                              platform_joints, idle_motions=tuple(motions), **common)
        if robot.nc != robot.m + robot.n:
            raise MobilityError(
                f"{ypath.name}: after locking {len(motions)} idle motion(s) ({', '.join(m.locked_joint for m in motions)}) "
                f"the closures keep {robot.nc} rows but m + n = {robot.m} + {robot.n} = {robot.m + robot.n}; "
                "some closure rows are redundant: drop them"
            )
        q_red = _map_configuration(model, q_full, reduced)
        _check_reference(robot, ypath, guess=q_red, verify_samples=True)
        return robot
    if check:
        _check_reference(robot, ypath)
    return robot



#: keys of the YAML beside an MJCF file (docs/mujoco.md); closures, actuators and limits come from the MJCF
MJCF_SIDECAR_KEYS = ("mjcf", "name", "platform", "reference", "singularity", "workspace", "description",
                     "actuator_limits", "idle")


def _load_mjcf(xpath: Path | None, ypath: Path | None, *, check: bool, platform, allow_external_meshes: bool) -> ParallelRobot:
    """A robot from a MuJoCo MJCF file (read by :mod:`parallel_ctc._mjcf_read`) and the YAML beside it.

    ``xpath``: the .xml (its YAML, same stem, is read when it exists); ``ypath``: a YAML whose
    ``mjcf`` key names the .xml. The YAML gives what MJCF cannot say: ``platform`` (required,
    unless ``platform`` joint names are passed), ``reference``, ``singularity``, ``workspace``,
    ``name``, ``description``; ``actuator_limits`` replaces the actuators' ranges.
    """
    from ._mjcf_read import read_mjcf

    if ypath is None and xpath.with_suffix(".yaml").is_file():
        ypath = xpath.with_suffix(".yaml")
    side: dict = {}
    if ypath is not None:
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
        if xpath is None:
            if target.suffix != ".xml" or not target.is_file():
                raise RobotNotFoundError(f"{ypath.name}: mjcf file '{short_path(target)}' does not exist (or is not an .xml); "
                                         "fix the 'mjcf' key")
            xpath = target
        elif target != xpath.resolve():
            raise DescriptionError(f"{ypath.name}: its 'mjcf' key names '{target.name}', not '{xpath.name}'")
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
    limits = side.get("actuator_limits")
    if limits is None and any(v is not None for v in mj.limits):
        if any(v is None for v in mj.limits):
            free = [j for j, v in zip(mj.actuated, mj.limits) if v is None]
            raise DescriptionError(
                f"{xpath.name}: the actuators of joints {bounded_repr(free, 200)} have no force range (or motor control "
                "range) while the others have one; give every actuator a range, or actuator_limits in the YAML")
        limits = list(mj.limits)
    raw = {k: v for k, v in side.items() if k != "mjcf"}
    raw.update(actuated=list(mj.actuated), closures=list(mj.closures), actuator_limits=limits)
    idle_policy = raw.get("idle", IDLE_POLICIES[0])
    if idle_policy not in IDLE_POLICIES:
        raise DescriptionError(f"{(ypath or xpath).name}: idle = {bounded_repr(idle_policy)} is not one of {list(IDLE_POLICIES)}")
    robot_name = _text(raw.get("name", mj.name), "name", ypath or xpath)
    robot = _assemble(robot_name, raw, xpath, xpath.resolve(), mj.model, mj.visual, mj.missing_meshes,
                      mj.external_meshes, None, {}, idle_policy, check)
    robot.yaml_path = ypath if ypath is not None else xpath  # what load_robot reads back (campaign workers)
    return robot


#: a residual row (m or rad) and its Jacobian row below this at every sampled configuration
#: vanish identically (log3 of a rotation about a turned axis leaves ~1e-11 in the others)
ZERO_ROW_TOL = 1e-9


def _identically_zero_rows(model, f1: str, f2: str, kind: str, n_samples: int = 4) -> set[int]:
    """Rows of a closure residual that vanish at every configuration (sampled).

    A row is dropped when its residual and its Jacobian row are zero (below
    :data:`ZERO_ROW_TOL`) at ``n_samples`` random configurations: the out-of-plane rows of a planar loop
    written as a 3d/6d closure in Gepetto's format. The rows are those the robot will
    use, computed by :func:`parallel_ctc.geometry.closure_residual_and_jacobian` itself on
    a one-closure probe: ``[p1 - p2, log3(R2^T R1)]`` (the rotation of frame 1 relative to
    frame 2, in frame 2's axes) and ``K = [J1 - J2, Jlog3(R) R1^T (J1 - J2)_angular]``
    (the hot path's closure kernel, :mod:`parallel_ctc.hotpath.python.closure`).
    """
    from .hotpath.python.closure import ClosureProbe
    from .hotpath.spec import ClosureSpec

    nrows = 3 if kind == "point" else 6
    closure = ClosureSpec(model.getFrameId(f1), model.getFrameId(f2), kind, tuple(range(nrows)), (), 0)
    probe = ClosureProbe(model, (closure,))  # the geometry's own closure kernel on this one closure
    rng = np.random.default_rng(12345)
    zero = np.ones(nrows, dtype=bool)
    q0 = pin.neutral(model)
    for _ in range(n_samples):
        q = pin.integrate(model, q0, rng.uniform(-1.0, 1.0, model.nv))
        r, J = probe(q)
        zero &= (np.abs(r) < ZERO_ROW_TOL) & np.all(np.abs(J) < ZERO_ROW_TOL, axis=1)
    return {int(i) for i in np.flatnonzero(zero)}


def _add_virtual_platform(model, frame: str, coords: list[str], ypath: Path):
    """Add a massless platform on 1-DoF joints providing ``coords`` and a closure to ``frame``."""
    if not coords:
        raise DescriptionError(f"{ypath.name}: 'platform.coordinates' is empty; e.g. [x, y] or [x, y, theta]")
    bad = [c for c in coords if c not in VIRTUAL_COORDS]
    if bad:
        raise DescriptionError(
            f"{ypath.name}: unknown platform coordinates {bounded_repr(bad)}; valid: {sorted(VIRTUAL_COORDS)}"
        )
    if len(set(coords)) != len(coords):
        raise DescriptionError(f"{ypath.name}: 'platform.coordinates' lists a coordinate twice: {bounded_repr(coords)}")
    model = pin.Model(model)
    parent = 0
    names = []
    ctor = {
        "PX": pin.JointModelPX, "PY": pin.JointModelPY, "PZ": pin.JointModelPZ,
        "RX": pin.JointModelRX, "RY": pin.JointModelRY, "RZ": pin.JointModelRZ,
    }
    for c in coords:
        kind, _ = VIRTUAL_COORDS[c]
        jname = f"virtual_platform_{c}"
        parent = model.addJoint(parent, ctor[kind](), pin.SE3.Identity(), jname)
        model.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
        names.append(jname)
    model.addFrame(pin.Frame("virtual_platform", parent, model.getFrameId("universe"), pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    rot = any(VIRTUAL_COORDS[c][1] >= 3 for c in coords)
    kind = "frame" if rot else "point"
    names_rows = FRAME_ROWS if rot else POINT_ROWS
    rows = [names_rows[VIRTUAL_COORDS[c][1]] for c in coords]
    return model, names, {"name": "virtual_platform", "frames": [frame, "virtual_platform"], "kind": kind, "rows": rows}


def _close_reference(robot: ParallelRobot, ypath: Path, *, square: bool = True, guess=None) -> np.ndarray:
    """A closed configuration at ``reference`` (IGM at reference.platform, else closing from the seed).

    ``square=False`` (a description with idle motions, fewer rows than unknowns) solves by
    minimum-norm Gauss-Newton steps. ``guess`` replaces neutral + seed as the start.
    """
    from .geometry import inverse_geometry, solve_closure  # local import: geometry builds on this module

    ref = robot.options.get("reference") or {}
    if guess is None:
        q0 = robot.neutral()
        for j, val in (ref.get("seed") or {}).items():
            if j not in robot._joint_ids:
                raise UnknownNameError(
                    f"{ypath.name}: reference.seed names unknown joint {bounded_repr(j)}; valid joints: {sorted(robot._joint_ids)}"
                )
            jm = robot.model.joints[robot._joint_ids[j]]
            if jm.nv != 1:
                raise DescriptionError(
                    f"{ypath.name}: reference.seed.{j}: joint '{j}' has {jm.nv} DoF; seed only 1-DoF joints"
                )
            if jm.nq == 2:  # a continuous joint: (cos, sin) of the angle
                q0[jm.idx_q : jm.idx_q + 2] = (np.cos(val), np.sin(val))
            else:
                q0[jm.idx_q] = val
    else:
        q0 = np.array(guess, dtype=float)
    data = robot.create_data()
    if "platform" in ref:
        x = np.asarray(ref["platform"], dtype=float)
        q0 = robot.set_platform(q0, x)
        try:
            if square:
                return inverse_geometry(robot, data, x, guess=q0, working_mode=None)
            return solve_closure(robot, data, q0, free="actuated_passive", max_iter=100)
        except ClosureError as exc:
            raise ClosureError(
                f"{ypath.name}: the reference configuration cannot be closed ({exc}); "
                "give a reachable reference.platform and a reference.seed near a closed configuration"
            ) from exc
    try:
        return solve_closure(robot, data, q0, free="passive_platform", max_iter=100)
    except ClosureError as exc:
        raise ClosureError(f"{ypath.name}: the reference configuration cannot be closed ({exc}); add 'reference.platform'") from exc


def _rank(K: np.ndarray) -> int:
    sv = np.linalg.svd(K, compute_uv=False)
    tol = max(K.shape) * np.finfo(float).eps * (sv[0] if sv.size else 1.0) * 1e4
    return int(np.sum(sv > tol))


def _check_reference(robot: ParallelRobot, ypath: Path, *, guess=None, verify_samples: bool = False) -> None:
    """Close the reference configuration and check the mobility at it.

    With ``verify_samples`` (after locking idle motions) the rank of K is also checked at
    two more closed configurations near the reference.
    """
    from .geometry import closure_jacobian

    q = _close_reference(robot, ypath, guess=guess)
    data = robot.create_data()
    K = closure_jacobian(robot, data, q)
    rank = _rank(K)
    if rank < robot.nc:
        hint = ""
        Z = _null_basis(K[:, robot.idx_d])
        if Z.size:
            idle = _moving_joints(Z, robot.passive_joints_v)
            hint = (f"; joints {bounded_repr(idle, 200)} also move with the actuated joints and the platform still "
                    "(an idle motion, locked once the redundant rows are dropped)")
        raise MobilityError(
            f"{ypath.name}: the closure Jacobian has {robot.nc} rows but rank {rank} at the reference configuration: "
            f"{robot.nc - rank} row(s) are redundant; drop them (a planar loop keeps rows [x, y]) or move the reference "
            f"away from a singularity{hint}"
        )
    mobility = robot.model.nv - rank
    if mobility != robot.n:
        raise MobilityError(
            f"{ypath.name}: mobility nv - rank(K) = {robot.model.nv} - {rank} = {mobility} but {robot.n} actuators are declared"
        )
    if verify_samples:
        rng = np.random.default_rng(7)
        for qs in _sample_closed(robot, data, q, 2, "passive_platform", rng):
            r = _rank(closure_jacobian(robot, data, qs))
            if r < robot.nc:
                raise MobilityError(
                    f"{ypath.name}: after locking the idle motions ({', '.join(m.locked_joint for m in robot.idle_motions)}) "
                    f"the closure Jacobian has rank {r} < {robot.nc} at a closed configuration near the reference: "
                    "a locked joint does not remove its motion everywhere; describe the mechanism without the duplicated joints"
                )
    robot.q_ref = q
    robot.q_ref.setflags(write=False)
