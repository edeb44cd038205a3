"""The closure file's schema: its keys, the typed readers of its values, the numeric options.

Every reader raises a :class:`~parallel_ctc.errors.DescriptionError` naming the file, the key
and the value (bounded); the format is documented in ``docs/robot-format.md``.
"""

from __future__ import annotations

import unicodedata
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import DescriptionError, InvalidInputError, RobotNotFoundError
from ..validation import bounded_repr, check_in_range, check_number, check_positive, check_vector, short_path

#: top-level keys of a closure file in this package's convention
TOP_KEYS = ("name", "urdf", "actuated", "platform", "closures", "reference", "singularity",
            "actuator_limits", "workspace", "description", "idle", "joint_name", "joint_type")
#: keys of each nested mapping
NESTED_KEYS = {
    "platform": ("joints", "frame", "coordinates"),
    "reference": ("platform", "seed", "characteristic_length"),
    "singularity": ("eps", "alpha"),
    "workspace": ("lower", "upper"),
}
#: keys of one entry of ``closures``
CLOSURE_KEYS = ("name", "frames", "kind", "rows")
#: what the loader does with idle internal motions (``idle:`` key); the first is the default
IDLE_POLICIES = ("lock", "keep")
#: platform coordinate names accepted for a virtual platform, with the joint that provides it
VIRTUAL_COORDS = {
    "x": ("PX", 0), "y": ("PY", 1), "z": ("PZ", 2),
    "rx": ("RX", 3), "ry": ("RY", 4), "rz": ("RZ", 5), "theta": ("RZ", 5),
}


def _as_list(value, what: str, path: Path) -> list:
    if isinstance(value, str):
        return [value]
    if not isinstance(value, (list, tuple)):
        raise DescriptionError(
            f"{path.name}: '{what}' must be a list, got {type(value).__name__}: {bounded_repr(value)}"
        )
    return list(value)


def _text(value, what: str, path: Path) -> str:
    if not isinstance(value, str) or not value:
        raise DescriptionError(f"{path.name}: '{what}' must be a non-empty string, got {bounded_repr(value)}")
    return _printable(value, f"'{what}'", path)


def _printable(name: str, what: str, path: Path) -> str:
    """``name`` if it has no control or format character (an ANSI escape sequence in a robot or
    joint name would reach the terminal raw: clear the screen, set its title), else DescriptionError."""
    bad = [c for c in name if unicodedata.category(c)[0] == "C"]
    if bad:
        raise DescriptionError(f"{path.name}: {what} {bounded_repr(name)} holds the control character {bad[0]!r}; "
                               "names are printable text")
    return name


def _names(value, what: str, path: Path) -> list[str]:
    return [_text(v, f"{what}[{i}]", path) for i, v in enumerate(_as_list(value, what, path))]


def _mapping(raw: dict, key: str, path: Path) -> dict:
    value = raw.get(key)
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise DescriptionError(
            f"{path.name}: '{key}' must be a mapping ({{key: value, ...}}), got {type(value).__name__}: {bounded_repr(value)}"
        )
    return value


def _check_keys(mapping: dict, valid: Sequence[str], where: str, path: Path) -> None:
    bad = [k for k in mapping if not isinstance(k, str)]
    if bad:
        raise DescriptionError(f"{path.name}: keys must be strings{where}, got {bounded_repr(bad[0])}; valid keys: {sorted(valid)}")
    unknown = sorted(set(mapping) - set(valid))
    if unknown:
        shown = [k if len(k) <= 40 else k[:37] + "..." for k in unknown[:10]]
        raise DescriptionError(f"{path.name}: unknown keys {shown}{where}; valid keys: {sorted(valid)}")


def _value(path: Path, fn, name: str, *args, **kw):
    """Run a ``validation.check_*`` helper and report its failure as a DescriptionError of this file."""
    try:
        return fn(name, *args, **kw)
    except InvalidInputError as exc:
        raise DescriptionError(f"{path.name}: {exc}") from None


def _options(raw: dict, n: int, n_x: int, ypath: Path) -> dict:
    """Validated numeric options (type, finiteness, sign, range; messages name the key)."""
    ref = _mapping(raw, "reference", ypath)
    sing = _mapping(raw, "singularity", ypath)
    ws = _mapping(raw, "workspace", ypath)
    out: dict[str, Any] = {"reference": dict(ref)}
    out["characteristic_length"] = _value(
        ypath, check_positive, "reference.characteristic_length", ref.get("characteristic_length", 1.0),
        fix="give L in m, of the order of the platform size")
    eps = _value(ypath, check_positive, "singularity.eps", sing.get("eps", 0.02), fix="e.g. 0.02")
    alpha = _value(ypath, check_in_range, "singularity.alpha", sing.get("alpha", 4.0), 1.0, None, lo_open=True,
                   fix="alpha * eps is where the general model takes over, e.g. 4.0")
    if eps * alpha >= 1.0:
        raise DescriptionError(
            f"{ypath.name}: singularity.eps * alpha = {eps * alpha:.4g} must be < 1 (|delta| <= 1 always); lower eps or alpha"
        )
    out["singularity"] = {"eps": eps, "alpha": alpha}
    lim = raw.get("actuator_limits")
    if lim is not None:
        arr = _value(ypath, check_vector, "actuator_limits", _plain_numbers(lim), n,
                     fix=f"give {n} finite limits > 0 (N m or N), one per actuated joint")
        if not np.all(arr > 0):
            raise DescriptionError(
                f"{ypath.name}: actuator_limits = {bounded_repr(np.asarray(lim).tolist())}: every limit must be > 0 "
                "(N m or N); give the actuators' peak torques or forces"
            )
        out["actuator_limits"] = arr
    else:
        out["actuator_limits"] = None
    wsv = {}
    for key in ("lower", "upper"):
        if key in ws:
            wsv[key] = _value(ypath, check_vector, f"workspace.{key}", _plain_numbers(ws[key]), n_x,
                              fix=f"give {n_x} finite platform coordinates (m, rad)")
    if ("lower" in wsv) != ("upper" in wsv):
        raise DescriptionError(f"{ypath.name}: 'workspace' needs both 'lower' and 'upper' (a box of platform coordinates)")
    if wsv and not np.all(wsv["lower"] < wsv["upper"]):
        bad = int(np.flatnonzero(~(wsv["lower"] < wsv["upper"]))[0])
        raise DescriptionError(
            f"{ypath.name}: workspace.lower[{bad}] = {wsv['lower'][bad]:g} is not below workspace.upper[{bad}] = "
            f"{wsv['upper'][bad]:g}; give lower < upper on every coordinate"
        )
    out["workspace"] = wsv
    if "platform" in ref:
        out["reference"]["platform"] = _value(
            ypath, check_vector, "reference.platform", _plain_numbers(ref["platform"]), n_x,
            fix=f"give {n_x} finite platform coordinates (m, rad)")
    seed = ref.get("seed")
    if seed is not None:
        if not isinstance(seed, dict):
            raise DescriptionError(f"{ypath.name}: 'reference.seed' must map joint names to values, got {bounded_repr(seed)}")
        out["reference"]["seed"] = {
            _text(j, "reference.seed key", ypath): _value(ypath, check_number, f"reference.seed.{j}", v)
            for j, v in seed.items()
        }
    return out


def _plain_numbers(value):
    """``value`` unchanged unless it holds booleans (YAML ``yes``/``true``), which are not numbers."""
    if isinstance(value, bool) or (isinstance(value, list) and any(isinstance(v, bool) for v in value)):
        return "<booleans>" if not isinstance(value, list) else [str(v) if isinstance(v, bool) else v for v in value]
    return value


def _idle_policy(raw: dict, path: Path) -> str:
    """The ``idle`` key: one of :data:`IDLE_POLICIES` (default: the first, lock)."""
    idle_policy = raw.get("idle", IDLE_POLICIES[0])
    if idle_policy not in IDLE_POLICIES:
        raise DescriptionError(
            f"{path.name}: idle = {bounded_repr(idle_policy)} is not one of {list(IDLE_POLICIES)} "
            "(lock: lock one joint per idle internal motion, the default)"
        )
    return idle_policy


def sidecar_model_file(target: Path, given: Path | None, key: str, suffix: str, ypath: Path) -> Path:
    """The model file a sidecar YAML names under ``key`` (``target``, resolved): when the model was
    not ``given``, it must exist with ``suffix``; when it was, the sidecar must name that file."""
    if given is None:
        if target.suffix != suffix or not target.is_file():
            raise RobotNotFoundError(f"{ypath.name}: {key} file '{short_path(target)}' does not exist (or is not "
                                     f"an {suffix}); fix the '{key}' key")
        return target
    if target != given.resolve():
        raise DescriptionError(f"{ypath.name}: its '{key}' key names '{target.name}', not '{given.name}'")
    return given

