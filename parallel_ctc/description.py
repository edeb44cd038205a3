"""Robot descriptions: a URDF tree plus loop-closure constraints (a YAML file beside it).

A :class:`ParallelRobot` is immutable: the Pinocchio model of the *virtual tree*
(each leg a serial chain from the base, the platform its own body on joints whose
coordinates are the platform coordinates x), the loop closures and the index sets
that split the tree velocity ``v = (qd_a, qd_d, xd)`` into actuated, passive and
platform parts. Scratch memory lives in a :class:`RobotData` from
:meth:`ParallelRobot.create_data` (Pinocchio's Model/Data split).

The closure file format is documented in ``docs/robot-format.md``. The keys of
Gepetto's example-parallel-robots YAML (``closed_loop``, ``type``, ``name_mot``)
are accepted too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pinocchio as pin
import yaml

from .errors import (
    ClosureError,
    DescriptionError,
    InvalidInputError,
    MobilityError,
    RobotNotFoundError,
    UnknownNameError,
)

__all__ = ["Closure", "ParallelRobot", "RobotData", "load_robot", "builtin_robots", "robots_dir"]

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
    residual rows in the world frame (``x y z`` and, for frames, ``rx ry rz``); a planar
    robot keeps the in-plane ones. ``leg_joints`` are the v-indices of the tree joints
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
    """Per-use scratch memory of a :class:`ParallelRobot` (Pinocchio ``Data`` and buffers)."""

    pin_data: Any
    K_full: np.ndarray  # (nc, nv) closure Jacobian
    phi: np.ndarray  # (nc,) closure residual
    extra: dict = field(default_factory=dict)


class ParallelRobot:
    """A parallel robot: virtual-tree Pinocchio model + loop closures (immutable).

    Attributes (all read-only by convention):

    - ``model``: ``pinocchio.Model`` of the tree; ``visual_model``: its visual geometry.
    - ``n``: degrees of freedom = number of actuators = number of platform velocity
      coordinates; ``m``: number of passive tree velocity coordinates; ``nc = m + n``
      closure rows.
    - ``idx_a``, ``idx_d``, ``idx_x``: index arrays into the tree velocity ``v`` of the
      actuated, passive and platform coordinates; ``idx_qa``, ``idx_qd``: into ``q``
      (1-DoF joints, so one index each).
    - ``closures``: tuple of :class:`Closure`.
    - ``q_ref``: a closed reference configuration in the reference working mode.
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
    ):
        self.name = name
        self.model = model
        self.visual_model = visual_model
        self.urdf_path = urdf_path
        self.yaml_path = yaml_path
        self.options = dict(options or {})
        self.closures = tuple(closures)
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
        self.idx_qd = np.array([model.joints[i].idx_q for i in self.passive_joint_ids], dtype=int)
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
        return RobotData(
            pin_data=self.model.createData(),
            K_full=np.zeros((self.nc, self.model.nv)),
            phi=np.zeros(self.nc),
        )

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
        "and not a path to a .yaml or .urdf file"
    )


def _as_list(value, what: str, path: Path) -> list:
    if isinstance(value, str):
        return [value]
    if not isinstance(value, (list, tuple)):
        raise DescriptionError(f"{path.name}: '{what}' must be a list, got {type(value).__name__}: {value!r}")
    return list(value)


def _normalise(raw: dict, path: Path) -> dict:
    """Translate the Gepetto keys (closed_loop/type/name_mot) to this package's schema."""
    if "closed_loop" in raw or "name_mot" in raw:
        if "closures" in raw or "actuated" in raw:
            raise DescriptionError(
                f"{path.name}: mixes the Gepetto keys (closed_loop, name_mot) with 'closures'/'actuated'; use one convention"
            )
        loops = _as_list(raw.get("closed_loop", []), "closed_loop", path)
        types = _as_list(raw.get("type", ["6d"] * len(loops)), "type", path)
        if len(types) != len(loops):
            raise DescriptionError(
                f"{path.name}: 'type' has {len(types)} entries but 'closed_loop' has {len(loops)}; give one type per loop"
            )
        closures = []
        for k, (pair, t) in enumerate(zip(loops, types)):
            t = str(t).lower()
            if t not in ("3d", "6d"):
                raise DescriptionError(f"{path.name}: closure type '{t}' is not one of 3d, 6d")
            c = {"name": f"loop{k + 1}", "frames": pair, "kind": "point" if t == "3d" else "frame"}
            if "rows" in raw and isinstance(raw["rows"], list) and k < len(raw["rows"]):
                c["rows"] = raw["rows"][k]
            else:
                # Gepetto's format cannot say which rows a planar loop keeps: drop the rows
                # that vanish identically (e.g. z of a planar 3d loop) at load time.
                c["auto_rows"] = True
            closures.append(c)
        out = {k: v for k, v in raw.items() if k not in ("closed_loop", "type", "name_mot", "rows", "joint_name", "joint_type")}
        out["closures"] = closures
        out["actuated"] = _as_list(raw.get("name_mot", []), "name_mot", path)
        return out
    return raw


def load_robot(name_or_path: str | Path, *, check: bool = True) -> ParallelRobot:
    """Load a parallel robot by built-in name (``"fivebar"``) or by path to its YAML/URDF.

    The closure YAML (``docs/robot-format.md``) names the URDF, the actuated joints, the
    platform and the loop closures. With ``check=True`` the loader also closes the
    reference configuration and verifies the mobility (rank of the closure Jacobian);
    every problem raises a :class:`~parallel_ctc.errors.DescriptionError` subclass that
    says what is wrong and how to fix it.
    """
    ypath = _resolve(name_or_path)
    try:
        raw = yaml.safe_load(ypath.read_text())
    except yaml.YAMLError as exc:
        raise DescriptionError(f"{ypath.name}: malformed YAML ({exc}); fix the syntax (see docs/robot-format.md)") from exc
    if not isinstance(raw, dict):
        raise DescriptionError(f"{ypath.name}: the closure file must be a YAML mapping, got {type(raw).__name__}")
    raw = _normalise(raw, ypath)
    known = {"name", "urdf", "actuated", "platform", "closures", "reference", "singularity",
             "actuator_limits", "workspace", "description"}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise DescriptionError(f"{ypath.name}: unknown keys {unknown}; valid keys: {sorted(known)}")
    urdf_name = raw.get("urdf", ypath.with_suffix(".urdf").name)
    upath = (ypath.parent / urdf_name).resolve()
    if not upath.is_file():
        raise RobotNotFoundError(f"{ypath.name}: URDF file '{upath}' does not exist; fix the 'urdf' key")
    try:
        model = pin.buildModelFromUrdf(str(upath))
    except Exception as exc:
        raise DescriptionError(f"{upath.name}: Pinocchio could not parse the URDF: {exc}") from exc
    try:
        visual = pin.buildGeomFromUrdf(model, str(upath), pin.GeometryType.VISUAL, package_dirs=[str(upath.parent)])
    except Exception:  # pragma: no cover - meshes missing
        visual = None

    joint_names = [model.names[i] for i in range(1, model.njoints)]
    frame_names = [f.name for f in model.frames]

    def need_joint(j):
        if j not in joint_names:
            raise UnknownNameError(f"{ypath.name}: unknown joint '{j}'; valid joints: {joint_names}")
        return j

    def need_frame(f):
        if not model.existFrame(f):
            raise UnknownNameError(f"{ypath.name}: unknown frame '{f}'; valid frames: {frame_names}")
        return f

    actuated = [need_joint(str(j)) for j in _as_list(raw.get("actuated", []), "actuated", ypath)]
    if not actuated:
        raise DescriptionError(f"{ypath.name}: no actuated joints; list them under 'actuated'")
    if len(set(actuated)) != len(actuated):
        raise DescriptionError(f"{ypath.name}: actuated joints listed twice: {actuated}")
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
        platform_joints = [need_joint(str(j)) for j in _as_list(plat["joints"], "platform.joints", ypath)]
    elif "frame" in plat:
        fname = need_frame(str(plat["frame"]))
        coords = [str(c) for c in _as_list(plat.get("coordinates", []), "platform.coordinates", ypath)]
        model, platform_joints, extra = _add_virtual_platform(model, fname, coords, ypath)
        closures_raw = closures_raw + [extra]
        if visual is not None:
            visual = pin.buildGeomFromUrdf(model, str(upath), pin.GeometryType.VISUAL, package_dirs=[str(upath.parent)])
    else:
        raise DescriptionError(f"{ypath.name}: 'platform' needs 'joints' or 'frame' + 'coordinates'")
    clash = set(platform_joints) & set(actuated)
    if clash:
        raise DescriptionError(f"{ypath.name}: joints {sorted(clash)} are both actuated and platform joints")

    plat_ids = {model.getJointId(j) for j in platform_joints}
    closures = []
    seen = set()
    for k, c in enumerate(closures_raw):
        if not isinstance(c, dict):
            raise DescriptionError(f"{ypath.name}: closure #{k + 1} must be a mapping with 'frames' and 'kind'")
        frames = _as_list(c.get("frames", []), "frames", ypath)
        if len(frames) != 2:
            raise DescriptionError(f"{ypath.name}: closure #{k + 1} needs exactly two frames, got {frames}")
        f1, f2 = (need_frame(str(f)) for f in frames)
        if f1 == f2:
            raise DescriptionError(f"{ypath.name}: closure #{k + 1} ties frame '{f1}' to itself")
        kind = str(c.get("kind", "point"))
        if kind not in ("point", "frame"):
            raise DescriptionError(f"{ypath.name}: closure #{k + 1} kind '{kind}' is not one of point, frame")
        names = POINT_ROWS if kind == "point" else FRAME_ROWS
        rows_raw = c.get("rows", list(names))
        rows = []
        for r in _as_list(rows_raw, "rows", ypath):
            if r not in names:
                raise DescriptionError(
                    f"{ypath.name}: closure #{k + 1} row '{r}' is not valid for a {kind} closure; valid rows: {list(names)}"
                )
            rows.append(names.index(r))
        if len(set(rows)) != len(rows):
            raise DescriptionError(f"{ypath.name}: closure #{k + 1} lists a row twice: {rows_raw}")
        if c.get("auto_rows"):
            zero = _identically_zero_rows(model, f1, f2, kind)
            rows = [r for r in rows if r not in zero]
        key = frozenset((f1, f2))
        if key in seen:
            raise DescriptionError(
                f"{ypath.name}: duplicate closure between '{f1}' and '{f2}'; remove one of them"
            )
        seen.add(key)
        fid1, fid2 = model.getFrameId(f1), model.getFrameId(f2)
        j1 = model.frames[fid1].parentJoint
        leg = [i for i in model.supports[j1] if i != 0 and i not in plat_ids]
        legv = []
        for i in leg:
            jm = model.joints[i]
            legv.extend(range(jm.idx_v, jm.idx_v + jm.nv))
        closures.append(Closure(str(c.get("name", f"C{k + 1}")), f1, f2, kind, tuple(sorted(rows)), fid1, fid2, tuple(legv)))
    if not closures:
        raise DescriptionError(f"{ypath.name}: no loop closures; list them under 'closures'")

    ref = raw.get("reference") or {}
    options = {
        "characteristic_length": ref.get("characteristic_length", 1.0),
        "singularity": raw.get("singularity") or {},
        "actuator_limits": raw.get("actuator_limits"),
        "workspace": raw.get("workspace") or {},
        "reference": ref,
    }
    robot = ParallelRobot(
        str(raw.get("name", ypath.stem)), model, closures, actuated, platform_joints,
        visual_model=visual, urdf_path=upath, yaml_path=ypath, options=options,
    )
    n_x = len(robot.idx_x)
    if n_x != robot.n:
        raise MobilityError(
            f"{ypath.name}: {robot.n} actuated joints but {n_x} platform velocity coordinates; "
            "a non-redundant parallel robot has as many actuators as platform DoF"
        )
    if robot.nc != robot.m + robot.n:
        raise MobilityError(
            f"{ypath.name}: the closures keep {robot.nc} rows but m + n = {robot.m} + {robot.n} = {robot.m + robot.n} "
            "(m passive, n actuated coordinates) are needed; "
            + ("remove redundant rows (e.g. keep only the in-plane rows [x, y] of a planar loop)" if robot.nc > robot.m + robot.n
               else "add closures or rows, or declare fewer joints")
        )
    if check:
        _check_reference(robot, ypath)
    return robot


def _identically_zero_rows(model, f1: str, f2: str, kind: str, n_samples: int = 4) -> set[int]:
    """Rows of a closure residual that vanish at every configuration (sampled).

    A row is dropped when its residual and its Jacobian row are zero (< 1e-12) at
    ``n_samples`` random configurations: the out-of-plane rows of a planar loop
    written as a 3d/6d closure in Gepetto's format.
    """
    rng = np.random.default_rng(12345)
    data = model.createData()
    fid1, fid2 = model.getFrameId(f1), model.getFrameId(f2)
    nrows = 3 if kind == "point" else 6
    zero = np.ones(nrows, dtype=bool)
    q0 = pin.neutral(model)
    for _ in range(n_samples):
        q = pin.integrate(model, q0, rng.uniform(-1.0, 1.0, model.nv))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        M1, M2 = data.oMf[fid1], data.oMf[fid2]
        r = M1.translation - M2.translation
        if nrows == 6:
            r = np.concatenate([r, pin.log3(M1.rotation @ M2.rotation.T)])
        J = (pin.getFrameJacobian(model, data, fid1, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
             - pin.getFrameJacobian(model, data, fid2, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED))[:nrows]
        zero &= (np.abs(r) < 1e-12) & np.all(np.abs(J) < 1e-12, axis=1)
    return {int(i) for i in np.flatnonzero(zero)}


def _add_virtual_platform(model, frame: str, coords: list[str], ypath: Path):
    """Add a massless platform on 1-DoF joints providing ``coords`` and a closure to ``frame``."""
    if not coords:
        raise DescriptionError(f"{ypath.name}: 'platform.coordinates' is empty; e.g. [x, y] or [x, y, theta]")
    bad = [c for c in coords if c not in VIRTUAL_COORDS]
    if bad:
        raise DescriptionError(f"{ypath.name}: unknown platform coordinates {bad}; valid: {sorted(VIRTUAL_COORDS)}")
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


def _check_reference(robot: ParallelRobot, ypath: Path) -> None:
    """Close the reference configuration and check the mobility at it."""
    from .geometry import inverse_geometry  # local import: geometry builds on this module
    from .geometry import closure_jacobian

    ref = robot.options.get("reference") or {}
    q0 = robot.neutral()
    seed = ref.get("seed") or {}
    if not isinstance(seed, dict):
        raise DescriptionError(f"{ypath.name}: 'reference.seed' must map joint names to values")
    for j, val in seed.items():
        jid = robot.joint_id(str(j)) if str(j) in robot._joint_ids else None
        if jid is None:
            raise UnknownNameError(f"{ypath.name}: reference.seed names unknown joint '{j}'; valid joints: {sorted(robot._joint_ids)}")
        q0[robot.model.joints[jid].idx_q] = float(val)
    data = robot.create_data()
    if "platform" in ref:
        x = np.asarray(ref["platform"], dtype=float)
        if x.shape != (robot.n,):
            raise DescriptionError(f"{ypath.name}: reference.platform needs {robot.n} values, got {x.tolist()}")
        q0 = robot.set_platform(q0, x)
        try:
            q = inverse_geometry(robot, data, x, guess=q0, working_mode=None)
        except ClosureError as exc:
            raise ClosureError(
                f"{ypath.name}: the reference configuration cannot be closed ({exc}); "
                "give a reachable reference.platform and a reference.seed near a closed configuration"
            ) from exc
    else:
        from .geometry import solve_closure

        try:
            q = solve_closure(robot, data, q0, free="passive_platform")
        except ClosureError as exc:
            raise ClosureError(f"{ypath.name}: the reference configuration cannot be closed ({exc}); add 'reference.platform'") from exc
    K = closure_jacobian(robot, data, q)
    sv = np.linalg.svd(K, compute_uv=False)
    tol = max(K.shape) * np.finfo(float).eps * (sv[0] if sv.size else 1.0) * 1e4
    rank = int(np.sum(sv > tol))
    if rank < robot.nc:
        raise MobilityError(
            f"{ypath.name}: the closure Jacobian has {robot.nc} rows but rank {rank} at the reference configuration: "
            f"{robot.nc - rank} row(s) are redundant; drop them (a planar loop keeps rows [x, y]) or move the reference away from a singularity"
        )
    mobility = robot.model.nv - rank
    if mobility != robot.n:
        raise MobilityError(
            f"{ypath.name}: mobility nv - rank(K) = {robot.model.nv} - {rank} = {mobility} but {robot.n} actuators are declared"
        )
    robot.q_ref = q
    robot.q_ref.setflags(write=False)
