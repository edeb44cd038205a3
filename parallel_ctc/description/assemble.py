"""Assembling a robot from a parsed description: joints, platform, closures, scope, idle motions.

:func:`_assemble` is shared by the URDF+YAML loader (:mod:`.urdf`) and the MJCF one
(:mod:`.mjcf_sidecar`): it takes the Pinocchio tree and the normalised closure mapping and
returns the :class:`~parallel_ctc.description.model.ParallelRobot`, its idle motions locked
(``idle: lock``, the unlocked tree kept beside it for the leg check of kinematics.analyze) or
kept (``idle: keep``), and its reference configuration closed.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import pinocchio as pin

from ..errors import DescriptionError, MobilityError, UnknownNameError
from ..validation import bounded_repr
from .closures import _closure_specs, _make_closures
from .idle import _find_idle, _lock_spherical_spins, attach_unlocked, measure_idle, warn_if_not_negligible
from .mobility import _check_reference, _close_reference
from .model import FRAME_ROWS, POINT_ROWS, ParallelRobot
from .schema import VIRTUAL_COORDS, _as_list, _names, _options, _printable, _text
from .tree import _map_configuration


def _check_scope(model, actuated: list[str], platform_joints: list[str], specs: list[dict], ypath: Path) -> None:
    """Refuse mechanisms with several end-effectors (one fixed base + one platform is the covered class)."""
    plat = {model.getJointId(j) for j in platform_joints}
    floating = [i for i in range(1, model.njoints)
                if model.joints[i].shortname() == "JointModelFreeFlyer" and i not in plat]
    for i in floating:
        children = [model.names[c] for c in range(1, model.njoints) if i in model.supports[c] and c != i]
        if children:
            raise DescriptionError(
                f"{ypath.name}: joint '{model.names[i]}' is a floating joint that is not the platform and carries "
                f"joints {bounded_repr(children, 200)}: a floating base with several end-effectors (e.g. a biped with two "
                "feet) cannot be described with one platform; parallel_ctc covers one fixed base and one platform "
                "(see 'Covered mechanisms' in docs/robot-format.md)"
            )
    for j in actuated:
        jid = model.getJointId(j)
        above = [model.names[i] for i in model.supports[jid] if i in plat and i != jid]
        if above:
            raise DescriptionError(
                f"{ypath.name}: actuated joint '{j}' hangs from the platform joint '{above[0]}': the legs must start at "
                "the fixed base; a floating base carrying legs (a legged robot) is out of scope "
                "(see 'Covered mechanisms' in docs/robot-format.md)"
            )

    def branch(frame: str) -> int:
        sup = model.supports[model.frames[model.getFrameId(frame)].parentJoint]
        return int(sup[1]) if len(sup) > 1 else 0

    parent = {}

    def find(a):
        while parent.get(a, a) != a:
            a = parent[a]
        return a

    for c in specs:
        b1, b2 = branch(c["frame1"]), branch(c["frame2"])
        if b1 and b2:
            parent[find(b1)] = find(b2)
    plat_roots = {find(int(model.supports[i][1])) for i in plat}
    if not plat_roots:
        return
    for j in actuated:
        jid = model.getJointId(j)
        b = int(model.supports[jid][1])
        if find(b) not in plat_roots:
            ends = sorted({f for c in specs for f in (c["frame1"], c["frame2"])
                           if branch(f) and find(branch(f)) == find(b)})
            raise DescriptionError(
                f"{ypath.name}: the leg of actuated joint '{j}' closes on {bounded_repr(ends, 200)}, which no closure "
                "connects to the platform: several end bodies cannot be described with one platform "
                "(see 'Covered mechanisms' in docs/robot-format.md); tie every leg to the platform"
            )


def _assemble(robot_name, raw, ypath, upath, model, visual, missing, external, urdf_text, conversions, idle_policy,
              check) -> ParallelRobot:
    """The robot of a parsed description (tree + normalised closure mapping): names, platform,
    closures, scope, options, idle motions, mobility and reference (shared by URDF and MJCF)."""
    for name in list(model.names) + [f.name for f in model.frames]:  # the tree's own names, printed by check
        _printable(name, "joint or frame name", upath if upath is not None else ypath)
    actuated = _actuated_joints(model, raw, ypath)
    model, platform_joints, closures_raw = _platform(model, raw, ypath, actuated)
    plat_ids = {model.getJointId(j) for j in platform_joints}
    specs = _closure_specs(model, closures_raw, ypath, lambda f: _need_frame(model, f, ypath))
    if not specs:
        raise DescriptionError(f"{ypath.name}: no loop closures; list them under 'closures'")
    _check_scope(model, actuated, platform_joints, specs, ypath)
    n_x = sum(model.joints[i].nv for i in plat_ids)
    options = _options(raw, len(actuated), n_x, ypath)
    options["idle"] = idle_policy
    common = dict(visual_model=visual, urdf_path=upath, yaml_path=ypath, options=options,
                  missing_meshes=tuple(missing), external_meshes=tuple(external),
                  joint_conversions=tuple(conversions.items()))
    robot = ParallelRobot(robot_name, model, _make_closures(model, specs, platform_joints), actuated,
                          platform_joints, **common)
    _check_counts(robot, ypath)
    if robot.nc < robot.m + robot.n:
        # fewer rows than unknowns: idle internal motions, or a mechanism that is not rigid
        # with its actuators locked; close the reference (least squares) and look
        return _lock_idle(robot, ypath, specs, common, urdf_text, idle_policy)
    if check:
        _check_reference(robot, ypath)
    return robot


def _need_joint(model, j, ypath: Path) -> str:
    """``j`` when it names a joint of ``model``, else an UnknownNameError listing the joints."""
    joint_names = [model.names[i] for i in range(1, model.njoints)]
    if j not in joint_names:
        raise UnknownNameError(f"{ypath.name}: unknown joint {bounded_repr(j)}; valid joints: {joint_names}")
    return j


def _need_frame(model, f, ypath: Path) -> str:
    """``f`` when it names a frame of ``model``, else an UnknownNameError listing the frames."""
    if not model.existFrame(f):
        frame_names = [fr.name for fr in model.frames]
        raise UnknownNameError(f"{ypath.name}: unknown frame {bounded_repr(f)}; valid frames: {frame_names}")
    return f


def _actuated_joints(model, raw: dict, ypath: Path) -> list[str]:
    """The ``actuated`` joints: listed once each, 1-DoF revolute or prismatic joints of the tree."""
    actuated = [_need_joint(model, j, ypath) for j in _names(raw.get("actuated", []), "actuated", ypath)]
    if not actuated:
        raise DescriptionError(f"{ypath.name}: no actuated joints; list them under 'actuated'")
    if len(set(actuated)) != len(actuated):
        raise DescriptionError(f"{ypath.name}: actuated joints listed twice: {bounded_repr(actuated)}")
    for j in actuated:
        jm = model.joints[model.getJointId(j)]
        if jm.nv != 1 or jm.nq != 1:
            raise DescriptionError(
                f"{ypath.name}: actuated joint '{j}' is a {jm.shortname()} with {jm.nv} DoF; "
                "actuated joints must be 1-DoF revolute or prismatic joints (nq = nv = 1): declare a "
                "'continuous' joint as 'revolute' with limits, and split a planar or floating joint into 1-DoF joints"
            )
    return actuated


def _platform(model, raw: dict, ypath: Path, actuated: list[str]) -> tuple[Any, list[str], list]:
    """The platform joints (``platform.joints``, or a virtual platform on ``platform.frame``, whose
    closure joins the others). Returns ``(model, platform joints, raw closure entries)``."""
    closures_raw = _as_list(raw.get("closures", []), "closures", ypath)
    plat = raw.get("platform")
    if not isinstance(plat, dict):
        raise DescriptionError(
            f"{ypath.name}: 'platform' is missing; give 'platform: {{joints: [...]}}' or "
            "'platform: {frame: NAME, coordinates: [x, y, ...]}'"
        )
    if "joints" in plat:
        if "frame" in plat or "coordinates" in plat:
            raise DescriptionError(f"{ypath.name}: 'platform' takes either 'joints' or 'frame' + 'coordinates', not both")
        platform_joints = [_need_joint(model, j, ypath) for j in _names(plat["joints"], "platform.joints", ypath)]
    elif "frame" in plat:
        fname = _need_frame(model, _text(plat["frame"], "platform.frame", ypath), ypath)
        coords = _names(plat.get("coordinates", []), "platform.coordinates", ypath)
        model, platform_joints, extra = _add_virtual_platform(model, fname, coords, ypath)
        closures_raw = closures_raw + [extra]
    else:
        raise DescriptionError(f"{ypath.name}: 'platform' needs 'joints' or 'frame' + 'coordinates'")
    clash = set(platform_joints) & set(actuated)
    if clash:
        raise DescriptionError(f"{ypath.name}: joints {sorted(clash)} are both actuated and platform joints")
    return model, platform_joints, closures_raw


def _check_counts(robot: ParallelRobot, ypath: Path) -> None:
    """As many actuators as platform velocity coordinates, and no more closure rows than m + n."""
    n_x = len(robot.idx_x)
    if n_x != robot.n:
        raise MobilityError(
            f"{ypath.name}: {robot.n} actuated joints but {n_x} platform velocity coordinates; "
            "a non-redundant parallel robot has as many actuators as platform DoF"
        )
    if robot.nc > robot.m + robot.n:
        raise MobilityError(
            f"{ypath.name}: the closures keep {robot.nc} rows but m + n = {robot.m} + {robot.n} = {robot.m + robot.n} "
            "(m passive, n actuated coordinates) are needed; "
            "remove redundant rows (e.g. keep only the in-plane rows [x, y] of a planar loop)"
        )


def _lock_idle(robot: ParallelRobot, ypath: Path, specs: list[dict], common: dict, urdf_text: str | None,
               idle_policy: str) -> ParallelRobot:
    """The robot with one joint locked per idle internal motion of ``robot`` (fewer rows than m + n),
    its reference closed and its mobility checked at it and at samples near it."""
    model, visual = robot.model, common["visual_model"]
    actuated, platform_joints = list(robot.actuated_joints), list(robot.platform_joints)
    unlocked = robot
    q_full = _close_reference(robot, ypath, square=False)
    motions, lock_ids, spins = _find_idle(robot, ypath, q_full)
    if not motions:  # pragma: no cover - _find_idle raises when the mobility is too large
        raise MobilityError(f"{ypath.name}: {robot.nc} closure rows for m + n = {robot.m + robot.n} unknowns")
    motions = measure_idle(robot, q_full, motions)
    if idle_policy == "keep":
        return _keep_idle(robot, ypath, specs, common, q_full, motions)
    warn_if_not_negligible(ypath, motions)
    if spins:
        model, q_full, visual = _lock_spherical_spins(model, q_full, spins, common["urdf_path"], urdf_text, visual)
        lock_ids = [model.getJointId(robot.model.names[i]) for i in lock_ids]
    if not lock_ids:
        reduced, visual_r = model, visual
    elif visual is not None:
        reduced, visual_r = pin.buildReducedModel(model, visual, lock_ids, q_full)
    else:
        reduced, visual_r = pin.buildReducedModel(model, lock_ids, q_full), None
    common = {**common, "visual_model": visual_r}
    robot = ParallelRobot(robot.name, reduced, _make_closures(reduced, specs, platform_joints), actuated,
                          platform_joints, idle_motions=tuple(motions), **common)
    if robot.nc != robot.m + robot.n:
        raise MobilityError(
            f"{ypath.name}: after locking {len(motions)} idle motion(s) ({', '.join(m.locked_joint for m in motions)}) "
            f"the closures keep {robot.nc} rows but m + n = {robot.m} + {robot.n} = {robot.m + robot.n}; "
            "some closure rows are redundant: drop them"
        )
    q_red = _map_configuration(model, q_full, reduced)
    _check_reference(robot, ypath, guess=q_red, verify_samples=True)
    if not spins:  # the unlocked tree kept beside it: kinematics.analyze checks a leg singularity on it
        attach_unlocked(robot, unlocked, q_full)
    return robot


def _keep_idle(robot: ParallelRobot, ypath: Path, specs: list[dict], common: dict, q_full,
               motions) -> ParallelRobot:
    """The robot with its idle motions kept (``idle: keep``): the unlocked tree, nc = m + n - k rows of
    full rank, mobility n + k, checked at the reference and at closed samples near it."""
    kept = tuple(dataclasses.replace(m, kept=True) for m in motions)
    robot = ParallelRobot(robot.name, robot.model, _make_closures(robot.model, specs, list(robot.platform_joints)),
                          list(robot.actuated_joints), list(robot.platform_joints), idle_motions=kept, **common)
    if robot.nc != robot.m + robot.n - len(kept):
        raise MobilityError(
            f"{ypath.name}: with {len(kept)} idle motion(s) kept the closures keep {robot.nc} rows but "
            f"m + n - k = {robot.m} + {robot.n} - {len(kept)} = {robot.m + robot.n - len(kept)} are needed; "
            "some closure rows are redundant: drop them"
        )
    _check_reference(robot, ypath, guess=q_full, verify_samples=True, idle=len(kept))
    return robot


def _add_virtual_platform(model, frame: str, coords: list[str], ypath: Path):
    """Add a massless platform on 1-DoF joints providing ``coords`` and a closure to ``frame``."""
    if not coords:
        raise DescriptionError(f"{ypath.name}: 'platform.coordinates' is empty; e.g. [x, y] or [x, y, theta]")
    bad = [c for c in coords if c not in VIRTUAL_COORDS]
    if bad:
        raise DescriptionError(
            f"{ypath.name}: unknown platform coordinates {bounded_repr(bad)}; valid: {sorted(VIRTUAL_COORDS)}"
        )
    if len(set(coords)) != len(coords):
        raise DescriptionError(f"{ypath.name}: 'platform.coordinates' lists a coordinate twice: {bounded_repr(coords)}")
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
