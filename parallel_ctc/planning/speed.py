"""The crossing-speed search and the effort refinement: plans whose exact efforts fit the actuators.

Near a Type-2 singularity the effort (6) grows as |t_s^T w_p| / |delta|: meeting the criterion
(9) at the crossing instant is not enough, the platform must not linger next to the locus with
it unmet. Where gravity acts along t_s (the 6-UPS) the criterion fixes the platform's
acceleration at the crossing whatever the duration, and the least-jerk plan slows down next to
the locus before crossing. When efforts are checked, the planner raises the crossing velocities
until the exact efforts fit (:func:`_crossing_speed_search`), then bounds the efforts and the
part of them the simplified models leave out by sequential linearisation (:func:`_effort_refine`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from ..dynamics import sigma_function, wrenches
from ..errors import ParallelCtcError, PlanningError
from ..geometry import continuation, inverse_geometry
from ..kinematics import analyze
from .qp import solve_qp, stack_rows
from .rates import _state
from .trajectory import CrossingPlan, _exact_effort, _near_crossing, _sample
from .verify import _corridor_excess, _limit_times
from .wrench import _solve_wrench

__all__ = ["SPEED_FACTORS", "EFFORT_TARGET", "EFFORT_ITERATIONS", "BAND_EFFORT"]

#: the factors on the crossing velocities tried by the crossing-speed search (see :func:`_crossing_speed_search`)
SPEED_FACTORS = (1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0)
#: the crossing-speed search aims at exact efforts within this fraction of the actuator limits (the rest is
#: the controller's headroom for its feedback and model errors); the limit check itself refuses beyond 1
EFFORT_TARGET = 0.8


def _effort_figures(plan, data):
    """(largest |effort| / limit over the actuators, locus crossings, time of the largest) on the limit samples."""
    js, tau = _sample(plan, _limit_times(plan), data, efforts=True)
    r = np.max(np.abs(tau) / np.asarray(plan.robot.actuator_limits, dtype=float)[None, :], axis=1)
    signs = np.sign(js.delta[js.delta != 0])
    k = int(np.argmax(r))
    return float(r[k]), int(np.sum(signs[1:] != signs[:-1])), float(js.time[k])


def _crossing_speed_search(robot, data, prog, plan, C, lo, hi, mode):
    """Faster crossings when the minimum-cost plan needs more effort than the actuators have.

    Near a Type-2 singularity the effort (6) grows as |t_s^T w_p| / |delta|: the criterion (9) can
    be met at the crossing instant only, while the platform lingers next to the locus with it unmet.
    Where gravity acts along t_s (the 6-UPS), the acceleration at the crossing is fixed by the
    criterion, not by the duration, and the least-jerk plan slows down next to the locus before
    it (exact efforts of 1e5 N on 2000 N actuators). The remedy is to cross faster, spending less
    time near the locus: the crossing velocities of the plan (free in the programme) are
    multiplied by the factors SPEED_FACTORS in turn, the programme solved with them fixed, and the
    smallest factor whose plan keeps the exact efforts (:func:`_exact_effort`) within
    EFFORT_TARGET of the actuator limits with the planned number of crossings is refined by
    bisection (3 steps); if none meets the target, the factor with the smallest efforts.
    Returns (plan, record): the record (None when the first plan is within its limits) lists the
    factors tried with their effort ratios; when no factor works the plan with the smallest
    ratio is returned (the limit check then refuses it with the numbers). The scan stops when a faster
    crossing needs more effort than the previous one (the efforts are then those of the motion as a whole,
    not of the locus: the five-bar's paper path in 0.5 s).
    """
    n_cross = len(plan.crossing_times)
    r0, c0, _ = _effort_figures(plan, data)
    if r0 <= EFFORT_TARGET and c0 == n_cross:
        return plan, None
    cross = [w for w in prog.wps if w.kind == "cross"]
    idx = [i for i, w in enumerate(prog.wps) if w.kind == "cross"]
    Cp, lp, hp = prog.progress_rows()
    C0, lo0, hi0 = stack_rows([C, Cp], prog.nz), np.concatenate([lo, lp]), np.concatenate([hi, hp])
    base = _base_velocities(prog, plan, idx)
    tried = [{"factor": 1.0, "effort_ratio": r0, "locus_crossings": c0}]
    bands = [_band_extent(robot, data, prog, plan, i, t) for i, t in zip(idx, plan.crossing_times)]

    def attempt(f):
        vel = [np.asarray(w.velocity, dtype=float) if w.velocity is not None else f * b for w, b in zip(cross, base)]
        Cb, lb, hb = prog.band_rows(idx, vel, bands)
        rows = stack_rows([C0, Cb], prog.nz), np.concatenate([lo0, lb]), np.concatenate([hi0, hb])
        p, r, c, entry = _attempt(robot, data, prog, plan, rows, mode, vel)
        tried.append({"factor": f, **entry})
        return p, (r if c == n_cross else math.inf)

    best, best_r, best_f = _scan_factors(attempt, plan, r0 if c0 == n_cross else math.inf)
    record = {"factor": best_f, "effort_ratio": best_r, "tried": tried}
    if best_r < math.inf:
        vel = [best.trajectory.evaluate(t, 1)[1] for t in best.crossing_times]
        Cb, lb, hb = prog.band_rows(idx, vel, bands)
        best, record["refined"], entry = _effort_refine(robot, data, prog, best, stack_rows([C0, Cb], prog.nz),
                                                        np.concatenate([lo0, lb]), np.concatenate([hi0, hb]), mode, vel)
        record["effort_ratio"] = entry.get("effort_ratio", best_r)
        record["band_ratio"] = entry.get("band_ratio")
    return best, record


def _base_velocities(prog, plan, idx):
    """The crossing velocities (n,) of ``plan`` the search scales, at the crossing waypoints of index ``idx``;
    at rest on the locus: along the path, at its mean speed between the crossing's neighbours."""
    base = []
    for c, t in enumerate(plan.crossing_times):
        v = plan.trajectory.evaluate(t, 1)[1]
        if float(np.linalg.norm(prog.scale * v)) < 1e-9:  # at rest on the locus: along the path, at its mean speed
            i = idx[c]
            d = prog.X[i + 1] - prog.X[i - 1]
            v = d / (prog.times[i + 1] - prog.times[i - 1])
        base.append(v)
    return base


def _attempt(robot, data, prog, plan, rows, mode, vel):
    """The plan with the crossing velocities ``vel`` and the inequality rows (C, lo, hi): (plan or None,
    effort ratio (inf when refused), locus crossings, the record of the try)."""
    C, lo, hi = rows
    failed = {"effort_ratio": None, "locus_crossings": None}
    try:
        zf = _solve_with_velocities(robot, data, prog, plan, C, lo, hi, mode, vel)
    except PlanningError:
        return None, math.inf, None, failed
    p = CrossingPlan(robot, prog.trajectory(zf), plan.waypoints, plan.crossing_times, plan.criterion_mode, plan.q0)
    ex, _, _, tol = _corridor_excess(prog, p)
    if ex > tol:  # the corridor holds at samples only around a crossing: a faster one may pass between them
        return None, math.inf, None, {**failed, "corridor_excess": ex}
    try:
        r, c, _ = _effort_figures(p, data)
    except ParallelCtcError:  # the faster plan leaves the reachable workspace
        return None, math.inf, None, failed
    return p, r, c, {"effort_ratio": r, "locus_crossings": c}


def _scan_factors(attempt, plan, r0):
    """The factors SPEED_FACTORS tried in turn by ``attempt`` (factor -> (plan, effort ratio)), from ``plan``
    of ratio ``r0``; the first that meets EFFORT_TARGET refined by bisection (3 steps). Stops when a faster
    crossing needs more effort than the previous one. Returns (best plan, its ratio, its factor)."""
    best, best_r, best_f = plan, r0, 1.0
    lo_f, last_r = 1.0, best_r
    for f in SPEED_FACTORS:
        p, r = attempt(f)
        if r < best_r:
            best, best_r, best_f = p, r, f
        if math.isfinite(last_r) and r > last_r:  # faster crossings need more effort: the limit is not the locus's
            break
        last_r = r
        if r <= EFFORT_TARGET:
            hi_f = f
            for _ in range(3):  # the smallest factor in (lo_f, hi_f] that meets the target
                mid = 0.5 * (lo_f + hi_f)
                pm, rm = attempt(mid)
                if rm <= EFFORT_TARGET:
                    hi_f, best, best_r, best_f = mid, pm, rm, mid
                else:
                    lo_f = mid
            break
        lo_f = f
    return best, best_r, best_f


def _solve_with_velocities(robot, data, prog, plan, C, lo, hi, mode, vel):
    """The programme with the crossing velocities fixed at ``vel`` (one (n,) per crossing; those given by
    their waypoint are already among its equalities) and the inequality rows (C, lo, hi): the wrench form
    with the jets of those velocities, or the acceleration form. Returns z."""
    if mode == "wrench":
        return _solve_wrench(robot, data, prog, plan, None, C, lo, hi, velocities=vel)
    A, b = prog.equalities(crossing_rows=True)
    rows, rhs = [A], [b]
    for w, v in zip([w for w in prog.wps if w.kind == "cross"], vel):
        if w.velocity is None:
            rows.append(prog.jet_rows(w.t, [1], sparse=True))
            rhs.append(v)
    return solve_qp(prog.H, None, stack_rows(rows, prog.nz), np.concatenate(rhs), C, lo, hi, blocks=prog.blocks,
                    what="the plan with its crossing velocities fixed")


def _band_extent(robot, data, prog, plan, i, tc):
    """(before, after): the lengths (scaled units) of the straight segments into and out of crossing waypoint
    ``i`` (at time ``tc``) over which |delta| < alpha eps, the band where the controllers (24)/(27) switch
    models (sampled on 41 points per side, IGM continuation from the crossing; a side that leaves the
    reachable workspace ends where it does)."""
    q_c = plan.configuration_at(tc, data)
    x_c = prog.X[i]
    band = robot.alpha * robot.eps
    out = []
    for j in (i - 1, i + 1):
        L = float(np.linalg.norm(prog.scale * (prog.X[j] - x_c)))
        fr = np.linspace(0.0, 1.0, 41)[1:]
        ext, q = L, q_c
        for f in fr:
            try:
                q = inverse_geometry(robot, data, x_c + f * (prog.X[j] - x_c), q)
            except ParallelCtcError:
                ext = f * L
                break
            if abs(analyze(robot, data, q).delta) >= band:
                ext = f * L
                break
        out.append(ext)
    return tuple(out)


#: most linearisations of the effort refinement (:func:`_effort_refine`)
EFFORT_ITERATIONS = 6


def _effort_rows(plan, prog, data, times):
    """Rows (C, lo, hi) bounding the exact efforts (:func:`_exact_effort`) at ``times`` by EFFORT_TARGET times
    the actuator limits, linearised at the plan: the efforts are affine in the platform acceleration at fixed
    position and velocity, with coefficients from n + 1 evaluations."""
    robot = plan.robot
    n = robot.n
    lim = np.asarray(robot.actuator_limits, dtype=float)
    X = plan.trajectory.evaluate(times, order=2)
    Q = continuation(robot, data, X[:, 0, :], plan.q0, kind="igm")
    near = _near_crossing(plan, times)

    def effort(k, xdd):
        v, a = _state(robot, data, Q[k], X[k, 0], X[k, 1], xdd)
        return _exact_effort(wrenches(robot, data, Q[k], v, a), near[k])

    C, lo, hi = [], [], []
    for k in range(len(times)):
        tau = effort(k, X[k, 2])
        P = np.empty((n, n))
        for j in range(n):
            e = X[k, 2].copy()
            e[j] += 1.0
            P[:, j] = effort(k, e) - tau
        off = tau - P @ X[k, 2]
        C.append(sp.csr_matrix(P) @ prog.jet_rows(float(times[k]), [2], sparse=True))
        lo.append(-EFFORT_TARGET * lim - off)
        hi.append(EFFORT_TARGET * lim - off)
    if not C:
        return sp.csr_matrix((0, prog.nz)), np.zeros(0), np.zeros(0)
    return stack_rows(C, prog.nz), np.concatenate(lo), np.concatenate(hi)


#: in the switching band (|delta| < alpha eps) the part of the effort (6) that the simplified models leave out
#: (its component on the smallest singular value of J_inv^T) is kept below this fraction of the actuator limits
#: by the effort refinement (:func:`_band_rows`)
BAND_EFFORT = 0.1


def _band_rows(plan, prog, data, times, target=None):
    """The omitted effort in the switching band, linearised: for each time, with J_inv^T = U S V^T at the plan,
    d = u_n^T w_p (affine in the platform acceleration at fixed position and velocity) gives the part
    v_n d / s_n of (6) that the simplified models (21)/(13) drop, sigma times (the controllers' switching);
    rows (C, lo, hi) bounding sigma |v_n d / s_n| by ``target`` (default BAND_EFFORT) times the actuator
    limits, and the current ratios (N,) of that omitted effort to the limits."""
    robot = plan.robot
    n = robot.n
    lim = np.asarray(robot.actuator_limits, dtype=float)
    X = plan.trajectory.evaluate(times, order=2)
    Q = continuation(robot, data, X[:, 0, :], plan.q0, kind="igm")
    C, lo, hi, ratio = [], [], [], np.zeros(len(times))
    for k in range(len(times)):
        def d_of(xdd):
            v, a = _state(robot, data, Q[k], X[k, 0], X[k, 1], xdd)
            w = wrenches(robot, data, Q[k], v, a)
            return w
        w = d_of(X[k, 2])
        U, S, Vt = np.linalg.svd(w.kin.J_inv.T)
        u_n, s_n, v_n = U[:, -1], S[-1], Vt[-1]
        d0 = float(u_n @ w.w_p)
        # the controllers leave out sigma times that part (sigma of (24)/(27): 1 inside eps, 0 from alpha eps)
        sig = max(sigma_function(w.kin.delta, robot.eps, robot.alpha), 1e-3)
        unit = s_n * float(np.min(lim / np.maximum(np.abs(v_n), 1e-300))) / sig  # |d| at the full limits
        ratio[k] = abs(d0) / max(unit, 1e-300)
        g = np.array([float(u_n @ d_of(X[k, 2] + e).w_p) - d0 for e in np.eye(n)])
        C.append(sp.csr_matrix(g[None, :]) @ prog.jet_rows(float(times[k]), [2], sparse=True))
        lo.append(d0 - g @ X[k, 2])  # the offset of the affine d
        hi.append(unit)
    if not C:
        return (sp.csr_matrix((0, prog.nz)), np.zeros(0), np.zeros(0)), ratio
    target = BAND_EFFORT if target is None else target
    off, unit = np.array(lo), np.array(hi)
    return (stack_rows(C, prog.nz), -target * unit - off, target * unit - off), ratio


def _effort_refine(robot, data, prog, plan, C, lo, hi, mode, vel):
    """Sequential linearisation of the exact efforts: the programme (crossing velocities ``vel`` fixed) with
    rows bounding the efforts (:func:`_effort_rows`, linearised at the current plan) at the limit samples
    where they have exceeded half the target so far, and rows bounding the effort the simplified models
    leave out (:func:`_band_rows`) at the samples in the switching band so far (both outside the crossing
    windows), solved again; at most EFFORT_ITERATIONS times, until the efforts are within EFFORT_TARGET and
    the omitted ones within BAND_EFFORT of the limits. Returns (the plan with the smallest excess and the
    planned crossings, per-iteration records)."""
    times = _limit_times(plan)
    lim = np.asarray(robot.actuator_limits, dtype=float)
    flagged = np.zeros(len(times), dtype=bool)
    in_band = np.zeros(len(times), dtype=bool)
    n_cross = len(plan.crossing_times)
    band = robot.alpha * robot.eps
    best, best_x, log, best_entry = plan, math.inf, [], {}
    for it in range(EFFORT_ITERATIONS + 1):
        js, tau = _sample(plan, times, data, efforts=True)
        ratio = np.max(np.abs(tau) / lim[None, :], axis=1)
        signs = np.sign(js.delta[js.delta != 0])
        crossings = int(np.sum(signs[1:] != signs[:-1]))
        r = float(ratio.max())
        far = ~_near_crossing(plan, times)
        in_band |= (np.abs(js.delta) < band) & far
        # the bound on the omitted effort tightened step by step (halved from its current value each time, down
        # to BAND_EFFORT): one linearisation far from the current plan is often infeasible
        (Cb, lb, hb), band_ratio = _band_rows(plan, prog, data, times[in_band], target=1.0)
        rb = float(band_ratio.max()) if len(band_ratio) else 0.0
        if Cb.shape[0]:  # rows at target 1 rescaled to the target of this step
            mid, half = 0.5 * (lb + hb), 0.5 * (hb - lb)
            step = max(BAND_EFFORT, 0.5 * rb)
            lb, hb = mid - step * half, mid + step * half
        log.append({"iteration": it, "effort_ratio": r, "band_ratio": rb, "locus_crossings": crossings,
                    "rows": int(flagged.sum()), "band_rows": int(in_band.sum())})
        excess = max(r / EFFORT_TARGET, rb / BAND_EFFORT)
        if crossings == n_cross and excess < best_x:
            best, best_x, best_entry = plan, excess, log[-1]
        if (excess <= 1.0 and crossings == n_cross) or it == EFFORT_ITERATIONS:
            break
        flagged |= (ratio > 0.5 * EFFORT_TARGET) & far
        Ce, le, he = _effort_rows(plan, prog, data, times[flagged])
        Ca, la, ha = stack_rows([C, Ce, Cb], prog.nz), np.concatenate([lo, le, lb]), np.concatenate([hi, he, hb])
        try:
            z = _solve_with_velocities(robot, data, prog, plan, Ca, la, ha, mode, vel)
        except PlanningError as exc:
            log.append({"iteration": it + 1, "error": str(exc)[:200]})
            break
        plan = CrossingPlan(robot, prog.trajectory(z), plan.waypoints, plan.crossing_times, plan.criterion_mode,
                            plan.q0)
    return best, log, best_entry
