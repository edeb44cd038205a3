"""Write the URDF + closure YAML cross-check of the built-in ``cassie_leg`` (cassie_leg.urdf, cassie_leg.yaml).

The same leg as ``robots/cassie_leg/cassie_leg.yaml`` reads from example-robot-data's cassie_v2.sdf,
written the way a person would write it in the package's URDF + YAML format, with plain XML and
numpy only (nothing from parallel_ctc.description): every SDF link is a URDF link at the SDF link
frame with the SDF inertial; a moving joint is a URDF joint at the SDF joint frame (the child's
pose times the joint pose) whose massless child carries the SDF link by a fixed joint; the springs
are fixed joints; each rod's hinge end is two revolutes (the hinge axis a, then the tilt axis
t = normalise(a x d), d from the hinge to the rod's other joint, both in the hinge's joint frame), as
docs/robot-format.md describes the ``tilting_hinges`` key; the two loops are cut at the
SDF's ball joints, each a point closure between massless links ``<joint>_child`` (on its child link)
and ``<joint>_parent`` (on its parent link) at the joint frame.

``cassie_leg_gepetto.yaml`` says the same in Gepetto's keys (closed_loop, type, name_mot). Run
``python tests/data/sdf/make_cassie_urdf.py`` (example-robot-data installed) to rewrite the files; tests/test_sdf_cassie.py checks that they are up to date and that both descriptions agree.
"""

from __future__ import annotations

import math
import sys
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SDF_REL = "robots/cassie_description/robots/cassie_v2.sdf"
LINKS = ["pelvis", "left-hip-roll", "left-hip-yaw", "left-hip-pitch", "left-achilles-rod", "left-knee", "left-shin",
         "left-tarsus", "left-heel-spring", "left-foot-crank", "left-plantar-rod", "left-foot"]
RIGID = ["left-knee-shin-joint", "left-tarsus-spring-joint"]
TILTING = {"left-achilles-spring-joint": "left-pitch-rod-joint", "left-crank-rod-joint": "left-plantar-foot-joint"}
CUTS = ["left-pitch-rod-joint", "left-plantar-foot-joint"]
ACTUATED = ["left-roll-op", "left-yaw-op", "left-pitch-op", "left-knee-op", "left-foot-op"]
BIG = "1.7976931348623157e308"  # no limit (what Pinocchio stores without one)


def sdf_path() -> Path:
    """cassie_v2.sdf among example-robot-data's installed files."""
    dist = metadata.distribution("example-robot-data")
    for f in dist.files:
        if str(f).replace("\\", "/").endswith(SDF_REL):
            return Path(dist.locate_file(f)).resolve()
    raise FileNotFoundError(SDF_REL)


def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """Rz(y) Ry(p) Rx(r) (SDF and URDF roll-pitch-yaw)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    p = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    return math.atan2(R[2, 1], R[2, 2]), p, math.atan2(R[1, 0], R[0, 0])


def pose(el) -> np.ndarray:
    """4x4 transform of an element's <pose> (identity when absent)."""
    T = np.eye(4)
    p = el.find("pose")
    if p is not None:
        v = [float(t) for t in p.text.split()]
        T[:3, :3], T[:3, 3] = rpy_matrix(*v[3:]), v[:3]
    return T


def origin(T: np.ndarray) -> dict:
    r, p, y = matrix_rpy(T[:3, :3])
    return {"xyz": " ".join(repr(float(v)) for v in T[:3, 3]), "rpy": f"{r!r} {p!r} {y!r}"}


def _link(robot, name, src=None):
    """A URDF link, with the SDF link src's inertial."""
    el = ET.SubElement(robot, "link", name=name)
    ine = src.find("inertial") if src is not None else None
    if ine is not None:
        i = ET.SubElement(el, "inertial")
        ET.SubElement(i, "origin", **origin(pose(ine)))
        ET.SubElement(i, "mass", value=ine.findtext("mass").strip())
        g = {k: ine.find("inertia").findtext(k).strip() for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
        ET.SubElement(i, "inertia", **g)


def _joint(robot, name, jtype, parent, child, T, axis=None, lim=None, dyn=None):
    """A URDF joint at the 4x4 transform T from its parent link."""
    el = ET.SubElement(robot, "joint", name=name, type=jtype)
    ET.SubElement(el, "parent", link=parent)
    ET.SubElement(el, "child", link=child)
    ET.SubElement(el, "origin", **origin(T))
    if axis is not None:
        ET.SubElement(el, "axis", xyz=" ".join(repr(float(v)) for v in axis))
        ET.SubElement(el, "limit", lower=lim[0], upper=lim[1], effort="0", velocity="0")
        if dyn is not None:
            ET.SubElement(el, "dynamics", damping=dyn, friction="0")


def build(sdf: Path) -> tuple[str, str]:
    """(URDF text, YAML text) of the left leg of ``sdf``."""
    model = ET.parse(sdf).getroot().find("model")
    joints_el = {j.get("name"): j for j in model.findall("joint")}
    X = {l.get("name"): pose(l) for l in model.findall("link") if l.get("name") in LINKS}
    links_el = {l.get("name"): l for l in model.findall("link")}
    robot = ET.Element("robot", name="cassie_leg")
    ET.SubElement(robot, "link", name="world_root")

    for name in LINKS:
        _link(robot, name, links_el[name])
    _joint(robot, "pelvis_weld", "fixed", "world_root", "pelvis", X["pelvis"])
    for j in model.findall("joint"):
        name, parent, child = j.get("name"), j.findtext("parent").strip(), j.findtext("child").strip()
        if parent not in X or child not in X:
            continue
        J = X[child] @ pose(j)
        if name in CUTS:
            for side, lk in (("child", child), ("parent", parent)):
                _link(robot, f"{name}_{side}")
                _joint(robot, f"{name}_{side}_weld", "fixed", lk, f"{name}_{side}", np.linalg.inv(X[lk]) @ J)
            continue
        if name in RIGID:
            _joint(robot, name, "fixed", parent, child, np.linalg.inv(X[parent]) @ X[child])
            continue
        a = np.array([float(t) for t in j.find("axis/xyz").text.split()])
        a /= np.linalg.norm(a)
        lim_el = j.find("axis/limit")
        lim = (lim_el.findtext("lower").strip(), lim_el.findtext("upper").strip()) if lim_el is not None else \
            ("-" + BIG, BIG)
        damping = j.findtext("axis/dynamics/damping")
        carrier = f"{child}__{name}"
        if name in TILTING:
            other = joints_el[TILTING[name]]
            d = (np.linalg.inv(J) @ X[other.findtext("child").strip()] @ pose(other))[:3, 3]
            t = np.cross(a, d)
            _link(robot, f"{name}__1")
            _joint(robot, name, "revolute", parent, f"{name}__1", np.linalg.inv(X[parent]) @ J, a, lim,
                  damping.strip() if damping else None)
            _link(robot, carrier)
            _joint(robot, f"{name}_tilt", "revolute", f"{name}__1", carrier, np.eye(4), t / np.linalg.norm(t), ("-" + BIG, BIG))
        else:
            _link(robot, carrier)
            _joint(robot, name, "revolute", parent, carrier, np.linalg.inv(X[parent]) @ J, a, lim,
                  damping.strip() if damping else None)
        _joint(robot, f"{child}_weld", "fixed", carrier, child, np.linalg.inv(J) @ X[child])
    ET.indent(robot)
    urdf = ("<?xml version=\"1.0\"?>\n<!-- Generated by tests/data/sdf/make_cassie_urdf.py from example-robot-data's "
            "cassie_v2.sdf: edit the generator, not this file. -->\n" + ET.tostring(robot, encoding="unicode") + "\n")
    closures = "".join(f"  - {{name: {c}, frames: [{c}_child, {c}_parent], kind: point}}\n" for c in CUTS)
    yaml = f"""# Generated by tests/data/sdf/make_cassie_urdf.py: the built-in cassie_leg written as URDF + closures.
name: cassie_leg_urdf
urdf: cassie_leg.urdf
actuated: [{', '.join(ACTUATED)}]
platform: {{frame: left-foot, coordinates: [x, y, z, ry, rz]}}
closures:
{closures}reference:
  seed: {{left-pitch-op: 0.3, left-knee-op: -1.0, left-shin-tarsus-joint: 1.0, left-achilles-spring-joint: -1.0,
         left-foot-op: -1.5, left-tarsus-crank-joint: -1.5, left-crank-rod-joint: 1.5}}
  characteristic_length: 0.3
"""
    return urdf, yaml


def gepetto_yaml(yaml: str) -> str:
    """The same closure file in Gepetto's example-parallel-robots keys (closed_loop, type, name_mot)."""
    lines = yaml.splitlines()
    out = ["# Generated by tests/data/sdf/make_cassie_urdf.py: the built-in cassie_leg as URDF + Gepetto's keys.",
           "name: cassie_leg_gepetto", "urdf: cassie_leg.urdf",
           "closed_loop: [" + ", ".join(f"[{c}_child, {c}_parent]" for c in CUTS) + "]",
           "type: [3D, 3D]", f"name_mot: [{', '.join(ACTUATED)}]"]
    keep = False
    for line in lines:
        keep = keep or line.startswith("platform:")
        if keep and not line.startswith(("closures:", "  - {name:")):
            out.append(line)
    return "\n".join(out) + "\n"


def main() -> int:
    urdf, yaml = build(sdf_path())
    (HERE / "cassie_leg.urdf").write_text(urdf)
    (HERE / "cassie_leg.yaml").write_text(yaml)
    (HERE / "cassie_leg_gepetto.yaml").write_text(gepetto_yaml(yaml))
    return 0


if __name__ == "__main__":
    sys.exit(main())
