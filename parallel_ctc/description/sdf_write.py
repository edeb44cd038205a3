"""A loaded robot as an SDFormat 1.7 model, so that it can go to Gazebo (``parallel-ctc export ROBOT --sdf FILE``).

SDF joints form a graph, so the closures are joints too. What is written (docs/robot-format.md,
"Export"), at the robot's closed reference configuration ``q_ref`` (SDF joint values are 0 at
the poses the file gives, and a joint that closes a loop is defined by where its frame is in
both links at those poses, so the poses must close every loop):

- one ``<link>`` per Pinocchio joint (its main link, at the joint frame: the name of the BODY
  frame there, else ``<joint>_link``) and one for the base, with ``<pose>`` its placement in the
  model frame at ``q_ref`` and ``<inertial>`` the joint's inertia (mass kg, ``<pose>`` at the
  centre of mass, the rotational inertia about it in the link's axes). Massless links get an
  explicit zero inertial (an SDF link without one weighs 1 kg). The base is fixed to ``world``;
- each tree joint: ``revolute`` (RX/RY/RZ, RevoluteUnaligned), ``continuous`` (unbounded revolutes),
  ``prismatic``, ``ball`` (spherical) with ``<axis><xyz>`` in the joint frame (the child link's
  frame), ``<limit>`` (lower/upper only where the robot has position limits, effort, velocity),
  ``<dynamics>`` (damping, friction). Joint values: SDF value = tree value - its value at ``q_ref``;
- each frame a closure or the platform uses (a fixed joint's child link, an MJCF site, a leg tip):
  a massless link on a ``fixed`` joint;
- each closure: a joint from the leg tip's link (``child``) to the platform's (``parent``) with its
  frame at the leg tip frame (``frame1``): ``ball`` for a point closure, ``fixed`` for a weld, and
  ``revolute`` about the one free axis of a frame closure keeping x y z and two rotation rows.
  Rows that vanish identically (the out-of-plane rows of a planar loop) are not written: an SDF
  reader finds them as the loader does for MJCF and Gepetto's files;
- a free-flyer joint from the base (the Gough-Stewart platform's): SDF has no floating joint inside a
  model, so its link is written without one, tied to the legs by the closing joints only (a reader
  mounts it on one of them); a free-flyer platform becomes a platform frame with coordinates
  ``[x, y, z, rx, ry, rz]`` in the YAML (position, and X-Y-Z angles: R = Rx Ry Rz), whose velocities
  equal the free-flyer's where the platform is level (R = I: the built-in reference);
- visuals: boxes, cylinders and spheres of ``robot.visual_model`` (no meshes, no collisions).

The YAML beside the file (:func:`sdf_sidecar`) says what SDF cannot: the actuated joints, the
platform, the reference, thresholds and limits. Refused with a DescriptionError naming the
joint or the closure: a planar joint or a free-flyer below another joint (SDF has no such joint
type), universal, composite or helical joints, a closure whose kept rows none of ball, fixed or
revolute gives.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from .._files import write_texts_atomically
from ..errors import DescriptionError, InvalidInputError
from ..validation import short_path
from .closures import _identically_zero_rows
from .model import FRAME_ROWS, POINT_ROWS
from .urdf_write import _main_links, clean_inertia, virtual_platform

__all__ = ["sdf_text", "export_sdf", "SDF_VERSION"]

SDF_VERSION = "1.7"
_UNIT = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _fmt(x) -> str:
    """Numbers as SDF text: the shortest repr that round-trips."""
    return " ".join(repr(float(v)) if v != 0 else "0" for v in np.atleast_1d(np.asarray(x, dtype=float)))


def _pose(parent: ET.Element, M: "pin.SE3", relative_to: str | None = None) -> None:
    """``<pose>x y z roll pitch yaw</pose>`` (m, rad; SDF's fixed-axis roll-pitch-yaw, as pin.rpy)."""
    el = ET.SubElement(parent, "pose")
    if relative_to is not None:
        el.set("relative_to", relative_to)
    el.text = _fmt(np.concatenate([M.translation, pin.rpy.matrixToRpy(M.rotation)]))


def _sdf_joint_kind(model, jid: int) -> tuple[str, tuple | None]:
    jm = model.joints[jid]
    s = jm.shortname()
    for prefix, kind in (("JointModelRUB", "continuous"), ("JointModelR", "revolute"), ("JointModelP", "prismatic")):
        if s.startswith(prefix) and len(s) == len(prefix) + 1 and s[-1] in _UNIT:
            return kind, _UNIT[s[-1]]
    unaligned = {"JointModelRevoluteUnaligned": "revolute", "JointModelRevoluteUnboundedUnaligned": "continuous",
                 "JointModelPrismaticUnaligned": "prismatic"}
    if s in unaligned:
        axis = np.asarray(jm.extract().axis, dtype=float)
        return unaligned[s], tuple(axis / np.linalg.norm(axis))
    if s == "JointModelSpherical":
        return "ball", None
    what = {"JointModelFreeFlyer": "a free-flyer below another joint (SDF has no floating joint; only a link free "
                                   "in the model frame can float)",
            "JointModelPlanar": "a planar joint (SDF has none; write it as two prismatic joints and a revolute)"}
    raise DescriptionError(f"joint '{model.names[jid]}' is {what.get(s, f'a {s}, which SDF cannot express')}; "
                           "SDF export supports revolute, continuous, prismatic and ball joints")


def _inertial(link: ET.Element, I: "pin.Inertia") -> None:
    inert = ET.SubElement(link, "inertial")
    _pose(inert, pin.SE3(np.eye(3), np.asarray(I.lever, dtype=float)))
    ET.SubElement(inert, "mass").text = _fmt(I.mass)
    I3 = clean_inertia(I.inertia)
    tensor = ET.SubElement(inert, "inertia")
    for key, (a, b) in (("ixx", (0, 0)), ("ixy", (0, 1)), ("ixz", (0, 2)), ("iyy", (1, 1)), ("iyz", (1, 2)), ("izz", (2, 2))):
        ET.SubElement(tensor, key).text = _fmt(I3[a, b])


def _closure_joint(robot, c) -> tuple[str, np.ndarray | None]:
    """(SDF joint type, axis in frame1's axes or None) of a closure; DescriptionError when none fits."""
    full = 3 if c.kind == "point" else 6
    dropped = [r for r in range(full) if r not in c.rows]
    zero = _identically_zero_rows(robot.model, c.frame1, c.frame2, c.kind) if dropped else set()
    free = [r for r in dropped if r not in zero]
    if not free:
        return ("ball" if c.kind == "point" else "fixed"), None
    if c.kind == "frame" and len(free) == 1 and free[0] >= 3:
        return "revolute", np.eye(3)[free[0] - 3]
    names = POINT_ROWS if c.kind == "point" else FRAME_ROWS
    raise DescriptionError(
        f"closure '{c.name}' ({c.frame1} <-> {c.frame2}) drops rows {[names[r] for r in free]} that are not "
        "identically zero: no SDF joint (ball, fixed, revolute) keeps exactly its rows; keep every row, or drop "
        "a single rotation row (a cut revolute)")


class _Writer:
    """The SDF ``<model>`` of a robot at its reference configuration."""

    def __init__(self, robot):
        if robot.q_ref is None:
            raise InvalidInputError(f"robot '{robot.name}' has no closed reference configuration (loaded with "
                                    "check=False?): SDF poses need one; load it with check=True")
        self.robot, self.model = robot, robot.model
        self.virtual = virtual_platform(robot)
        self.skip = {robot.joint_id(j) for j in robot.platform_joints} if self.virtual else set()
        # free-flyer joints from the base (a platform's): their links are written without a joint, tied by the closures
        self.free = {j for j in range(1, self.model.njoints) if self.model.joints[j].shortname() == "JointModelFreeFlyer"
                     and int(self.model.parents[j]) == 0 and j not in self.skip}
        _free_platform(robot)
        self.links, self.main_frames = _main_links(self.model, self.skip)
        self.data = self.model.createData()
        pin.framesForwardKinematics(self.model, self.data, robot.q_ref)
        self.sdf = ET.Element("sdf", version=SDF_VERSION)
        self.el = ET.SubElement(self.sdf, "model", name=str(robot.name))
        self.frame_link: dict[int, str] = {}

    def write(self) -> ET.Element:
        model = self.model
        for jid in range(model.njoints):
            if jid not in self.skip:
                self._link(self.links[jid], self.data.oMi[jid], model.inertias[jid] if jid else None, jid)
        fix = ET.SubElement(self.el, "joint", name=_unique_name("world_fixed", model), type="fixed")
        ET.SubElement(fix, "parent").text = "world"
        ET.SubElement(fix, "child").text = self.links[0]
        for jid in range(1, model.njoints):
            if jid not in self.skip and jid not in self.free:
                self._tree_joint(jid)
        self._frames()
        for c in self.robot.closures:
            if self.virtual and c.name == "virtual_platform" and c.frame2 == "virtual_platform":
                continue
            self._closure(c)
        return self.sdf

    def _link(self, name: str, oM: "pin.SE3", inertia, jid: int | None) -> ET.Element:
        link = ET.SubElement(self.el, "link", name=name)
        _pose(link, oM)
        _inertial(link, inertia if inertia is not None else pin.Inertia.Zero())
        if jid is not None and self.robot.visual_model is not None:
            self._visuals(link, jid)
        return link

    def _tree_joint(self, jid: int) -> None:
        model = self.model
        kind, axis = _sdf_joint_kind(model, jid)
        j = ET.SubElement(self.el, "joint", name=model.names[jid], type=kind)
        ET.SubElement(j, "parent").text = self.links[int(model.parents[jid])]
        ET.SubElement(j, "child").text = self.links[jid]
        if axis is None:
            return
        ax = ET.SubElement(j, "axis")
        ET.SubElement(ax, "xyz").text = _fmt(axis)
        iv = model.joints[jid].idx_v
        lim = ET.SubElement(ax, "limit")
        if kind != "continuous":
            lo, hi = self.robot.position_limits(jid)
            if math.isfinite(lo):
                q0 = float(self.robot.q_ref[model.joints[jid].idx_q])  # SDF values are 0 at q_ref
                ET.SubElement(lim, "lower").text = _fmt(lo - q0)
                ET.SubElement(lim, "upper").text = _fmt(hi - q0)
        for key, arr in (("effort", model.upperEffortLimit), ("velocity", model.upperVelocityLimit)):
            v = float(arr[iv])
            if math.isfinite(v):
                ET.SubElement(lim, key).text = _fmt(v)
        fr, dm = float(model.upperDryFrictionLimit[iv]), float(model.damping[iv])
        if fr or dm:
            dyn = ET.SubElement(ax, "dynamics")
            ET.SubElement(dyn, "damping").text = _fmt(dm)
            ET.SubElement(dyn, "friction").text = _fmt(fr)

    def _frames(self) -> None:
        """A massless link on a fixed joint for every frame the closures and the platform name."""
        model = self.model
        wanted = []
        for c in self.robot.closures:
            wanted += [c.frame1, c.frame2]
        if self.virtual:
            wanted.append(self.virtual[0])
        taken = set(self.links.values())
        for name in dict.fromkeys(wanted):
            if name == "virtual_platform" or name in taken:
                continue
            fid = model.getFrameId(name)
            f = model.frames[fid]
            if f.type == pin.FrameType.JOINT:
                continue  # a joint's frame is its main link's: the closure joint is posed there
            taken.add(name)
            self._link(name, self.data.oMf[fid], None, None)
            j = ET.SubElement(self.el, "joint", name=_unique_name(f"{name}_fixed", model), type="fixed")
            ET.SubElement(j, "parent").text = self.links[f.parentJoint]
            ET.SubElement(j, "child").text = name
            self.frame_link[fid] = name

    def _link_of(self, frame: str) -> tuple[str, "pin.SE3"]:
        """The SDF link carrying a frame and the frame's placement on it."""
        fid = self.model.getFrameId(frame)
        if fid in self.frame_link:
            return self.frame_link[fid], pin.SE3.Identity()
        f = self.model.frames[fid]
        return self.links[f.parentJoint], f.placement

    def _closure(self, c) -> None:
        kind, axis = _closure_joint(self.robot, c)
        child, M1 = self._link_of(c.frame1)
        parent, _ = self._link_of(c.frame2)
        j = ET.SubElement(self.el, "joint", name=c.name, type=kind)
        ET.SubElement(j, "parent").text = parent
        ET.SubElement(j, "child").text = child
        _pose(j, M1, relative_to=child)
        if axis is not None:
            ax = ET.SubElement(j, "axis")
            ET.SubElement(ax, "xyz").text = _fmt(axis)

    def _visuals(self, link: ET.Element, jid: int) -> None:
        for go in self.robot.visual_model.geometryObjects:
            if int(go.parentJoint) != jid:
                continue
            g = go.geometry
            if isinstance(g, coal.Box):
                tag, attrs = "box", {"size": 2.0 * np.asarray(g.halfSide, dtype=float)}
            elif isinstance(g, coal.Cylinder):
                tag, attrs = "cylinder", {"radius": g.radius, "length": 2.0 * g.halfLength}
            elif isinstance(g, coal.Sphere):
                tag, attrs = "sphere", {"radius": g.radius}
            else:
                continue
            vis = ET.SubElement(link, "visual", name=go.name)
            _pose(vis, go.placement)
            geo = ET.SubElement(ET.SubElement(vis, "geometry"), tag)
            for k, v in attrs.items():
                ET.SubElement(geo, k).text = _fmt(v)
            rgba = np.asarray(go.meshColor, dtype=float)
            if rgba.size == 4:
                mat = ET.SubElement(vis, "material")
                for key in ("ambient", "diffuse"):
                    ET.SubElement(mat, key).text = " ".join(f"{v:.6g}" for v in rgba)


def _free_platform(robot) -> int | None:
    """The joint id of a free-flyer platform joint (SDF has no floating joint inside a model: its link is
    written without a joint, tied to the legs by the closing joints), else None."""
    ids = robot.platform_joint_ids
    if len(ids) == 1 and robot.model.joints[ids[0]].shortname() == "JointModelFreeFlyer":
        if int(robot.model.parents[ids[0]]) != 0:
            raise DescriptionError(f"platform joint '{robot.platform_joints[0]}' is a free-flyer that does not hang "
                                   "from the base; SDF export needs the platform free in the model frame")
        return int(ids[0])
    return None


def _euler_xyz(R: np.ndarray) -> list[float]:
    """Angles (rx, ry, rz) (rad) with R = Rx(rx) Ry(ry) Rz(rz): the coordinates of a virtual platform
    ``[x, y, z, rx, ry, rz]`` (its rotation joints chained in that order)."""
    ry = math.asin(max(-1.0, min(1.0, float(R[0, 2]))))
    rx = math.atan2(-float(R[1, 2]), float(R[2, 2]))
    rz = math.atan2(-float(R[0, 1]), float(R[0, 0]))
    return [rx, ry, rz]


def _unique_name(name: str, model) -> str:
    taken = set(model.names) | {f.name for f in model.frames}
    base, k = name, 1
    while name in taken:
        k += 1
        name = f"{base}_{k}"
    return name


def sdf_text(robot) -> str:
    """``robot`` as an SDFormat 1.7 document (text), at its closed reference configuration."""
    root = _Writer(robot).write()
    ET.indent(root, space="  ")
    head = (f"<!-- written by parallel_ctc (the export command, sdf format) from robot '{robot.name}' at its closed "
            "reference configuration (joint values 0 there); loop closures are joints; the actuated joints and the "
            "platform are in the YAML of the same stem -->\n")
    return '<?xml version="1.0"?>\n' + head + ET.tostring(root, encoding="unicode") + "\n"


def sdf_sidecar(robot, sdf_name: str) -> dict:
    """The YAML beside an exported SDF file: what SDF cannot say (actuated joints, platform, reference,
    thresholds, limits, workspace), in the SDF file's coordinates (tree joint values 0 at ``q_ref``:
    the platform joints' reference and workspace box are shifted by their values there)."""
    virtual = virtual_platform(robot)
    free = _free_platform(robot)
    out: dict = {"sdf": sdf_name, "name": str(robot.name), "actuated": list(robot.actuated_joints)}
    x_ref = np.asarray(robot.platform_coordinates(robot.q_ref), dtype=float)
    shift = np.zeros_like(x_ref) if virtual else x_ref
    if free is not None:  # the free platform's pose as a virtual platform: position and X-Y-Z angles
        links, _ = _main_links(robot.model, set())
        data = robot.model.createData()
        pin.forwardKinematics(robot.model, data, robot.q_ref)
        oM = data.oMi[free]
        virtual = (links[free], ["x", "y", "z", "rx", "ry", "rz"])
        x_ref, shift = np.concatenate([oM.translation, _euler_xyz(oM.rotation)]), np.zeros(6)
    out["platform"] = ({"frame": virtual[0], "coordinates": list(virtual[1])} if virtual
                       else {"joints": list(robot.platform_joints)})
    out["reference"] = {"platform": [float(v) for v in x_ref - shift],
                        "characteristic_length": float(robot.characteristic_length)}
    out["singularity"] = {"eps": float(robot.eps), "alpha": float(robot.alpha)}
    if robot.actuator_limits is not None:
        out["actuator_limits"] = [float(v) for v in robot.actuator_limits]
    if robot.options.get("idle") == "keep":
        out["idle"] = "keep"
    if robot.workspace_lower is not None and free is None:  # (a free-flyer's box is in roll-pitch-yaw: left out)
        out["workspace"] = {"lower": [float(v) for v in robot.workspace_lower - shift],
                            "upper": [float(v) for v in robot.workspace_upper - shift]}
    return out


def export_sdf(robot, path, *, sidecar: bool = True) -> list[Path]:
    """Write ``robot`` as an SDF file (``.sdf``) and, with ``sidecar``, the YAML beside it (same stem),
    both or neither (never through a link, never over a YAML that is not an SDF sidecar). Returns the
    paths written."""
    import yaml

    from .._yaml import read_yaml

    p = Path(path)
    if p.suffix != ".sdf":
        raise InvalidInputError(f"--sdf '{short_path(p)}': the SDF file must end in .sdf")
    files = [(p, sdf_text(robot))]
    if sidecar:
        ypath = p.with_suffix(".yaml")
        if ypath.exists():
            try:
                raw = read_yaml(ypath)
            except DescriptionError:
                raw = None
            if not (isinstance(raw, dict) and "sdf" in raw):
                raise InvalidInputError(f"'{short_path(ypath)}' exists and is not an SDF sidecar (no 'sdf' key): it is "
                                        "not overwritten; export to another file name or folder")
        head = (f"# parallel_ctc sidecar of {p.name}: what SDF cannot say (actuated joints, platform, reference, "
                "thresholds).\n# Coordinates are the SDF file's: every tree joint is 0 at the reference configuration.\n")
        text = head + yaml.safe_dump(sdf_sidecar(robot, p.name), sort_keys=False, default_flow_style=None, width=100)
        files.append((ypath, text))
    write_texts_atomically(files, "--sdf: file")
    return [f for f, _ in files]
