"""Parsing helpers of the SDF reader (:mod:`.sdf_read`): the hardened XML read, poses, frames, links, joints.

Every malformed element is a :class:`~parallel_ctc.errors.DescriptionError` naming it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
import numpy as np
import pinocchio as pin

from ..errors import DescriptionError, UnknownNameError
from ..validation import bounded_repr, short_path

__all__ = ["JOINT_TYPES", "MAX_BYTES"]

#: largest SDF file read (bytes)
MAX_BYTES = 20_000_000
#: most links (and joints) read: Pinocchio 4.1's Data of a 150-joint chain takes 220 MB (grows as n^2), and the
#: loader makes several; a parallel robot has tens (example-robot-data's whole Cassie: 23 links, 26 joints)
MAX_ELEMENTS = 128
#: SDF joint types read, in the order the spanning tree prefers to keep them (the last ones are cut first)
JOINT_TYPES = ("fixed", "prismatic", "revolute", "continuous", "universal", "ball")
#: SDF joint types that exist but are not supported
OTHER_TYPES = ("revolute2", "screw", "gearbox", "gear")
#: joint types a cut may be (their closure kind)
CUT_KINDS = {"ball": "point", "fixed": "frame", "revolute": "frame", "continuous": "frame"}
#: |limit| at or beyond this is no limit (SDFormat's default range is +-1e16)
NO_LIMIT = 1e16
MODEL = "__model__"


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    el: ET.Element
    index: int
    tilt: object = None  # tilting hinge (the YAML's tilting_hinges): its tilt axis in the joint frame


def _err(path: Path, text: str) -> DescriptionError:
    return DescriptionError(f"{path.name}: {text}")


def _parse(path: Path) -> ET.Element:
    """The root ``<sdf>`` element of ``path`` (size cap, no entity declarations, well-formed XML)."""
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise _err(path, f"{size} bytes, more than the {MAX_BYTES} an SDF file may have here")
        data = path.read_bytes()
    except OSError as exc:
        raise DescriptionError(f"SDF file '{short_path(path)}' cannot be read: {exc.strerror}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _err(path, f"is not UTF-8 text (byte {exc.start}): write the SDF file in UTF-8") from None
    if "<!ENTITY" in text or "<!DOCTYPE" in text:
        raise _err(path, "holds a <!DOCTYPE> or <!ENTITY> declaration, which is not read (entity expansion); "
                         "remove it: SDFormat does not use entities")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        line, col = getattr(exc, "position", (0, 0))
        raise _err(path, f"malformed XML at line {line}, column {col}: {bounded_repr(str(exc), 120)}") from None
    if root.tag != "sdf":
        raise _err(path, f"the root element is <{root.tag}>, not <sdf>: not an SDFormat file")
    version = (root.get("version") or "").strip()
    try:
        major, minor = (int(v) for v in version.split(".")[:2])
    except ValueError:
        raise _err(path, f"<sdf version={bounded_repr(version)}> is not a version such as 1.7") from None
    if (major, minor) < (1, 5):
        raise _err(path, f"SDF {version} is not read (before 1.5 joint axes were in the model frame): convert it "
                         "with gz sdf -p (or ign sdf -p) to a newer version")
    return root


def _model_element(root: ET.Element, path: Path) -> ET.Element:
    """The one ``<model>`` of the file; worlds, includes and nested models refused."""
    for tag, why in (("world", "give the robot's model file (one <model> under <sdf>), not a world"),
                     ("include", "resolve it first (gz sdf -p model.sdf > flat.sdf) or copy the included model in")):
        el = root.find(f".//{tag}")
        if el is not None:
            raise _err(path, f"<{tag}{_name_attr(el)}> is not supported: {why}")
    models = root.findall("model")
    if len(models) != 1:
        raise _err(path, f"{len(models)} <model> elements under <sdf>; give exactly one")
    if (models[0].findtext("static") or "").strip().lower() in ("1", "true"):
        raise _err(path, f"<model{_name_attr(models[0])}> is <static>: a static model does not move; remove "
                         "<static>true</static> to read it as a mechanism")
    nested = models[0].find(".//model")
    if nested is not None:
        raise _err(path, f"nested <model{_name_attr(nested)}> is not supported: flatten it into the outer model "
                         "(its links and joints written in the outer one)")
    return models[0]


def _name_attr(el: ET.Element) -> str:
    n = el.get("name") or el.get("uri") or (el.findtext("uri") or "").strip()
    return f" '{bounded_repr(n, 80)[1:-1]}'" if n else ""


def _floats(text: str | None, n: tuple[int, ...], what: str, path: Path) -> np.ndarray:
    try:
        arr = np.array([float(t) for t in (text or "").split()], dtype=float)
    except ValueError:
        arr = None
    if arr is None or arr.size not in n or not np.all(np.isfinite(arr)):
        raise _err(path, f"{what} = {bounded_repr(text)} is not {' or '.join(map(str, n))} finite numbers")
    return arr


def _number(el: ET.Element, tag: str, default: float, what: str, path: Path) -> float:
    text = el.findtext(tag)
    if text is None or not text.strip():
        return default
    return float(_floats(text, (1,), f"{what} <{tag}>", path)[0])


def _pose(el: ET.Element, what: str, path: Path) -> tuple[pin.SE3, str | None]:
    """``(pose, relative_to or None)`` of the ``<pose>`` child of ``el`` (identity when absent)."""
    p = el.find("pose")
    if p is None:
        return pin.SE3.Identity(), None
    fmt = p.get("rotation_format", "euler_rpy")
    if fmt not in ("euler_rpy", "quat_xyzw"):
        raise _err(path, f"{what} <pose rotation_format={bounded_repr(fmt)}> is not euler_rpy or quat_xyzw")
    v = _floats(p.text or "0 0 0 0 0 0", (6,) if fmt == "euler_rpy" else (7,), f"{what} <pose>", path)
    if fmt == "quat_xyzw":
        qn = np.linalg.norm(v[3:])
        if qn < 1e-12:
            raise _err(path, f"{what} <pose> has a zero quaternion")
        x, y, z, w = v[3:] / qn
        R = pin.Quaternion(w, x, y, z).matrix()
    else:
        rpy = np.radians(v[3:]) if p.get("degrees", "false").strip().lower() in ("true", "1") else v[3:]
        R = pin.rpy.rpyToMatrix(*rpy)
    rel = p.get("relative_to") or p.get("frame") or None
    return pin.SE3(R, v[:3]), rel


class _Frames:
    """Poses in the model frame of every named frame (links, joints, ``<frame>``s), at zero joint values."""

    def __init__(self, model_el: ET.Element, links: dict, joints: dict, path: Path):
        self.path, self.links, self.joints = path, links, joints
        self.frames = {f.get("name"): f for f in model_el.findall("frame") if f.get("name")}
        self.poses: dict[str, pin.SE3] = {MODEL: pin.SE3.Identity()}

    def element(self, name: str) -> ET.Element | None:
        if name in self.links:
            return self.links[name]
        if name in self.joints:
            return self.joints[name].el
        return self.frames.get(name)

    def of(self, name: str, who: str) -> pin.SE3:
        """Pose of frame ``name`` in the model frame (``who`` names the element asking, for errors).

        The chain of ``relative_to`` frames is walked up to a known pose, then composed down (no
        recursion: a chain may be as long as the file)."""
        chain: list[tuple[str, pin.SE3]] = []
        seen: set[str] = set()
        cur = name
        while cur not in self.poses:
            el = self.element(cur)
            if el is None:
                names = sorted(set(self.links) | set(self.joints) | set(self.frames))
                raise UnknownNameError(f"{self.path.name}: {who}: frame {bounded_repr(cur)} does not exist; valid "
                                       f"frames: {bounded_repr(names, 300)}")
            if cur in seen:
                raise _err(self.path, f"the poses of {bounded_repr(sorted(seen), 200)} are relative to each other (a "
                                      "cycle of relative_to); give one of them relative to the model")
            seen.add(cur)
            kind = "link" if cur in self.links else "joint" if cur in self.joints else "frame"
            pose, rel = _pose(el, f"<{kind} name='{cur}'>", self.path)
            if rel is None:
                rel = MODEL if kind == "link" else self.joints[cur].child if kind == "joint" else \
                    el.get("attached_to") or MODEL
            if rel == cur:
                raise _err(self.path, f"<{kind} name='{cur}'> pose is relative to itself")
            chain.append((cur, pose))
            who, cur = f"<{kind} name='{cur}'> pose relative_to", rel
        base = self.poses[cur]
        for n, pose in reversed(chain):
            base = base * pose
            self.poses[n] = base
        return self.poses[name]

    def link_of(self, name: str) -> str:
        """The link a frame is attached to (a joint: its child link; a frame: its attached_to), or MODEL."""
        seen = set()
        while name not in self.links:
            if name in self.joints:
                return self.joints[name].child
            if name == MODEL or name in seen or name not in self.frames:
                return MODEL
            seen.add(name)
            name = self.frames[name].get("attached_to") or MODEL
        return name


def _links_and_joints(model_el: ET.Element, path: Path) -> tuple[dict, dict]:
    for tag in ("link", "joint", "frame"):
        count = len(model_el.findall(tag))
        if count > MAX_ELEMENTS:
            raise _err(path, f"{count} <{tag}> elements, more than the {MAX_ELEMENTS} read here (a parallel robot has "
                             "tens); keep the mechanism's links only")
    links: dict[str, ET.Element] = {}
    for k, el in enumerate(model_el.findall("link")):
        name = el.get("name")
        if not name:
            raise _err(path, f"<link> #{k + 1} has no name")
        if name in links:
            raise _err(path, f"link '{name}' is defined twice")
        links[name] = el
    joints: dict[str, _Joint] = {}
    for k, el in enumerate(model_el.findall("joint")):
        name = el.get("name")
        if not name:
            raise _err(path, f"<joint> #{k + 1} has no name")
        if name in joints or name in links:
            raise _err(path, f"joint '{name}' has the name of another joint or link; names must be unique")
        jtype = (el.get("type") or "").strip()
        if jtype not in JOINT_TYPES:
            known = " (an SDF joint type that parallel_ctc does not support)" if jtype in OTHER_TYPES else ""
            raise _err(path, f"<joint name='{name}'> has type {bounded_repr(jtype)}{known}; supported types: "
                             f"{', '.join(JOINT_TYPES)}" + ("; a gearbox couples two joints' velocities, which is not "
                                                            "a loop closure: use a model without gearboxes (e.g. "
                                                            "cassie_v2.sdf)" if jtype == "gearbox" else ""))
        ends = []
        for key in ("parent", "child"):
            text = (el.findtext(key) or "").strip()
            if text != "world" and text not in links:
                frame = any(f.get("name") == text for f in model_el.findall("frame"))
                raise UnknownNameError(f"{path.name}: <joint name='{name}'> {key} link {bounded_repr(text)} "
                                       + ("is a <frame>, not a link: name the link it is attached to"
                                          if frame else f"does not exist; links: {bounded_repr(sorted(links), 300)}"))
            ends.append(text)
        if ends[0] == ends[1]:
            raise _err(path, f"<joint name='{name}'> ties link '{ends[0]}' to itself")
        if ends[1] == "world":
            raise _err(path, f"<joint name='{name}'> has the world as its child; make the world its parent")
        joints[name] = _Joint(name, jtype, ends[0], ends[1], el, k)
    if not links:
        raise _err(path, "the model has no <link>")
    return links, joints


def _inertia(el: ET.Element, frames: _Frames, path: Path) -> pin.Inertia:
    """The link's inertia in its own frame (SDFormat's default when it has no <inertial>)."""
    name = el.get("name")
    ine = el.find("inertial")
    if ine is None:
        return pin.Inertia(1.0, np.zeros(3), np.eye(3))
    what = f"<link name='{name}'> <inertial>"
    mass = _number(ine, "mass", 1.0, what, path)
    if mass < 0:
        raise _err(path, f"{what} mass = {mass:g} kg is negative")
    I_el = ine.find("inertia")
    I = np.eye(3)
    if I_el is not None:
        g = {k: _number(I_el, k, 1.0 if k in ("ixx", "iyy", "izz") else 0.0, what, path)
             for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
        I = np.array([[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]], [g["ixz"], g["iyz"], g["izz"]]])
        if np.linalg.eigvalsh(I).min() < -1e-12 * max(1.0, np.abs(I).max()):
            raise _err(path, f"{what} inertia is not positive semi-definite")
    pose, rel = _pose(ine, what, path)
    link_pose = frames.of(name, what)
    M = pose if rel is None else link_pose.inverse() * frames.of(rel, f"{what} pose relative_to") * pose
    return pin.Inertia(mass, M.translation, M.rotation @ I @ M.rotation.T)


def _axis(j: _Joint, key: str, frames: _Frames, path: Path) -> tuple[np.ndarray, ET.Element]:
    """The unit axis of a joint in its joint frame and its ``<axis>`` element."""
    ax = j.el.find(key)
    what = f"<joint name='{j.name}'> <{key}>"
    if ax is None or ax.find("xyz") is None:
        raise _err(path, f"{what}: a {j.type} joint needs <{key}><xyz>")
    xyz_el = ax.find("xyz")
    v = _floats(xyz_el.text, (3,), f"{what} <xyz>", path)
    n = np.linalg.norm(v)
    if n < 1e-12:
        raise _err(path, f"{what} <xyz> is the zero vector")
    v = v / n
    expressed = xyz_el.get("expressed_in")
    if expressed is None and (ax.findtext("use_parent_model_frame") or "").strip().lower() in ("1", "true"):
        expressed = MODEL
    if expressed:
        R = frames.of(j.name, what).rotation.T @ frames.of(expressed, f"{what} expressed_in").rotation
        v = R @ v
    return v, ax


def _aligned(axis: np.ndarray) -> np.ndarray:
    """A rotation whose z column is ``axis`` (identity for +z; the same for the same axis every time)."""
    z = axis / np.linalg.norm(axis)
    if abs(z[2] - 1.0) < 1e-15:
        return np.eye(3)
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(ref, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _limits(j: _Joint, ax: ET.Element | None, path: Path) -> dict:
    """lower, upper (rad or m, +-inf when none), effort (N m or N, None when none), velocity, damping, friction."""
    what = f"<joint name='{j.name}'> <axis>"
    lim = ax.find("limit") if ax is not None else None
    dyn = ax.find("dynamics") if ax is not None else None
    out = {"lower": -math.inf, "upper": math.inf, "effort": None, "velocity": None, "damping": 0.0, "friction": 0.0}
    if lim is not None and j.type != "continuous":
        lo, hi = _number(lim, "lower", -NO_LIMIT, what, path), _number(lim, "upper", NO_LIMIT, what, path)
        if abs(lo) < NO_LIMIT and abs(hi) < NO_LIMIT:
            if hi < lo:
                raise _err(path, f"{what} <limit> lower {lo:g} is above upper {hi:g}")
            out["lower"], out["upper"] = lo, hi
    if lim is not None:
        eff, vel = _number(lim, "effort", -1.0, what, path), _number(lim, "velocity", -1.0, what, path)
        out["effort"] = eff if eff > 0 else None
        out["velocity"] = vel if vel > 0 else None
    if dyn is not None:
        for key in ("damping", "friction"):
            out[key] = _number(dyn, key, 0.0, what, path)
            if out[key] < 0:
                raise _err(path, f"{what} <dynamics><{key}> = {out[key]:g} is negative")
    return out
