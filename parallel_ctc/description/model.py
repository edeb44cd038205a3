"""The robot model and its data: :class:`ParallelRobot` (immutable) and :class:`RobotData` (scratch).

A :class:`ParallelRobot` holds the Pinocchio model of the *virtual tree* (each leg a serial
chain from the base, the platform its own body on joints whose coordinates are the platform
coordinates x), the loop closures (:class:`Closure`) and the index sets that split the tree
velocity ``v = (qd_a, qd_d, xd)`` into actuated, passive and platform parts. Scratch memory
lives in a :class:`RobotData` from :meth:`ParallelRobot.create_data` (Pinocchio's Model/Data
split). The hot-path backend belongs to the data: ``create_data(backend=...)`` gives a data whose
``kernels`` (:mod:`parallel_ctc.hotpath`) and workspace every algorithm on it uses; the robot's own
``backend`` (``load_robot(..., backend=...)``) is the default, and :meth:`ParallelRobot.with_backend`
gives another robot rather than changing this one.
"""

from __future__ import annotations

import copy
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError, UnknownNameError
from ..hotpath import BACKENDS, BackendUnavailable, select
from ..validation import check_choice
from .meshes import _some

if TYPE_CHECKING:  # only for the annotations (idle builds robots of this module)
    from .idle import IdleMotion

#: names of the residual rows of a point closure and of a frame closure (``rows`` index them)
POINT_ROWS = ("x", "y", "z")
FRAME_ROWS = ("x", "y", "z", "rx", "ry", "rz")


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

    ``kernels``: the hot-path kernels (:mod:`parallel_ctc.hotpath`) of the backend this data was
    made for (``robot.create_data(backend=...)``); every algorithm given this data runs on them.
    ``ws``: their workspace, the preallocated buffers every kernel writes (with the Python backend
    it shares ``pin_data``, ``K_full`` and ``phi``); made on first use when None.
    """

    pin_data: Any
    K_full: np.ndarray  # (nc, nv) closure Jacobian
    phi: np.ndarray  # (nc,) closure residual
    extra: dict = field(default_factory=dict)
    ws: Any = None
    kernels: Any = None

    @property
    def backend(self) -> str:
        """``"python"`` or ``"native"``: the backend of :attr:`kernels`."""
        return self.kernels.backend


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
        self._kernels = {}  # backend asked for -> its kernels: derived from the model, made on first use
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

        self._set_index_sets(model, actuated, platform_joints)
        self._set_options()
        # row bookkeeping: for each closure, its rows in the stacked residual
        offs, o = [], 0
        for c in self.closures:
            offs.append(np.arange(o, o + len(c.rows)))
            o += len(c.rows)
        self.closure_rows = tuple(offs)
        self.q_ref: np.ndarray | None = None

    # ------------------------------------------------------------------ helpers
    def _set_index_sets(self, model, actuated: Sequence[str], platform_joints: Sequence[str]) -> None:
        """Joint ids, index arrays into q and v, coordinate names and sizes (n, m, nc) of the tree."""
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

    def _set_options(self) -> None:
        """Characteristic length, singularity thresholds, actuator limits and workspace box from the options."""
        self.characteristic_length = float(self.options.get("characteristic_length", 1.0))
        sing = self.options.get("singularity", {}) or {}
        self.eps = float(sing.get("eps", 0.02))
        self.alpha = float(sing.get("alpha", 4.0))
        lim = self.options.get("actuator_limits")
        self.actuator_limits = None if lim is None else np.asarray(lim, dtype=float)
        ws = self.options.get("workspace") or {}
        self.workspace_lower = None if "lower" not in ws else np.asarray(ws["lower"], dtype=float)
        self.workspace_upper = None if "upper" not in ws else np.asarray(ws["upper"], dtype=float)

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

    def create_data(self, backend: str | None = None) -> RobotData:
        """A fresh scratch workspace (Pinocchio Data + buffers) for this robot.

        ``backend``: ``"auto"`` (native when it loads and covers this robot, else Python),
        ``"python"`` or ``"native"`` (InvalidInputError with the reason when unavailable); None:
        the robot's own (``robot.backend``). The data carries those kernels (``data.kernels``).
        """
        data = RobotData(
            pin_data=self.model.createData(),
            K_full=np.zeros((self.nc, self.model.nv)),
            phi=np.zeros(self.nc),
            kernels=self.kernels_for(self._backend if backend is None else backend),
        )
        self.workspace(data)
        return data

    # ------------------------------------------------------------------ hot-path backend
    def kernels_for(self, backend: str):
        """The hot-path kernels of this robot for ``backend`` (:func:`parallel_ctc.hotpath.select`);
        the same object for the same backend (kernels hold no state of a computation)."""
        backend = _check_backend(backend)
        k = self._kernels.get(backend)
        if k is None:
            try:
                k = select(self, backend)
            except BackendUnavailable as exc:
                raise InvalidInputError(f"robot '{self.name}': backend='native' is not available: {exc}; "
                                        "use backend='auto' or 'python' (the pure-Python kernels)") from None
            self._kernels[backend] = k
            if k.backend == "python":
                self._kernels.setdefault("python", k)
        return k

    @property
    def kernels(self):
        """The hot-path kernels of this robot's own backend (those of ``create_data()``)."""
        return self.kernels_for(self._backend)

    @property
    def backend(self) -> str:
        """The backend of this robot's data: ``"python"`` or ``"native"`` (``backend_reason`` says why
        not native)."""
        return self.kernels.backend

    @property
    def backend_choice(self) -> str:
        """The backend asked for, ``"auto"``, ``"python"`` or ``"native"`` (what a worker process loading
        this robot again should ask for; :attr:`backend` is what it resolved to here)."""
        return self._backend

    @property
    def backend_reason(self) -> str:
        """Why ``backend="auto"`` runs the Python kernels ("" when native, or when python was asked)."""
        return self.kernels.reason if self._backend == "auto" else ""

    def with_backend(self, backend: str) -> "ParallelRobot":
        """This robot with another default backend (a new robot sharing the model; this one is
        unchanged): ``"auto"``, ``"python"`` or ``"native"`` (InvalidInputError with the reason when
        unavailable)."""
        other = copy.copy(self)
        other._backend = _check_backend(backend)
        other._kernels = self._kernels  # the same model: the same kernels per backend
        other.kernels  # noqa: B018 - a native backend that cannot serve this robot fails here
        return other

    def with_model(self, model: "pin.Model") -> "ParallelRobot":
        """This robot on an edited copy of its model (masses, inertias, friction, limits; the same
        joints and frames): a new robot whose kernels are built from ``model``."""
        if not isinstance(model, pin.Model):
            raise InvalidInputError(f"with_model: model must be a pinocchio.Model, got {type(model).__name__}")
        if (model.nq, model.nv, list(model.names)) != (self.model.nq, self.model.nv, list(self.model.names)):
            raise InvalidInputError(f"with_model: the model of robot '{self.name}' has other joints "
                                    f"(nq={model.nq}, nv={model.nv}); edit a copy, pin.Model(robot.model)")
        other = copy.copy(self)
        other.model = model
        other._kernels = {}
        return other

    def use_backend(self, backend: str) -> "ParallelRobot":
        """Deprecated: ``robot.with_backend(backend)`` (a new robot; this one no longer changes)."""
        warnings.warn("robot.use_backend(b) is deprecated and no longer changes the robot: use "
                      "robot = robot.with_backend(b), or robot.create_data(backend=b)", DeprecationWarning, stacklevel=2)
        return self.with_backend(backend)

    def model_changed(self) -> "ParallelRobot":
        """Deprecated: ``robot.with_model(model)`` (a new robot with kernels of the edited model)."""
        warnings.warn("robot.model_changed() is deprecated and no longer changes the robot: use "
                      "robot = robot.with_model(model)", DeprecationWarning, stacklevel=2)
        return self.with_model(self.model)

    @property
    def python_kernels(self):
        """The pure-Python kernels of this robot (the reference implementation), whatever its backend."""
        k = self.kernels
        return k if k.backend == "python" else self.kernels_for("python")

    def workspace(self, data: RobotData):
        """The hot-path workspace of ``data`` for its kernels (``data.kernels``; made on first use).

        With the Python backend it shares ``data.pin_data``, ``data.K_full`` and ``data.phi``; with
        the native one ``data.K_full`` and ``data.phi`` become the native workspace's K and Phi
        (numpy views of its buffers), so that both read the closure kernel's last result."""
        if data.kernels is None:  # a RobotData made by hand: this robot's kernels
            data.kernels = self.kernels
        ws = data.ws
        if ws is None:
            k = data.kernels
            if k.backend == "python":
                ws = k.workspace(data.pin_data, data.K_full, data.phi)
            else:
                ws = k.workspace()
                data.K_full, data.phi = ws.K, ws.phi
            data.ws = ws
        return ws

    def python_workspace(self, data: RobotData):
        """A workspace of the Python kernels on ``data`` (the same as :meth:`workspace` for data of the
        Python backend); for the paths only the reference implementation covers. For data of another
        backend it has its own K and Phi (that backend's workspace owns data.K_full and data.phi)."""
        ws = self.workspace(data)
        if data.kernels.backend == "python":
            return ws
        pk = self.python_kernels
        ws = data.extra.get("_python_ws")
        if ws is None or data.extra.get("_python_ws_kernels") is not pk:
            ws = data.extra["_python_ws"] = pk.workspace(data.pin_data)
            data.extra["_python_ws_kernels"] = pk
        return ws

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_kernels"] = {}  # rebuilt on first use where unpickled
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

    def position_limits(self, joint) -> tuple[float, float]:
        """The URDF position limits (lo, hi) of a 1-DoF joint (its name or Pinocchio joint id), in
        its units (rad or m); (-inf, inf) where the description gives none.

        Pinocchio reads a ``<limit effort=... velocity=.../>`` without ``lower``/``upper`` (and a
        ``continuous`` joint) as lower = upper = 0, and some exporters write +-1.8e308: a range that
        is empty (hi <= lo + 1e-9), not finite, or beyond +-1e300 is no limit, here and in the
        planner's limit report (:func:`~parallel_ctc.planning.plan_crossing`).
        """
        jid = self.joint_id(joint) if isinstance(joint, str) else int(joint)
        j = self.model.joints[jid]
        lo = float(self.model.lowerPositionLimit[j.idx_q])
        hi = float(self.model.upperPositionLimit[j.idx_q])
        if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo + 1e-9 or max(abs(lo), abs(hi)) > 1e300:
            return -math.inf, math.inf
        return lo, hi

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
        units = ["m" if p else "rad" for p in self.actuated_is_prismatic]
        lims = [self.position_limits(j) for j in self.actuated_joints]
        lines.append("  actuated position limits: " + ", ".join(
            f"{j} [{lo:.6g}, {hi:.6g}] {u}" if math.isfinite(lo) else f"{j} none"
            for j, (lo, hi), u in zip(self.actuated_joints, lims, units)))
        passive = [jid for jid in range(1, self.model.njoints) if self.model.joints[jid].nq == 1
                   and self.model.names[jid] not in self.actuated_joints]
        absent = sum(1 for jid in passive if not math.isfinite(self.position_limits(jid)[0]))
        if absent:
            lines.append(f"  1-DoF passive joints without position limits: {absent} of {len(passive)} "
                         "(the mode searches seed them over a full turn or the mechanism's size)")
        if self.joint_conversions:
            lines.append("  joint conversions: " + ", ".join(f"{j} -> {t}" for j, t in self.joint_conversions))
        if self.idle_motions:
            how = "kept (idle: keep)" if self.idle_motions[0].kept else "one joint locked each"
            lines.append(f"  idle motions ({len(self.idle_motions)}, {how}):")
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


def _check_backend(backend):
    """``backend`` if it is one of :data:`parallel_ctc.hotpath.BACKENDS`, else InvalidInputError."""
    return check_choice("backend", backend, BACKENDS,
                        fix="'auto' (the compiled kernels when installed, else Python), 'python' or 'native'")
