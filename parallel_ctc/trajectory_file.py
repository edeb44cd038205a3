"""Trajectory files (docs/trajectory-format.md): read, check strictly, plan."""

from __future__ import annotations

import numpy as np

from ._yaml import load_yaml_file, yaml_vector
from .errors import InvalidInputError
from .planning import MAX_DURATION, MAX_WAYPOINTS, plan_crossing
from .validation import bounded_repr, check_number

TRAJECTORY_KEYS = ("criterion", "waypoints")
WAYPOINT_KEYS = ("t", "x", "kind")


def load_trajectory_file(robot, path):
    """Read a trajectory YAML (docs/trajectory-format.md), check it strictly and plan it.

    Refused with :class:`~parallel_ctc.errors.InvalidInputError` naming the file and the
    waypoint: anything but a mapping with ``waypoints`` (and optionally ``criterion``),
    unknown keys, more than ``MAX_WAYPOINTS`` waypoints, a ``t`` that is not a finite
    number >= 0, times that do not increase strictly, a last time beyond
    ``MAX_DURATION`` s, an ``x`` that is not a list of n finite numbers, a ``kind`` other
    than rest|cross (a missing kind is ``rest``, as documented). The file itself is read
    by :func:`parallel_ctc._yaml.load_yaml_file` (size cap, UTF-8, no duplicate keys,
    no aliases).
    """
    shown = str(path) if len(str(path)) <= 120 else str(path)[:120] + "..."
    where = f"trajectory file '{shown}'"
    spec = load_yaml_file(path, "trajectory file")
    if not isinstance(spec, dict) or "waypoints" not in spec:
        raise InvalidInputError(f"{where} needs a mapping with a 'waypoints' list (docs/trajectory-format.md)")
    unknown = [k for k in spec if k not in TRAJECTORY_KEYS]
    if unknown:
        raise InvalidInputError(f"{where}: unknown key {bounded_repr(unknown[0])}; valid keys: {', '.join(TRAJECTORY_KEYS)}")
    raw = spec["waypoints"]
    if not isinstance(raw, list) or len(raw) < 2:
        raise InvalidInputError(f"{where}: 'waypoints' must be a list of at least 2 waypoints, got {bounded_repr(raw)}")
    if len(raw) > MAX_WAYPOINTS:
        raise InvalidInputError(f"{where}: {len(raw)} waypoints, more than the {MAX_WAYPOINTS} accepted")
    wps, defaulted = [], []
    for k, w in enumerate(raw, 1):
        here = f"{where}, waypoint #{k}"
        if not isinstance(w, dict):
            raise InvalidInputError(f"{here} must be a mapping {{t: s, x: [...], kind: rest|cross}}, got {bounded_repr(w)}")
        bad = [key for key in w if key not in WAYPOINT_KEYS]
        if bad:
            raise InvalidInputError(f"{here}: unknown key {bounded_repr(bad[0])}; valid keys: {', '.join(WAYPOINT_KEYS)}")
        for key in ("t", "x"):
            if key not in w:
                raise InvalidInputError(f"{here} has no '{key}' ({'time in s' if key == 't' else 'platform coordinates'})")
        t = check_number(f"{here}: t", w["t"], fix="a time in s")
        if t < 0:
            raise InvalidInputError(f"{here}: t = {t:g} s is negative")
        if t > MAX_DURATION:
            raise InvalidInputError(f"{here}: t = {t:g} s is beyond the {MAX_DURATION:g} s accepted for a trajectory")
        if wps and t <= wps[-1][0]:
            raise InvalidInputError(f"{here}: t = {t:g} s does not increase (previous waypoint at {wps[-1][0]:g} s)")
        x = yaml_vector(f"{here}: x", w["x"], robot.n, fix=f"{robot.n} platform coordinates of robot '{robot.name}'")
        if np.any(np.abs(x) > 1e6):
            raise InvalidInputError(f"{here}: x has a coordinate beyond 1e6 (m or rad), not a platform pose")
        kind = w.get("kind", "rest")  # documented default; the planner refuses a rest point on the Type-2 locus
        if "kind" not in w:
            defaulted.append(k)
        if kind not in ("rest", "cross"):
            raise InvalidInputError(f"{here}: kind = {bounded_repr(kind)}; valid: rest, cross")
        wps.append((t, x, kind))
    criterion = spec.get("criterion", "auto")
    if criterion not in ("auto", "acceleration", "wrench"):
        raise InvalidInputError(f"{where}: criterion = {bounded_repr(criterion)}; valid: auto, acceleration, wrench")
    try:
        return plan_crossing(robot, wps, criterion=criterion)
    except InvalidInputError as exc:  # a waypoint the planner refuses: say which file
        hint = ""
        if defaulted and any(f"waypoint #{k} (rest" in str(exc) for k in defaulted):
            hint = " (a waypoint without 'kind' is 'rest'; write kind: cross for a crossing)"
        elif defaulted and "crosses the Type-2 locus" in str(exc):
            shown_k = ", ".join(f"#{k}" for k in defaulted[:5]) + (", ..." if len(defaulted) > 5 else "")
            hint = f" (waypoint {shown_k} has no 'kind', so it is 'rest')"
        raise InvalidInputError(f"{where}: {exc}{hint}") from None
