"""Reading an SDFormat model with loops into a Pinocchio tree and closures (:mod:`.sdf_sidecar`).

The ``pin`` wheel is built without SDFormat (``pin.WITH_SDFORMAT`` is False), so the XML is read
here (:mod:`xml.etree`, size-capped, entity declarations refused) and the
:class:`pinocchio.Model` is built joint by joint. What is mapped (docs/robot-format.md, "SDF
import"):

- ``<link>``: a body; its ``<inertial>`` (mass kg, inertia kg m^2 about the centre of mass, in
  the inertial pose's axes) the body's inertia. A link without ``<inertial>`` has SDFormat's
  default, mass 1 kg and unit inertia (one ``UserWarning`` names those links).
- poses: ``<pose>`` (m, rad; ``degrees="true"``; ``rotation_format="quat_xyzw"``) relative to the
  model frame for a link, to the child link for a joint, to ``attached_to`` for a ``<frame>``,
  or to the frame named by ``relative_to`` (SDF 1.7+; SDF 1.5-1.6's ``frame`` attribute is read
  the same way). The joint values are 0 at the poses the file gives.
- ``<joint>``: revolute and continuous (one revolute about ``<axis><xyz>``), prismatic, ball
  (spherical), fixed (the child merged into the parent body), universal (two revolutes about
  ``axis`` then ``axis2``, named ``<joint>_1`` and ``<joint>_2``); ``<limit>`` lower/upper
  (rad or m), effort (N m or N), velocity; ``<dynamics>`` damping and friction. Axes are in the
  joint frame unless ``expressed_in`` (1.7+) or ``use_parent_model_frame`` (1.5-1.6) says otherwise.
- the spanning tree (deterministic): the joints are taken in the order fixed (and held rigid),
  actuated, prismatic, revolute, universal, tilting hinge, ball, ties in document order, and each
  joint that would close a cycle among those already taken (Kruskal) is a **cut**; the tree joints
  are then mounted from the base, depth first in document order. A tree joint met from its child
  link is mounted reversed with its axis negated, so its coordinate is the SDF one (a reversed ball
  joint's rotation is the inverse). The base is the link a joint ties to ``world``, else the
  model's canonical link (its first link), fixed to the world at its pose. Revolute and prismatic
  joints are Pinocchio RZ/PZ joints in a frame whose z is the SDF axis (:func:`.sdf_xml._aligned`).
- a tilting hinge (the YAML's ``tilting_hinges``): the hinge, then a revolute ``<joint>_tilt`` about
  t = axis x d / |axis x d|, d the line from the joint to the other joint of its child link (a rod).
  A rod between a tilting hinge and a ball constrains a distance, as a rod with two ball ends,
  without the idle spin: the cure for a loop of hinges closed by one ball, which keeps a redundant
  out-of-plane row when the hinges are parallel and cannot move when they are not.
- each cut becomes a closure between the frames ``<joint>_child`` (on its child link) and
  ``<joint>_parent`` (on its parent link), both at the joint frame (z along a revolute's axis):
  a ball joint a ``point`` closure, a fixed joint a ``frame`` closure, a revolute a ``frame``
  closure without the rotation about its axis (rows x y z rx ry); rows that vanish at every
  configuration (the out-of-plane rows of a planar loop) are dropped as for MJCF.

Refused with a :class:`~parallel_ctc.errors.DescriptionError` naming the element: malformed XML, SDF
before 1.5,
entity declarations, files over :data:`MAX_BYTES`, ``<include>``, nested ``<model>``, ``<world>``,
joint types other than those above (revolute2, screw, gearbox, ...), a parent or child link that
does not exist, a joint from a link to itself, a prismatic, universal or tilting joint that would
close a cycle (its closure rows cannot be written as the package's rows), links not connected to the base,
unknown or cyclic ``relative_to`` frames. Visual and collision geometry is not read.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import DescriptionError, UnknownNameError
from ..validation import bounded_repr
from .sdf_xml import (CUT_KINDS, MODEL, _aligned, _axis, _err, _Frames, _inertia, _Joint, _limits, _links_and_joints,
                      _model_element, _parse, _pose)

__all__ = ["SdfContent", "read_sdf", "TREE_ORDER"]

#: the order in which the spanning tree takes the joints (0 first); the joints taken last are cut first
TREE_ORDER = {"fixed": 0, "actuated": 1, "prismatic": 2, "revolute": 3, "continuous": 3, "universal": 4, "tilting": 5,
              "ball": 6}
#: closure rows of a cut revolute (its frames' z along the axis: the rotation about z is free)
REVOLUTE_ROWS = ["x", "y", "z", "rx", "ry"]


@dataclass
class SdfContent:
    """What :func:`read_sdf` found: the Pinocchio tree, the closure entries and the joints' data."""

    model: Any
    closures: list  # [{"name", "frames": [child side, parent side], "kind", "rows", "_auto_rows": True}]
    name: str
    cuts: list  # SDF joints that close a cycle, in document order
    tree_joints: list  # SDF joints mounted in the tree (fixed and held-rigid ones included), in mounting order
    efforts: dict  # moving tree joint -> effort limit (N m or N) or None
    reversed: list = field(default_factory=list)  # tree joints mounted from their child link
    base: str = ""  # the link fixed to the world when no joint has the world as parent ("" otherwise)
    tilting: list = field(default_factory=list)  # hinges that also tilt (tilting_hinges)


def read_sdf(path: Path, *, links=None, rigid=(), actuated=(), tilting_hinges=()) -> SdfContent:
    """Read the SDF model ``path`` (see the module docstring for the mapping).

    ``links``: the links kept (None: all; the joints to dropped links are dropped); ``rigid``: joints
    held at 0 (mounted as fixed); ``actuated``: joints the spanning tree must keep (never cut);
    ``tilting_hinges``: hinges at the end of a rod that also tilt about the normal to their axis and
    the rod (:func:`_tilt_axis`): a rod between such a hinge and a ball joint constrains a distance
    only, as a rod with two ball ends, without the idle spin. Unknown names raise
    :class:`~parallel_ctc.errors.UnknownNameError` naming them.
    """
    path = Path(path)
    model_el = _model_element(_parse(path), path)
    all_links, all_joints = _links_and_joints(model_el, path)
    keep = list(all_links) if links is None else list(links)
    for name in keep:
        if name not in all_links:
            raise UnknownNameError(f"{path.name}: the link to keep {bounded_repr(name)} does not exist; links: "
                                   f"{bounded_repr(sorted(all_links), 300)}")
    kept = set(keep)
    joints = {n: j for n, j in all_joints.items() if (j.parent == "world" or j.parent in kept) and j.child in kept}
    for key, names in (("held rigid", rigid), ("actuated", actuated), ("tilting_hinges", tilting_hinges)):
        for n in names:
            if n not in joints:
                where = "is not between two kept links" if n in all_joints else "does not exist"
                raise UnknownNameError(f"{path.name}: the {key} joint {bounded_repr(n)} {where}; joints: "
                                       f"{bounded_repr(sorted(joints), 300)}")
    frames = _Frames(model_el, all_links, all_joints, path)
    for n in tilting_hinges:
        if joints[n].type not in ("revolute", "continuous") or n in rigid or n in actuated:
            raise _err(path, f"tilting_hinges: joint '{n}' is a {joints[n].type} joint"
                             + (" held rigid or actuated" if n in rigid or n in actuated else "")
                             + "; only passive revolute or continuous joints tilt")
        joints[n] = replace(joints[n], tilt=_tilt_axis(path, joints[n], joints, frames))
    link_names = [n for n in all_links if n in kept]
    tree, cuts, base = _spanning_tree(path, model_el, link_names, joints, set(rigid), set(actuated))
    default = [n for n in link_names if all_links[n].find("inertial") is None]
    if default:
        warnings.warn(f"{path.name}: links {bounded_repr(default, 200)} have no <inertial>: SDFormat's default, 1 kg "
                      "and unit inertia (kg m^2), is used; give massless links an explicit zero <inertial>",
                      UserWarning, stacklevel=3)
    b = _Builder(path, frames, all_links, set(rigid), model_el)
    b.mount(tree, base)
    closures = [b.cut_closure(j) for j in sorted(cuts, key=lambda j: j.index)]
    b.add_sdf_frames(model_el, kept)
    b.finish()
    cut_names = [j.name for j in sorted(cuts, key=lambda j: j.index)]
    return SdfContent(b.model, closures, model_el.get("name") or path.stem, cut_names, b.mounted, b.efforts,
                      b.reversed, base or "", list(tilting_hinges))


def _tilt_axis(path: Path, j: _Joint, joints: dict, frames: _Frames) -> np.ndarray:
    """The tilt axis of a tilting hinge, in its joint frame: normal to its axis and to its rod, the line
    from the joint to the other joint of its child link (which must have exactly one other joint)."""
    others = [k for k in joints.values() if k.name != j.name and j.child in (k.parent, k.child)]
    if len(others) != 1:
        raise _err(path, f"tilting_hinges: the child link '{j.child}' of joint '{j.name}' is not a rod: it has "
                         f"{len(others)} other joints {bounded_repr([k.name for k in others], 200)}, a rod has one")
    J = frames.of(j.name, f"<joint name='{j.name}'>")
    d = J.actInv(frames.of(others[0].name, f"<joint name='{others[0].name}'>").translation)
    axis, _ = _axis(j, "axis", frames, path)
    t = np.cross(axis, d)
    if np.linalg.norm(t) < 1e-9 * max(np.linalg.norm(d), 1e-300):
        raise _err(path, f"tilting_hinges: the rod of joint '{j.name}' (to joint '{others[0].name}') lies along "
                         "its axis")
    return t / np.linalg.norm(t)


def _spanning_tree(path: Path, model_el, link_names: list, joints: dict, rigid: set, actuated: set):
    """``(tree joints, cut joints, base link or None)``: Kruskal over the joints in :data:`TREE_ORDER`
    (ties in document order); a joint whose two links are already connected is a cut."""
    parent: dict[str, str] = {}

    def find(a: str) -> str:
        while parent.get(a, a) != a:
            parent[a] = parent.get(parent[a], parent[a])
            a = parent[a]
        return a

    base = None
    if not any(j.parent == "world" for j in joints.values()):
        canonical = model_el.get("canonical_link")
        base = canonical if canonical in link_names else link_names[0]
        parent[find(base)] = find("world")

    def rank(j: _Joint) -> int:
        if j.name in rigid or j.type == "fixed":
            return TREE_ORDER["fixed"]
        if j.name in actuated:
            return TREE_ORDER["actuated"]
        return TREE_ORDER["tilting" if j.tilt is not None else j.type]

    tree, cuts = [], []
    for j in sorted(joints.values(), key=lambda j: (rank(j), j.index)):
        a, c = find(j.parent), find(j.child)
        if a == c:
            cuts.append(j)
        else:
            parent[a] = c
            tree.append(j)
    loose = [n for n in link_names if find(n) != find("world")]
    if loose:
        raise _err(path, f"links {bounded_repr(loose, 200)} are not connected to the base "
                         f"({'link ' + repr(base) if base else 'the world'}) by joints; keep only connected links "
                         "(the 'links' key of the YAML) or add the joints")
    for j in cuts:
        kind = "fixed" if j.name in rigid else "tilting hinge" if j.tilt is not None else j.type
        if kind not in CUT_KINDS:
            raise _err(path, f"<joint name='{j.name}'> ({kind}) closes a cycle between links '{j.parent}' and "
                             f"'{j.child}', and a {kind} joint cannot be a loop closure here (its rows are not world "
                             "axes); make a ball, revolute or fixed joint close the loop")
        if j.name in actuated:
            raise _err(path, f"actuated joint '{j.name}' closes a cycle of fixed (or held rigid) joints between "
                             f"'{j.parent}' and '{j.child}': it cannot move")
    return tree, cuts, base


class _Builder:
    """The Pinocchio model, mounted link by link from the world."""

    def __init__(self, path: Path, frames: _Frames, links: dict, rigid: set, model_el):
        self.path, self.frames, self.links, self.rigid = path, frames, links, rigid
        self.model = pin.Model()
        self.model.name = model_el.get("name") or path.stem
        model_pose, rel = _pose(model_el, f"<model name='{self.model.name}'>", path)
        if rel not in (None, "world"):
            raise _err(path, f"<model> pose relative_to {bounded_repr(rel)}: a model's pose is relative to the world")
        # per placed link: (Pinocchio joint id, model-frame pose of that joint's frame at q = 0, body frame id)
        self.placed: dict[str, tuple[int, pin.SE3, int]] = {"world": (0, model_pose.inverse(), 0)}
        self.mounted: list[str] = []
        self.reversed: list[str] = []
        self.efforts: dict[str, float | None] = {}
        self._limits: list[tuple[int, dict]] = []

    def mount(self, tree: list, base: str | None) -> None:
        """Mount the tree joints from the world (or the base link welded to it), depth first."""
        adj: dict[str, list[_Joint]] = {}
        for j in tree:
            adj.setdefault(j.parent, []).append(j)
            adj.setdefault(j.child, []).append(j)
        if base is not None:
            self._weld("world", base, None)
        done = {"world"} if base is None else {"world", base}

        start = "world" if base is None else base
        stack = [iter(sorted(adj.get(start, []), key=lambda j: j.index))]
        parents = [start]
        while stack:  # depth first, each link's joints in document order (no recursion: chains may be long)
            a = parents[-1]
            j = next(stack[-1], None)
            if j is None:
                stack.pop()
                parents.pop()
                continue
            b = j.child if j.parent == a else j.parent
            if b not in done:
                done.add(b)
                self._mount_joint(j, a, b)
                stack.append(iter(sorted(adj.get(b, []), key=lambda j: j.index)))
                parents.append(b)

    def _weld(self, a: str, b: str, j: _Joint | None) -> None:
        pid, T, fa = self.placed[a]
        Xb = self.frames.of(b, f"<link name='{b}'>")
        if j is not None:
            fa = self.model.addFrame(pin.Frame(j.name, pid, fa, T.inverse() * self.frames.of(j.name, j.name),
                                               pin.FrameType.FIXED_JOINT))
        place = T.inverse() * Xb
        self.model.appendBodyToJoint(pid, _inertia(self.links[b], self.frames, self.path), place)
        fid = self.model.addFrame(pin.Frame(b, pid, fa, place, pin.FrameType.BODY))
        self.placed[b] = (pid, T, fid)

    def _mount_joint(self, j: _Joint, a: str, b: str) -> None:
        """Mount tree joint ``j`` from placed link ``a`` to link ``b`` (forward when a is its parent)."""
        self.mounted.append(j.name)
        if j.name in self.rigid or j.type == "fixed":
            return self._weld(a, b, j)
        forward = j.parent == a
        if not forward:
            self.reversed.append(j.name)
        s = 1.0 if forward else -1.0
        pid, T, fa = self.placed[a]
        J = self.frames.of(j.name, f"<joint name='{j.name}'>")
        if j.tilt is not None:  # the hinge (its SDF coordinate), then the tilt about the normal to it and the rod
            axis, ax = _axis(j, "axis", self.frames, self.path)
            chain = [(j.name, pin.JointModelRZ(), J * pin.SE3(_aligned(s * axis), np.zeros(3)), ax),
                     (f"{j.name}_tilt", pin.JointModelRZ(), J * pin.SE3(_aligned(s * j.tilt), np.zeros(3)), None)]
            chain = chain if forward else chain[::-1]
        elif j.type == "ball":
            chain = [(j.name, pin.JointModelSpherical(), J, None)]
        elif j.type == "universal":
            a1, ax = _axis(j, "axis", self.frames, self.path)
            a2, ax2 = _axis(j, "axis2", self.frames, self.path)
            chain = [(f"{j.name}_1", pin.JointModelRZ(), J * pin.SE3(_aligned(s * a1), np.zeros(3)), ax),
                     (f"{j.name}_2", pin.JointModelRZ(), J * pin.SE3(_aligned(s * a2), np.zeros(3)), ax2)]
            chain = chain if forward else chain[::-1]
        else:
            axis, ax = _axis(j, "axis", self.frames, self.path)
            jm = pin.JointModelPZ() if j.type == "prismatic" else pin.JointModelRZ()
            chain = [(j.name, jm, J * pin.SE3(_aligned(s * axis), np.zeros(3)), ax)]
        for name, jm, M, ax in chain:
            jid = self.model.addJoint(pid, jm, T.inverse() * M, name)
            fa = self.model.addJointFrame(jid, fa)
            lim = _limits(j, ax, self.path)
            self._limits.append((jid, lim))
            self.efforts[name] = lim["effort"]
            pid, T = jid, M
        Xb = self.frames.of(b, f"<link name='{b}'>")
        place = T.inverse() * Xb
        self.model.appendBodyToJoint(pid, _inertia(self.links[b], self.frames, self.path), place)
        fid = self.model.addFrame(pin.Frame(b, pid, fa, place, pin.FrameType.BODY))
        self.placed[b] = (pid, T, fid)

    def _unique(self, name: str) -> str:
        base, k = name, 1
        while self.model.existFrame(name):
            k += 1
            name = f"{base}_{k}"
        return name

    def _frame_on(self, link: str, name: str, M: pin.SE3) -> str:
        pid, T, fid = self.placed[link]
        name = self._unique(name)
        self.model.addFrame(pin.Frame(name, pid, fid, T.inverse() * M, pin.FrameType.OP_FRAME))
        return name

    def cut_closure(self, j: _Joint) -> dict:
        """The closure entry of a cut joint: frames at its joint frame on its child and on its parent link."""
        kind = "fixed" if j.name in self.rigid else j.type
        J = self.frames.of(j.name, f"<joint name='{j.name}'>")
        rows = None
        if kind in ("revolute", "continuous"):
            axis, _ = _axis(j, "axis", self.frames, self.path)
            J = J * pin.SE3(_aligned(axis), np.zeros(3))
            rows = list(REVOLUTE_ROWS)
        f1 = self._frame_on(j.child, f"{j.name}_child", J)
        f2 = self._frame_on(j.parent, f"{j.name}_parent", J)
        entry = {"name": j.name, "frames": [f1, f2], "kind": CUT_KINDS[kind], "_auto_rows": True}
        if rows is not None:
            entry["rows"] = rows
        return entry

    def add_sdf_frames(self, model_el, kept: set) -> None:
        """Every ``<frame>`` of the model attached (through frames and joints) to a kept link, or to the model."""
        for f in model_el.findall("frame"):
            name = f.get("name")
            if not name:
                raise _err(self.path, "a <frame> has no name")
            link = self.frames.link_of(name)
            if link == MODEL:
                link = "world"
            if link not in self.placed:
                continue
            if self.model.existFrame(name):
                raise DescriptionError(f"{self.path.name}: <frame name='{name}'> has the name of a link or joint")
            self._frame_on(link, name, self.frames.of(name, f"<frame name='{name}'>"))

    def finish(self) -> None:
        """Position, effort and velocity limits, damping and dry friction into the model's vectors."""
        m = self.model
        arrays = {k: np.array(getattr(m, k), dtype=float) for k in (
            "lowerPositionLimit", "upperPositionLimit", "lowerEffortLimit", "upperEffortLimit",
            "lowerVelocityLimit", "upperVelocityLimit", "damping", "lowerDryFrictionLimit", "upperDryFrictionLimit")}
        big = np.finfo(float).max
        for jid, lim in self._limits:
            jm = m.joints[jid]
            if jm.nq != 1:
                continue
            iq, iv = jm.idx_q, jm.idx_v
            arrays["lowerPositionLimit"][iq] = lim["lower"] if np.isfinite(lim["lower"]) else -big
            arrays["upperPositionLimit"][iq] = lim["upper"] if np.isfinite(lim["upper"]) else big
            e = lim["effort"] if lim["effort"] is not None else big
            v = lim["velocity"] if lim["velocity"] is not None else big
            arrays["lowerEffortLimit"][iv], arrays["upperEffortLimit"][iv] = -e, e
            arrays["lowerVelocityLimit"][iv], arrays["upperVelocityLimit"][iv] = v, v
            arrays["damping"][iv] = lim["damping"]
            arrays["lowerDryFrictionLimit"][iv], arrays["upperDryFrictionLimit"][iv] = -lim["friction"], lim["friction"]
        for k, v in arrays.items():
            setattr(m, k, v)
