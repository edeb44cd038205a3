"""Gepetto's example-parallel-robots convention: its YAML keys and its joint conversions.

The keys ``closed_loop``, ``type``, ``name_mot`` (and ``rows``) translate to this package's
``closures``/``actuated`` (:func:`_normalise`); the ``joint_name``/``joint_type`` pairs, accepted in
both conventions, rebuild the URDF model with the joints converted (:func:`_convert_joints`).
"""

from __future__ import annotations

from pathlib import Path

import pinocchio as pin

from ..errors import DescriptionError, UnknownNameError
from ..validation import bounded_repr
from .meshes import _rebuild_visual
from .schema import CLOSURE_KEYS, _as_list, _check_keys, _names
from .tree import _rebuild_model

#: keys of Gepetto's example-parallel-robots convention (translated by _normalise)
GEPETTO_KEYS = ("closed_loop", "type", "name_mot", "rows")
#: Gepetto ``joint_type`` conversions: what each does to the joint named in ``joint_name``
JOINT_CONVERSIONS = {
    "SPHERICAL": "replaced by a spherical joint (3 DoF) at the same placement",
    "CARDAN": "replaced by two revolutes about the joint frame's x then y axes (<name>_X, <name>_Y)",
    "UJOINT": "the same as CARDAN",
    "FIXED": "removed: locked at its neutral value (0)",
}


def _normalise(raw: dict, path: Path) -> tuple[dict, dict[str, str]]:
    """Translate the Gepetto keys (closed_loop/type/name_mot) to this package's schema.

    Returns the translated mapping and the joint conversions ``{joint: TYPE}`` of the
    ``joint_name`` / ``joint_type`` keys (accepted in both conventions).
    """
    conversions = _conversions(raw, path)
    raw = {k: v for k, v in raw.items() if k not in ("joint_name", "joint_type")}
    if "closed_loop" in raw or "name_mot" in raw:
        if "closures" in raw or "actuated" in raw:
            raise DescriptionError(
                f"{path.name}: mixes Gepetto keys (closed_loop/name_mot) with closures/actuated; use one convention"
            )
        loops = _as_list(raw.get("closed_loop", []), "closed_loop", path)
        types = _as_list(raw.get("type", ["6d"] * len(loops)), "type", path)
        if len(types) != len(loops):
            raise DescriptionError(
                f"{path.name}: 'type' has {len(types)} entries but 'closed_loop' has {len(loops)}; give one type per loop"
            )
        rows_all = raw.get("rows")
        if rows_all is not None and not isinstance(rows_all, list):
            raise DescriptionError(f"{path.name}: 'rows' must be a list with one list of rows per loop, got {bounded_repr(rows_all)}")
        closures = []
        for k, (pair, t) in enumerate(zip(loops, types)):
            t = str(t).lower() if isinstance(t, str) else t
            if t not in ("3d", "6d"):
                raise DescriptionError(f"{path.name}: closure type {bounded_repr(t)} is not one of 3d, 6d")
            c = {"name": f"loop{k + 1}", "frames": pair, "kind": "point" if t == "3d" else "frame"}
            if rows_all is not None and k < len(rows_all):
                c["rows"] = rows_all[k]
            else:
                # Gepetto's format cannot say which rows a planar loop keeps: drop the rows
                # that vanish identically (e.g. z of a planar 3d loop) at load time.
                c["_auto_rows"] = True
            closures.append(c)
        out = {k: v for k, v in raw.items() if k not in GEPETTO_KEYS}
        out["closures"] = closures
        out["actuated"] = _as_list(raw.get("name_mot", []), "name_mot", path)
        return out, conversions
    for k in GEPETTO_KEYS:
        if k in raw:
            raise DescriptionError(
                f"{path.name}: '{k}' is a key of Gepetto's convention, which needs 'closed_loop' and 'name_mot'; "
                "in this package's convention write the rows inside each 'closures' entry"
            )
    for k, c in enumerate(_as_list(raw.get("closures", []), "closures", path)):
        if not isinstance(c, dict):
            raise DescriptionError(f"{path.name}: closure #{k + 1} must be a mapping with 'frames' and 'kind'")
        _check_keys(c, CLOSURE_KEYS, f" in closure #{k + 1}", path)
    return raw, conversions


def _conversions(raw: dict, path: Path) -> dict[str, str]:
    if "joint_name" not in raw and "joint_type" not in raw:
        return {}
    names = _names(raw.get("joint_name", []), "joint_name", path)
    types = _as_list(raw.get("joint_type", []), "joint_type", path)
    if len(names) != len(types):
        raise DescriptionError(
            f"{path.name}: 'joint_name' has {len(names)} entries but 'joint_type' has {len(types)}; give one type per joint"
        )
    out: dict[str, str] = {}
    for j, t in zip(names, types):
        tt = t.upper() if isinstance(t, str) else None
        if tt not in JOINT_CONVERSIONS:
            raise DescriptionError(
                f"{path.name}: joint_type {bounded_repr(t)} of joint '{j}' is not supported; valid types: "
                f"{sorted(JOINT_CONVERSIONS)}"
            )
        if j in out:
            raise DescriptionError(f"{path.name}: joint_name lists '{j}' twice; give one joint_type per joint")
        out[j] = "CARDAN" if tt == "UJOINT" else tt
    return out


def _convert_joints(model, conversions: dict[str, str], upath: Path, text: str | None, ypath: Path):
    """Apply Gepetto's ``joint_name``/``joint_type`` conversions (rebuild the Pinocchio model).

    Every joint keeps its placement, its body's inertia, its frames and (when its type is
    kept) its limits, friction and damping; SPHERICAL and CARDAN replace the joint model,
    FIXED joints are then locked at their neutral value with ``pin.buildReducedModel``.
    Returns ``(model, visual GeometryModel or None)``.
    """
    names = [model.names[i] for i in range(1, model.njoints)]
    unknown = [j for j in conversions if j not in names]
    if unknown:
        raise UnknownNameError(f"{ypath.name}: joint_name names unknown joint '{unknown[0]}'; valid joints: {names}")
    I = pin.SE3.Identity()
    replace = {}
    for name, kind in conversions.items():
        if kind == "SPHERICAL":
            replace[name] = [(name, pin.JointModelSpherical(), I)]
        elif kind == "CARDAN":
            replace[name] = [(name + "_X", pin.JointModelRX(), I), (name + "_Y", pin.JointModelRY(), I)]
    new = _rebuild_model(model, replace)
    visual = _rebuild_visual(new, upath, text)
    fixed = [new.getJointId(j) for j, k in conversions.items() if k == "FIXED"]
    if fixed:
        if visual is not None:
            new, visual = pin.buildReducedModel(new, visual, fixed, pin.neutral(new))
        else:
            new = pin.buildReducedModel(new, fixed, pin.neutral(new))
    return new, visual

