"""Excitation trajectories: platform waypoints optimised for the condition number of the observation matrix.

The trajectory is the planner's spline (:class:`~parallel_ctc.planning.splines.SplineTrajectory`,
degree 7): it starts and ends at rest at the reference pose and passes ``round(duration / period)``
times through the same ``n_waypoints`` platform poses and back through the reference pose, at
equally spaced times (an interpolating B-spline with zero first three derivatives at both ends): a
periodic excitation, so that the estimate averages over the repetitions. The waypoints ``x_i = x_ref + box * tanh(z_i)`` (box: ``amplitude`` times
half the workspace box, or 0.05 m / 0.2 rad without one) are the unknowns z (n_waypoints n values),
optimised by ``scipy.optimize.minimize`` (Powell, derivative-free, ``max_evaluations``) for

    cond(W_b D^-1)    W_b the base observation matrix at ``n_samples`` states along the trajectory,
                      D its column norms (the condition number with unit-norm columns, independent of units)

plus a penalty ``1e6 (1 + violation)`` wherever a constraint fails at a sample: the IGM fails; the
Type-2 margin ``|delta| >= delta_margin`` (default alpha eps: outside the controllers' switching band); the Type-1 margin ``beta >=
beta_margin`` (default 0.15); joint position limits (URDF) of every joint (a range of a full turn
each way, or none, is no limit); actuated velocity limits
(URDF) and efforts (the nominal inverse dynamics (6)) within ``limit_fraction`` of the limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.interpolate
import scipy.optimize

from ..errors import ClosureError, InvalidInputError, SingularityError
from ..geometry.closure import _close_platform
from ..kinematics import analyze
from ..planning import CrossingPlan, Waypoint
from ..planning.rates import _state
from ..planning.splines import DEGREE, SplineTrajectory
from .base import BaseParameters, base_parameters
from .regressor import closed_loop_regressor, parameter_set

__all__ = ["ExcitationPlan", "plan_excitation", "excitation_spline", "normalized_condition"]

_PENALTY = 1e6


def normalized_condition(Wb) -> float:
    """cond(W_b D^-1), D the column norms (the condition number reported everywhere; inf if a column is 0)."""
    norms = np.linalg.norm(Wb, axis=0)
    if np.any(norms == 0):
        return float("inf")
    return float(np.linalg.cond(Wb / norms))


def excitation_spline(robot, waypoints, duration, periods=1) -> SplineTrajectory:
    """The degree-7 spline from rest at the reference pose through ``waypoints`` (K, n), back through the
    reference pose, ``periods`` times, ending at rest there (``duration`` s in all)."""
    x0 = robot.platform_coordinates(robot.q_ref)
    X = np.vstack([x0] + [np.vstack([np.atleast_2d(waypoints), x0]) for _ in range(int(periods))])
    times = np.linspace(0.0, float(duration), len(X))
    rest = [(d, np.zeros(robot.n)) for d in (1, 2, 3)]
    spl = scipy.interpolate.make_interp_spline(times, X, k=DEGREE, bc_type=(rest, rest))
    return SplineTrajectory(times, spl.t, spl.c, DEGREE)


@dataclass
class ExcitationPlan:
    """An optimised excitation trajectory: the :class:`~parallel_ctc.planning.CrossingPlan` (no crossing;
    ``plan.sample(t)`` gives the states for :func:`~parallel_ctc.simulate`), the waypoints (K, n), the
    condition number (with unit-norm columns) at the start and the end of the optimisation (whether the
    start met the margins: ``initial_feasible``), the
    margins reached (min |delta|, min beta, max share of velocity and effort limits) and the count
    of cost evaluations."""

    plan: CrossingPlan
    waypoints: np.ndarray
    condition_number: float
    initial_condition_number: float
    margins: dict
    evaluations: int
    base: BaseParameters
    initial_feasible: bool = True

    def write(self, path, period=1e-3):
        """Write the desired actuated positions and velocities every ``period`` s as a run log (CSV or
        .npz, :mod:`parallel_ctc.logs`; columns t, q:<joint>, qd:<joint>): the reference a lab's own
        controller tracks to record the identification log. Returns the path."""
        from ..logs import write_log

        robot = self.plan.robot
        t = np.arange(0.0, self.plan.trajectory.times[-1] + 0.5 * period, period)
        js = self.plan.sample(t)
        return write_log(path, t, js.q_a, joints=robot.actuated_joints, qd=js.qd_a, robot=robot)


def _igm_path(robot, data, X):
    """(closed q along the platform path X (N, n) while the IGM converges, the count of samples it missed):
    continuation from the reference with a first-order predictor (the working mode followed)."""
    out, prev, cur = [], None, np.array(robot.q_ref, dtype=float)
    model = robot.model
    for k, x in enumerate(X):
        guess = cur if prev is None else pin.integrate(model, cur, pin.difference(model, prev, cur))
        try:
            q = _close_platform(robot, data, x, guess)
        except ClosureError:
            return out, float(len(X) - k)
        prev, cur = cur, q
        out.append(q)
    return out, 0.0


class _Cost:
    def __init__(self, robot, base, duration, periods, n_wp, n_samples, box, delta_margin, beta_margin, fraction):
        self.robot, self.base, self.duration, self.n_wp, self.periods = robot, base, duration, n_wp, periods
        self.box, self.delta_margin, self.beta_margin, self.fraction = box, delta_margin, beta_margin, fraction
        self.data = robot.create_data()
        # the first two periods (the first is shaped by the start at rest, the others alike)
        self.ts = np.linspace(0.0, duration * min(2, periods) / periods, n_samples + 2)[1:-1]
        self.x0 = robot.platform_coordinates(robot.q_ref)
        model = robot.model
        self.vlim = np.asarray(model.velocityLimit)[robot.idx_a]
        lo, hi = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
        free = (lo <= -2 * np.pi + 1e-9) & (hi >= 2 * np.pi - 1e-9) | ~np.isfinite(lo) | ~np.isfinite(hi) | (lo >= hi)
        lo[free], hi[free] = -np.inf, np.inf  # a full turn each way (or none given): no position limit
        self.lo, self.hi = lo, hi
        lim = robot.actuator_limits
        self.tlim = None if lim is None else np.asarray(lim, dtype=float)
        self.evaluations = 0

    def waypoints(self, z):
        return self.x0 + self.box * np.tanh(np.reshape(z, (self.n_wp, self.robot.n)))

    def evaluate(self, z):
        """(cost, cond, margins)."""
        self.evaluations += 1
        robot, data = self.robot, self.data
        traj = excitation_spline(robot, self.waypoints(z), self.duration, self.periods)
        X = traj.evaluate(self.ts, order=2)
        Q, viol = _igm_path(robot, data, X[:, 0, :])
        rows = []
        m = dict(min_abs_delta=np.inf, min_beta=np.inf, velocity_share=0.0, effort_share=0.0)
        pi = self.base.params.nominal
        for k, q in enumerate(Q):  # the samples the IGM reached
            try:
                kin = analyze(robot, data, q)
                v, a = _state(robot, data, q, *X[k])
                Y, t_known = closed_loop_regressor(robot, data, q, v, a, self.base.params, kin=kin)
            except (SingularityError, ClosureError):
                viol += 1.0
                continue
            m["min_abs_delta"] = min(m["min_abs_delta"], abs(kin.delta))
            m["min_beta"] = min(m["min_beta"], kin.beta)
            viol += max(0.0, self.delta_margin - abs(kin.delta)) / self.delta_margin
            viol += max(0.0, self.beta_margin - kin.beta) / self.beta_margin
            viol += float(np.sum(np.maximum(0.0, self.lo - q[:len(self.lo)]) + np.maximum(0.0, q[:len(self.hi)] - self.hi)))
            vs = np.max(np.abs(v[robot.idx_a]) / self.vlim)
            m["velocity_share"] = max(m["velocity_share"], float(vs))
            viol += max(0.0, vs - self.fraction)
            if self.tlim is not None:
                es = np.max(np.abs(Y @ pi + t_known) / self.tlim)
                m["effort_share"] = max(m["effort_share"], float(es))
                viol += max(0.0, es - self.fraction)
            rows.append(Y)
        if not rows:
            return _PENALTY * (1.0 + viol), float("inf"), m
        c = normalized_condition(self.base.columns(np.vstack(rows)))
        cost = np.log10(c) if np.isfinite(c) else 20.0
        return (cost + (_PENALTY * (1.0 + viol) if viol > 0 else 0.0)), c, m

    def dense_ok(self, z, rate=200.0):
        """Whether the IGM follows the whole trajectory at ``rate`` Hz within the Type-1 and Type-2 margins
        (the cost sees n_samples points of the first two periods only)."""
        robot, data = self.robot, self.data
        traj = excitation_spline(robot, self.waypoints(z), self.duration, self.periods)
        ts = np.arange(0.0, self.duration + 0.5 / rate, 1.0 / rate)
        Q, missed = _igm_path(robot, data, traj.evaluate(ts, order=0)[:, 0, :])
        if missed:
            return False
        for q in Q:
            kin = analyze(robot, data, q)
            if abs(kin.delta) < 0.9 * self.delta_margin or kin.beta < 0.9 * self.beta_margin:
                return False
        return True

    def __call__(self, z):
        return self.evaluate(z)[0]


def _fmt(m):
    return ", ".join(f"{k} {v:.3g}" for k, v in m.items())


def plan_excitation(robot, *, duration=10.0, period=2.0, n_waypoints=4, friction=("coulomb", "viscous"), bodies="massive",
                    amplitude=0.2, n_samples=60, max_evaluations=300, delta_margin=None, beta_margin=0.15,
                    limit_fraction=0.8, seed=0, base=None) -> ExcitationPlan:
    """Optimise an excitation trajectory for ``robot`` (module docstring) and return it.

    ``duration`` s, made of ``round(duration / period)`` repetitions of one period (s) through
    ``n_waypoints`` poses (n_waypoints n unknowns: keep it small; each cost evaluation samples
    ``n_samples`` states over the first two periods); ``base``: the base parameters to excite (default those of
    :func:`~.regressor.parameter_set` with ``friction`` and ``bodies``). The start is the best of a few
    random waypoint sets (``seed``; the penalty, growing with the violation, leads an infeasible start
    back inside); a result that still violates a margin, or whose whole trajectory sampled at 200 Hz
    leaves the IGM's reach or 0.9 of the margins, is drawn towards the reference pose (waypoint offsets
    times 0.7, up to 8 times). InvalidInputError when even that fails.
    """
    if not (np.isfinite(duration) and 0.5 <= duration <= 600):
        raise InvalidInputError(f"duration = {duration!r} s: between 0.5 and 600 s, e.g. 10")
    if not (isinstance(n_waypoints, int) and 1 <= n_waypoints <= 20):
        raise InvalidInputError(f"n_waypoints = {n_waypoints!r}: an integer 1..20, e.g. 4")
    if base is None:
        base = base_parameters(robot, parameter_set(robot, friction=friction, bodies=bodies))
    if robot.workspace_lower is not None:
        half = 0.5 * (robot.workspace_upper - robot.workspace_lower)
    else:
        half = np.where(robot.platform_is_rotation, 0.2, 0.05)
    dm = robot.alpha * robot.eps if delta_margin is None else float(delta_margin)
    if not (np.isfinite(period) and 0.2 <= period <= duration):
        raise InvalidInputError(f"period = {period!r} s: between 0.2 s and the duration {duration:g} s, e.g. 2")
    periods = max(1, int(round(duration / period)))
    cost = _Cost(robot, base, float(duration), periods, n_waypoints, int(n_samples), amplitude * half, dm, beta_margin,
                 limit_fraction)
    rng = np.random.default_rng(seed)
    best = None
    for _ in range(12):
        z = rng.uniform(-0.6, 0.6, n_waypoints * robot.n)
        val = cost(z)
        if best is None or val < best[0]:
            best = (val, z)
    c0 = cost.evaluate(best[1])[1]
    feasible0 = bool(best[0] < _PENALTY)
    res = scipy.optimize.minimize(cost, best[1], method="Powell",
                                  options=dict(maxfev=int(max_evaluations), xtol=1e-3, ftol=1e-4))
    z = res.x if res.fun <= best[0] else best[1]
    val, c, margins = cost.evaluate(z)
    for _ in range(8):  # still infeasible: the waypoints drawn towards the reference pose until the margins hold
        if val < _PENALTY and cost.dense_ok(z):
            break
        z = np.arctanh(0.7 * np.tanh(z))
        val, c, margins = cost.evaluate(z)
    if val >= _PENALTY:
        raise InvalidInputError(f"plan_excitation: no trajectory of '{robot.name}' found within the margins "
                                f"(|delta| >= {dm:g}, beta >= {beta_margin:g}, {limit_fraction:g} of the velocity and "
                                f"effort limits; reached {_fmt(margins)}); lower amplitude or lengthen the duration")
    wp = cost.waypoints(z)
    traj = excitation_spline(robot, wp, duration, periods)
    times = traj.times
    poses = np.vstack([cost.x0] + [np.vstack([wp, cost.x0]) for _ in range(periods)])
    plan = CrossingPlan(robot=robot, trajectory=traj, waypoints=[Waypoint(float(t), x) for t, x in zip(times, poses)],
                        crossing_times=[], criterion_mode="none", q0=np.array(robot.q_ref, dtype=float))
    return ExcitationPlan(plan=plan, waypoints=wp, condition_number=c, initial_condition_number=c0,
                          margins=margins, evaluations=cost.evaluations, base=base, initial_feasible=feasible0)
