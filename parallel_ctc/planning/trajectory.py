"""Crossing plans and their sampling: waypoints, the planned platform trajectory, the tree states along it.

A :class:`CrossingPlan` is the planner's output (:func:`~parallel_ctc.planning.plan_crossing`):
the platform trajectory x(t) (a :class:`~parallel_ctc.planning.splines.SplineTrajectory`), its
waypoints and the robot. :meth:`CrossingPlan.sample` gives the desired tree states along it
(:class:`JointTrajectory`), and with them, for the planner's checks, the actuator efforts that
realise the plan exactly (:func:`_exact_effort`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..dynamics import wrenches
from ..geometry import continuation
from ..kinematics import analyze
from .criterion import CRITERION_STEP, _criterion_jet, _interval_around
from .rates import _state
from .splines import SplineTrajectory

__all__ = ["Waypoint", "JointTrajectory", "CrossingPlan", "MAX_DURATION", "MAX_WAYPOINTS", "CROSSING_WINDOW"]

#: longest trajectory accepted (s): 600 s is 600 000 control periods at 1 ms, about 15 min of simulation
MAX_DURATION = 600.0
#: most waypoints accepted in one trajectory
MAX_WAYPOINTS = 200


@dataclass(frozen=True)
class Waypoint:
    """A waypoint of a crossing trajectory: time (s), platform coordinates x (n,), kind.

    ``kind`` is ``"rest"`` (the default) or ``"cross"``; a rest waypoint on the Type-2 locus is
    refused by :func:`plan_crossing`. For a crossing, ``velocity`` (n,) may be given
    (default: optimised with the whole trajectory).
    """

    t: float
    x: np.ndarray
    kind: str = "rest"
    velocity: np.ndarray | None = None


@dataclass
class JointTrajectory:
    """The plan sampled at ``time`` (N,): platform coordinates x (N, n) and platform rates xd, xdd
    (N, n) in the robot's velocity coordinates (the time derivatives of x, except for a
    free-flyer: its LOCAL twist and the twist's derivative, see :func:`platform_rates`);
    tree q (N, nq), v, a (N, nv); actuated q_a, qd_a, qdd_a (N, n); delta (N,) and the
    criterion t_s^T w_p (N,) (N or N m)."""

    time: np.ndarray
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    q_a: np.ndarray
    qd_a: np.ndarray
    qdd_a: np.ndarray
    delta: np.ndarray
    criterion: np.ndarray


@dataclass
class CrossingPlan:
    """A planned crossing: the platform trajectory, its waypoints, and the robot it is for.

    ``info`` holds the planner's figures (crossing points and velocities, peak speed and
    acceleration, the straight-line bounds, the criterion at the crossings and its tolerance,
    the corridor deviation, the limit checks); see :func:`plan_crossing`.
    """

    robot: object
    trajectory: SplineTrajectory
    waypoints: list
    crossing_times: list
    criterion_mode: str
    q0: np.ndarray
    info: dict = field(default_factory=dict)
    #: the last sampling with efforts (times, JointTrajectory, efforts): the crossing-speed search and the limit
    #: check sample the same plan at the same times (:func:`_sample`)
    _last_sampling: tuple | None = field(default=None, init=False, repr=False, compare=False)

    def sample(self, times, data=None) -> JointTrajectory:
        """Desired tree states along the plan: IGM continuation + second-order kinematics (16).

        Smooth through the singularity (only [K_a K_d] is inverted, which stays regular at a
        Type-2 singularity).
        """
        return _sample(self, times, data)[0]

    def configuration_at(self, t, data=None):
        """The closed configuration q (nq,) of the plan at time t (IGM continuation from the start)."""
        data = data or self.robot.create_data()
        t0 = float(self.trajectory.times[0])
        tt = np.linspace(t0, float(t), max(2, int(40 * (float(t) - t0) / max(self.trajectory.duration, 1e-12)) + 2))
        X = self.trajectory.evaluate(tt, order=0)[:, 0, :]
        return continuation(self.robot, data, X, self.q0, kind="igm")[-1]

    def criterion_at(self, t, data=None, h=None):
        """Criterion phi = t_s^T w_p and its first two time derivatives at t: array (3,) (N or N m, /s, /s^2).

        phi depends on (x, xd, xdd), so phi' and phi'' on x up to its fourth derivative: they are
        computed from the plan's exact derivatives at t, along their Taylor polynomial, by central
        differences on 7 points of step ``h`` (s; default 1.5 x CRITERION_STEP of the shorter
        waypoint interval around t). t_s keeps the sign it has at t (its sign is a convention).
        """
        data = data or self.robot.create_data()
        if h is None:
            h = 1.5 * CRITERION_STEP * _interval_around(self.trajectory.times, t)
        q_t = self.configuration_at(t, data)
        ref = analyze(self.robot, data, q_t).t_s
        J = self.trajectory.evaluate(float(t), order=4)
        return _criterion_jet(self.robot, data, J[0], J[1:], q_t, ref, h, points=7)


def _sample(plan, times, data=None, efforts=False):
    """(JointTrajectory, efforts (N, n) or None): the plan at ``times``; with ``efforts`` also
    the actuator efforts that realise the plan exactly (:func:`_exact_effort`). The last sampling with
    efforts is kept on the plan and returned again for the same times (the planner's checks ask twice)."""
    robot = plan.robot
    data = data or robot.create_data()
    times = np.asarray(times, dtype=float)
    last = plan._last_sampling
    if efforts and last is not None and last[0].shape == times.shape and np.array_equal(last[0], times):
        return last[1], last[2]
    X = plan.trajectory.evaluate(times, order=2)
    Q = continuation(robot, data, X[:, 0, :], plan.q0, kind="igm")
    N = len(times)
    nv, n = robot.model.nv, robot.n
    V, A = np.zeros((N, nv)), np.zeros((N, nv))
    dl, cr = np.zeros(N), np.zeros(N)
    tau = np.zeros((N, n)) if efforts else None
    near = _near_crossing(plan, times) if efforts else None
    for k in range(N):
        V[k], A[k] = _state(robot, data, Q[k], *X[k])
        w = wrenches(robot, data, Q[k], V[k], A[k])
        kin = w.kin
        dl[k] = kin.delta
        cr[k] = float(kin.t_s @ w.w_p)
        if efforts:
            tau[k] = _exact_effort(w, near[k])
    js = JointTrajectory(
        time=times, x=X[:, 0].copy(), xd=V[:, robot.idx_x].copy(), xdd=A[:, robot.idx_x].copy(), q=Q, v=V, a=A,
        q_a=Q[:, robot.idx_qa].copy(), qd_a=V[:, robot.idx_a].copy(), qdd_a=A[:, robot.idx_a].copy(),
        delta=dl, criterion=cr,
    )
    if efforts:
        plan._last_sampling = (times.copy(), js, tau)
    return js, tau


#: half-width of the window around a crossing, as a fraction of the shorter waypoint interval around it,
#: where the planned efforts are the minimum-norm exact solution (13) instead of (6) (which is 0/0 there)
CROSSING_WINDOW = 0.01


def _near_crossing(plan, times):
    """(N,) bool: the samples within CROSSING_WINDOW of a crossing time."""
    near = np.zeros(len(times), dtype=bool)
    for tc in plan.crossing_times:
        near |= np.abs(times - tc) < CROSSING_WINDOW * _interval_around(plan.trajectory.times, tc)
    return near


def _exact_effort(w, at_crossing):
    """The actuator efforts (n,) that produce the tree motion of the wrenches ``w`` exactly.

    Away from a crossing, the dynamic model (6) tau = w_b + J_inv^-T w_p (as w_b - B^T A^-T w_p;
    near the Type-2 locus it grows as |t_s^T w_p| / |delta|: a plan that comes close to the locus
    with the criterion (9) unmet needs unbounded efforts). At a crossing (``at_crossing``), where (6)
    is 0/0, the minimum-norm exact solution (13) tau* = G w_b + J_inv^{T+} w_p (the pseudo-inverse
    without the smallest singular value, G its projector): the criterion holds there, so (13) is the
    limit of (6) along the plan.
    """
    kin = w.kin
    if not at_crossing:
        mu = np.linalg.lstsq(kin.A.T, w.w_p, rcond=None)[0] if kin.type2 else np.linalg.solve(kin.A.T, w.w_p)
        return w.w_b - kin.B.T @ mu
    U, s, Vt = np.linalg.svd(kin.J_inv.T)
    r = len(s) - 1
    Jp = (Vt[:r].T / s[:r]) @ U[:, :r].T
    G = Vt[:r].T @ Vt[:r]
    return G @ w.w_b + Jp @ w.w_p
