"""MJCF (MuJoCo XML) export and import of closed-loop robots.

**Export** (:func:`export_mjcf`, ``parallel-ctc export ROBOT --mjcf FILE``) writes the
virtual tree of a :class:`~parallel_ctc.description.ParallelRobot` (docs/robot-format.md) as
one MuJoCo model: one ``<body>`` per Pinocchio joint, with its placement, its inertia
(``<inertial>``: mass, centre of mass and full rotational inertia), its joint (``hinge``,
``slide``, ``ball``, ``free``; a planar joint as two slides and a hinge) with the robot's
``armature``, viscous ``damping`` and dry friction (``frictionloss``); the loop closures as
equality constraints between two sites, ``connect`` for a point closure (the frame origins
coincide: a cut revolute/spherical joint) and ``weld`` for a frame closure, with the stiff
``solref``/``solimp`` below (also used for the dry friction, ``solreffriction``/``solimpfriction``,
which MuJoCo solves as a constraint as well); one ``motor`` per actuated joint with the robot's
``actuator_limits`` as ``ctrlrange``/``forcerange``; a site ``platform`` at the frame of the
last platform joint (the point whose coordinates x are); visual primitives (boxes,
cylinders, spheres, capsules; no meshes) that never collide (contacts are disabled).

MuJoCo closes loops with *soft* constraints: each constraint row behaves like a stiff,
damped spring-damper of time constant ``solref[0]`` (s) and damping ratio ``solref[1]``,
scaled by the impedance ``solimp`` (d0, dwidth, width, midpoint, power: the fraction of
the constraint force MuJoCo lets act, 0.9 by default, here 0.9999). The defaults of this
module, ``solref = (0.0005, 1)`` and ``solimp = (0.9999, 0.9999, 0.001, 0.5, 2)`` with a
0.1 ms RK4 step, were chosen with ``scripts/mujoco_solver_study.py`` (docs/mujoco.md): passive
motion within 1e-9 rad of the general model (17); in the paper's crossing, results that no
longer change with a stiffer setting or a smaller step (a 1 ms time constant still gives a
7.3 N m torque peak just after the crossing instead of 5.08; MuJoCo's default 20 ms saturates
the motors), with a time constant of 5 steps (MuJoCo needs at least 2).

MuJoCo refuses moving bodies with zero mass or inertia; the DexTAR's massless distal links
get ``<compiler boundmass="1e-9" boundinertia="1e-12">`` (the same order as the regularising
armature of the Pinocchio plant, 1e-9 kg m^2). A rotational inertia that violates MuJoCo's
triangle inequality (the DexTAR's proximal links carry only zz_iR) gets its two smaller
principal moments raised until it holds: about axes the joint cannot turn, so the mass
matrix of the robot is unchanged; the file says so in a comment.

**Import** (``load_robot("robot.xml")``, :mod:`parallel_ctc.description.mjcf_read`) reads a MuJoCo model with loops:
the tree through Pinocchio's MJCF parser, the ``connect`` equalities as point closures and
the ``weld`` equalities as frame closures (the rows that vanish identically, such as z of a
planar loop, are dropped as for Gepetto's files), the actuated joints from the
``<actuator>`` elements (``joint`` transmissions) with their force or control ranges as
``actuator_limits``, and ``platform`` (and optionally ``reference``, ``singularity``,
``workspace``, ``name``, ``description``) from a small YAML beside the file (same stem) or
from the caller. Pinocchio 4.1 reads only the first body under ``<worldbody>``; the importer
wraps every top-level body in one fixed body first.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, NamedTuple

import coal  # Pinocchio's collision library (a dependency of pin): the visual primitives
import numpy as np
import pinocchio as pin
import yaml

from ._files import write_texts_atomically
from ._yaml import read_yaml
from .description.closures import FRAME_ROWS, POINT_ROWS, _identically_zero_rows
from .errors import DescriptionError, InvalidInputError, MissingDependencyError
from .validation import check_bool, check_choice, check_in_range, check_vector, short_path

__all__ = [
    "DEFAULT_SOLREF", "DEFAULT_SOLIMP", "DEFAULT_TIMESTEP", "DEFAULT_INTEGRATOR", "MIN_MASS", "MIN_INERTIA",
    "export_mjcf", "mjcf_joint_map", "pin_to_mujoco", "mujoco_to_pin", "velocity_map", "require_mujoco", "INSTALL_HINT",
]

#: closure ``solref`` (time constant s, damping ratio): 5 steps of the default 0.1 ms step
DEFAULT_SOLREF = (0.0005, 1.0)
#: closure ``solimp`` (d0, dwidth, width m, midpoint, power): impedance 0.9999 everywhere
DEFAULT_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
#: MuJoCo time step of an exported model (s)
DEFAULT_TIMESTEP = 1e-4
#: MuJoCo integrator of an exported model
DEFAULT_INTEGRATOR = "RK4"
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
#: lower bounds MuJoCo's compiler applies to every body (kg, kg m^2): massless virtual links
MIN_MASS = 1e-9
MIN_INERTIA = 1e-12
#: the one line that says how to get MuJoCo
INSTALL_HINT = 'MuJoCo is not installed: pip install "parallel_ctc[mujoco]" (or pip install mujoco)'


def require_mujoco():
    """The ``mujoco`` module, or a MissingDependencyError saying how to install it (one line)."""
    try:
        import mujoco
    except ImportError:
        raise MissingDependencyError(INSTALL_HINT) from None
    return mujoco


# =============================================================================== export
def _fmt(x) -> str:
    """Numbers as MJCF text: shortest repr that round-trips (17 significant digits at most)."""
    return " ".join(repr(float(v)) if v != 0 else "0" for v in np.atleast_1d(np.asarray(x, dtype=float)))


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    qq = pin.Quaternion(np.asarray(R, dtype=float))
    qq.normalize()
    return np.array([qq.w, qq.x, qq.y, qq.z])


def _pose_attrs(el: ET.Element, M: "pin.SE3") -> None:
    if np.any(M.translation != 0):
        el.set("pos", _fmt(M.translation))
    if not np.allclose(M.rotation, np.eye(3), atol=0, rtol=0):
        el.set("quat", _fmt(_quat_wxyz(M.rotation)))


def _joint_axes(jm) -> tuple[str, list[tuple[str, np.ndarray]]]:
    """(kind, [(mjcf joint type, axis)]) of a Pinocchio joint model; kind names the mapping."""
    s = jm.shortname()
    unit = {"X": np.array([1.0, 0, 0]), "Y": np.array([0, 1.0, 0]), "Z": np.array([0, 0, 1.0])}
    for prefix, mtype in (("JointModelRUB", "hinge"), ("JointModelR", "hinge"), ("JointModelP", "slide")):
        if s.startswith(prefix) and len(s) == len(prefix) + 1 and s[-1] in unit:
            return ("continuous" if prefix == "JointModelRUB" else "1dof"), [(mtype, unit[s[-1]])]
    if s in ("JointModelRevoluteUnaligned", "JointModelRevoluteUnboundedUnaligned", "JointModelPrismaticUnaligned"):
        axis = np.asarray(jm.extract().axis, dtype=float)
        mtype = "slide" if "Prismatic" in s else "hinge"
        return ("continuous" if "Unbounded" in s else "1dof"), [(mtype, axis / np.linalg.norm(axis))]
    if s == "JointModelSpherical":
        return "ball", [("ball", None)]
    if s == "JointModelFreeFlyer":
        return "free", [("free", None)]
    if s == "JointModelPlanar":
        return "planar", [("slide", unit["X"]), ("slide", unit["Y"]), ("hinge", unit["Z"])]
    return s, []


def _principal_fix(I3: np.ndarray) -> tuple[np.ndarray, bool]:
    """The rotational inertia with MuJoCo's triangle inequality made to hold (and whether it changed).

    In principal axes A + B >= C must hold for every permutation; the two smaller moments
    are raised (each by half the deficit, plus 1e-9 relative) when it does not.
    """
    I3 = 0.5 * (I3 + I3.T)
    w, V = np.linalg.eigh(I3)
    w = np.maximum(w, 0.0)
    deficit = w[2] - (w[0] + w[1])
    if deficit <= 1e-12 * max(w[2], 1e-300):
        return I3, False
    add = 0.5 * deficit * (1.0 + 1e-9)
    w = w + np.array([add, add, 0.0])
    return (V * w) @ V.T, True


def _body_name(model, jid: int, used: set) -> str:
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint == jid and f.placement.isIdentity():
            name = f.name
            break
    else:
        name = f"{model.names[jid]}_body"
    base, k = name, 1
    while name in used:
        k += 1
        name = f"{base}_{k}"
    used.add(name)
    return name


def _check_exportable(robot) -> None:
    """Closures MuJoCo's connect/weld cannot express: a DescriptionError naming the closure."""
    for c in robot.closures:
        full = 3 if c.kind == "point" else 6
        dropped = [r for r in range(full) if r not in c.rows]
        if not dropped:
            continue
        zero = _identically_zero_rows(robot.model, c.frame1, c.frame2, c.kind)
        bad = [r for r in dropped if r not in zero]
        if bad:
            names = POINT_ROWS if c.kind == "point" else FRAME_ROWS
            eq = "connect" if c.kind == "point" else "weld"
            raise DescriptionError(
                f"closure '{c.name}' ({c.frame1} <-> {c.frame2}) drops rows {[names[r] for r in bad]} that are not "
                f"identically zero: MuJoCo's {eq} constrains all {full} rows, so this closure cannot be exported; "
                "keep every row, or describe the free motion as a joint of the tree"
            )


def _solver_tuple(name: str, value, size: int, fix: str) -> tuple:
    arr = check_vector(name, value, size, fix=fix)
    return tuple(float(v) for v in arr)


class _ExportOptions(NamedTuple):
    """The checked arguments of :func:`export_mjcf`."""

    model: Any
    solref: tuple
    solimp: tuple
    timestep: float
    integrator: str
    sidecar: bool
    visuals: bool


def export_mjcf(robot, path=None, *, model=None, solref=DEFAULT_SOLREF, solimp=DEFAULT_SOLIMP,
                timestep: float = DEFAULT_TIMESTEP, integrator: str = DEFAULT_INTEGRATOR,
                sidecar: bool | None = None, visuals: bool = True) -> str:
    """The robot as an MJCF model (text); written to ``path`` (.xml) when given.

    ``model``: a Pinocchio model of the same tree to export instead of ``robot.model``
    (the MuJoCo plant exports ``simulation.perturbed_model``, the true robot). ``solref``
    (time constant s, damping ratio) and ``solimp`` (5 numbers) go on every closure;
    ``timestep`` (s) and ``integrator`` (``Euler``, ``RK4``, ``implicit``, ``implicitfast``)
    into ``<option>``. With ``sidecar`` (default: True when ``path`` is given) the platform,
    reference configuration, singularity thresholds and workspace go into ``<stem>.yaml``
    beside the file, so that ``load_robot(path)`` reads the robot back (an existing
    ``<stem>.yaml`` that is not such a sidecar, e.g. a URDF closure file, is never
    overwritten: DescriptionError). Refused with a DescriptionError naming the joint or the
    closure: joint types MuJoCo has no equivalent for, a free joint that is not a child of
    the base, a closure whose dropped rows are not identically zero.
    """
    opts = _export_options(robot, path, model, solref, solimp, timestep, integrator, sidecar, visuals)
    _check_exportable(robot)
    root, world = _mujoco_root(robot, opts)
    bodies = _add_bodies(root, world, opts.model)
    _add_sites(root, robot, opts.model, bodies)
    if opts.visuals and robot.visual_model is not None and opts.model is not None:
        _export_visuals(robot, bodies)
    _add_closures_and_motors(root, robot, opts)
    ET.indent(root, space="  ")
    text = ET.tostring(root, encoding="unicode") + "\n"
    if path is not None:
        _write_export(robot, Path(path), text, opts.sidecar)
    return text


def _export_options(robot, path, model, solref, solimp, timestep, integrator, sidecar, visuals) -> _ExportOptions:
    """The arguments of :func:`export_mjcf` checked (InvalidInputError naming the bad one) and completed."""
    model = robot.model if model is None else model
    if not isinstance(model, pin.Model) or model.nv != robot.model.nv or model.njoints != robot.model.njoints:
        raise InvalidInputError("export_mjcf: model must be a pinocchio.Model of the robot's own tree "
                                "(e.g. simulation.perturbed_model(robot, ...))")
    solref = _solver_tuple("solref", solref, 2, "(time constant s > 0, damping ratio > 0), e.g. (0.001, 1)")
    if not (solref[0] > 0 and solref[1] > 0):
        raise InvalidInputError(f"solref = {list(solref)}: the time constant (s) and damping ratio must be > 0, e.g. (0.001, 1)")
    solimp = _solver_tuple("solimp", solimp, 5, "(d0, dwidth, width, midpoint, power), e.g. (0.9999, 0.9999, 0.001, 0.5, 2)")
    if not (0 < solimp[0] < 1 and 0 < solimp[1] < 1 and solimp[2] > 0 and 0 < solimp[3] < 1 and solimp[4] >= 1):
        raise InvalidInputError(f"solimp = {list(solimp)}: need 0 < d0, dwidth < 1, width > 0, 0 < midpoint < 1, "
                                "power >= 1, e.g. (0.9999, 0.9999, 0.001, 0.5, 2)")
    timestep = check_in_range("timestep", timestep, 1e-7, 1e-2, fix="the MuJoCo time step in s, e.g. 1e-4")
    integrator = check_choice("integrator", integrator, INTEGRATORS)
    visuals = check_bool("visuals", visuals)
    if sidecar is None:
        sidecar = path is not None
    sidecar = check_bool("sidecar", sidecar)
    if sidecar and path is None:
        raise InvalidInputError("export_mjcf: sidecar=True needs a path (the YAML is written beside the .xml)")
    return _ExportOptions(model, solref, solimp, timestep, integrator, sidecar, visuals)


def _mujoco_root(robot, opts: _ExportOptions) -> tuple[ET.Element, ET.Element]:
    """The ``<mujoco>`` element with its header comment, compiler, option and defaults; and its ``<worldbody>``."""
    root = ET.Element("mujoco", model=str(robot.name))
    root.append(ET.Comment(
        f" parallel_ctc export of robot '{robot.name}': virtual tree (one body per Pinocchio joint), loop closures as "
        "connect/weld equalities between sites, one motor per actuated joint. Platform, reference configuration and "
        "singularity thresholds: the YAML with the same stem beside this file. "))
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false",
                  boundmass=_fmt(MIN_MASS), boundinertia=_fmt(MIN_INERTIA))
    opt = ET.SubElement(root, "option", timestep=_fmt(opts.timestep), integrator=opts.integrator,
                        gravity=_fmt(opts.model.gravity.linear))
    ET.SubElement(opt, "flag", contact="disable")
    default = ET.SubElement(root, "default")
    # dry friction (frictionloss) is a constraint too: as stiff as the closures, else it creeps
    # (MuJoCo's default 0.02 s: 0.015 rad/s under 2/3 of the friction torque on a DexTAR motor)
    ET.SubElement(default, "joint", solreffriction=_fmt(opts.solref), solimpfriction=_fmt(opts.solimp))
    ET.SubElement(default, "geom", contype="0", conaffinity="0", group="1")
    ET.SubElement(default, "site", size="0.004", rgba="1 0.2 0.2 1", group="4")
    return root, ET.SubElement(root, "worldbody")


def _add_bodies(root: ET.Element, world: ET.Element, model) -> dict[int, ET.Element]:
    """One ``<body>`` per Pinocchio joint (placement, joints, inertial) under its parent's; returns them by joint id.

    A rotational inertia raised to MuJoCo's triangle inequality is named in a comment at the top of ``root``.
    """
    bodies = {0: world}
    used: set = set()
    fixed_inertia = []
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        name = model.names[jid]
        kind, axes = _joint_axes(jm)
        if not axes:
            raise DescriptionError(
                f"joint '{name}' is a {kind}, which has no MuJoCo joint equivalent; export supports revolute, "
                "prismatic (aligned or not), continuous, spherical, planar and free-flyer joints")
        parent = int(model.parents[jid])
        if kind == "free" and parent != 0:
            raise DescriptionError(
                f"joint '{name}' is a free-flyer under joint '{model.names[parent]}': MuJoCo accepts free joints only "
                "on bodies attached to the world")
        body = ET.SubElement(bodies[parent], "body", name=_body_name(model, jid, used))
        _pose_attrs(body, model.jointPlacements[jid])
        bodies[jid] = body
        _add_joints(body, model, jid, kind, axes)
        I = model.inertias[jid]
        I3, changed = _principal_fix(np.asarray(I.inertia))
        if changed:
            fixed_inertia.append(body.get("name"))
        ET.SubElement(body, "inertial", pos=_fmt(I.lever), mass=_fmt(max(I.mass, 0.0)),
                      fullinertia=_fmt([I3[0, 0], I3[1, 1], I3[2, 2], I3[0, 1], I3[0, 2], I3[1, 2]]))
    if fixed_inertia:
        root.insert(1, ET.Comment(
            " rotational inertias raised to satisfy MuJoCo's triangle inequality (two smaller principal moments, about "
            f"axes their joint does not turn in this tree): {', '.join(fixed_inertia)} "))
    return bodies


def _add_joints(body: ET.Element, model, jid: int, kind: str, axes) -> None:
    """The MuJoCo joints of Pinocchio joint ``jid`` (``axes`` from :func:`_joint_axes`) with its armature,
    damping and dry friction; a ball or free joint takes one value of each (DescriptionError otherwise)."""
    jm = model.joints[jid]
    name = model.names[jid]
    sl = slice(jm.idx_v, jm.idx_v + jm.nv)

    def one(values, what):
        vals = np.asarray(values[sl], dtype=float)
        if vals.size and np.ptp(vals) > 1e-15 and kind in ("ball", "free"):
            raise DescriptionError(
                f"joint '{name}' has a different {what} on each of its {jm.nv} coordinates ({vals.tolist()}); "
                f"MuJoCo's {kind} joint takes one value")
        return vals

    friction, damping, armature = np.asarray(model.friction), np.asarray(model.damping), np.asarray(model.armature)
    fr, dm, ar = one(friction, "dry friction"), one(damping, "damping"), one(armature, "armature")
    for k, (mtype, axis) in enumerate(axes):
        jname = name if len(axes) == 1 else f"{name}__{'xyz'[k] if k < 2 else 'theta'}"
        jel = ET.SubElement(body, "joint", name=jname, type=mtype)
        if axis is not None:
            jel.set("axis", _fmt(axis))
        kk = 0 if kind in ("ball", "free") else k
        for attr, vals in (("armature", ar), ("damping", dm), ("frictionloss", fr)):
            if vals.size and vals[kk] != 0:
                jel.set(attr, _fmt(vals[kk]))


def _add_sites(root: ET.Element, robot, model, bodies: dict[int, ET.Element]) -> None:
    """A ``<site>`` at every closure frame and one at the platform (``platform``, or ``platform_origin``
    when a closure frame is already named ``platform`` elsewhere: said in a comment)."""
    sites: dict[str, tuple[int, Any]] = {}
    for c in robot.closures:
        for fname, fid in ((c.frame1, c.frame1_id), (c.frame2, c.frame2_id)):
            f = model.frames[fid]
            sites.setdefault(fname, (int(f.parentJoint), f.placement))
    last_plat = robot.platform_joint_ids[-1]
    plat_name = "platform"
    if plat_name in sites and not (sites[plat_name][0] == last_plat and sites[plat_name][1].isIdentity()):
        plat_name = "platform_origin"
    sites.setdefault(plat_name, (last_plat, pin.SE3.Identity()))
    for sname, (jid, M) in sites.items():
        sel = ET.SubElement(bodies[jid], "site", name=sname)
        _pose_attrs(sel, M)
    if plat_name != "platform":
        root.insert(1, ET.Comment(f" the platform site is '{plat_name}' (a closure frame is named 'platform') "))


def _add_closures_and_motors(root: ET.Element, robot, opts: _ExportOptions) -> None:
    """The closures as ``connect``/``weld`` equalities between their sites, and one motor per actuated joint."""
    eq = ET.SubElement(root, "equality")
    for c in robot.closures:
        ET.SubElement(eq, "connect" if c.kind == "point" else "weld", name=c.name, site1=c.frame1, site2=c.frame2,
                      solref=_fmt(opts.solref), solimp=_fmt(opts.solimp))
    act = ET.SubElement(root, "actuator")
    lim = robot.actuator_limits
    for k, j in enumerate(robot.actuated_joints):
        m = ET.SubElement(act, "motor", name=j, joint=j, gear="1")
        if lim is not None:
            m.set("ctrlrange", _fmt([-lim[k], lim[k]]))
            m.set("forcerange", _fmt([-lim[k], lim[k]]))


def _write_export(robot, path: Path, text: str, sidecar: bool) -> None:
    """Write the MJCF ``text`` to ``path`` (.xml) and, with ``sidecar``, the YAML beside it (never over a foreign
    one): both or neither, never through a symbolic link or into a special file."""
    if path.suffix != ".xml":
        raise InvalidInputError(f"export_mjcf: the MJCF file must end in .xml, got '{short_path(path)}'")
    ypath = path.with_suffix(".yaml")
    if sidecar:
        _refuse_foreign_yaml(ypath)
    files = [(path, text)] + ([(ypath, _sidecar_text(robot, path.name))] if sidecar else [])
    write_texts_atomically(files, "export_mjcf: file")  # the pair is written whole or not at all


def _export_visuals(robot, bodies) -> None:
    """Primitive visual geometries (box, cylinder, sphere, capsule) of the robot; meshes are left out."""
    for go in robot.visual_model.geometryObjects:
        g = go.geometry
        jid = int(go.parentJoint)
        if jid not in bodies:
            continue
        if isinstance(g, coal.Box):
            attrs = {"type": "box", "size": _fmt(np.asarray(g.halfSide))}
        elif isinstance(g, coal.Cylinder):
            attrs = {"type": "cylinder", "size": _fmt([g.radius, g.halfLength])}
        elif isinstance(g, coal.Capsule):
            attrs = {"type": "capsule", "size": _fmt([g.radius, g.halfLength])}
        elif isinstance(g, coal.Sphere):
            attrs = {"type": "sphere", "size": _fmt([g.radius])}
        else:
            continue
        el = ET.SubElement(bodies[jid], "geom", name=go.name, **attrs)
        _pose_attrs(el, go.placement)
        rgba = np.asarray(go.meshColor, dtype=float)
        if rgba.size == 4:
            el.set("rgba", " ".join(f"{v:.3g}" for v in rgba))


def _refuse_foreign_yaml(ypath: Path) -> None:
    if not ypath.exists():
        return
    try:
        raw = read_yaml(ypath)
    except DescriptionError:
        raw = None
    if not (isinstance(raw, dict) and "mjcf" in raw):
        raise DescriptionError(
            f"'{short_path(ypath)}' exists and is not an MJCF sidecar (no 'mjcf' key): it is not overwritten; "
            "export to another file name or folder")


def _sidecar_text(robot, xml_name: str) -> str:
    """The YAML beside an exported MJCF file: platform joints, reference, thresholds, workspace."""
    seed = {}
    q = robot.q_ref
    if q is not None:
        for jid in range(1, robot.model.njoints):
            jm = robot.model.joints[jid]
            if jm.nv == 1 and jid not in robot.platform_joint_ids:
                qq = q[jm.idx_q : jm.idx_q + jm.nq]
                seed[robot.model.names[jid]] = float(math.atan2(qq[1], qq[0]) if jm.nq == 2 else qq[0])
    ref: dict[str, Any] = {"characteristic_length": float(robot.characteristic_length)}
    if q is not None:
        ref["platform"] = [float(v) for v in robot.platform_coordinates(q)]
        ref["seed"] = seed
    data = {
        "mjcf": xml_name,
        "name": robot.name,
        "platform": {"joints": list(robot.platform_joints)},
        "reference": ref,
        "singularity": {"eps": float(robot.eps), "alpha": float(robot.alpha)},
    }
    if robot.workspace_lower is not None:
        data["workspace"] = {"lower": [float(v) for v in robot.workspace_lower],
                             "upper": [float(v) for v in robot.workspace_upper]}
    head = (f"# parallel_ctc sidecar of {xml_name}: what MJCF cannot say (platform, reference, thresholds).\n"
            "# Closures, actuated joints and actuator limits are read from the MJCF file itself.\n")
    return head + yaml.safe_dump(data, sort_keys=False, default_flow_style=None)


# =============================================================================== joint map
def mjcf_joint_map(robot, mj_model) -> list[dict]:
    """How each Pinocchio joint of ``robot`` maps to the joints of an exported MuJoCo model.

    One entry per Pinocchio joint with ``nv > 0``: ``kind`` (``1dof``, ``continuous``,
    ``ball``, ``free``, ``planar``), Pinocchio ``idx_q``/``idx_v``/``nq``/``nv``, MuJoCo
    ``qpos``/``dof`` start addresses and the joint placement (for a free joint). The
    names are those :func:`export_mjcf` writes (a planar joint ``J`` becomes ``J__x``,
    ``J__y``, ``J__theta``).
    """
    mujoco = require_mujoco()
    out = []
    model = robot.model
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        if jm.nv == 0:
            continue
        kind, axes = _joint_axes(jm)
        name = model.names[jid]
        first = name if len(axes) == 1 else f"{name}__x"
        mid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, first)
        if mid < 0:
            raise DescriptionError(f"the MuJoCo model has no joint '{first}' for the robot's joint '{name}'; "
                                   "build it with export_mjcf(robot)")
        out.append({"name": name, "kind": kind, "idx_q": jm.idx_q, "idx_v": jm.idx_v, "nq": jm.nq, "nv": jm.nv,
                    "qpos": int(mj_model.jnt_qposadr[mid]), "dof": int(mj_model.jnt_dofadr[mid]),
                    "placement": model.jointPlacements[jid]})
    return out


def pin_to_mujoco(jmap, q, v=None, nq_mj=None, nv_mj=None):
    """MuJoCo (qpos, qvel) of a Pinocchio state (q, v) through a :func:`mjcf_joint_map`.

    Free joint: qpos = pose of the body in the world (placement * M(q)), quaternion w x y z;
    qvel = (linear velocity in world axes, angular velocity in body axes), Pinocchio's v
    being both in body axes. Ball: quaternion reordered, angular velocity unchanged (body
    axes in both). Planar: (x, y, theta), velocities rotated to the parent's axes.
    """
    q = np.asarray(q, dtype=float)
    qpos = np.zeros(nq_mj if nq_mj is not None else sum(_mj_nq(e) for e in jmap))
    qvel = None if v is None else np.zeros(nv_mj if nv_mj is not None else sum(e["nv"] for e in jmap))
    for e in jmap:
        a, b = e["idx_q"], e["qpos"]
        k = e["kind"]
        if k == "1dof":
            qpos[b] = q[a]
        elif k == "continuous":
            qpos[b] = math.atan2(q[a + 1], q[a])
        elif k == "ball":
            qpos[b : b + 4] = (q[a + 3], q[a], q[a + 1], q[a + 2])
        elif k == "free":
            M = e["placement"] * pin.XYZQUATToSE3(q[a : a + 7])
            qpos[b : b + 3] = M.translation
            qpos[b + 3 : b + 7] = _quat_wxyz(M.rotation)
        elif k == "planar":
            qpos[b], qpos[b + 1], qpos[b + 2] = q[a], q[a + 1], math.atan2(q[a + 3], q[a + 2])
        if v is not None:
            va, vb = e["idx_v"], e["dof"]
            vv = np.asarray(v, dtype=float)[va : va + e["nv"]]
            if k == "free":
                R = pin.XYZQUATToSE3(q[a : a + 7]).rotation
                qvel[vb : vb + 3] = e["placement"].rotation @ (R @ vv[:3])
                qvel[vb + 3 : vb + 6] = vv[3:]
            elif k == "planar":
                c, s = q[a + 2], q[a + 3]
                qvel[vb] = c * vv[0] - s * vv[1]
                qvel[vb + 1] = s * vv[0] + c * vv[1]
                qvel[vb + 2] = vv[2]
            else:
                qvel[vb : vb + e["nv"]] = vv
    return qpos, qvel


def mujoco_to_pin(jmap, qpos, qvel, nq: int, nv: int):
    """Pinocchio (q, v) of a MuJoCo state: the inverse of :func:`pin_to_mujoco`."""
    q = np.zeros(nq)
    v = np.zeros(nv)
    for e in jmap:
        a, b, va, vb, k = e["idx_q"], e["qpos"], e["idx_v"], e["dof"], e["kind"]
        if k == "1dof":
            q[a] = qpos[b]
        elif k == "continuous":
            q[a], q[a + 1] = math.cos(qpos[b]), math.sin(qpos[b])
        elif k == "ball":
            w, x, y, z = qpos[b : b + 4]
            nrm = math.sqrt(w * w + x * x + y * y + z * z)
            q[a : a + 4] = (x / nrm, y / nrm, z / nrm, w / nrm)
        elif k == "free":
            w, x, y, z = qpos[b + 3 : b + 7]
            R = pin.Quaternion(w, x, y, z).normalized().matrix()
            M = e["placement"].inverse() * pin.SE3(R, np.asarray(qpos[b : b + 3], dtype=float))
            q[a : a + 7] = pin.SE3ToXYZQUAT(M)
        elif k == "planar":
            th = qpos[b + 2]
            q[a], q[a + 1], q[a + 2], q[a + 3] = qpos[b], qpos[b + 1], math.cos(th), math.sin(th)
        if k == "free":
            R = pin.XYZQUATToSE3(q[a : a + 7]).rotation
            v[va : va + 3] = R.T @ (e["placement"].rotation.T @ qvel[vb : vb + 3])
            v[va + 3 : va + 6] = qvel[vb + 3 : vb + 6]
        elif k == "planar":
            c, s = q[a + 2], q[a + 3]
            vx, vy = qvel[vb], qvel[vb + 1]
            v[va], v[va + 1], v[va + 2] = c * vx + s * vy, -s * vx + c * vy, qvel[vb + 2]
        else:
            v[va : va + e["nv"]] = qvel[vb : vb + e["nv"]]
    return q, v


def velocity_map(jmap, q, nv_mj: int, nv: int) -> np.ndarray:
    """T (nv_mj, nv) with qvel = T v at the Pinocchio configuration q (the kinetic energy
    gives M_pin = T^T M_mujoco T)."""
    T = np.zeros((nv_mj, nv))
    for k in range(nv):
        e = np.zeros(nv)
        e[k] = 1.0
        T[:, k] = pin_to_mujoco(jmap, q, e, nv_mj=nv_mj)[1]
    return T


def _mj_nq(e) -> int:
    return {"1dof": 1, "continuous": 1, "ball": 4, "free": 7, "planar": 3}[e["kind"]]
