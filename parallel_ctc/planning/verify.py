"""The planner's checks of its own output: Type-2 crossings of the path, corridor, criterion, limits.

A plan is refused with :class:`~parallel_ctc.errors.PlanningError` naming the violated
condition and by how much: the number of Type-2 crossings of the planned path (sign of
delta, sampled) equals the number of ``cross`` waypoints, each at its waypoint
(:func:`check_path_crossings`); the criterion and its two derivatives at each crossing are
below :data:`~parallel_ctc.planning.criterion.CRITERION_TOL` times their scale; the motion
is inside its corridor; and (``check_limits``) the actuated joint positions and velocities
stay within the URDF limits and the actuator efforts that realise the plan exactly
(:func:`~parallel_ctc.planning.trajectory._exact_effort`) within the robot's actuator limits.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..dynamics import wrenches
from ..errors import ClosureError, InvalidInputError, PlanningError
from ..geometry import continuation
from ..kinematics import analyze
from ..validation import bounded_repr
from .criterion import _criterion_tolerance
from .locus import _fmt
from .trajectory import _sample

__all__ = ["check_path_crossings", "path_delta", "UnplannedCrossingWarning", "straight_line_bound", "LIMITS",
           "PATH_SAMPLES", "CORRIDOR_TOL", "LIMIT_SAMPLES", "LIMIT_SAMPLES_NEAR_CROSSING"]

#: tolerance of the corridor check, relative to the segment's length: the corridor rows are exact on the control
#: points (convex hull) except around a crossing, where they hold at samples (16 per knot interval)
CORRIDOR_TOL = 1e-4
#: samples per waypoint interval of the limit check (actuated positions, velocities, efforts)
LIMIT_SAMPLES = 80
#: the same in the waypoint intervals next to a crossing
LIMIT_SAMPLES_NEAR_CROSSING = 400
#: samples per segment of the delta-sign check of :func:`check_path_crossings`
PATH_SAMPLES = 60
#: the limits the planner checks (``plan_crossing(check_limits=...)``)
LIMITS = ("position", "velocity", "effort")


def _checked(check_limits):
    """The set of limit names ``check_limits`` (True, False or names of LIMITS) asks to check."""
    if check_limits is True:
        return set(LIMITS)
    if check_limits is False:
        return set()
    names = [check_limits] if isinstance(check_limits, str) else check_limits
    try:
        names = list(names)
    except TypeError:
        names = None
    bad = None if names is None else [n for n in names if not isinstance(n, str) or n not in LIMITS]
    if names is None or bad:
        what = f"unknown limit {bounded_repr(bad[0])} in {bounded_repr(check_limits)}" if bad else bounded_repr(check_limits)
        raise InvalidInputError(f"check_limits: {what}; expected True, False or a list of the limits to check "
                                f"among {', '.join(repr(k) for k in LIMITS)}")
    return set(names)


def _verify(plan, prog, data, allow_unplanned, check_limits, mode):
    """The planner's checks of its own output (see plan_crossing); fills ``plan.info``."""
    info = dict(plan.info)  # the crossing-speed search's record, if any
    info.update(criterion_mode=mode)
    _check_locus_crossings(plan, data, allow_unplanned, info)
    _check_corridor(plan, prog, info)
    _check_criterion(plan, data, mode, info)
    _check_limits(plan, data, allow_unplanned, check_limits, info)
    plan.info = _figures(plan, info)
    return plan


def _check_locus_crossings(plan, data, allow_unplanned, info):
    """The Type-2 crossings of the path (:func:`check_path_crossings`): as many as the crossing waypoints."""
    with warnings.catch_warnings():  # an unplanned crossing was already reported on the first plan
        warnings.simplefilter("ignore", UnplannedCrossingWarning)
        times, dl = check_path_crossings(plan, data, allow_unplanned=allow_unplanned)
    signs = np.sign(dl[dl != 0])
    info["locus_crossings"] = int(np.sum(signs[1:] != signs[:-1]))
    n_cross = len(plan.crossing_times)
    if not allow_unplanned and info["locus_crossings"] != n_cross:
        raise PlanningError(f"the planned path crosses the Type-2 locus {info['locus_crossings']} times, "
                            f"{n_cross} crossing(s) were asked for", limit="crossings",
                            value=info["locus_crossings"], bound=n_cross)


def _check_corridor(plan, prog, info):
    """The motion inside its corridor, within CORRIDOR_TOL."""
    ex, t_ex, seg, corr_tol = _corridor_excess(prog, plan)
    info["corridor"] = prog.corridor
    info["corridor_deviation"] = {"excess": ex, "time": t_ex, "segment": seg + 1, "tolerance": corr_tol}
    if ex > corr_tol:
        raise PlanningError(f"segment #{seg + 1}: the planned motion leaves its corridor by {ex:.3g} (scaled units, m "
                            f"or L x rad) at t = {t_ex:.4g} s (tolerance {corr_tol:.2g}); widen the corridor or give the "
                            "motion more time", limit="corridor", value=ex, bound=corr_tol, time=t_ex)


def _check_criterion(plan, data, mode, info):
    """The criterion (9) and its two derivatives at every crossing within their tolerance."""
    crit, tols = [], []
    if len(plan.crossing_times):
        F = _wrench_scale(plan, data)
        for k, t in enumerate(plan.crossing_times):
            phi = plan.criterion_at(t, data)
            tol = _criterion_tolerance(plan, F, t)
            crit.append(phi.tolist())
            tols.append(tol.tolist())
            bad = np.flatnonzero(np.abs(phi) > tol)
            if len(bad):
                j = int(bad[0])
                what = ("t_s^T w_p", "its first time derivative", "its second time derivative")[j]
                unit = ("", "/s", "/s^2")[j]
                raise PlanningError(f"crossing {k + 1} at t = {t:g} s: the criterion (9) {what} is {phi[j]:.3g} N{unit} "
                                    f"(or N m{unit}), above the tolerance {tol[j]:.3g} (criterion '{mode}'); use "
                                    "criterion='wrench' or move the crossing", limit="criterion",
                                    value=float(phi[j]), bound=float(tol[j]), time=t)
    info["criterion_at_crossings"] = crit
    info["criterion_tolerance"] = tols


def _check_limits(plan, data, allow_unplanned, check_limits, info):
    """The limits along the plan (those not waived by ``check_limits``), and the locus crossings once more on
    these denser samples (a brief touch of the locus between two samples of the first check)."""
    n_cross = len(plan.crossing_times)
    js, tau = _sample(plan, _limit_times(plan), data, efforts=True)
    signs = np.sign(js.delta[js.delta != 0])
    dense = int(np.sum(signs[1:] != signs[:-1]))
    info["locus_crossings"] = max(info["locus_crossings"], dense)
    if not allow_unplanned and dense != n_cross:
        flips = np.flatnonzero(np.sign(js.delta[:-1]) * np.sign(js.delta[1:]) < 0)
        raise PlanningError(f"the planned path crosses the Type-2 locus {dense} times (delta changes sign at t = "
                            f"{', '.join(f'{js.time[i]:.4g}' for i in flips[:6])} s), {n_cross} crossing(s) were asked "
                            "for; give the motion more time or move the waypoints", limit="crossings",
                            value=dense, bound=n_cross)
    limits = _limit_report(plan.robot, js, tau)
    info["limits"] = limits
    waived = set(LIMITS) - _checked(check_limits)
    info["waived_limits"] = {k: limits[k] for k in LIMITS if k in waived and k in limits}
    violated = [v for key, v in limits.items() if v["excess"] > 0 and key not in waived]
    if violated:
        v = max(violated, key=lambda v: v["excess"] / v["scale"])  # violated: bound and scale are numbers
        search = info.get("crossing_speed_search")
        tried = ("" if v["limit"] != "actuator limit" or not search else
                 f" (crossing velocities up to x{max(e['factor'] for e in search['tried']):g} tried; the smallest "
                 f"effort ratio was {search['effort_ratio']:.3g} at x{search['factor']:g})")
        raise PlanningError(f"the planned motion exceeds the {v['limit']} of '{v['joint']}': {v['value']:.4g} {v['unit']} "
                            f"at t = {v['time']:.4g} s against {v['bound']:.4g} {v['unit']} (over by {v['excess']:.3g} "
                            f"{v['unit']}, {100 * v['excess'] / v['scale']:.0f} % of {v['scale_name']}){tried}; give the motion more "
                            "time (speeds scale as 1/T, efforts about as 1/T^2) or move the waypoints "
                            "(check_limits=False to plan it anyway)", limit=v["limit"], value=v["value"],
                            bound=v["bound"], time=v["time"])


def _limit_times(plan):
    """Sample times of the limit check: LIMIT_SAMPLES per waypoint interval, LIMIT_SAMPLES_NEAR_CROSSING in
    the intervals next to a crossing (the effort (6) varies as 1 / delta there)."""
    T = plan.trajectory.times
    tc = plan.crossing_times
    parts = []
    for k in range(len(T) - 1):
        near = any(T[k] - 1e-12 <= t <= T[k + 1] + 1e-12 for t in tc)
        parts.append(np.linspace(T[k], T[k + 1], LIMIT_SAMPLES_NEAR_CROSSING if near else LIMIT_SAMPLES))
    return np.unique(np.concatenate(parts + [np.asarray(tc, dtype=float)]))


def _corridor_excess(prog, plan):
    """(excess, time, segment index, tolerance) of the plan's largest corridor violation (scaled units)."""
    ex, t_ex, seg, _ = prog.corridor_deviation(plan.trajectory)
    seg_len = float(np.linalg.norm(prog.scale * (prog.X[seg + 1] - prog.X[seg])))
    return ex, t_ex, seg, CORRIDOR_TOL * max(seg_len, prog._path_scale() * 1e-3) + 1e-12


def _limit_report(robot, js, tau):
    """Worst value of each limit along the sampled plan: actuated positions and velocities (URDF)
    and the planned efforts (robot.actuator_limits).

    A limit the description does not give is absent (bound None, never violated): position limits
    by :meth:`~parallel_ctc.description.ParallelRobot.position_limits` (a ``<limit>`` without
    lower/upper reads as 0, 0 in Pinocchio), a revolute range of a full turn or more, and a velocity
    limit that is not a positive finite number. ``scale`` is what an excess is a share of: the
    position range hi - lo, the velocity or effort bound."""
    m = robot.model
    names = list(robot.actuated_joints)
    units = ["m" if p else "rad" for p in robot.actuated_is_prismatic]
    out = {}

    def put(key, label, values, bound_lo, bound_hi, unit, scale, scale_name):
        ex = np.maximum(bound_lo[None, :] - values, values - bound_hi[None, :])
        ex[:, ~np.isfinite(scale)] = -math.inf  # no limit on that joint
        k, j = np.unravel_index(int(np.argmax(ex)), ex.shape)
        val = float(values[k, j])
        bound = float(bound_hi[j] if abs(val - bound_hi[j]) <= abs(val - bound_lo[j]) else bound_lo[j])
        limited = bool(math.isfinite(bound) and math.isfinite(scale[j]))
        out[key] = {"limit": label, "joint": names[j], "value": val, "bound": bound if limited else None,
                    "excess": float(max(ex[k, j], 0.0)) if limited else 0.0, "time": float(js.time[k]), "unit": unit[j],
                    "peak": float(np.max(np.abs(values))), "scale": float(scale[j]) if limited else None,
                    "scale_name": scale_name}

    lim = np.array([robot.position_limits(j) for j in robot.actuated_joints], dtype=float).reshape(-1, 2)
    lo, hi = lim[:, 0].copy(), lim[:, 1].copy()
    # a revolute joint whose range spans a full turn or more has no effective position limit (its angle is
    # defined modulo 2 pi: the IGM may give it outside the written range)
    free = ~np.asarray(robot.actuated_is_prismatic, dtype=bool) & (hi - lo >= 2 * math.pi - 1e-9)
    lo[free], hi[free] = -math.inf, math.inf
    put("position", "joint position limit", js.q_a, lo, hi, units, hi - lo, "the joint's range")
    vl = np.asarray(m.velocityLimit, dtype=float)[robot.idx_a].copy()
    vl[~(np.isfinite(vl) & (vl > 0))] = math.inf
    put("velocity", "joint velocity limit", js.qd_a, -vl, vl, [u + "/s" for u in units], vl, "the limit")
    if robot.actuator_limits is not None:
        el = np.asarray(robot.actuator_limits, dtype=float)
        put("effort", "actuator limit", tau, -el, el, ["N" if p else "N m" for p in robot.actuated_is_prismatic],
            el, "the limit")
    else:
        out["effort"] = {"limit": "actuator limit", "joint": "", "value": float(np.max(np.abs(tau))), "bound": None,
                         "excess": 0.0, "time": float(js.time[int(np.argmax(np.abs(tau).max(axis=1)))]),
                         "unit": "", "peak": float(np.max(np.abs(tau))), "scale": None, "scale_name": "the limit"}
    return out


def straight_line_bound(waypoints) -> dict:
    """Lower bounds on the peak speed and acceleration of any motion through ``waypoints`` that
    rests at its rest waypoints: for every move between two consecutive rest waypoints
    (polyline length D, duration T) the peak speed is at least D / T and the peak acceleration
    at least 4 D / T^2 (bang-bang); the largest over the moves (norms over the coordinates,
    robot units)."""
    v = a = 0.0
    rest = [i for i, w in enumerate(waypoints) if w.kind == "rest"]
    for i0, i1 in zip(rest[:-1], rest[1:]):
        xs = np.array([np.asarray(waypoints[i].x, dtype=float) for i in range(i0, i1 + 1)])
        D = float(np.linalg.norm(np.diff(xs, axis=0), axis=1).sum())
        T = float(waypoints[i1].t - waypoints[i0].t)
        v, a = max(v, D / T), max(a, 4 * D / T**2)
    return {"speed": v, "acceleration": a}


def _figures(plan, info):
    """``info`` completed with the crossing points and velocities, the peaks and the straight-line bounds."""
    info = dict(info)
    info["crossing_points"] = [w.x.tolist() for w in plan.waypoints if w.kind == "cross"]
    info["crossing_velocity"] = [plan.trajectory.evaluate(t, 1)[1].tolist() for t in plan.crossing_times]
    tt = np.linspace(plan.trajectory.times[0], plan.trajectory.times[-1], 4001)
    X = plan.trajectory.evaluate(tt, order=2)
    info.update(peak_figures(plan.robot, X[:, 1], X[:, 2]))
    # the ratios compare like with like: the same norm over all the coordinates as straight_line_bound
    speed, acc = float(np.max(np.linalg.norm(X[:, 1], axis=1))), float(np.max(np.linalg.norm(X[:, 2], axis=1)))
    bound = straight_line_bound(plan.waypoints)
    info["straight_line_bound"] = bound
    info["speed_ratio"] = speed / bound["speed"] if bound["speed"] > 0 else math.nan
    info["acceleration_ratio"] = acc / bound["acceleration"] if bound["acceleration"] > 0 else math.nan
    return info


def peak_figures(robot, XD, XDD) -> dict:
    """The peaks of the platform velocity XD (N, n) and acceleration XDD (N, n) split by unit
    (``robot.platform_is_rotation``): ``peak_speed_m_s`` and ``peak_acceleration_m_s2``, the
    largest norm over the translational coordinates (m/s, m/s^2); ``peak_angular_rate_rad_s``
    and ``peak_angular_acceleration_rad_s2`` over the rotational ones (rad/s, rad/s^2); None
    for a type the platform does not have. ``peak_speed`` and ``peak_acceleration`` (with
    ``peak_speed_unit`` / ``peak_acceleration_unit``) only for a platform whose coordinates
    are all of one type (the five-bar: m/s and m/s^2), never a norm over m and rad together."""
    rot = np.asarray(robot.platform_is_rotation, dtype=bool)

    def peak(A, mask):
        return float(np.max(np.linalg.norm(np.asarray(A)[:, mask], axis=1))) if np.any(mask) else None

    out = {"peak_speed_m_s": peak(XD, ~rot), "peak_acceleration_m_s2": peak(XDD, ~rot),
           "peak_angular_rate_rad_s": peak(XD, rot), "peak_angular_acceleration_rad_s2": peak(XDD, rot)}
    if rot.size and not np.any(rot):
        out.update(peak_speed=out["peak_speed_m_s"], peak_speed_unit="m/s",
                   peak_acceleration=out["peak_acceleration_m_s2"], peak_acceleration_unit="m/s^2")
    elif rot.size and np.all(rot):
        out.update(peak_speed=out["peak_angular_rate_rad_s"], peak_speed_unit="rad/s",
                   peak_acceleration=out["peak_angular_acceleration_rad_s2"], peak_acceleration_unit="rad/s^2")
    return out


def _wrench_scale(plan, data, per=20):
    """F: the largest |w_p| (N, N m) along the plan (``per`` samples per waypoint interval)."""
    T = plan.trajectory.times
    ts = np.unique(np.concatenate([np.linspace(T[k], T[k + 1], per) for k in range(len(T) - 1)]))
    js = plan.sample(ts, data)
    F = 0.0
    for k in range(len(ts)):
        F = max(F, float(np.linalg.norm(wrenches(plan.robot, data, js.q[k], js.v[k], js.a[k]).w_p)))
    return max(F, 1e-12)


class UnplannedCrossingWarning(UserWarning):
    """A planned segment crosses the Type-2 locus with no ``"cross"`` waypoint there
    (``plan_crossing(..., allow_unplanned_crossings=True)``)."""


def path_delta(plan, data=None, samples=PATH_SAMPLES):
    """delta along the plan: (times (N,), delta (N,)) with ``samples`` points per segment
    (its ends included), by IGM continuation from ``plan.q0`` (the working mode of the start)."""
    robot = plan.robot
    data = data or robot.create_data()
    T = plan.trajectory.times
    times = np.unique(np.concatenate([np.linspace(T[k], T[k + 1], samples) for k in range(len(T) - 1)]))
    X = plan.trajectory.evaluate(times, order=0)[:, 0, :]
    Q = continuation(robot, data, X, plan.q0, kind="igm")
    return times, np.array([analyze(robot, data, q).delta for q in Q])


def check_path_crossings(plan, data=None, *, allow_unplanned=False, samples=PATH_SAMPLES):
    """Check the Type-2 crossings of ``plan`` against its waypoints (see :func:`plan_crossing`).

    Raises PlanningError (an InvalidInputError) for a rest waypoint with |delta| < robot.eps,
    a ``cross`` waypoint where delta does not change sign, and (unless ``allow_unplanned``,
    then an :class:`UnplannedCrossingWarning`) a segment inside which delta changes sign.
    Returns (times, delta) of :func:`path_delta`.
    """
    robot = plan.robot
    wps = plan.waypoints
    try:
        times, dl = path_delta(plan, data, samples)
    except ClosureError as exc:
        raise PlanningError(f"the planned path leaves the reachable workspace ({exc}); move the waypoints",
                            limit="workspace") from None
    T = plan.trajectory.times
    for k, w in enumerate(wps):
        if w.kind == "rest":
            d = float(dl[np.argmin(np.abs(times - w.t))])
            if abs(d) < robot.eps:
                raise PlanningError(
                    f"waypoint #{k + 1} (rest, t = {w.t:g} s, x = {_fmt(w.x)}) is on the Type-2 locus "
                    f"(|delta| = {abs(d):.3g} < eps = {robot.eps:g}): the robot cannot be held at rest at a "
                    "Type-2 singularity; move it off the locus, or make it a 'cross' waypoint",
                    limit="crossings", value=abs(d), bound=robot.eps, time=w.t)
    for k in range(len(T) - 1):
        inside = (times > T[k]) & (times < T[k + 1])
        seg_t, seg_d = times[inside], dl[inside]
        flips = np.flatnonzero(np.sign(seg_d[:-1]) * np.sign(seg_d[1:]) < 0)
        if len(flips):
            i = flips[0]
            tc = 0.5 * (seg_t[i] + seg_t[i + 1])
            xc = plan.trajectory.evaluate(tc, order=0)[0]
            msg = (f"segment #{k + 1} (waypoint #{k + 1} at t = {T[k]:g} s -> #{k + 2} at t = {T[k + 1]:g} s) crosses "
                   f"the Type-2 locus near t = {tc:.4g} s, x = {_fmt(xc)} with no 'cross' waypoint there: add a "
                   "'cross' waypoint at the crossing (the planner then makes the criterion (9) hold) or keep the "
                   "path off the locus")
            if not allow_unplanned:
                raise PlanningError(msg + " (allow_unplanned_crossings=True to plan it anyway)", limit="crossings",
                                    time=tc)
            warnings.warn(msg, UnplannedCrossingWarning, stacklevel=3)
    for k, w in enumerate(wps):
        if w.kind == "cross":
            before = dl[(times > T[k - 1]) & (times < w.t)]
            after = dl[(times > w.t) & (times < T[k + 1])]
            if len(before) and len(after) and np.sign(before[-1]) == np.sign(after[0]):
                raise PlanningError(
                    f"waypoint #{k + 1} (cross, t = {w.t:g} s, x = {_fmt(w.x)}): the path touches the Type-2 locus "
                    "there without crossing it (delta has the same sign on both sides); make it a 'rest' waypoint "
                    "off the locus or change its neighbours so the path crosses", limit="crossings", time=w.t)
    return times, dl
