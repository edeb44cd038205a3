"""The crossing planner: a smooth platform trajectory through waypoints, crossing Type-2 singularities.

See :mod:`parallel_ctc.planning` for the programme and the conditions at a crossing.
"""

from __future__ import annotations

import math

from ..errors import ClosureError, InvalidInputError, PlanningError, SingularityError
from ..geometry import inverse_geometry, working_modes
from ..validation import bounded_repr, check_in_range, check_number, check_vector
from .locus import _snap
from .programme import OBJECTIVES, _Programme
from .qp import solve_qp
from .speed import _crossing_speed_search
from .trajectory import MAX_DURATION, MAX_WAYPOINTS, CrossingPlan, Waypoint
from .verify import _checked, _verify, check_path_crossings
from .wrench import _solve_wrench

__all__ = ["plan_crossing"]


def plan_crossing(robot, waypoints, *, criterion="auto", q0=None, data=None, snap_to_singularity=True,
                  objective="jerk", corridor=0.1, allow_unplanned_crossings=False, check_limits=True) -> CrossingPlan:
    """Plan a smooth platform trajectory through ``waypoints`` (list of :class:`Waypoint` or tuples
    ``(t, x, kind)``), crossing Type-2 singularities with the criterion (9) and its first two
    derivatives satisfied at every ``"cross"`` waypoint (see the module docstring).

    ``objective``: ``"jerk"`` or ``"snap"``, the integral minimised. ``corridor`` (> 0,
    dimensionless): half-width across each segment as a fraction of its length (rotations
    counted as L metres per rad, L the robot's characteristic length). ``check_limits``:
    refuse a plan that exceeds the actuated joint limits or the actuator limits: True (all),
    False (none: plan anyway and report them in ``info["limits"]``) or the names of those
    checked among ``"position"``, ``"velocity"``, ``"effort"`` (the others are reported and
    listed in ``info["waived_limits"]``).

    Efforts are those that realise the plan exactly (:func:`_exact_effort`: the dynamic model
    (6), and (13) at the crossings), sampled LIMIT_SAMPLES_NEAR_CROSSING times in the intervals
    next to a crossing. When efforts are checked and the least-cost plan exceeds the actuator
    limits, the crossing velocities are raised until it does not
    (:func:`_crossing_speed_search`, recorded in ``info["crossing_speed_search"]``).

    With ``snap_to_singularity`` each crossing point is moved along the line joining its
    neighbours onto the nearest exact Type-2 point (the paper's P_s = (0, 0.084) m becomes
    (0, 0.0844926032) m on the DexTAR).

    Refused with :class:`~parallel_ctc.errors.InvalidInputError` (bad waypoints) or
    :class:`~parallel_ctc.errors.PlanningError` (its subclass: conditions that cannot be met),
    each naming the waypoint, segment or limit:

    - a ``"rest"`` waypoint out of reach (no closed configuration: the inverse geometry has no
      solution from the reference nor from the seeds of :func:`~parallel_ctc.geometry.working_modes`),
      checked before any crossing logic;
    - a ``"cross"`` waypoint with no Type-2 point near it, or whose snapped point is not
      strictly between its two neighbours (projection on the line joining them);
    - a ``"rest"`` waypoint on the Type-2 locus, |delta| < ``robot.eps`` (a robot cannot be
      held at rest on or next to a Type-2 singularity);
    - a planned path whose delta (IGM continuation from the start, ``PATH_SAMPLES`` points per
      segment) changes sign inside a segment (an unplanned crossing: an error, or with
      ``allow_unplanned_crossings=True`` an :class:`UnplannedCrossingWarning`) or does not
      change sign across a ``"cross"`` waypoint;
    - constraints without solution (a given crossing velocity against the corridor, ...);
    - the criterion at a crossing above its tolerance, the motion outside its corridor, the
      actuated joint or actuator limits exceeded (``check_limits``).

    ``info``: crossing points and velocities, the peak speeds and accelerations split by unit
    (``peak_speed_m_s``, ``peak_angular_rate_rad_s``, ...: see :func:`~parallel_ctc.planning.verify.peak_figures`),
    ``straight_line_bound`` (see :func:`straight_line_bound`),
    ``criterion_at_crossings`` and ``criterion_tolerance`` ((3,) per crossing), ``locus_crossings``,
    ``corridor_deviation``, ``limits`` (per limit: worst value, bound, time, joint).
    """
    corridor = _check_options(objective, criterion, corridor, check_limits)
    data = data or robot.create_data()
    wps = _parse_waypoints(robot, waypoints)
    q_start = _check_rest_reachable(robot, data, wps, q0)  # before any crossing logic
    if snap_to_singularity:
        wps = _snap(robot, data, wps, q_start)
    prog = _Programme(robot, wps, objective, corridor)
    A, b = prog.equalities(crossing_rows=True)
    C, lo, hi = prog.inequalities()
    z = solve_qp(prog.H, None, A, b, C, lo, hi, blocks=prog.blocks, what="the acceleration-form plan")
    crossing_times = [w.t for w in wps if w.kind == "cross"]
    plan = CrossingPlan(robot, prog.trajectory(z), wps, crossing_times, "acceleration", q_start)
    check_path_crossings(plan, data, allow_unplanned=allow_unplanned_crossings)  # not in a helper: the warning points at our caller
    mode = "acceleration"
    if crossing_times and criterion != "acceleration":
        phis = [plan.criterion_at(t, data)[0] for t in crossing_times]
        if criterion == "wrench" or max(abs(p) for p in phis) > 1e-9:
            mode = "wrench"
            z = _solve_wrench(robot, data, prog, plan, z, C, lo, hi)
            plan = CrossingPlan(robot, prog.trajectory(z), wps, crossing_times, "wrench", q_start)
    if "effort" in _checked(check_limits) and robot.actuator_limits is not None and crossing_times:
        plan, search = _crossing_speed_search(robot, data, prog, plan, C, lo, hi, mode)
        plan.info = {"crossing_speed_search": search} if search else {}
    return _verify(plan, prog, data, allow_unplanned_crossings, check_limits, mode)


def _check_rest_reachable(robot, data, wps, q0):
    """The closed start configuration; PlanningError (``limit="workspace"``) naming the first rest
    waypoint that no closed configuration reaches (the IGM fails from ``q0`` / the reference and
    from every seed of :func:`~parallel_ctc.geometry.working_modes`: outside the workspace)."""
    q_start = None
    for k, w in enumerate(wps, 1):
        if w.kind != "rest":
            continue
        try:
            q = inverse_geometry(robot, data, w.x, q0 if k == 1 else None)
        except (ClosureError, SingularityError) as exc:
            sols = working_modes(robot, data, w.x)
            if not sols:
                units = ", ".join("rad" if r else "m" for r in robot.platform_is_rotation)
                res = getattr(exc, "residual", math.nan)
                rows = "m" if all(c.kind == "point" for c in robot.closures) else "m and rad rows"
                why = (f"the closure equations keep a residual of {res:.2e} (norm over the closure rows, {rows}) "
                       if math.isfinite(res) else f"{' '.join(str(exc).split())[:120]}; ")
                raise PlanningError(
                    f"waypoint #{k} (rest, t = {w.t:g} s, x = [{', '.join(f'{v:.6g}' for v in w.x)}] ({units})) is out "
                    f"of reach: the inverse geometry has no solution there ({why}from the reference configuration "
                    "and from every seed of working_modes); the point is outside the robot's workspace: move it "
                    "inside", limit="workspace") from None
            if k == 1:
                raise  # reachable, but not from this guess: the IGM's own error, as before
            q = None
        if k == 1:
            q_start = q
    return q_start


def _check_options(objective, criterion, corridor, check_limits):
    """The options of :func:`plan_crossing` checked (InvalidInputError); returns the corridor."""
    if objective not in OBJECTIVES:
        raise InvalidInputError(f"objective must be one of {', '.join(OBJECTIVES)}, got {bounded_repr(objective)}")
    if criterion not in ("auto", "acceleration", "wrench"):
        raise InvalidInputError(f"criterion must be 'auto', 'acceleration' or 'wrench', got {bounded_repr(criterion)}")
    corridor = check_in_range("corridor", corridor, 0.0, 10.0, lo_open=True,
                              fix="a half-width as a fraction of each segment's length, e.g. 0.1")
    _checked(check_limits)
    return corridor


def _parse_waypoints(robot, waypoints):
    """The waypoints as checked :class:`Waypoint` objects (times increasing in [0, MAX_DURATION], kinds,
    coordinates), starting and ending at rest; InvalidInputError naming the waypoint otherwise."""
    try:
        waypoints = list(waypoints)
    except TypeError:
        raise InvalidInputError(f"waypoints must be a list of Waypoint or (t, x, kind), got {bounded_repr(waypoints)}") from None
    if not 2 <= len(waypoints) <= MAX_WAYPOINTS:
        raise InvalidInputError(f"waypoints: {len(waypoints)} given, a trajectory needs 2 to {MAX_WAYPOINTS}")
    wps = []
    for k, w in enumerate(waypoints, 1):
        if not isinstance(w, Waypoint):
            try:
                t, x, kind = w
            except (TypeError, ValueError):
                raise InvalidInputError(f"waypoint #{k} must be a Waypoint or a tuple (t, x, kind), "
                                        f"got {bounded_repr(w)}") from None
            w = Waypoint(t, x, kind)
        t = check_number(f"waypoint #{k} t", w.t, fix="a time in s")
        if not 0.0 <= t <= MAX_DURATION:
            raise InvalidInputError(f"waypoint #{k} t = {t:g} s: expected a time in [0, {MAX_DURATION:g}] s "
                                    f"(longest trajectory accepted: {MAX_DURATION:g} s)")
        if wps and t <= wps[-1].t:
            raise InvalidInputError(f"waypoint #{k} t = {t:g} s: times must increase strictly (previous {wps[-1].t:g} s)")
        if w.kind not in ("rest", "cross"):
            raise InvalidInputError(f"waypoint #{k} kind must be 'rest' or 'cross', got {bounded_repr(w.kind)}")
        x = check_vector(f"waypoint #{k} x", w.x, robot.n, fix=f"{robot.n} platform coordinates (m, rad)")
        vel = None if w.velocity is None else check_vector(f"waypoint #{k} velocity", w.velocity, robot.n)
        wps.append(Waypoint(t, x, w.kind, vel))
    if wps[0].kind != "rest" or wps[-1].kind != "rest":
        raise InvalidInputError("a crossing trajectory starts and ends at rest: first and last waypoints must be 'rest'")
    return wps
