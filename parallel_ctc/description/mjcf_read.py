"""Reading a MuJoCo MJCF file with loops, for :func:`parallel_ctc.description.load_robot` (:mod:`.mjcf_sidecar`).

What the loader needs from an MJCF model, in this package's terms:

- the tree, as a Pinocchio model (Pinocchio's own MJCF parser). Pinocchio 4.1 reads only the
  first body under ``<worldbody>``: every child of ``<worldbody>`` is moved into one fixed
  body (``mjcf_world``) of a temporary copy first, whose asset folders are made absolute;
- the loop closures: each ``<connect>`` equality is a point closure, each ``<weld>`` a frame
  closure. Between two sites (``site1``/``site2``) the closure frames are the sites' frames
  (MuJoCo makes their origins, or their frames, coincide). Between two bodies
  (``body1``/``body2``, ``body2`` omitted or ``world``: the world) the frames are added here
  as MuJoCo defines them: the ``anchor`` point in body1 and the point of body2 that
  coincides with it in the reference configuration qpos0 (for a weld: body2's pose relative
  to body1 from ``relpose``, or from qpos0 when ``relpose`` has a zero quaternion);
- the actuated joints: one per ``<actuator>`` element with a ``joint`` transmission, and
  its limit (``forcerange`` when limited, else a motor's ``ctrlrange`` times its gear).

Everything else is refused with a :class:`~parallel_ctc.errors.DescriptionError` that names
the element: tendons, equality types other than connect/weld, inactive equalities,
transmissions other than joints, ``<include>`` (flatten the model first), a body with several
joints (Pinocchio merges them into one composite joint), a joint ``ref`` other than 0 when a
closure between bodies needs qpos0, names that do not exist, malformed XML.
This module imports nothing from :mod:`parallel_ctc.description` (which imports it).
"""

from __future__ import annotations

import tempfile
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import DescriptionError
from ..validation import bounded_repr, short_path

__all__ = ["MjcfContent", "read_mjcf", "WORLD_BODY"]

#: the fixed body that wraps the children of <worldbody> for Pinocchio's parser
WORLD_BODY = "mjcf_world"
#: largest MJCF file read (bytes)
MAX_BYTES = 20_000_000
ACTUATOR_TAGS = ("motor", "general", "position", "velocity", "intvelocity", "damper", "cylinder", "muscle",
                 "adhesion", "plugin")
EQUALITY_TAGS = ("connect", "weld", "joint", "tendon", "flex", "flexvert", "flexstrain", "distance")
TRANSMISSIONS = ("joint", "jointinparent", "tendon", "site", "body", "slidersite", "cranksite")


@dataclass
class MjcfContent:
    """What :func:`read_mjcf` found: the Pinocchio tree and the description's raw entries."""

    model: Any
    visual: Any
    closures: list  # [{"name", "frames": [f1, f2], "kind", "_auto_rows": True}]
    actuated: list  # joint names, in actuator order
    limits: list  # one limit (N m or N) or None per actuated joint
    name: str
    missing_meshes: list = field(default_factory=list)
    external_meshes: list = field(default_factory=list)


def _label(el: ET.Element, k: int | None = None) -> str:
    """``<connect name='c1'>``, or ``<connect> #2`` for an unnamed element (its position among its siblings)."""
    name = el.get("name")
    if name:
        return f"<{el.tag} name='{bounded_repr(name)[1:-1]}'>"
    return f"<{el.tag}>" + (f" #{k + 1}" if k is not None else "")


def _floats(text: str | None, n: int | None, what: str, path: Path) -> np.ndarray | None:
    if text is None:
        return None
    try:
        arr = np.array([float(t) for t in text.split()], dtype=float)
    except ValueError:
        raise DescriptionError(f"{path.name}: {what} = {bounded_repr(text)} is not a list of numbers") from None
    if (n is not None and arr.size != n) or not np.all(np.isfinite(arr)):
        raise DescriptionError(f"{path.name}: {what} = {bounded_repr(text)} must be {n} finite numbers")
    return arr


#: numeric attributes of the tree's elements and how many numbers each takes (None: 1 to 3)
NUMERIC = {"pos": 3, "quat": 4, "axis": 3, "euler": 3, "axisangle": 4, "xyaxes": 6, "zaxis": 3, "mass": 1,
           "diaginertia": 3, "fullinertia": 6, "fromto": 6, "range": 2, "armature": 1, "damping": 1,
           "frictionloss": 1, "stiffness": 1, "ref": 1, "size": None}
#: numeric attributes of actuators (gear: 1 to 6 numbers, checked apart)
ACTUATOR_NUMERIC = {"ctrlrange": 2, "forcerange": 2}


def _check_numbers(el: ET.Element, path: Path, where: str = "", numeric: dict = NUMERIC) -> None:
    """Malformed numbers in the tree (and in the default classes, the actuators: ``where`` says which)
    are an error naming the element (Pinocchio's parser reads them as garbage)."""
    if not isinstance(el.tag, str):
        return
    for key, n in numeric.items():
        text = el.get(key)
        if text is None:
            continue
        try:
            vals = [float(t) for t in text.split()]
        except ValueError:
            vals = None
        if vals is None or not all(np.isfinite(vals)) or (len(vals) != n if n else not 1 <= len(vals) <= 3):
            raise DescriptionError(f"{path.name}: {where}{_label(el)} {key}={bounded_repr(text)} is not "
                                   f"{n if n else '1 to 3'} finite number(s)")


class _Defaults:
    """MuJoCo's default classes: the attributes an element inherits (class chain from 'main')."""

    def __init__(self, root: ET.Element, path: Path):
        self.classes: dict[str, tuple[str | None, ET.Element]] = {}
        self.path = path
        for top in root.findall("default"):
            self._walk(top, None)

    def _walk(self, el: ET.Element, parent: str | None) -> None:
        name = el.get("class", "main")
        if name in self.classes:  # MuJoCo refuses it too; a repeated name would make the class chain a cycle
            raise DescriptionError(f"{self.path.name}: default class {bounded_repr(name)} is defined twice; "
                                   "give every <default class=...> its own name")
        self.classes[name] = (parent, el)
        for child in el:
            if isinstance(child.tag, str) and child.tag != "default":
                _check_numbers(child, self.path, f"default class '{name}': ")
        for child in el.findall("default"):
            self._walk(child, name)

    def attrs(self, tag: str, cls: str | None) -> dict:
        chain, c = [], cls or "main"
        while c is not None and c in self.classes:
            chain.append(c)
            c = self.classes[c][0]
        out: dict = {}
        for c in reversed(chain):
            for el in self.classes[c][1].findall(tag):
                out.update(el.attrib)
        return out


def _parse(path: Path) -> ET.Element:
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise DescriptionError(f"MJCF file '{short_path(path)}' cannot be read: {exc.strerror}") from None
    if size > MAX_BYTES:
        raise DescriptionError(f"{path.name}: {size} bytes, more than the {MAX_BYTES} an MJCF file may have here")
    try:
        root = ET.fromstring(path.read_bytes())
    except ET.ParseError as exc:
        line, col = getattr(exc, "position", (0, 0))
        raise DescriptionError(f"{path.name}: malformed XML at line {line}, column {col}: {bounded_repr(str(exc), 120)}") from None
    if root.tag != "mujoco":
        raise DescriptionError(f"{path.name}: the root element is <{root.tag}>, not <mujoco>: not an MJCF file")
    return root


def _bool(text: str | None, default: bool) -> bool:
    if text is None or text == "auto":
        return default
    return text == "true"


def read_mjcf(path: Path, *, allow_external_meshes: bool = False) -> MjcfContent:
    """Read the MJCF file ``path``; see the module docstring for what is mapped and refused."""
    path = Path(path)
    root = _parse(path)
    _refuse_include_and_tendons(root, path)
    compiler = root.find("compiler")
    autolimits = _bool(compiler.get("autolimits") if compiler is not None else None, True)
    defaults = _Defaults(root, path)
    world = root.find("worldbody")
    if world is None:
        raise DescriptionError(f"{path.name}: no <worldbody>: not a robot model")
    for el in world.iter():
        _check_numbers(el, path)
    names = _TreeNames(world, defaults, path)
    specs = _equality_specs(root, names, path)  # checked before any parse
    actuated, limits = _actuators(root, defaults, names.joints, autolimits, path)
    # the tree, through a wrapped copy
    model, visual, missing, external = _build(path, root, world, allow_external_meshes)
    for i in range(1, model.njoints):
        if model.joints[i].shortname() == "JointModelComposite":  # pragma: no cover - refused above
            raise DescriptionError(f"{path.name}: joint '{model.names[i]}' is a composite joint (several joints in one body)")
    aliases: dict = {}
    closures = [_closure(model, s, path, aliases) for s in specs]
    name = root.get("model") or path.stem
    return MjcfContent(model, visual, closures, actuated, limits, name, missing, external)


def _refuse_include_and_tendons(root: ET.Element, path: Path) -> None:
    inc = root.find(".//include")
    if inc is not None:
        raise DescriptionError(
            f"{path.name}: <include file={bounded_repr(inc.get('file'))}> is not supported: flatten the model into one "
            "file first (python -c \"import mujoco; m = mujoco.MjModel.from_xml_path('in.xml'); mujoco.mj_saveLastXML('out.xml', m)\")")
    for tendon in root.findall("tendon"):  # every <tendon> section, an empty one first included
        if not len(tendon):
            continue
        el = tendon[0]
        raise DescriptionError(
            f"{path.name}: tendon {_label(el, 0)} is not supported: parallel_ctc maps loops given as connect/weld "
            "equalities only; model the loop as bodies and joints closed by a connect")


class _TreeNames:
    """The named bodies, sites and joints of ``<worldbody>``, and the joints with a ``ref`` other than 0;
    a body with several joints is refused (Pinocchio would merge them into one composite joint)."""

    def __init__(self, world: ET.Element, defaults: _Defaults, path: Path):
        self.bodies: dict[str, ET.Element] = {}
        self.sites: dict[str, ET.Element] = {}
        self.joints: dict[str, ET.Element] = {}
        self.nonzero_ref: list[str] = []
        self._defaults, self._path = defaults, path
        for s in world.findall("site"):
            if s.get("name"):
                self.sites[s.get("name")] = s
        self._walk(world, None)

    def _walk(self, el: ET.Element, childclass: str | None) -> None:
        for b in el.findall("body"):
            cls = b.get("childclass", childclass)
            name = b.get("name")
            if name:
                self.bodies[name] = b
            js = b.findall("joint") + b.findall("freejoint")
            if len(js) > 1:
                names = [j.get("name", "?") for j in js]
                raise DescriptionError(
                    f"{self._path.name}: body '{name or '?'}' has {len(js)} joints {names}: Pinocchio merges them into "
                    "one composite joint, which parallel_ctc does not support; give each joint its own body (massless "
                    "intermediate bodies)")
            for j in js:
                if j.get("name"):
                    self.joints[j.get("name")] = j
                ref = j.get("ref", self._defaults.attrs("joint", j.get("class", cls)).get("ref"))
                if ref is not None and float(ref) != 0.0:
                    self.nonzero_ref.append(j.get("name", "?"))
            for s in b.findall("site"):
                if s.get("name"):
                    self.sites[s.get("name")] = s
            self._walk(b, cls)


def _equality_specs(root: ET.Element, names: _TreeNames, path: Path) -> list[dict]:
    """One closure spec per connect/weld equality (its sites or bodies checked); other equalities refused."""
    specs = []
    # every <equality> section, in order (MuJoCo reads them all)
    for k, e in enumerate([e for eq in root.findall("equality") for e in eq]):
        if not isinstance(e.tag, str):
            continue  # a comment
        lab = _label(e, k)
        if e.tag not in ("connect", "weld"):
            raise DescriptionError(
                f"{path.name}: equality {lab} is not supported: only connect (a point closure) and weld (a frame "
                "closure) map to loop closures" + (f" (MJCF equality types: {', '.join(EQUALITY_TAGS)})"
                                                      if e.tag not in EQUALITY_TAGS else ""))
        if e.get("active", "true") == "false":
            raise DescriptionError(f"{path.name}: equality {lab} is inactive (active='false'): a loop closure is always "
                                   "active; remove it or make it active")
        s1, s2, b1, b2 = e.get("site1"), e.get("site2"), e.get("body1"), e.get("body2")
        if (s1 or s2) and (b1 or b2):
            raise DescriptionError(f"{path.name}: equality {lab} names both sites and bodies; give site1/site2 or body1/body2")
        if s1 or s2:
            _check_sites(lab, s1, s2, names, path)
        else:
            _check_bodies(lab, b1, b2, names, path)
        kind = "point" if e.tag == "connect" else "frame"
        specs.append({"el": e, "label": lab, "kind": kind, "sites": (s1, s2) if s1 else None,
                      "bodies": None if s1 else (b1, b2 or "world"),
                      "anchor": _floats(e.get("anchor", "0 0 0"), 3, f"{lab} anchor", path),
                      "relpose": _floats(e.get("relpose"), 7, f"{lab} relpose", path),
                      "name": e.get("name") or f"{e.tag}{k + 1}"})
    if not specs:
        raise DescriptionError(f"{path.name}: no <connect> or <weld> equality: a parallel robot needs its loop closures "
                               "as equality constraints")
    return specs


def _check_sites(lab: str, s1, s2, names: _TreeNames, path: Path) -> None:
    for key, s in (("site1", s1), ("site2", s2)):
        if not s:
            raise DescriptionError(f"{path.name}: equality {lab} has no {key}; a site closure needs both sites")
        if s not in names.sites:
            raise DescriptionError(f"{path.name}: equality {lab}: {key} {bounded_repr(s)} does not exist; "
                                   f"sites: {bounded_repr(sorted(names.sites), 300)}")


def _check_bodies(lab: str, b1, b2, names: _TreeNames, path: Path) -> None:
    if not b1:
        raise DescriptionError(f"{path.name}: equality {lab} has neither site1/site2 nor body1")
    for key, b in (("body1", b1), ("body2", b2)):
        if b is not None and b != "world" and b not in names.bodies:
            raise DescriptionError(f"{path.name}: equality {lab}: {key} {bounded_repr(b)} does not exist; "
                                   f"bodies: {bounded_repr(sorted(names.bodies), 300)}")
    if b1 == (b2 or "world"):
        raise DescriptionError(f"{path.name}: equality {lab} ties body '{b1}' to itself")
    if names.nonzero_ref:
        raise DescriptionError(
            f"{path.name}: equality {lab} between bodies is defined at the reference configuration qpos0, but "
            f"joints {bounded_repr(names.nonzero_ref, 200)} have a ref other than 0, which this reader does not "
            "support; give the closures as site1/site2 pairs or set ref to 0")


def _actuators(root: ET.Element, defaults: _Defaults, joints: dict, autolimits: bool,
               path: Path) -> tuple[list[str], list]:
    """The actuated joints (one per actuator with a joint transmission, in order) and their limits."""
    actuated, limits = [], []
    # every <actuator> section, in order (MuJoCo reads them all)
    for k, a in enumerate([a for act in root.findall("actuator") for a in act]):
        if not isinstance(a.tag, str):
            continue
        lab = _label(a, k)
        if a.tag not in ACTUATOR_TAGS:
            raise DescriptionError(f"{path.name}: actuator {lab} is not an MJCF actuator ({', '.join(ACTUATOR_TAGS)})")
        _check_numbers(a, path, "actuator ", ACTUATOR_NUMERIC)
        attrs = {**defaults.attrs(a.tag, a.get("class")), **a.attrib}
        gear = attrs.get("gear")
        if gear is not None and not 1 <= _floats(gear, None, f"actuator {lab} gear", path).size <= 6:
            raise DescriptionError(f"{path.name}: actuator {lab} gear={bounded_repr(gear)} is not 1 to 6 finite numbers")
        trn = [t for t in TRANSMISSIONS if t in attrs]
        if trn[:1] not in (["joint"], ["jointinparent"]) or len(trn) > 1:
            raise DescriptionError(
                f"{path.name}: actuator {lab} acts through {trn or 'nothing'}: only joint transmissions "
                "(joint='...') map to actuated joints")
        j = attrs[trn[0]]
        if j not in joints:
            raise DescriptionError(f"{path.name}: actuator {lab}: joint {bounded_repr(j)} does not exist; "
                                   f"joints: {bounded_repr(sorted(joints), 300)}")
        if j in actuated:
            raise DescriptionError(f"{path.name}: joint '{j}' is driven by two actuators; give one actuator per joint")
        actuated.append(j)
        limits.append(_limit(a.tag, attrs, autolimits, lab, path))
    if not actuated:
        raise DescriptionError(f"{path.name}: no <actuator> with a joint transmission: the actuated joints are read from them")
    return actuated, limits


def _limit(tag: str, attrs: dict, autolimits: bool, lab: str, path: Path) -> float | None:
    """The symmetric limit (N m or N) of an actuator: its forcerange when limited, else a motor's
    ctrlrange times |gear| (a motor's force is gear x ctrl); None when it has neither."""
    for rng_key, lim_key in (("forcerange", "forcelimited"), ("ctrlrange", "ctrllimited")):
        rng = attrs.get(rng_key)
        if rng is None or not _bool(attrs.get(lim_key), autolimits):
            continue
        if rng_key == "ctrlrange" and tag != "motor":
            return None  # a servo's control is a set point, not a force
        lo, hi = _floats(rng, 2, f"{lab} {rng_key}", path)
        scale = 1.0
        if rng_key == "ctrlrange":
            gear = _floats(attrs.get("gear", "1"), None, f"{lab} gear", path)
            scale = abs(float(gear[0]))
        if not (lo < 0 < hi) or abs(lo + hi) > 1e-12 * max(abs(lo), abs(hi)):
            raise DescriptionError(
                f"{path.name}: actuator {lab} has {rng_key} [{lo:g}, {hi:g}]: parallel_ctc's actuator limits are "
                "symmetric; give a symmetric range, or actuator_limits in the YAML beside the file")
        return float(hi * scale)
    return None


def _absolute_assets(root: ET.Element, folder: Path) -> None:
    comp = root.find("compiler")
    if comp is None:
        comp = ET.Element("compiler")
        root.insert(0, comp)
    for key in ("meshdir", "texturedir", "assetdir"):
        d = comp.get(key)
        if d is not None:
            comp.set(key, str((folder / d).resolve()))
    if comp.get("meshdir") is None:
        comp.set("meshdir", str(Path(comp.get("assetdir", folder)).resolve()))


def _restrict_meshes(root: ET.Element, folder: Path, allow_external: bool) -> tuple[list, list]:
    """Drop the mesh assets (and the geoms using them) that are missing or outside the file's folder."""
    comp = root.find("compiler")
    meshdir = Path(comp.get("meshdir")) if comp is not None and comp.get("meshdir") else folder
    missing, external, dropped = [], [], set()
    for assets in root.findall("asset"):
        for m in list(assets.findall("mesh")):
            f = m.get("file")
            if not f:
                continue
            p = (meshdir / f).resolve()
            if not p.is_file():
                missing.append(f)
            elif not allow_external and folder.resolve() not in p.parents:
                external.append(f)
            else:
                continue
            dropped.add(m.get("name") or Path(f).stem)
            assets.remove(m)
    if dropped:
        for parent in root.iter():
            for g in list(parent.findall("geom")):
                if g.get("mesh") in dropped:
                    parent.remove(g)
    return missing, external


def _build(path: Path, root: ET.Element, world: ET.Element, allow_external: bool):
    """Pinocchio model (and visual model) of the MJCF tree, all top-level bodies wrapped in one fixed body."""
    folder = path.resolve().parent
    _absolute_assets(root, folder)
    missing, external = _restrict_meshes(root, folder, allow_external)
    wrapper = ET.Element("body", name=WORLD_BODY)
    ET.SubElement(wrapper, "inertial", pos="0 0 0", mass="0", diaginertia="0 0 0")  # fixed: never moves
    for child in list(world):
        if isinstance(child.tag, str) and child.tag in ("body", "site", "geom", "frame"):
            world.remove(child)
            wrapper.append(child)
    world.insert(0, wrapper)
    with tempfile.TemporaryDirectory(prefix="parallel-ctc-mjcf-") as tmp:
        tpath = Path(tmp) / path.name
        tpath.write_bytes(ET.tostring(root))
        try:
            model = pin.buildModelFromMJCF(str(tpath))
        except Exception as exc:
            raise DescriptionError(f"{path.name}: Pinocchio could not read the MJCF tree: "
                                   f"{bounded_repr(' '.join(str(exc).split()), 240)}") from None
        try:
            visual = pin.buildGeomFromMJCF(model, str(tpath), pin.GeometryType.VISUAL)
        except Exception as exc:
            visual = None
            warnings.warn(f"{path.name}: the visual geometry was not read ({bounded_repr(str(exc), 120)}); "
                          "the robot has no visuals", UserWarning, stacklevel=3)
    if missing or external:
        warnings.warn(
            f"{path.name}: {len(missing) + len(external)} mesh file(s) left out of the visual model"
            + (f"; not found: {', '.join(missing[:5])}" if missing else "")
            + (f"; outside the file's folder, not read: {', '.join(external[:5])} (allow_external_meshes=True "
               "reads them)" if external else ""), UserWarning, stacklevel=3)
    return model, visual, missing, external


def _frame_id(model, name: str, ftype) -> int:
    for i, f in enumerate(model.frames):
        if f.name == name and f.type == ftype:
            return i
    return -1


def _unique_frame(model, name: str) -> str:
    base, k = name, 1
    while model.existFrame(name):
        k += 1
        name = f"{base}_{k}"
    return name


def _closure(model, spec: dict, path: Path, aliases: dict) -> dict:
    """The closure entry of one equality, adding the frames it needs to ``model``."""
    lab = spec["label"]
    if spec["sites"]:
        frames = []
        for s in spec["sites"]:
            fid = _frame_id(model, s, pin.FrameType.OP_FRAME)
            if fid < 0:
                raise DescriptionError(f"{path.name}: equality {lab}: Pinocchio made no frame for site '{s}'")
            if s in aliases:
                s = aliases[s]
            elif sum(f.name == s for f in model.frames) > 1:  # a body or joint has the same name: give the site its own
                f = model.frames[fid]
                alias = _unique_frame(model, f"{s}_site")
                model.addFrame(pin.Frame(alias, f.parentJoint, f.parentFrame, f.placement, pin.FrameType.OP_FRAME))
                aliases[s] = s = alias
            frames.append(s)
    else:
        b1, b2 = spec["bodies"]
        ids = []
        for b in (b1, b2):
            fid = 0 if b == "world" else _frame_id(model, b, pin.FrameType.BODY)
            if fid < 0:
                raise DescriptionError(f"{path.name}: equality {lab}: body '{b}' is not a moving or fixed body Pinocchio kept")
            ids.append(fid)
        data = model.createData()
        pin.framesForwardKinematics(model, data, pin.neutral(model))
        o1, o2 = data.oMf[ids[0]], data.oMf[ids[1]]
        anchor = pin.SE3(np.eye(3), spec["anchor"])
        if spec["kind"] == "point":  # the anchor in body1 and the point of body2 at the same place in qpos0
            m1 = anchor
            m2 = o2.inverse() * o1 * anchor
        else:  # weld: the anchor in body2, and body2's pose in body1 (relpose, or that of qpos0)
            rel = spec["relpose"]
            if rel is not None and np.any(rel[3:] != 0):
                quat = rel[3:] / np.linalg.norm(rel[3:])
                b2_in_b1 = pin.SE3(pin.Quaternion(quat[0], quat[1], quat[2], quat[3]).matrix(), rel[:3])
            else:
                b2_in_b1 = o1.inverse() * o2
            m2 = anchor
            m1 = b2_in_b1 * anchor
        frames = []
        for k, (fid, M) in enumerate(((ids[0], m1), (ids[1], m2))):
            f = model.frames[fid]
            name = _unique_frame(model, f"{spec['name']}_{k + 1}")
            model.addFrame(pin.Frame(name, f.parentJoint, fid, f.placement * M, pin.FrameType.OP_FRAME))
            frames.append(name)
    return {"name": spec["name"], "frames": frames, "kind": spec["kind"], "_auto_rows": True}
