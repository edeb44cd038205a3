"""The identified model: a complete robot description (URDF + closure YAML) with the identified
inertias and friction, loadable by :func:`parallel_ctc.load_robot` and usable by every command.

From base parameters to a URDF. The base parameters beta (r,) fix only r combinations of the p
standard ones. :meth:`~.base.BaseParameters.to_standard` picks the standard set that keeps every
*dependent* (non-base) parameter at its nominal (URDF) value and solves for the base columns' ones,
so ``K pi = beta`` holds exactly: the identified model predicts the identified torques, and the
parameters the data cannot see stay what the description said. With ``--consistent`` the standard
set is the physically consistent estimate instead (:mod:`.consistent`).

Each identified body's ten parameters (about its joint frame) are written as the ``<inertial>``
of the link its joint carries (mass, COM, inertia about the COM in the link's axes); the inertials
of the other links rigidly attached to that body (fixed joints, joints locked at load time) are
removed, their share being part of the identified body. Identified friction coefficients replace
the ``<dynamics friction= damping=>`` of their joints; a negative one (a frictionless joint
identified as -0.001 +- 60 %) cannot be written (Pinocchio refuses the URDF): it is written as 0
and the report says so. The YAML is the original one with ``name``
(``<robot>_identified``) and ``urdf`` changed; relative mesh files are copied beside the URDF.
"""

from __future__ import annotations

import re
import shutil
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._files import write_texts_atomically
from ..errors import InvalidInputError

__all__ = ["identified_model", "identified_texts", "write_identified", "copy_meshes", "physically_consistent", "body_inertia"]


def body_inertia(p10) -> pin.Inertia:
    """pin.Inertia of ten standard parameters; a body of zero mass keeps its rotational inertia (and must
    have m c = 0; Pinocchio's FromDynamicParameters divides by the mass)."""
    p10 = np.asarray(p10, dtype=float)
    if p10[0] != 0.0:
        return pin.Inertia.FromDynamicParameters(p10)
    if np.any(p10[1:4] != 0.0):
        raise InvalidInputError(f"a body of zero mass with first moments {p10[1:4].tolist()} is not a rigid body; "
                                "identify with --consistent")
    xx, xy, yy, xz, yz, zz = p10[4:]
    return pin.Inertia(0.0, np.zeros(3), np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))


def identified_model(robot, params, pi) -> pin.Model:
    """A copy of the robot's Pinocchio model with the standard parameters pi (p,) of ``params``."""
    model = pin.Model(robot.model)
    for b, j in enumerate(params.bodies):
        model.inertias[j] = body_inertia(pi[10 * b:10 * b + 10])
    o = 10 * len(params.bodies)
    fr, dm = model.friction.copy(), model.damping.copy()
    for kind in params.friction:
        for i in params.friction_dofs:
            (fr if kind == "coulomb" else dm)[i] = pi[o]
            o += 1
    model.friction, model.damping = fr, dm
    return model


def physically_consistent(params, pi) -> list[str]:
    """The bodies (link names) whose identified parameters are not physical: pseudo-inertia not positive
    semi-definite, except a massless rotor (m = 0, m c = 0, inertia positive semi-definite), the
    description's way of giving a motor's inertia alone."""
    from .consistent import pseudo_inertia

    bad = []
    for b, j in enumerate(params.bodies):
        p10 = np.asarray(pi[10 * b:10 * b + 10], dtype=float)
        if p10[0] == 0.0 and not np.any(p10[1:4]):
            xx, xy, yy, xz, yz, zz = p10[4:]
            M = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        else:
            M = pseudo_inertia(p10)
        if np.min(np.linalg.eigvalsh(M)) < -1e-9 * max(1e-12, np.max(np.abs(M))):
            bad.append(params.names[10 * b].split(":", 1)[1])
    return bad


def _fmt(x) -> str:
    return f"{float(x):.12g}"


def _inertial(parent, mass, com, I_c):
    for old in parent.findall("inertial"):
        parent.remove(old)
    el = ET.SubElement(parent, "inertial")
    ET.SubElement(el, "origin", xyz=" ".join(_fmt(c) for c in com), rpy="0 0 0")
    ET.SubElement(el, "mass", value=_fmt(mass))
    ET.SubElement(el, "inertia", ixx=_fmt(I_c[0, 0]), ixy=_fmt(I_c[0, 1]), ixz=_fmt(I_c[0, 2]),
                  iyy=_fmt(I_c[1, 1]), iyz=_fmt(I_c[1, 2]), izz=_fmt(I_c[2, 2]))


def _body_links(model, j):
    """The BODY frames (name, placement in the joint frame) rigidly carried by joint j, the first one first."""
    return [(str(f.name), f.placement) for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == j]


def _link_inertia(p10, placement):
    """(mass, com, I about the COM) of ten parameters about the joint frame, in a link frame at ``placement``."""
    B = body_inertia(p10)
    if B.mass == 0.0:  # a massless body with a rotational inertia (a rotor): no COM
        R = placement.rotation
        return 0.0, np.zeros(3), R.T @ np.array(B.inertia) @ R
    I = placement.actInv(B)
    return I.mass, np.array(I.lever), np.array(I.inertia)


def _edit_urdf(robot, params, pi, root) -> list[str]:
    links = {el.get("name"): el for el in root.iter("link")}
    joints = {el.get("name"): el for el in root.iter("joint")}
    model = robot.model
    for b, j in enumerate(params.bodies):
        bl = _body_links(model, j)
        if not bl or bl[0][0] not in links:
            raise InvalidInputError(f"the body of joint '{model.names[j]}' has no link in the URDF (a virtual "
                                    "platform joint?); leave it out of the identified bodies")
        name, placement = bl[0]
        mass, com, I_c = _link_inertia(pi[10 * b:10 * b + 10], placement)
        _inertial(links[name], mass, com, I_c)
        for other, _ in bl[1:]:
            for old in links[other].findall("inertial") if other in links else []:
                links[other].remove(old)
    notes = []
    o = 10 * len(params.bodies)
    names = {i: str(model.names[jj]) for jj in range(1, model.njoints) for i in
             range(model.joints[jj].idx_v, model.joints[jj].idx_v + model.joints[jj].nv) if model.joints[jj].nv == 1}
    for kind in params.friction:
        attr = "friction" if kind == "coulomb" else "damping"
        for i in params.friction_dofs:
            jn = names.get(i)
            if jn is None or jn not in joints:
                raise InvalidInputError(f"friction coordinate {params.names[o]} is not a 1-DoF URDF joint; "
                                        "identify without passive friction")
            dyn = joints[jn].find("dynamics")
            if dyn is None:
                dyn = ET.SubElement(joints[jn], "dynamics")
            value = float(pi[o])
            if value < 0.0:  # a URDF friction is >= 0 (Pinocchio refuses the file): said, never silent
                notes.append(f"{params.names[o]} = {value:.4g} {params.units[o]} written as 0 (a joint friction "
                             "cannot be negative; --consistent keeps it >= 0)")
                value = 0.0
            dyn.set(attr, _fmt(value))
            o += 1
    return notes


def _yaml_text(robot, name, urdf_name):
    text = Path(robot.yaml_path).read_text(encoding="utf-8")
    kept = [ln for ln in text.splitlines() if not re.match(r"^(name|urdf)\s*:", ln)]
    head = [f"# Identified model of '{robot.name}' (parallel-ctc identify); closures as in {Path(robot.yaml_path).name}.",
            f"name: {name}", f"urdf: {urdf_name}"]
    return "\n".join(head + kept) + "\n"


def _meshes(root, src_dir):
    """(source, relative path) of every relative mesh file the URDF names (copied beside the new URDF)."""
    pairs = []
    for el in root.iter("mesh"):
        fn = el.get("filename", "")
        if fn and "://" not in fn and not Path(fn).is_absolute() and ".." not in Path(fn).parts:
            src = (src_dir / fn).resolve()
            if src.is_file():
                pairs.append((src, Path(fn)))
    return pairs


def identified_texts(robot, params, pi):
    """(urdf name, URDF text, yaml name, YAML text, [(mesh source, relative target)], notes) of the identified
    model; ``notes`` says what could not be written as identified (a negative friction coefficient, written
    as 0)."""
    if robot.urdf_path is None or robot.yaml_path is None or Path(str(robot.urdf_path)).suffix.lower() != ".urdf":
        raise InvalidInputError(f"robot '{robot.name}' is not described by a URDF + closure YAML; the identified "
                                "model is written as one (export it with 'parallel-ctc export ROBOT --urdf' first)")
    tree = ET.parse(robot.urdf_path)
    root = tree.getroot()
    notes = _edit_urdf(robot, params, pi, root)
    name = f"{robot.name}_identified"
    root.set("name", name)
    ET.indent(tree)
    urdf_text = '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    meshes = _meshes(root, Path(robot.urdf_path).parent)
    return f"{name}.urdf", urdf_text, f"{name}.yaml", _yaml_text(robot, name, f"{name}.urdf"), meshes, notes


def write_identified(robot, params, pi, out_dir) -> tuple[Path, Path]:
    """Write ``out_dir/<robot>_identified.urdf`` and ``.yaml`` (module docstring); returns their paths.
    Both files are written or neither (atomically); relative meshes are copied first. A value that
    could not be written as identified (a negative friction coefficient, written as 0) is a UserWarning."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InvalidInputError(f"--out '{out}' exists and is not a folder; give a folder")
    urdf_name, urdf_text, yaml_name, yaml_text, meshes, notes = identified_texts(robot, params, pi)
    for note in notes:  # what could not be written as identified is said, never silent
        warnings.warn(f"identified model of '{robot.name}': {note}", UserWarning, stacklevel=2)
    out.mkdir(parents=True, exist_ok=True)
    copy_meshes(meshes, out)
    paths = (out / urdf_name, out / yaml_name)
    write_texts_atomically([(paths[0], urdf_text), (paths[1], yaml_text)], "identified model")
    return paths


def copy_meshes(meshes, out) -> None:
    """Copy each (source, relative path) mesh under ``out``."""
    for src, rel in meshes:
        dst = Path(out) / rel
        if src != dst.resolve():
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst)
