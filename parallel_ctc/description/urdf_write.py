"""A loaded robot's virtual tree as URDF, written through yourdfpy's object model (``docs/robot-format.md``).

:func:`urdf_tree` turns the Pinocchio model of a :class:`~.model.ParallelRobot` (the reduced model
when idle motions were locked: ``robot.idle_motions``) into a :class:`yourdfpy.URDF`, which
validates and writes it; :func:`export_urdf` writes it with the closure YAML
(:mod:`.closure_write`) and the mesh files into a folder, whole or not at all.

The mapping, chosen so that ``load_robot`` reads the same model back (same joints, placements,
inertias, limits, frames; the q and v orders follow from the joint names, as for any URDF):

- each joint i is a URDF joint of the same name, from the *main link* of its parent joint to its
  own main link (the BODY frame at the joint frame, else ``<joint>_link``); its origin is
  ``model.jointPlacements[i]``. Types: RX/RY/RZ and RevoluteUnaligned -> ``revolute`` with the
  axis, PX/PY/PZ and PrismaticUnaligned -> ``prismatic``, the unbounded revolutes -> ``continuous``,
  FreeFlyer -> ``floating``, Planar -> ``planar``. A spherical joint has no URDF type: it is written
  as a ``continuous`` joint and named in the YAML's ``joint_name``/``joint_type: SPHERICAL``
  (Gepetto's conversion, which the loader applies at the same placement);
- ``model.inertias[i]`` (mass, centre of mass ``lever`` and rotational inertia at the centre of
  mass, in the joint frame) is the main link's ``<inertial>``: origin at the centre of mass, no
  rotation, the tensor as it is. Every body merged into the joint (fixed links, locked joints)
  is in it already; the other links are massless;
- position limits as ``robot.position_limits`` gives them: absent limits stay absent (a ``<limit>``
  with only effort and velocity); effort and velocity limits, dry friction and viscous damping
  (``<dynamics>``) as Pinocchio holds them;
- every other frame (a fixed joint's frame, a link, an MJCF site, a locked joint) becomes a URDF
  fixed joint (FIXED_JOINT frames keep their name) and a massless link of the frame's name, so
  that closure and platform frames exist under their names;
- visuals: boxes, cylinders, spheres and meshes of ``robot.visual_model`` with their colour;
  meshes are copied under ``meshes/`` and named relative to the URDF (capsules, which URDF lacks,
  are left out and said so).

Refused with a :class:`~parallel_ctc.errors.DescriptionError` naming the joint: joint types URDF
and the conversions cannot express (a universal, composite, helical or translation joint).
"""

from __future__ import annotations

import io
import math
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import coal  # Pinocchio's collision library (a dependency of pin): the visual primitives
import numpy as np
import pinocchio as pin
import yourdfpy
from yourdfpy import (Box, Color, Cylinder, Dynamics, Geometry, Inertial, Joint, Limit, Link, Material, Mesh,
                      Robot, Sphere, Visual)

from ..errors import DescriptionError, InvalidInputError
from .._files import check_target_folder
from ..validation import short_path
from .meshes import collada_images, mesh_is_inside, mesh_roots

__all__ = ["UrdfTree", "urdf_tree", "export_urdf", "ExportedFiles", "virtual_platform"]

#: URDF joint type of each Pinocchio joint model with one axis, and whether the axis is written
_AXIS = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
#: the largest finite double: what an infinite effort or velocity limit is written as (URDF needs a number)
_HUGE = float(np.finfo(float).max)
#: yourdfpy's validator wants lower and upper on every revolute and prismatic <limit>; the URDF spec makes
#: them optional (default 0), and a joint without position limits is written so (Pinocchio reads 0, 0: no limit)
_NO_POSITION_LIMIT = {"URDFIncompleteError: Tag <limit> of joint is missing attribute 'upper'.",
                      "URDFIncompleteError: Tag <limit> of joint is missing attribute 'lower'."}
#: where the exported meshes go, relative to the URDF
MESH_FOLDER = "meshes"


@dataclass
class UrdfTree:
    """The URDF of a robot's virtual tree and what the closure YAML must add to it.

    ``urdf``: the yourdfpy object model (``urdf.write_xml_string()``); ``spherical``: joints written
    as ``continuous`` that the YAML converts back (``joint_type: SPHERICAL``); ``meshes``: exported
    mesh file name (relative to the URDF) -> the source file; ``virtual``: the virtual platform
    (frame, coordinates) left out of the URDF (the YAML's ``platform: {frame, coordinates}`` adds it
    again), or None; ``notes``: what the URDF cannot carry (armature, gravity, capsules).
    """

    urdf: yourdfpy.URDF
    spherical: tuple[str, ...] = ()
    meshes: dict = field(default_factory=dict)
    virtual: tuple | None = None
    notes: list = field(default_factory=list)


def virtual_platform(robot) -> tuple[str, list[str]] | None:
    """``(frame, coordinates)`` of the virtual platform the loader added (``platform: {frame,
    coordinates}``, docs/robot-format.md), or None when the platform joints are the description's own."""
    from .schema import VIRTUAL_COORDS

    names = list(robot.platform_joints)
    coords = [j[len("virtual_platform_"):] for j in names if j.startswith("virtual_platform_")]
    if len(coords) != len(names) or not all(c in VIRTUAL_COORDS for c in coords):
        return None
    vc = [c for c in robot.closures if c.name == "virtual_platform" and c.frame2 == "virtual_platform"]
    if len(vc) != 1:
        return None
    return vc[0].frame1, coords


def _joint_kind(model, jid: int) -> tuple[str, tuple | None, bool]:
    """(URDF type, axis or None, whether the joint is spherical) of Pinocchio joint ``jid``."""
    jm = model.joints[jid]
    s = jm.shortname()
    for prefix, kind in (("JointModelRUB", "continuous"), ("JointModelR", "revolute"), ("JointModelP", "prismatic")):
        if s.startswith(prefix) and len(s) == len(prefix) + 1 and s[-1] in _AXIS:
            return kind, _AXIS[s[-1]], False
    unaligned = {"JointModelRevoluteUnaligned": "revolute", "JointModelRevoluteUnboundedUnaligned": "continuous",
                 "JointModelPrismaticUnaligned": "prismatic"}
    if s in unaligned:
        axis = np.asarray(jm.extract().axis, dtype=float)
        return unaligned[s], tuple(float(a) for a in axis / np.linalg.norm(axis)), False
    if s == "JointModelSpherical":
        return "continuous", (0.0, 0.0, 1.0), True
    if s == "JointModelFreeFlyer":
        return "floating", None, False
    if s == "JointModelPlanar":
        return "planar", (0.0, 0.0, 1.0), False
    raise DescriptionError(
        f"joint '{model.names[jid]}' is a {s}, which URDF cannot express (nor Gepetto's conversions); export "
        "supports revolute, prismatic (aligned or not), continuous, spherical, planar and free-flyer joints")


def _as_given(filename: str) -> str:
    return filename


def _homogeneous(M: "pin.SE3") -> np.ndarray:
    return np.asarray(M.homogeneous, dtype=float).copy()


def _finite(x: float) -> float:
    x = float(x)
    return x if math.isfinite(x) else _HUGE


def _limit(robot, model, jid: int, kind: str) -> Limit | None:
    """The ``<limit>`` of a 1-DoF joint: position limits only when the robot has them."""
    if kind not in ("revolute", "prismatic", "continuous"):
        return None
    iv = model.joints[jid].idx_v
    effort, velocity = float(model.upperEffortLimit[iv]), float(model.upperVelocityLimit[iv])
    if kind == "continuous" and not (math.isfinite(effort) or math.isfinite(velocity)):
        return None  # a continuous joint needs no <limit>: Pinocchio reads none as infinite effort and velocity
    lim = Limit(effort=_finite(effort), velocity=_finite(velocity))
    if kind != "continuous":
        lo, hi = robot.position_limits(jid)
        if math.isfinite(lo):
            lim.lower, lim.upper = float(lo), float(hi)
    return lim


def _dynamics(model, jid: int) -> Dynamics | None:
    jm = model.joints[jid]
    if jm.nv != 1:
        return None
    fr, dm = float(model.upperDryFrictionLimit[jm.idx_v]), float(model.damping[jm.idx_v])
    return Dynamics(damping=dm, friction=fr) if (fr or dm) else None


def _inertial(I: "pin.Inertia") -> Inertial | None:
    """URDF inertial of a Pinocchio inertia (COM lever and rotational inertia at the COM, body axes)."""
    mass, lever, I3 = float(I.mass), np.asarray(I.lever, dtype=float), np.asarray(I.inertia, dtype=float)
    if mass == 0 and not lever.any() and not I3.any():
        return None
    origin = np.eye(4)
    origin[:3, 3] = lever
    return Inertial(origin=origin, mass=mass, inertia=clean_inertia(I3))


def clean_inertia(I3: np.ndarray) -> np.ndarray:
    """The rotational inertia (3, 3) kg m^2 as written: symmetric, its entries below 1e-14 of the largest
    set to 0 (the roundoff of a rotation, e.g. -7e-18 beside 0.0137, would make a positive semi-definite
    inertia indefinite for the next reader; 1e-14 relative is far below every tolerance of the round trips)."""
    I3 = 0.5 * (np.asarray(I3, dtype=float) + np.asarray(I3, dtype=float).T)
    I3[np.abs(I3) < 1e-14 * np.abs(I3).max(initial=0.0)] = 0.0
    return I3


def _main_links(model, skip: set) -> tuple[dict[int, str], set[int]]:
    """joint id -> the name of its main link (0: the root), and the frame ids used as main links."""
    used_names = {f.name for f in model.frames} | set(model.names)
    links, frames = {}, set()
    for jid in range(model.njoints):
        if jid in skip:
            continue
        found = None
        for fid, f in enumerate(model.frames):
            if f.type == pin.FrameType.BODY and f.parentJoint == jid and f.placement.isIdentity() and fid not in frames:
                found = fid
                break
        if found is not None:
            links[jid] = model.frames[found].name
            frames.add(found)
        else:
            name, k = (f"{model.names[jid]}_link" if jid else "base_link"), 1
            while name in used_names:
                k += 1
                name = f"{model.names[jid]}_link_{k}" if jid else f"base_link_{k}"
            used_names.add(name)
            links[jid] = name
    return links, frames


def urdf_tree(robot, *, mesh_folder: str = MESH_FOLDER, allow_external_meshes: bool = False) -> UrdfTree:
    """The URDF of ``robot``'s virtual tree (yourdfpy object model) and the YAML's additions (:class:`UrdfTree`).

    Mesh files of ``robot.visual_model`` are named ``<mesh_folder>/<path>`` (relative to the URDF);
    a mesh outside the description's folders (:func:`~.meshes.mesh_roots`) is refused
    (InvalidInputError) unless ``allow_external_meshes``.
    """
    model = robot.model
    virtual = virtual_platform(robot)
    skip = {robot.joint_id(j) for j in robot.platform_joints} if virtual else set()
    links, main_frames = _main_links(model, skip)
    out = UrdfTree(urdf=None, virtual=virtual)
    rob = Robot(name=str(robot.name))
    link_el = {name: Link(name=name) for name in (links[j] for j in sorted(links))}
    spherical = []
    for jid in range(1, model.njoints):
        if jid in skip:
            continue
        kind, axis, sph = _joint_kind(model, jid)
        if sph:
            spherical.append(model.names[jid])
        rob.joints.append(Joint(name=model.names[jid], type=kind, parent=links[int(model.parents[jid])],
                                child=links[jid], origin=_homogeneous(model.jointPlacements[jid]),
                                axis=None if axis is None else np.array(axis), limit=_limit(robot, model, jid, kind),
                                dynamics=_dynamics(model, jid)))
        link_el[links[jid]].inertial = _inertial(model.inertias[jid])
    _add_frames(model, links, main_frames, skip, rob, link_el)
    rob.links = list(link_el.values())
    out.meshes = _add_visuals(robot, links, link_el, rob, mesh_folder, allow_external_meshes, out.notes)
    out.spherical = tuple(spherical)
    _notes(robot, out.notes)
    # the file names as given (yourdfpy's default handler would look the meshes up, and rewrite them on writing)
    out.urdf = yourdfpy.URDF(robot=rob, build_scene_graph=False, load_meshes=False, filename_handler=_as_given)
    errors = []
    out.urdf.validate(validation_fn=lambda errs: errors.extend(e for e in errs if str(e) not in _NO_POSITION_LIMIT) or True)
    if errors:  # pragma: no cover - the object model is built valid; this is yourdfpy's second opinion
        raise DescriptionError(f"robot '{robot.name}': the URDF written is not valid: " + "; ".join(map(str, errors[:3])))
    return out


def _add_frames(model, links, main_frames, skip, rob, link_el) -> None:
    """Every frame that is not a joint or a main link: a fixed joint and a massless link of its name."""
    taken_joints = set(model.names) | {f.name for f in model.frames if f.type == pin.FrameType.FIXED_JOINT}
    frame_link: dict[int, tuple[str, "pin.SE3"]] = {}  # frame id -> (link carrying it, its placement on the joint)
    child_of_fixed = {}
    for fid, f in enumerate(model.frames):
        if f.type == pin.FrameType.BODY and model.frames[f.parentFrame].type == pin.FrameType.FIXED_JOINT \
                and fid not in main_frames:
            child_of_fixed.setdefault(f.parentFrame, fid)
    emitted_children = set()
    for fid, f in enumerate(model.frames):
        if fid == 0 or fid in main_frames or f.type == pin.FrameType.JOINT or f.parentJoint in skip \
                or fid in emitted_children or f.name == "virtual_platform":
            continue
        parent_name, parent_M = _frame_parent(model, f, links, frame_link)
        if f.type == pin.FrameType.FIXED_JOINT:
            child = child_of_fixed.get(fid)
            if child is not None and model.frames[child].placement.isApprox(f.placement, 1e-15):
                cname = model.frames[child].name
                emitted_children.add(child)
                frame_link[child] = (cname, f.placement)
            else:
                cname = _unique(f"{f.name}_link", set(link_el))
            jname = f.name
        else:
            cname = f.name
            jname = _unique(f"{f.name}_joint", taken_joints)
        taken_joints.add(jname)
        if cname in link_el:  # a frame whose name is already a link: keep the first
            continue
        link_el[cname] = Link(name=cname)
        frame_link[fid] = (cname, f.placement)
        rob.joints.append(Joint(name=jname, type="fixed", parent=parent_name, child=cname,
                                origin=_homogeneous(parent_M.actInv(f.placement))))


def _frame_parent(model, f, links, frame_link) -> tuple[str, "pin.SE3"]:
    """The link a frame hangs from (its parent frame's, when on the same joint) and that link's placement."""
    if f.parentFrame in frame_link and model.frames[f.parentFrame].parentJoint == f.parentJoint:
        return frame_link[f.parentFrame]
    return links[f.parentJoint], pin.SE3.Identity()


def _unique(name: str, taken: set) -> str:
    base, k = name, 1
    while name in taken:
        k += 1
        name = f"{base}_{k}"
    return name


def _add_visuals(robot, links, link_el, rob, mesh_folder, allow_external, notes) -> dict:
    """The visual primitives and meshes of ``robot.visual_model`` on the main links; returns the meshes to copy."""
    vis = robot.visual_model
    meshes: dict[str, Path] = {}
    if vis is None:
        return meshes
    roots = mesh_roots(robot.urdf_path, robot.yaml_path)
    colours: dict[tuple, str] = {}
    left_out = []
    for go in vis.geometryObjects:
        jid = int(go.parentJoint)
        if jid not in links:
            continue
        geom = _geometry(go, roots, allow_external, meshes, mesh_folder)
        if geom is None:
            left_out.append(go.name)
            continue
        rgba = tuple(float(f"{c:.6g}") for c in np.asarray(go.meshColor, dtype=float))
        if rgba not in colours:
            colours[rgba] = f"colour_{len(colours) + 1}"
            rob.materials.append(Material(name=colours[rgba], color=Color(rgba=np.array(rgba))))
        link_el[links[jid]].visuals.append(Visual(name=go.name, origin=_homogeneous(go.placement), geometry=geom,
                                                  material=Material(name=colours[rgba])))
    if left_out:
        notes.append(f"{len(left_out)} visual(s) URDF cannot express left out (capsules, convex or height "
                     f"fields): {', '.join(left_out[:5])}")
    return meshes


def _geometry(go, roots, allow_external, meshes, mesh_folder) -> Geometry | None:
    g = go.geometry
    if isinstance(g, coal.Box):
        return Geometry(box=Box(size=2.0 * np.asarray(g.halfSide, dtype=float)))
    if isinstance(g, coal.Cylinder):
        return Geometry(cylinder=Cylinder(radius=float(g.radius), length=2.0 * float(g.halfLength)))
    if isinstance(g, coal.Sphere):
        return Geometry(sphere=Sphere(radius=float(g.radius)))
    src = str(getattr(go, "meshPath", "") or "")
    if not src or not os.path.isfile(src):
        return None
    if not allow_external and not mesh_is_inside(src, roots):
        raise InvalidInputError(
            f"mesh '{short_path(src)}' of visual '{go.name}' is outside the description's folder "
            f"({', '.join(short_path(r, 80) for r in roots) or 'none'}); meshes are read only from there: move it "
            "inside, or pass --allow-external-meshes (allow_external_meshes=True)")
    rel = _mesh_name(Path(src), roots, meshes)
    meshes[f"{mesh_folder}/{rel}"] = Path(src)
    if src.lower().endswith(".dae"):  # its images, at the same place relative to the copied mesh
        for img in collada_images(Path(src)):
            if not allow_external and not mesh_is_inside(img, roots):
                raise InvalidInputError(
                    f"image '{short_path(img)}' of the Collada mesh '{Path(src).name}' (visual '{go.name}') is outside "
                    "the description's folder; move it inside, or pass --allow-external-meshes")
            try:
                img_rel = (Path(rel).parent / os.path.relpath(img.resolve(), Path(src).resolve().parent)).as_posix()
            except ValueError:  # another drive
                continue
            if img.is_file() and not img_rel.startswith("../") and img_rel not in (k.split("/", 1)[1] for k in meshes):
                meshes[f"{mesh_folder}/{img_rel}"] = img
    scale = np.asarray(go.meshScale, dtype=float)
    return Geometry(mesh=Mesh(filename=f"{mesh_folder}/{rel}", scale=None if np.all(scale == 1) else scale))


def _mesh_name(src: Path, roots, meshes: dict) -> str:
    """The mesh's path inside the export's mesh folder: relative to the description folder holding it
    (so that a Collada mesh's relative images keep their place), else its file name; never two
    sources on one name."""
    real = src.resolve()
    rel = None
    for r in roots:
        if r in real.parents:
            rel = real.relative_to(r).as_posix()
            break
    rel = rel or real.name
    taken = {k.split("/", 1)[1]: v for k, v in meshes.items()}
    base, k = rel, 1
    while rel in taken and taken[rel].resolve() != real:
        k += 1
        stem, dot, ext = base.rpartition(".")
        rel = f"{stem}_{k}.{ext}" if dot else f"{base}_{k}"
    return rel


def _notes(robot, notes) -> None:
    model = robot.model
    if np.any(np.asarray(model.armature) != 0):
        notes.append("armature (rotor inertia) is not part of URDF: left out")
    g = np.asarray(model.gravity.linear, dtype=float)
    if not np.allclose(g, [0.0, 0.0, -9.81], rtol=0, atol=1e-12):
        notes.append(f"gravity {g.tolist()} m/s^2 is not part of URDF (a URDF robot gets (0, 0, -9.81))")
    if robot.missing_meshes:
        notes.append(f"{len(robot.missing_meshes)} mesh file(s) the description names were not found at load: left out")


@dataclass(frozen=True)
class ExportedFiles:
    """What :func:`export_urdf` wrote: the URDF, the closure YAML, the mesh files (paths) and the notes."""

    urdf: Path
    yaml: Path
    meshes: tuple[Path, ...]
    notes: tuple[str, ...]


def export_urdf(robot, folder, *, allow_external_meshes: bool = False) -> ExportedFiles:
    """Write ``robot`` as ``folder/<name>.urdf`` + ``folder/<name>.yaml`` (+ ``folder/meshes/``), whole or not at all.

    The URDF is :func:`urdf_tree`'s, the YAML :func:`.closure_write.closure_yaml`'s (actuated joints,
    platform, closures with their rows, reference configuration, thresholds, limits, workspace), so
    that ``load_robot(folder/<name>.yaml)`` gives the same robot: the same closed reference
    configuration, J_inv and dynamics (idle motions stay locked: the exported tree is the reduced
    one). Everything is written into a staging folder beside ``folder`` and then moved into place;
    ``folder`` is created if missing. InvalidInputError when ``folder`` is a file, a link or not
    writable, or when a file to write there is a link or a special file.
    """
    from .closure_write import closure_yaml

    folder = _check_folder(folder)
    tree = urdf_tree(robot, allow_external_meshes=allow_external_meshes)
    stem = _file_stem(robot.name)
    urdf_text = urdf_text_of(tree.urdf)
    yaml_text = closure_yaml(robot, f"{stem}.urdf", spherical=tree.spherical, virtual=tree.virtual)
    files = {f"{stem}.urdf": urdf_text, f"{stem}.yaml": yaml_text}
    written = _stage_and_publish(folder, files, tree.meshes)
    return ExportedFiles(folder / f"{stem}.urdf", folder / f"{stem}.yaml",
                         tuple(p for p in written if p.suffix not in (".urdf", ".yaml") or p.parent != folder),
                         tuple(tree.notes))


def urdf_text_of(urdf: yourdfpy.URDF) -> str:
    """The URDF document of a yourdfpy object model (indented, UTF-8), with a comment saying where it comes from."""
    buf = io.BytesIO()
    urdf.write_xml().write(buf, xml_declaration=True, pretty_print=True, encoding="utf-8")
    text = buf.getvalue().decode("utf-8")
    decl, _, body = text.partition("\n")
    return (decl + "\n<!-- written by parallel_ctc (the export command, urdf format): the virtual tree of the robot; its "
            "loop closures are in the YAML of the same stem -->\n" + body)


def _file_stem(name: str) -> str:
    stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in str(name)).strip(".") or "robot"
    return stem


def _check_folder(folder) -> Path:
    """``folder`` if it is, or can become, a folder this process writes into (InvalidInputError otherwise)."""
    return check_target_folder(folder, "--urdf", refuse_link=True)


def _move_all(stage: Path, folder: Path, rels: list[Path]) -> None:
    """Rename every staged file into ``folder``, all or none: a file it replaces is kept aside in the
    staging folder until the last rename, and put back (the new ones removed) if one fails."""
    aside = stage / ".replaced"
    moved: list[tuple[Path, Path | None]] = []  # (target, its old file kept aside or None)
    try:
        for r in rels:
            target = folder / r
            target.parent.mkdir(parents=True, exist_ok=True)
            old = None
            if target.exists():
                old = aside / r
                old.parent.mkdir(parents=True, exist_ok=True)
                os.replace(target, old)
            moved.append((target, old))
            os.replace(stage / r, target)
    except BaseException:
        for target, old in reversed(moved):
            if old is not None and old.exists():
                os.replace(old, target)
            elif old is None:
                target.unlink(missing_ok=True)
        raise


def _stage_and_publish(folder: Path, texts: dict[str, str], meshes: dict[str, Path]) -> list[Path]:
    """Write ``texts`` and copy ``meshes`` into a staging folder beside ``folder``, then move them in:
    a new ``folder`` is the staging folder renamed; into an existing one each file is renamed into
    place (after every target was checked: no link, no special file); when only ``folder`` is writable
    (not its parent) the staging folder is inside it. Nothing is left on failure."""
    parent = folder.absolute().parent
    parent.mkdir(parents=True, exist_ok=True)
    inside = folder.is_dir() and not os.access(parent, os.W_OK | os.X_OK)  # DIR writable, its folder not
    stage = Path(tempfile.mkdtemp(prefix=f".{folder.name}.export-", dir=folder if inside else parent))
    try:
        for name, text in texts.items():
            (stage / name).write_text(text, encoding="utf-8")
        for rel, src in meshes.items():
            dst = stage / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst)  # the file's content (a link inside the description is read, never kept)
        rels = sorted(p.relative_to(stage) for p in stage.rglob("*") if p.is_file())
        if inside:
            _check_and_move(stage, folder, rels)
            return [folder / r for r in rels]
        if not folder.exists():
            os.rename(stage, folder)
            return [folder / r for r in rels]
        _check_and_move(stage, folder, rels)
        return [folder / r for r in rels]
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _check_and_move(stage: Path, folder: Path, rels: list[Path]) -> None:
    """Every target in ``folder`` checked (no link, no special file, no file where a folder goes), then
    every staged file renamed into place, all or none (:func:`_move_all`)."""
    from .._files import check_target_file

    for r in rels:
        for sub in list(reversed(r.parents))[1:]:
            if (folder / sub).is_symlink() or ((folder / sub).exists() and not (folder / sub).is_dir()):
                raise InvalidInputError(f"--urdf: '{short_path(folder / sub)}' exists and is not a folder (or is a "
                                        "link); remove it or export to another folder")
        check_target_file(folder / r, "--urdf: file")
    _move_all(stage, folder, rels)
