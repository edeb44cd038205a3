"""Planning of Type-2 crossing trajectories (section 4.2 and criterion (9)).

A crossing trajectory is a platform trajectory x(t) (n,) through waypoints, a clamped
B-spline of degree 7 with 16 knot intervals per waypoint interval
(:class:`~parallel_ctc.splines.SplineTrajectory`), whose control points minimise the
integral of the squared jerk (``objective="jerk"``, the default) or snap (``"snap"``) of
every coordinate (rotations weighted by the robot's characteristic length) under
constraints (a convex quadratic programme, solved with ProxQP; see
:mod:`parallel_ctc.splines` and docs/control.md):

- the waypoints: position at each waypoint time; a *rest* waypoint has zero velocity,
  acceleration, jerk and snap; a *crossing* waypoint sits on a Type-2 singularity (snapped
  onto it, see :func:`plan_crossing`) and its velocity is free (optimised with the rest)
  unless given;
- the crossing conditions, criterion (9) ``t_s^T w_p = 0`` and its first m = 2 time
  derivatives at every crossing (the paper's choice, so that the simplified model (21) stays
  exact around the singularity):

  - ``criterion="acceleration"``: xdd = x''' = x'''' = 0 at the crossing, i.e. w_p = 0 and its
    two derivatives where c_x = 0 (the paper's five-bar, a point-mass platform); linear;
  - ``criterion="wrench"``: where c_x is not zero (massive legs, gravity on the platform),
    phi = t_s^T w_p, phi' and phi'' vanish at the crossing. They are nonlinear functions of the
    jet (x, xd, xdd, x''', x'''') there, linearised around the current plan (finite
    differences) and solved by sequential quadratic programming;
  - ``criterion="auto"``: "wrench" when phi at the crossing of the acceleration-form plan
    exceeds 1e-9 N (or N m), "acceleration" otherwise;

- the corridor: along every segment between two waypoints the progress along the segment
  stays in [0, its length] (no overshoot of either end) and the distance across it below
  ``corridor`` times its length, so the motion cannot wander into other singular regions.

The planner then verifies its own output and raises
:class:`~parallel_ctc.errors.PlanningError` (an InvalidInputError) naming the violated
condition and by how much: the number of Type-2 crossings of the planned path (sign of
delta, sampled) equals the number of ``cross`` waypoints, each at its waypoint; the
criterion and its two derivatives at each crossing are below :data:`CRITERION_TOL` times
their scale; the motion is inside its corridor; and (``check_limits``) the actuated joint
positions and velocities stay within the URDF limits and the actuator efforts that realise
the plan exactly (the dynamic model (6), and the minimum-norm exact solution (13) at the
crossings) within the robot's actuator limits.

Efforts near the locus. (6) grows as |t_s^T w_p| / |delta| near a Type-2 singularity, so
meeting the criterion at the crossing instant is not enough: the platform must not linger
next to the locus with the criterion unmet. Where gravity acts along t_s (the 6-UPS) the
criterion fixes the platform's acceleration at the crossing whatever the duration, and the
least-jerk plan slows down next to the locus before crossing; when efforts are checked the
planner then raises the crossing velocities until the exact efforts fit
(:func:`_crossing_speed_search`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from .errors import ClosureError, InvalidInputError, ParallelCtcError, PlanningError
from .geometry import continuation, inverse_geometry
from .kinematics import analyze
from .splines import DEGREE, SplineTrajectory, basis, cost_matrix, knot_vector, solve_qp

__all__ = ["reference_instance", "Waypoint", "SplineTrajectory", "CrossingPlan", "plan_crossing", "paper_trajectory",
           "find_singularity_on_line", "JointTrajectory", "check_path_crossings", "path_delta", "UnplannedCrossingWarning",
           "platform_rates", "straight_line_bound", "CRITERION_TOL", "OBJECTIVES"]

#: longest trajectory accepted (s): 600 s is 600 000 control periods at 1 ms, about 15 min of simulation
MAX_DURATION = 600.0
#: most waypoints accepted in one trajectory
MAX_WAYPOINTS = 200
#: relative tolerance on the criterion at a crossing: |phi^(j)| <= CRITERION_TOL * F / tau^j, j = 0, 1, 2, with F
#: the largest platform wrench |w_p| along the plan (N, N m) and tau the shorter waypoint interval around the crossing (s)
CRITERION_TOL = 1e-6
#: the cost: integral of the squared derivative of this order of every coordinate
OBJECTIVES = {"jerk": 3, "snap": 4}
#: knot intervals per waypoint interval (fewer for long waypoint lists, so that the unknowns stay below MAX_UNKNOWNS)
KNOTS_PER_INTERVAL = 16
#: knot intervals per waypoint interval next to a crossing (the crossing conditions need a fast local change of
#: the acceleration where c_x is not zero)
KNOTS_NEAR_CROSSING = 32
#: longest knot interval (s) within FINE_HALF_WIDTH (s) of a crossing: the acceleration a crossing needs where
#: gravity acts along t_s (the 6-UPS: about 38 rad/s^2) must build up within the last tens of ms before the locus,
#: whatever the duration, without the motion backing off (:meth:`_Programme.progress_rows`)
KNOT_SPACING_NEAR_CROSSING = 0.02
FINE_HALF_WIDTH = 0.2
#: corridor samples per waypoint interval in the programme (the check uses 8 times as many)
CORRIDOR_SAMPLES = 48
#: tolerance of the corridor check, relative to the segment's length: the corridor rows are exact on the control
#: points (convex hull) except around a crossing, where they hold at samples (16 per knot interval)
CORRIDOR_TOL = 1e-4
#: samples per waypoint interval of the limit check (actuated positions, velocities, efforts)
LIMIT_SAMPLES = 80
#: the same in the waypoint intervals next to a crossing
LIMIT_SAMPLES_NEAR_CROSSING = 400
#: samples per segment of the delta-sign check of :func:`check_path_crossings`
PATH_SAMPLES = 60
#: most unknowns (control points x coordinates) of the programme
MAX_UNKNOWNS = 2400
_DEBUG = False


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


# ------------------------------------------------------------------------------ platform rates
def platform_rates(robot, x, xd, xdd):
    """Platform velocity and acceleration in the robot's velocity coordinates (v[idx_x], a[idx_x]).

    ``x``, ``xd``, ``xdd`` (n,) are the platform coordinates and their time derivatives. For
    1-DoF platform joints the rates are the derivatives themselves; for a free-flyer
    (x, y, z, roll, pitch, yaw) they are Pinocchio's LOCAL twist (R^T p', omega = J_rpy(rpy) rpy')
    and its time derivative (R^T p'' - omega x R^T p', J_rpy rpy'' + J_rpy' rpy').
    Returns two (n,) arrays.
    """
    x, xd, xdd = (np.asarray(a, dtype=float) for a in (x, xd, xdd))
    if not robot.free_flyer:
        return xd, xdd
    import pinocchio as pin

    v = np.empty(robot.n)
    a = np.empty(robot.n)
    k = 0
    for i in robot.platform_joint_ids:
        j = robot.model.joints[i]
        if j.shortname() == "JointModelFreeFlyer":
            rpy, rpyd, rpydd = x[k + 3:k + 6], xd[k + 3:k + 6], xdd[k + 3:k + 6]
            R = pin.rpy.rpyToMatrix(*rpy)
            J = pin.rpy.computeRpyJacobian(rpy, pin.LOCAL)
            Jd = pin.rpy.computeRpyJacobianTimeDerivative(rpy, rpyd, pin.LOCAL)
            lin = R.T @ xd[k:k + 3]
            om = J @ rpyd
            v[k:k + 3], v[k + 3:k + 6] = lin, om
            a[k:k + 3] = R.T @ xdd[k:k + 3] - np.cross(om, lin)
            a[k + 3:k + 6] = J @ rpydd + Jd @ rpyd
            k += 6
        else:
            v[k:k + j.nv], a[k:k + j.nv] = xd[k:k + j.nv], xdd[k:k + j.nv]
            k += j.nv
    return v, a


# ------------------------------------------------------------------------------ singular points
def find_singularity_on_line(robot, data, x_near, direction, *, span=0.02, q_guess=None, samples=41):
    """The Type-2 point on the line x_near + s * direction closest to x_near (root of delta).

    Samples delta at ``samples`` points of s in [-span, span] (units of x), walking outwards
    from s = 0 by IGM continuation (so the working mode of ``q_guess`` is kept); samples out
    of reach are skipped (a sign change is only accepted between two reachable neighbours),
    and the bracket nearest to s = 0 is refined by bisection. Raises
    :class:`~parallel_ctc.errors.PlanningError` when no sign change is found.
    """
    d = np.asarray(direction, dtype=float)
    nd = float(np.linalg.norm(d))
    if not nd > 0 or not np.isfinite(nd):
        raise InvalidInputError(f"direction must be a nonzero finite vector, got {_fmt(direction)}")
    d = d / nd
    x0 = np.asarray(x_near, dtype=float)
    samples = max(3, int(samples) | 1)
    ss = np.linspace(-span, span, samples)
    mid = samples // 2
    vals = np.full(samples, np.nan)
    qs = [None] * samples

    def solve(s, guess):
        try:
            q = inverse_geometry(robot, data, x0 + s * d, guess)
            return q, analyze(robot, data, q).delta
        except ParallelCtcError:
            return None, math.nan

    start = q_guess
    q_mid, vals[mid] = solve(0.0, start)
    qs[mid] = q_mid
    for step in (1, -1):  # outwards from s = 0, each side from the last reachable sample
        guess = q_mid if q_mid is not None else start
        for i in range(mid + step, samples if step > 0 else -1, step):
            q, vals[i] = solve(ss[i], guess)
            qs[i] = q
            if q is not None:
                guess = q
    ok = np.isfinite(vals)
    pair = ok[:-1] & ok[1:] & (np.sign(vals[:-1]) * np.sign(vals[1:]) <= 0)
    idx = np.flatnonzero(pair)
    if len(idx) == 0:
        reach = f"{int(ok.sum())} of {samples} samples reachable"
        raise PlanningError(f"no Type-2 singularity within {span:g} of {_fmt(x0)} along {_fmt(d)} ({reach}): delta keeps "
                            "its sign there; put the 'cross' waypoint nearer the singular locus", limit="crossings")
    k = idx[np.argmin(np.minimum(np.abs(ss[idx]), np.abs(ss[idx + 1])))]
    a, b = ss[k], ss[k + 1]
    fa, qa = vals[k], qs[k]
    if fa == 0.0:
        return x0 + a * d
    if vals[k + 1] == 0.0:
        return x0 + b * d
    for _ in range(60):
        m = 0.5 * (a + b)
        qm, fm = solve(m, qa)
        if qm is None:
            break
        if fm == 0.0:
            a = b = m
            break
        if np.sign(fm) == np.sign(fa):
            a, fa, qa = m, fm, qm
        else:
            b = m
    return x0 + 0.5 * (a + b) * d


# ------------------------------------------------------------------------------ sampled plan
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
        return continuation(self.robot, X, self.q0, kind="igm", data=data)[-1]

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


def _interval_around(T, t):
    """The shorter waypoint interval adjacent to t (the one containing t if t is not a waypoint), s."""
    T = np.asarray(T, dtype=float)
    k = int(np.clip(np.searchsorted(T, t, side="right") - 1, 0, len(T) - 2))
    lens = [T[k + 1] - T[k]]
    if abs(t - T[k]) < 1e-12 and k > 0:
        lens.append(T[k] - T[k - 1])
    if abs(t - T[k + 1]) < 1e-12 and k + 2 < len(T):
        lens.append(T[k + 2] - T[k + 1])
    return float(min(lens))


def _state(robot, data, q, x, xd, xdd):
    from .dynamics import state_from_platform

    vx, ax = platform_rates(robot, x, xd, xdd)
    return state_from_platform(robot, data, q, vx, ax)


def _criterion_samples(robot, data, jets, q_guess, t_ref, start=0):
    """phi = t_s^T w_p (sign of t_s aligned with ``t_ref``) at the coordinate jets (m, 3, n):
    IGM continuation outwards from sample ``start`` (solved from ``q_guess``)."""
    from .dynamics import wrenches

    m = len(jets)
    out = np.empty(m)
    qs = [None] * m

    def one(i, guess):
        q = inverse_geometry(robot, data, jets[i, 0], guess, tol=1e-13)
        v, a = _state(robot, data, q, *jets[i])
        w = wrenches(robot, data, q, v, a)
        ts = w.kin.t_s if float(w.kin.t_s @ t_ref) >= 0 else -w.kin.t_s
        out[i] = float(ts @ w.w_p)
        qs[i] = q

    one(start, q_guess)
    for rng in (range(start + 1, m), range(start - 1, -1, -1)):
        g = qs[start]
        for i in rng:
            one(i, g)
            g = qs[i]
    return out


def _sample(plan, times, data=None, efforts=False):
    """(JointTrajectory, efforts (N, n) or None): the plan at ``times``; with ``efforts`` also
    the actuator efforts that realise the plan exactly (:func:`_exact_effort`)."""
    from .dynamics import wrenches

    robot = plan.robot
    data = data or robot.create_data()
    times = np.asarray(times, dtype=float)
    X = plan.trajectory.evaluate(times, order=2)
    Q = continuation(robot, X[:, 0, :], plan.q0, kind="igm", data=data)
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


# ------------------------------------------------------------------------------ the programme
class _Programme:
    """The quadratic programme of a plan: knots, cost, rows of the waypoint conditions, corridor."""

    def __init__(self, robot, wps, objective, corridor):
        self.robot, self.wps = robot, wps
        self.n = n = robot.n
        self.times = np.array([w.t for w in wps])
        self.X = np.array([w.x for w in wps], dtype=float)
        self.kinds = [w.kind for w in wps]
        L = float(robot.characteristic_length)
        self.scale = np.where(np.asarray(robot.platform_is_rotation, dtype=bool), L, 1.0)
        n_int = len(wps) - 1
        near = [self.kinds[k] == "cross" or self.kinds[k + 1] == "cross" for k in range(n_int)]
        want = np.array([KNOTS_NEAR_CROSSING if c else KNOTS_PER_INTERVAL for c in near], dtype=float)
        budget = (MAX_UNKNOWNS / n - DEGREE)
        if want.sum() > budget:  # long waypoint lists: fewer knots, at least 4 per interval
            want = want * budget / want.sum()
        per = [int(max(4, math.floor(w))) for w in want]
        self.per = per
        # a crossing in the middle of a knot interval: x is a polynomial around it, so phi is smooth there
        crossings = [i for i, k in enumerate(self.kinds) if k == "cross"]
        self.knots = knot_vector(self.times, per, centred=crossings,
                                 fine=[(i, FINE_HALF_WIDTH, KNOT_SPACING_NEAR_CROSSING) for i in crossings])
        self.nb = nb = len(self.knots) - DEGREE - 1
        Q = cost_matrix(self.knots, OBJECTIVES[objective])
        self.H = np.kron(np.diag(self.scale**2), Q)
        self.H /= max(float(np.abs(self.H).max()), 1e-300)
        self.nz = n * nb
        self.blocks = [np.arange(j * nb, (j + 1) * nb) for j in range(n)]  # z: the control points coordinate by coordinate
        self.corridor = corridor
        self._polys = [self._polytope(k) for k in range(n_int)]
        #: segments that stay at one point (a dwell between two rest waypoints)
        self._dwells = [k for k in range(n_int) if np.all(self.X[k] == self.X[k + 1])]

    # rows -----------------------------------------------------------------
    def jet_rows(self, t, orders):
        """Rows (len(orders) * n, nz) giving the derivatives ``orders`` of every coordinate at t."""
        rows = np.zeros((len(orders) * self.n, self.nz))
        for i, d in enumerate(orders):
            b = basis(self.knots, [t], d)[0]
            for j in range(self.n):
                rows[i * self.n + j, j * self.nb:(j + 1) * self.nb] = b
        return rows

    def equalities(self, crossing_rows=True):
        """Positions at the waypoints, rest conditions, given crossing velocities and (with
        ``crossing_rows``) the acceleration form of the crossing conditions."""
        A, b = [], []
        for w in self.wps:
            A.append(self.jet_rows(w.t, [0]))
            b.append(np.asarray(w.x, dtype=float))
            if w.kind == "rest":
                A.append(self.jet_rows(w.t, [1, 2, 3, 4]))
                b.append(np.zeros(4 * self.n))
            else:
                if w.velocity is not None:
                    A.append(self.jet_rows(w.t, [1]))
                    b.append(np.asarray(w.velocity, dtype=float))
                if crossing_rows:
                    A.append(self.jet_rows(w.t, [2, 3, 4]))
                    b.append(np.zeros(3 * self.n))
        for k in self._dwells:  # a rest between two rest waypoints at one point: every control point there at it
            for i in range(self.nb):
                if self.knots[i] < self.times[k + 1] and self.knots[i + DEGREE + 1] > self.times[k]:
                    for j in range(self.n):
                        row = np.zeros(self.nz)
                        row[j * self.nb + i] = 1.0
                        A.append(row[None, :])
                        b.append(self.X[k, j:j + 1])
        return np.vstack(A), np.concatenate(b)

    def _polytope(self, k):
        """Corridor of segment k as rows (vec (n,), lo, hi) on the scaled coordinates S x."""
        a, b = self.scale * self.X[k], self.scale * self.X[k + 1]
        L = float(np.linalg.norm(b - a))
        if L <= 1e-12 * max(1.0, float(np.abs(a).max())):
            w = 1e-6 * max(self._path_scale(), 1e-9)
            return [(e, float(e @ a) - w, float(e @ a) + w) for e in np.eye(self.n)]
        u = (b - a) / L
        U = np.linalg.svd(u[:, None])[0][:, 1:]
        w = self.corridor * L
        return [(u, float(u @ a), float(u @ a) + L)] + [(U[:, i], float(U[:, i] @ a) - w, float(U[:, i] @ a) + w)
                                                        for i in range(self.n - 1)]

    def _path_scale(self):
        d = np.diff(self.scale * self.X, axis=0)
        return float(np.linalg.norm(d, axis=1).sum())

    def _rows_for(self, B0, poly):
        C, lo, hi = [], [], []
        for vec, l, h in poly:
            M = np.zeros((len(B0), self.nz))
            for j in range(self.n):
                if vec[j] != 0.0:
                    M[:, j * self.nb:(j + 1) * self.nb] = (vec[j] * self.scale[j]) * B0
            C.append(M)
            lo.append(np.full(len(B0), l))
            hi.append(np.full(len(B0), h))
        return C, lo, hi

    def inequalities(self):
        """The corridor: sampled rows in every interval, and rows on the control points whose
        support lies in one interval or straddles a rest waypoint (exact by the convex-hull
        property of B-splines)."""
        C, lo, hi = [], [], []
        T = self.times
        for k in range(len(T) - 1):
            if k in self._dwells:
                continue
            ts = np.linspace(T[k], T[k + 1], max(CORRIDOR_SAMPLES, 4 * self.per[k]) + 1)[1:-1]
            # where the along-track rows are sampled only (the supports of the control points that straddle a
            # crossing), 16 samples per knot interval
            for j in (k, k + 1):
                if self.kinds[j] == "cross":
                    brk = np.unique(self.knots)
                    i = int(np.searchsorted(brk, T[j]))
                    a, b = brk[max(i - DEGREE - 1, 0)], brk[min(i + DEGREE, len(brk) - 1)]
                    a, b = max(a, T[k]), min(b, T[k + 1])
                    if b > a:
                        ts = np.concatenate([ts, np.linspace(a, b, 16 * (DEGREE + 1) + 1)[1:-1]])
            ts = np.unique(ts)
            c, l, h = self._rows_for(basis(self.knots, ts, 0), self._polys[k])
            C += c
            lo += l
            hi += h
        for i in range(self.nb):
            s0, s1 = self.knots[i], self.knots[i + DEGREE + 1]
            inner = [k for k in range(1, len(T) - 1) if s0 < T[k] < s1]
            e = np.zeros((1, self.nb))
            e[0, i] = 1.0
            straddles = any(self.kinds[k] == "cross" for k in inner)
            for k in range(len(T) - 1):
                if T[k] < s1 and T[k + 1] > s0 and k not in self._dwells:
                    poly = self._polys[k]
                    if straddles:
                        # the along-track rows of the two sides of a crossing meet only at the crossing point:
                        # only the across rows, and only where both sides share them (a straight path)
                        if not self._straight_through(inner):
                            continue
                        poly = poly[1:]
                    c, l, h = self._rows_for(e, poly)
                    C += c
                    lo += l
                    hi += h
        if not C:
            return np.zeros((0, self.nz)), np.zeros(0), np.zeros(0)
        return np.vstack(C), np.concatenate(lo), np.concatenate(hi)

    def progress_rows(self, samples=None):
        """Monotonic progress on the segments next to a crossing: 0 <= u^T S xd(t) (u the segment's
        direction in scaled coordinates S x) at ``samples`` (default 4 CORRIDOR_SAMPLES) times inside
        each such segment, as rows (C, lo, hi) on z: the motion may slow down but never back off
        from the locus and come at it again."""
        samples = samples or 4 * CORRIDOR_SAMPLES
        C, lo, hi = [], [], []
        T = self.times
        for k in range(len(T) - 1):
            if k in self._dwells or not (self.kinds[k] == "cross" or self.kinds[k + 1] == "cross"):
                continue
            poly = self._polys[k]
            if len(poly) != self.n:  # a segment of zero length
                continue
            ts = np.linspace(T[k], T[k + 1], samples + 1)[1:-1]
            c, _, _ = self._rows_for(basis(self.knots, ts, 1), poly[:1])
            C += c
            lo.append(np.zeros(len(ts)))
            # an upper bound that never binds (ProxQP and the LP take finite bounds): 100 times the mean speed
            hi.append(np.full(len(ts), 100.0 * (poly[0][2] - poly[0][1]) / (T[k + 1] - T[k])))
        if not C:
            return np.zeros((0, self.nz)), np.zeros(0), np.zeros(0)
        return np.vstack(C), np.concatenate(lo), np.concatenate(hi)

    def band_rows(self, idx, velocities, bands, samples=40):
        """Progress at least BAND_SPEED times the crossing speed while the motion is in the switching band
        around each crossing waypoint of index in ``idx``: u^T S xd(t) >= BAND_SPEED u^T S v_c for t within
        (band length) / (u^T S v_c) of the crossing on each side (``bands``: (before, after) lengths,
        scaled units), u the direction of the segment; rows (C, lo, hi) on z."""
        C, lo, hi = [], [], []
        for i, v, (b_in, b_out) in zip(idx, velocities, bands):
            tc = self.times[i]
            for k, length, sign in ((i - 1, b_in, -1.0), (i, b_out, 1.0)):
                poly = self._polys[k]
                if len(poly) != self.n:
                    continue
                speed = float(poly[0][0] @ (self.scale * v))
                if speed <= 0.0:
                    continue
                span = min(length / speed, self.times[k + 1] - self.times[k])
                ts = tc + sign * np.linspace(0.0, span, samples + 1)[1:]
                c, _, _ = self._rows_for(basis(self.knots, ts, 1), poly[:1])
                C += c
                lo.append(np.full(len(ts), BAND_SPEED * speed))
                hi.append(np.full(len(ts), 100.0 * speed))
        if not C:
            return np.zeros((0, self.nz)), np.zeros(0), np.zeros(0)
        return np.vstack(C), np.concatenate(lo), np.concatenate(hi)

    def _straight_through(self, inner):
        """Whether the path is straight (the two segments collinear, same direction) through every
        crossing waypoint of index in ``inner``."""
        for k in inner:
            if self.kinds[k] != "cross":
                continue
            u1 = self._polys[k - 1][0][0]
            u2 = self._polys[k][0][0]
            if len(self._polys[k - 1]) != self.n or len(self._polys[k]) != self.n or float(u1 @ u2) < 1 - 1e-9:
                return False
        return True

    def trajectory(self, z):
        return SplineTrajectory(self.times, self.knots, z.reshape(self.n, self.nb).T)

    def corridor_deviation(self, traj, samples=8 * CORRIDOR_SAMPLES):
        """Largest corridor violation along ``traj`` (scaled units, >= 0 inside) and where:
        (excess, time, segment index, allowed width)."""
        worst = (0.0, float(self.times[0]), 0, 0.0)
        for k in range(len(self.times) - 1):
            ts = np.linspace(self.times[k], self.times[k + 1], samples + 1)
            Y = traj.evaluate(ts, order=0)[:, 0, :] * self.scale
            for vec, l, h in self._polys[k]:
                p = Y @ vec
                ex = np.maximum(l - p, p - h)
                i = int(np.argmax(ex))
                if ex[i] > worst[0]:
                    worst = (float(ex[i]), float(ts[i]), k, float(h - l))
        return worst


def _criterion_jet(robot, data, x_c, jet, q_c, t_ref, h, points=5):
    """(phi, phi', phi'') at a point from the jet (xd, xdd, jerk, snap) (4, n) of x there.

    phi = t_s^T w_p depends on (x, xd, xdd), so phi' and phi'' depend on x up to its fourth
    derivative only: any motion with this jet has the same three values. They are taken along the
    jet's Taylor polynomial (degree 4), by central differences of step h (s) on ``points`` = 5 or
    7 samples (the derivatives at 0 of the interpolating polynomial).
    """
    m = points // 2
    taus = h * np.arange(-m, m + 1)
    jets = np.empty((len(taus), 3, len(x_c)))
    for i, tau in enumerate(taus):
        p = [tau, tau**2 / 2, tau**3 / 6, tau**4 / 24]
        jets[i, 0] = x_c + sum(c * jet[k] for k, c in enumerate(p))
        jets[i, 1] = jet[0] + tau * jet[1] + p[1] * jet[2] + p[2] * jet[3]
        jets[i, 2] = jet[1] + tau * jet[2] + p[1] * jet[3]
    f = _criterion_samples(robot, data, jets, q_c, t_ref, start=m)
    c = np.polynomial.polynomial.polyfit(np.arange(-m, m + 1), f, 2 * m)
    return np.array([f[m], c[1] / h, 2.0 * c[2] / h**2])


#: step of the differences in time of the criterion: this fraction of the waypoint interval around the crossing
#: (the planner's; the check of :meth:`CrossingPlan.criterion_at` uses 1.5 times it on 7 points)
CRITERION_STEP = 1e-3


# ------------------------------------------------------------------------------ the planner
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

    ``info``: crossing points and velocities, ``peak_speed``, ``peak_acceleration`` (norms over
    the coordinates, robot units), ``straight_line_bound`` (see :func:`straight_line_bound`),
    ``criterion_at_crossings`` and ``criterion_tolerance`` ((3,) per crossing), ``locus_crossings``,
    ``corridor_deviation``, ``limits`` (per limit: worst value, bound, time, joint).
    """
    from .validation import bounded_repr, check_in_range, check_number, check_vector

    if objective not in OBJECTIVES:
        raise InvalidInputError(f"objective must be one of {', '.join(OBJECTIVES)}, got {bounded_repr(objective)}")
    if criterion not in ("auto", "acceleration", "wrench"):
        raise InvalidInputError(f"criterion must be 'auto', 'acceleration' or 'wrench', got {bounded_repr(criterion)}")
    corridor = check_in_range("corridor", corridor, 0.0, 10.0, lo_open=True,
                              fix="a half-width as a fraction of each segment's length, e.g. 0.1")
    _checked(check_limits)

    data = data or robot.create_data()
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
    q_start = inverse_geometry(robot, data, wps[0].x, q0)
    if snap_to_singularity:
        wps = _snap(robot, data, wps, q_start)
    n_cross = sum(w.kind == "cross" for w in wps)
    prog = _Programme(robot, wps, objective, corridor)
    A, b = prog.equalities(crossing_rows=True)
    C, lo, hi = prog.inequalities()
    z = solve_qp(prog.H, None, A, b, C, lo, hi, blocks=prog.blocks, what="the acceleration-form plan")
    crossing_times = [w.t for w in wps if w.kind == "cross"]
    plan = CrossingPlan(robot, prog.trajectory(z), wps, crossing_times, "acceleration", q_start)
    check_path_crossings(plan, data, allow_unplanned=allow_unplanned_crossings)
    mode = "acceleration"
    if n_cross and criterion != "acceleration":
        phis = [plan.criterion_at(t, data)[0] for t in crossing_times]
        if criterion == "wrench" or max(abs(p) for p in phis) > 1e-9:
            mode = "wrench"
            z = _solve_wrench(robot, data, prog, plan, z, C, lo, hi)
            plan = CrossingPlan(robot, prog.trajectory(z), wps, crossing_times, "wrench", q_start)
    if "effort" in _checked(check_limits) and robot.actuator_limits is not None and n_cross:
        plan, search = _crossing_speed_search(robot, data, prog, plan, C, lo, hi, mode)
        plan.info = {"crossing_speed_search": search} if search else {}
    return _verify(plan, prog, data, allow_unplanned_crossings, check_limits, mode)


def _checked(check_limits):
    """The set of limit names ``check_limits`` (True, False or names of LIMITS) asks to check."""
    from .validation import bounded_repr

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
    C0, lo0, hi0 = np.vstack([C, Cp]), np.concatenate([lo, lp]), np.concatenate([hi, hp])
    base = []
    for c, t in enumerate(plan.crossing_times):
        v = plan.trajectory.evaluate(t, 1)[1]
        if float(np.linalg.norm(prog.scale * v)) < 1e-9:  # at rest on the locus: along the path, at its mean speed
            i = idx[c]
            d = prog.X[i + 1] - prog.X[i - 1]
            v = d / (prog.times[i + 1] - prog.times[i - 1])
        base.append(v)
    tried = [{"factor": 1.0, "effort_ratio": r0, "locus_crossings": c0}]
    bands = [_band_extent(robot, data, prog, plan, i, t) for i, t in zip(idx, plan.crossing_times)]

    def attempt(f):
        vel = [np.asarray(w.velocity, dtype=float) if w.velocity is not None else f * b for w, b in zip(cross, base)]
        Cb, lb, hb = prog.band_rows(idx, vel, bands)
        C, lo, hi = np.vstack([C0, Cb]), np.concatenate([lo0, lb]), np.concatenate([hi0, hb])
        try:
            zf = _solve_with_velocities(robot, data, prog, plan, C, lo, hi, mode, vel)
        except PlanningError:
            tried.append({"factor": f, "effort_ratio": None, "locus_crossings": None})
            return None, math.inf
        p = CrossingPlan(robot, prog.trajectory(zf), plan.waypoints, plan.crossing_times, plan.criterion_mode, plan.q0)
        ex, _, _, tol = _corridor_excess(prog, p)
        if ex > tol:  # the corridor holds at samples only around a crossing: a faster one may pass between them
            tried.append({"factor": f, "effort_ratio": None, "locus_crossings": None, "corridor_excess": ex})
            return None, math.inf
        try:
            r, c, _ = _effort_figures(p, data)
        except ParallelCtcError:  # the faster plan leaves the reachable workspace
            tried.append({"factor": f, "effort_ratio": None, "locus_crossings": None})
            return None, math.inf
        tried.append({"factor": f, "effort_ratio": r, "locus_crossings": c})
        return p, (r if c == n_cross else math.inf)

    best, best_r, best_f = plan, (r0 if c0 == n_cross else math.inf), 1.0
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
    record = {"factor": best_f, "effort_ratio": best_r, "tried": tried}
    if best_r < math.inf:
        vel = [best.trajectory.evaluate(t, 1)[1] for t in best.crossing_times]
        Cb, lb, hb = prog.band_rows(idx, vel, bands)
        best, record["refined"], entry = _effort_refine(robot, data, prog, best, np.vstack([C0, Cb]),
                                                        np.concatenate([lo0, lb]), np.concatenate([hi0, hb]), mode, vel)
        record["effort_ratio"] = entry.get("effort_ratio", best_r)
        record["band_ratio"] = entry.get("band_ratio")
    return best, record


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
            rows.append(prog.jet_rows(w.t, [1]))
            rhs.append(v)
    return solve_qp(prog.H, None, np.vstack(rows), np.concatenate(rhs), C, lo, hi, blocks=prog.blocks,
                    what="the plan with its crossing velocities fixed")


#: inside the controller's switching band around a crossing (|delta| < alpha eps), the faster plans of the
#: crossing-speed search progress at least this fraction of their crossing speed (:meth:`_Programme.band_rows`)
BAND_SPEED = 0.5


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
    from .dynamics import wrenches

    robot = plan.robot
    n = robot.n
    lim = np.asarray(robot.actuator_limits, dtype=float)
    X = plan.trajectory.evaluate(times, order=2)
    Q = continuation(robot, X[:, 0, :], plan.q0, kind="igm", data=data)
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
        C.append(P @ prog.jet_rows(float(times[k]), [2]))
        lo.append(-EFFORT_TARGET * lim - off)
        hi.append(EFFORT_TARGET * lim - off)
    if not C:
        return np.zeros((0, prog.nz)), np.zeros(0), np.zeros(0)
    return np.vstack(C), np.concatenate(lo), np.concatenate(hi)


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
    from .dynamics import sigma_function, wrenches

    robot = plan.robot
    n = robot.n
    lim = np.asarray(robot.actuator_limits, dtype=float)
    X = plan.trajectory.evaluate(times, order=2)
    Q = continuation(robot, X[:, 0, :], plan.q0, kind="igm", data=data)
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
        C.append(g @ prog.jet_rows(float(times[k]), [2]))
        lo.append(d0 - g @ X[k, 2])  # the offset of the affine d
        hi.append(unit)
    if not C:
        return (np.zeros((0, prog.nz)), np.zeros(0), np.zeros(0)), ratio
    target = BAND_EFFORT if target is None else target
    off, unit = np.array(lo), np.array(hi)
    return (np.vstack(C), -target * unit - off, target * unit - off), ratio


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
        if len(Cb):  # rows at target 1 rescaled to the target of this step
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
        Ca, la, ha = np.vstack([C, Ce, Cb]), np.concatenate([lo, le, lb]), np.concatenate([hi, he, hb])
        try:
            z = _solve_with_velocities(robot, data, prog, plan, Ca, la, ha, mode, vel)
        except PlanningError as exc:
            log.append({"iteration": it + 1, "error": str(exc)[:200]})
            break
        plan = CrossingPlan(robot, prog.trajectory(z), plan.waypoints, plan.crossing_times, plan.criterion_mode,
                            plan.q0)
    return best, log, best_entry


def _snap(robot, data, wps, q_start):
    """Each crossing waypoint moved onto the nearest Type-2 point along the line joining its neighbours."""
    new = []
    for k, w in enumerate(wps):
        if w.kind == "cross":
            direction = np.asarray(wps[k + 1].x) - np.asarray(wps[k - 1].x)
            if np.linalg.norm(direction) == 0:
                direction = np.asarray(w.x) - np.asarray(wps[k - 1].x)
            if np.linalg.norm(direction) == 0:
                raise InvalidInputError(f"waypoint #{k + 1} (cross, t = {w.t:g} s) is at the same point as its "
                                        "neighbours: a crossing needs a motion through it")
            path = np.array([np.asarray(v.x) for v in wps[:k]] + [np.asarray(w.x)])
            dense = np.vstack([np.linspace(path[i], path[i + 1], 15) for i in range(len(path) - 1)])
            q_near = continuation(robot, dense, q_start, kind="igm", data=data)[-1]
            try:
                xs = find_singularity_on_line(robot, data, w.x, direction, q_guess=q_near)
            except PlanningError as exc:
                raise PlanningError(f"waypoint #{k + 1} (cross, t = {w.t:g} s, x = {_fmt(w.x)}): {exc}",
                                    limit="crossings") from None
            _check_between(k, wps, xs)
            w = Waypoint(w.t, xs, "cross", w.velocity)
        new.append(w)
    return new


def _wrench_scale(plan, data, per=20):
    """F: the largest |w_p| (N, N m) along the plan (``per`` samples per waypoint interval)."""
    from .dynamics import wrenches

    T = plan.trajectory.times
    ts = np.unique(np.concatenate([np.linspace(T[k], T[k + 1], per) for k in range(len(T) - 1)]))
    js = plan.sample(ts, data)
    F = 0.0
    for k in range(len(ts)):
        F = max(F, float(np.linalg.norm(wrenches(plan.robot, data, js.q[k], js.v[k], js.a[k]).w_p)))
    return max(F, 1e-12)


def _criterion_tolerance(plan, F, t):
    tau = _interval_around(plan.trajectory.times, t)
    return CRITERION_TOL * F / tau ** np.arange(3)


def _phi0(robot, data, x_c, jet, q_c, t_ref):
    """phi = t_s^T w_p at the crossing itself (q_c closed at x_c) for the jet (xd, xdd, ...) (>= 2, n)."""
    from .dynamics import wrenches

    v, a = _state(robot, data, q_c, x_c, jet[0], jet[1])
    w = wrenches(robot, data, q_c, v, a)
    ts = w.kin.t_s if float(w.kin.t_s @ t_ref) >= 0 else -w.kin.t_s
    return float(ts @ w.w_p)


def _crossing_jet(robot, data, x_c, v, q_c, t_ref, h, scale, u, corridor):
    """The acceleration, jerk and snap (3, n) at a crossing with velocity ``v`` that make phi, phi' and
    phi'' vanish (wrench form), each along d = S^-1 P S^-1 M^T t_s, with S the coordinate weights of
    the cost and P = u u^T + c^2 (I - u u^T) (u the unit direction of the path through the crossing in
    scaled coordinates, c the corridor): the least-cost direction in a metric where moving across the
    path costs 1 / c^2 times more than along it (the corridor is c times the length wide).

    phi is affine in xdd at fixed (x, xd), phi' in the jerk at fixed (x, xd, xdd), phi'' in the snap
    at fixed lower derivatives, all with the coefficient M^T t_s = dphi / dxdd: three one-dimensional
    solves in turn give the jet (a second pass removes what the finite differences in time of phi'
    and phi'' see of the higher derivatives). d is the least-cost direction for phi = 0 in the
    metric of the cost.
    """
    n = len(x_c)
    jet = np.zeros((4, n))
    jet[0] = v
    f0 = _phi0(robot, data, x_c, jet, q_c, t_ref)
    grad = np.empty(n)
    for j in range(n):  # exact: phi is affine in xdd
        jp = jet.copy()
        jp[1, j] = 1.0
        grad[j] = _phi0(robot, data, x_c, jp, q_c, t_ref) - f0
    g_s = grad / scale
    P = np.outer(u, u) + corridor**2 * (np.eye(n) - np.outer(u, u))
    d = (P @ g_s) / scale
    gd = float(grad @ d)
    if not gd > 0:
        raise PlanningError("the criterion (9) does not depend on the platform acceleration at this crossing "
                            "(M^T t_s = 0): the motion cannot make it vanish", limit="criterion")
    d = d / math.sqrt(gd)
    for _ in range(2):
        for k in (1, 2, 3):  # xdd for phi, the jerk for phi', the snap for phi''
            phi = _criterion_jet(robot, data, x_c, jet, q_c, t_ref, h)[k - 1]
            jp = jet.copy()
            jp[k] += d
            slope = _criterion_jet(robot, data, x_c, jp, q_c, t_ref, h)[k - 1] - phi
            if slope == 0.0:
                raise PlanningError("the criterion (9) at a crossing does not respond to the motion", limit="criterion")
            jet[k] -= (phi / slope) * d
    return jet[1:]


def _solve_wrench(robot, data, prog, plan, z, C, lo, hi, max_iter=8, velocities=None):
    """The wrench form: at each crossing the jet that zeroes phi, phi', phi'' for the current crossing
    velocity (:func:`_crossing_jet`), the programme solved with that jet fixed and the velocity free,
    repeated until the crossing velocities settle; then once more with the velocities fixed at
    their last value, so that the jet and the velocity at each crossing are consistent. With
    ``velocities`` (one (n,) per crossing), the programme with those crossing velocities and their jets."""
    A0, b0 = prog.equalities(crossing_rows=False)
    cross = [w for w in prog.wps if w.kind == "cross"]
    E = [prog.jet_rows(w.t, [1]) for w in cross]
    R = [prog.jet_rows(w.t, [2, 3, 4]) for w in cross]
    qc = [plan.configuration_at(w.t, data) for w in cross]
    ref = [analyze(robot, data, q).t_s for q in qc]
    hs = [CRITERION_STEP * _interval_around(prog.times, w.t) for w in cross]
    vscale = max(prog._path_scale(), 1e-9) / max(prog.times[-1] - prog.times[0], 1e-9)
    idx = [i for i, w in enumerate(prog.wps) if w.kind == "cross"]
    us = []
    for i in idx:  # direction of the path through the crossing (scaled), from its neighbours
        dd = prog.scale * (prog.X[i + 1] - prog.X[i - 1])
        us.append(dd / max(float(np.linalg.norm(dd)), 1e-300))

    def solve(vel, fix_velocity):
        rows, rhs = [A0], [b0]
        for c, w in enumerate(cross):
            jet = _crossing_jet(robot, data, np.asarray(w.x), vel[c], qc[c], ref[c], hs[c], prog.scale, us[c],
                                prog.corridor)
            rows.append(R[c])
            rhs.append(jet.ravel())
            if fix_velocity and w.velocity is None:
                rows.append(E[c])
                rhs.append(vel[c])
        return solve_qp(prog.H, None, np.vstack(rows), np.concatenate(rhs), C, lo, hi, blocks=prog.blocks,
                        what="the wrench-form plan (criterion (9) and its derivatives at the crossings)")

    if velocities is not None:
        return solve([np.asarray(v, dtype=float) for v in velocities], True)
    vel = [E[c] @ z for c in range(len(cross))]
    for _ in range(max_iter):
        z = solve(vel, False)
        new = [E[c] @ z for c in range(len(cross))]
        change = max(float(np.max(np.abs((a - b) * prog.scale))) for a, b in zip(new, vel))
        vel = new
        if _DEBUG:
            print("wrench iteration: velocity change", change, [np.round(v, 6).tolist() for v in vel])
        if change < 1e-6 * vscale:
            break
    return solve(vel, True)


def _verify(plan, prog, data, allow_unplanned, check_limits, mode):
    """The planner's checks of its own output (see plan_crossing); fills ``plan.info``."""
    robot = plan.robot
    info = dict(plan.info)  # the crossing-speed search's record, if any
    info.update(objective_order=None, criterion_mode=mode)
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
    # corridor
    ex, t_ex, seg, corr_tol = _corridor_excess(prog, plan)
    info["corridor"] = prog.corridor
    info["corridor_deviation"] = {"excess": ex, "time": t_ex, "segment": seg + 1, "tolerance": corr_tol}
    if ex > corr_tol:
        raise PlanningError(f"segment #{seg + 1}: the planned motion leaves its corridor by {ex:.3g} (scaled units, m "
                            f"or L x rad) at t = {t_ex:.4g} s (tolerance {corr_tol:.2g}); widen the corridor or give the "
                            "motion more time", limit="corridor", value=ex, bound=corr_tol, time=t_ex)
    # criterion at the crossings
    crit, tols = [], []
    if n_cross:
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
    # limits along the plan, and the locus crossings once more on these denser samples (a brief touch of the
    # locus between two samples of the first check)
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
    limits = _limit_report(robot, js, tau)
    info["limits"] = limits
    waived = set(LIMITS) - _checked(check_limits)
    info["waived_limits"] = {k: limits[k] for k in LIMITS if k in waived and k in limits}
    violated = [v for key, v in limits.items() if v["excess"] > 0 and key not in waived]
    if violated:
        v = max(violated, key=lambda v: v["excess"] / max(abs(v["bound"]), 1e-300))  # violated: bound is a number
        search = info.get("crossing_speed_search")
        tried = ("" if v["limit"] != "actuator limit" or not search else
                 f" (crossing velocities up to x{max(e['factor'] for e in search['tried']):g} tried; the smallest "
                 f"effort ratio was {search['effort_ratio']:.3g} at x{search['factor']:g})")
        raise PlanningError(f"the planned motion exceeds the {v['limit']} of '{v['joint']}': {v['value']:.4g} {v['unit']} "
                            f"at t = {v['time']:.4g} s against {v['bound']:.4g} {v['unit']} (over by {v['excess']:.3g} "
                            f"{v['unit']}, {100 * v['excess'] / max(abs(v['bound']), 1e-300):.0f} %){tried}; give the motion more "
                            "time (speeds scale as 1/T, efforts about as 1/T^2) or move the waypoints "
                            "(check_limits=False to plan it anyway)", limit=v["limit"], value=v["value"],
                            bound=v["bound"], time=v["time"])
    plan.info = _figures(plan, info)
    return plan


#: the limits the planner checks (``plan_crossing(check_limits=...)``)
LIMITS = ("position", "velocity", "effort")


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
    and the planned efforts (robot.actuator_limits)."""
    m = robot.model
    names = list(robot.actuated_joints)
    units = ["m" if p else "rad" for p in robot.actuated_is_prismatic]
    out = {}

    def put(key, label, values, bound_lo, bound_hi, unit):
        ex = np.maximum(bound_lo[None, :] - values, values - bound_hi[None, :])
        k, j = np.unravel_index(int(np.argmax(ex)), ex.shape)
        val = float(values[k, j])
        bound = float(bound_hi[j] if abs(val - bound_hi[j]) <= abs(val - bound_lo[j]) else bound_lo[j])
        bound = bound if math.isfinite(bound) else None  # no limit on that joint
        out[key] = {"limit": label, "joint": names[j], "value": val, "bound": bound, "excess": float(max(ex[k, j], 0.0)),
                    "time": float(js.time[k]), "unit": unit[j], "peak": float(np.max(np.abs(values)))}

    lo = np.asarray(m.lowerPositionLimit)[robot.idx_qa].copy()
    hi = np.asarray(m.upperPositionLimit)[robot.idx_qa].copy()
    # a revolute joint whose range spans a full turn or more has no effective position limit (its angle is
    # defined modulo 2 pi: the IGM may give it outside the written range)
    free = ~np.asarray(robot.actuated_is_prismatic, dtype=bool) & (hi - lo >= 2 * math.pi - 1e-9)
    lo[free], hi[free] = -math.inf, math.inf
    put("position", "joint position limit", js.q_a, lo, hi, units)
    vl = np.asarray(m.velocityLimit)[robot.idx_a]
    put("velocity", "joint velocity limit", js.qd_a, -vl, vl, [u + "/s" for u in units])
    if robot.actuator_limits is not None:
        el = np.asarray(robot.actuator_limits, dtype=float)
        put("effort", "actuator limit", tau, -el, el, ["N" if p else "N m" for p in robot.actuated_is_prismatic])
    else:
        out["effort"] = {"limit": "actuator limit", "joint": "", "value": float(np.max(np.abs(tau))), "bound": None,
                         "excess": 0.0, "time": float(js.time[int(np.argmax(np.abs(tau).max(axis=1)))]),
                         "unit": "", "peak": float(np.max(np.abs(tau)))}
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
    info = dict(info)
    info["crossing_points"] = [w.x.tolist() for w in plan.waypoints if w.kind == "cross"]
    info["crossing_velocity"] = [plan.trajectory.evaluate(t, 1)[1].tolist() for t in plan.crossing_times]
    tt = np.linspace(plan.trajectory.times[0], plan.trajectory.times[-1], 4001)
    X = plan.trajectory.evaluate(tt, order=2)
    info["peak_acceleration"] = float(np.max(np.linalg.norm(X[:, 2], axis=1)))
    info["peak_speed"] = float(np.max(np.linalg.norm(X[:, 1], axis=1)))
    bound = straight_line_bound(plan.waypoints)
    info["straight_line_bound"] = bound
    info["speed_ratio"] = info["peak_speed"] / bound["speed"] if bound["speed"] > 0 else math.nan
    info["acceleration_ratio"] = info["peak_acceleration"] / bound["acceleration"] if bound["acceleration"] > 0 else math.nan
    info.pop("objective_order", None)
    return info


# ------------------------------------------------------------------------------ path checks
class UnplannedCrossingWarning(UserWarning):
    """A planned segment crosses the Type-2 locus with no ``"cross"`` waypoint there
    (``plan_crossing(..., allow_unplanned_crossings=True)``)."""


def _fmt(x) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in np.asarray(x, dtype=float).ravel()[:8]) + "]"


def _check_between(k, wps, xs):
    """Refuse a snapped crossing point ``xs`` of waypoint index ``k`` that is not strictly between
    its neighbours (projection on the line joining them outside (0, 1))."""
    a, b = np.asarray(wps[k - 1].x, dtype=float), np.asarray(wps[k + 1].x, dtype=float)
    d = b - a
    dd = float(d @ d)
    s = float((np.asarray(xs) - a) @ d / dd) if dd > 0 else math.nan
    if not 0.0 < s < 1.0:
        where = "before" if s <= 0 else "beyond"
        nb = k if s <= 0 else k + 2
        raise PlanningError(
            f"waypoint #{k + 1} (cross, t = {wps[k].t:g} s, x = {_fmt(wps[k].x)}): the nearest Type-2 point "
            f"{_fmt(xs)} is not between its neighbours #{k} {_fmt(a)} and #{k + 2} {_fmt(b)} "
            f"(it lies {where} #{nb}); move the crossing waypoint or its neighbours so that the locus "
            "is crossed between them", limit="crossings")


def path_delta(plan, data=None, samples=PATH_SAMPLES):
    """delta along the plan: (times (N,), delta (N,)) with ``samples`` points per segment
    (its ends included), by IGM continuation from ``plan.q0`` (the working mode of the start)."""
    robot = plan.robot
    data = data or robot.create_data()
    T = plan.trajectory.times
    times = np.unique(np.concatenate([np.linspace(T[k], T[k + 1], samples) for k in range(len(T) - 1)]))
    X = plan.trajectory.evaluate(times, order=0)[:, 0, :]
    Q = continuation(robot, X, plan.q0, kind="igm", data=data)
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


# ------------------------------------------------------------------------------ the paper's trajectory
def reference_instance() -> dict:
    """The reference instance ``robots/fivebar/reference.yaml`` (what the paper specifies)."""
    import yaml

    from .description import robots_dir

    return yaml.safe_load((robots_dir() / "fivebar" / "reference.yaml").read_text())


def paper_trajectory(robot, *, duration=0.8, data=None, dwell=0.0, check_limits=False) -> CrossingPlan:
    """The paper's DexTAR trajectory (section 4.2): P0 = (0, 0.15) m -> Pf = (0, 0.02) m and back,
    crossing the Type-2 point on the y axis at 3/8 and 5/8 of ``duration`` (0.3 s and 0.5 s
    for the paper's 0.8 s), Pf reached at rest at half time. Longer durations scale all
    times (1.6 s, 2.4 s: slower crossings).

    The corridor keeps the path within [Pf, P0] on the y axis: leaving P0 at rest at t = 0
    and reaching the crossing speed (about 1.2 m/s, forced by the 0.1 s crossing-to-Pf leg)
    at 0.3 s, the minimum-jerk motion waits near P0 and then accelerates, instead of backing
    up beyond P0 (a degree-9 polynomial per segment did, by 10 to 35 mm, to the workspace
    boundary y_max = 0.1700 m). ``dwell`` (fraction of the 0.8 s reference duration, default
    0) adds a rest at P0 of that length at both ends. ``check_limits`` (default False: the studies
    run this path on purpose at durations where the +-8 N m saturate; ``info["limits"]`` reports
    the planned efforts): see :func:`plan_crossing`.
    """
    from .validation import check_in_range

    if robot.n != 2:
        raise InvalidInputError(f"the paper's trajectory is for the five-bar (n=2), robot '{robot.name}' has n={robot.n}")
    duration = check_in_range("duration", duration, 0.1, MAX_DURATION, fix="the paper's trajectory lasts 0.8 s")
    dwell = check_in_range("dwell", dwell, 0.0, 0.3, fix="a fraction of the 0.8 s reference duration, default 0")
    spec = reference_instance()["trajectory"]
    T0 = float(spec["duration"])
    s = duration / T0
    dw = dwell * s
    P0, Ps, Pf = (np.asarray(spec[k], dtype=float) for k in ("P0", "Ps", "Pf"))
    t1, t2 = (float(t) * s for t in spec["crossing_times"])
    wps = [(0.0, P0, "rest")]
    if dw > 0:
        wps.append((dw, P0, "rest"))
    wps += [(t1, Ps, "cross"), (0.5 * (t1 + t2), Pf, "rest"), (t2, Ps, "cross"), (T0 * s - dw, P0, "rest")]
    if dw > 0:
        wps.append((T0 * s, P0, "rest"))
    return plan_crossing(robot, wps, criterion="acceleration", data=data, check_limits=check_limits)
