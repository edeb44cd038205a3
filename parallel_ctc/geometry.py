"""Closed-loop geometry: closure residual and Jacobian, FGM, IGM, assembly/working modes.

The closure residual ``Phi(q)`` (nc,) stacks, for every :class:`~parallel_ctc.description.Closure`,
the kept rows of ``[p1 - p2, log3(R2^T R1)]`` (m, rad), where frame 1 is the leg tip and
frame 2 the platform frame: the translation rows in the world frame, the rotation rows
the relative rotation of frame 1 with respect to frame 2, in frame 2's axes. Its
Jacobian with respect to the tree velocity ``v`` is ``K = dPhi/dv = [K_a K_d K_x]``
(nc, nv), exact at every configuration (closed or not):

- translation rows: ``J1 - J2`` of the LOCAL_WORLD_ALIGNED frame Jacobians (linear part);
- rotation rows: with ``R = R2^T R1`` and world angular velocities w1, w2,
  ``dR/dt = R [R1^T (w1 - w2)]``, so ``d log3(R)/dv = Jlog3(R) R1^T (J1 - J2)_angular``
  (``pin.Jlog3`` is the right Jacobian of log3). At a closed full weld R = I and this is
  ``R1^T (J1 - J2)``; with a partial rotation set R is not I at a closed configuration
  and the factor matters (without it K is off dPhi/dv by ~1e-2, issue 8).

Why the relative rotation in the platform's axes (and not ``log3(R1 R2^T)`` in world
axes): a closure keeping only some rotation rows leaves the others free, and what is
free physically is a rotation about an axis *fixed in both bodies*: the axis of a cut
revolute joint, or the tool axis about which a 5-DoF tool tip may spin (platform
coordinates ``[x, y, z, ry, rz]`` of a virtual platform ``R2 = Ry(ry) Rz(rz)``: the
rows ``ry, rz`` of ``log3(R2^T R1)`` vanish exactly when ``R1 = R2 Rx(theta)``, i.e.
when the tool's x axis is the platform's x axis, whatever the spin theta). The kept
rows are then exact constraints: the residual is zero on the whole family of
admissible poses, and the residual spin theta is a coordinate of no consequence. World
axes would make the free axis the world's x axis, which a moving tool does not keep.
For a planar robot (rows ``x, y, rz``) both conventions coincide.

Solvers are Newton iterations on the residual, stepping on the configuration manifold
with ``pin.integrate`` (so a free-flyer platform is handled on SE(3)):

- :func:`close_actuated` (the FGM from a guess; :func:`parallel_ctc.kinematics.forward_geometry`
  adds the choice of the assembly mode): actuated coordinates q_a fixed, solve for the
  passive and platform coordinates;
- :func:`inverse_geometry` (IGM): platform coordinates x fixed, solve for q_a and q_d;
- :func:`assembly_modes` / :func:`working_modes`: the distinct solutions from many seeds
  (degenerate joint limits treated as absent, :func:`joint_range`);
- :func:`continuation`: a path of FGM or IGM solves, each warm-started by a
  first-order predictor from the previous two solutions, so the solution follows
  its branch (also through a Type-2 crossing, where the two FGM branches meet).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .errors import ClosureError, ConvergenceError, InvalidInputError
from .validation import MAX_ENTRY, bounded_repr, check_configuration, check_int, check_positive

__all__ = [
    "closure_residual",
    "closure_jacobian",
    "closure_residual_and_jacobian",
    "solve_closure",
    "least_squares_closure",
    "close_actuated",
    "inverse_geometry",
    "assembly_modes",
    "working_modes",
    "working_mode",
    "continuation",
    "joint_range",
    "closure_error",
    "check_closed",
    "CLOSURE_TOL",
]

#: default tolerance of :func:`check_closed` (dimensionless, relative to the robot's
#: characteristic length L): a configuration is closed when its largest closure residual,
#: translation rows in m and rotation rows times L, is at most ``CLOSURE_TOL * L`` (9e-8 m
#: for the five-bar, L = 0.09 m). The solvers close to 1e-11 (their default ``tol``), the
#: rigid plant projects to 1e-13; a pose typed with 6 digits, or an elastic plant's state,
#: is farther and is refused unless the caller says the configuration is open on purpose
#: (``closure_tol=None``). First-order quantities (K split, A, B, J_inv, delta) computed at
#: a configuration this close to the closure differ from the closed ones by ~CLOSURE_TOL
#: relative, far below the singularity thresholds.
CLOSURE_TOL = 1e-6

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


# The closure kernels (residual, Jacobian, Newton, Levenberg-Marquardt) live in the hot-path layer
# (parallel_ctc.hotpath; the reference implementation: hotpath/python/closure.py); the functions
# below check their arguments, run the robot's kernels on the data's workspace and raise.


def closure_residual(robot, data, q) -> np.ndarray:
    """Closure residual Phi(q) (nc,): world translation rows (m), relative-rotation rows (rad)."""
    q = check_configuration(robot, q)  # InvalidInputError, not Pinocchio's ValueError
    ws = robot.workspace(data)
    robot.kernels.closure(ws, q, False)
    return ws.phi.copy()


def closure_jacobian(robot, data, q) -> np.ndarray:
    """Closure Jacobian K = dPhi/dv (nc, nv) at q, exact also off the closure (see the module notes)."""
    q = check_configuration(robot, q)
    ws = robot.workspace(data)
    robot.kernels.closure(ws, q, True)
    return ws.K.copy()


def closure_residual_and_jacobian(robot, data, q):
    """(Phi, K) at q in one kinematics pass (no argument check: the hot path); the arrays are the
    workspace's buffers, overwritten by the next call (copy to keep). With the Python backend they
    are ``data.phi`` and ``data.K_full``."""
    ws = robot.workspace(data)
    robot.kernels.closure(ws, q, True)
    return ws.phi, ws.K


def closure_error(robot, data) -> float:
    """Largest closure residual (m) at the configuration of data's last forward kinematics.

    Max over the kept rows of ``|Phi_i|``, rotation rows (rad) times the characteristic
    length L. Needs the joint placements of a forward kinematics at q in ``data.pin_data``
    (``forwardKinematics`` or ``computeJointJacobians``), so that it costs no kinematics pass
    of its own (the closure frames are placed one by one); the Python kernels compute it.
    """
    kern, ws = robot.python_kernels, robot.python_workspace(data)
    return kern.closure_error_scaled(ws, kern._residual(ws))


def closure_row_scale(robot):
    """(nc,) factors homogenising the closure rows (1 for m rows, L for rad rows), or None.

    None when every kept row is a translation row (the point-only fast path). Cached.
    """
    cache = robot.__dict__.get("_row_scale_cache")
    if cache is None:
        r = np.ones(robot.nc)
        for c, rows in zip(robot.closures, robot.closure_rows):
            for k, row in zip(rows, c.rows):
                if row >= 3:
                    r[k] = robot.characteristic_length
        cache = (None if np.all(r == 1.0) else r,)
        robot._row_scale_cache = cache
    return cache[0]


def _closed_or_raise(robot, r, closure_tol, what) -> None:
    """ClosureError unless the closure error r (m) is at most closure_tol * L."""
    L = robot.characteristic_length
    tol = float(closure_tol) * L
    if not r <= tol:
        raise ClosureError(
            f"{what} is not closed: closure residual {r:.2e} m (largest closure row, rotation rows times "
            f"L = {L:g} m) exceeds the tolerance {tol:.1e} m (closure_tol = {float(closure_tol):g} times L); "
            "close it with forward_geometry (actuated coordinates fixed) or inverse_geometry (platform "
            "fixed), or pass closure_tol=None for a configuration that is open on purpose (elastic closures)"
        )


def check_closure_tol(closure_tol):
    """closure_tol as a float in (0, inf), or None (InvalidInputError otherwise)."""
    if closure_tol is None or (type(closure_tol) is float and 0.0 < closure_tol < math.inf):
        return closure_tol
    return check_positive("closure_tol", closure_tol,
                          fix="a tolerance relative to the characteristic length (default 1e-6), or None")


def check_closed(robot, data, q, closure_tol=CLOSURE_TOL, what="configuration q", *, fresh=False) -> None:
    """ClosureError unless q is closed: :func:`closure_error` <= ``closure_tol * L``.

    ``closure_tol`` (dimensionless, relative to the characteristic length L; default
    :data:`CLOSURE_TOL`) or None to skip the check. With ``fresh`` the forward kinematics
    of ``data.pin_data`` is already at q (the caller just computed it with Pinocchio);
    otherwise the closure kernel computes it here.
    """
    if closure_tol is None:
        return
    closure_tol = check_closure_tol(closure_tol)
    if fresh:
        r = closure_error(robot, data)
    else:
        r = robot.kernels.closure(robot.workspace(data), q, False)[1]
    _closed_or_raise(robot, r, closure_tol, what)


_FREE = {
    "passive_platform": ("idx_d", "idx_x"),
    "actuated_passive": ("idx_a", "idx_d"),
    "passive": ("idx_d",),
    "all": ("idx_a", "idx_d", "idx_x"),
}
_FREE_CODE = {"passive_platform": 0, "actuated_passive": 1, "passive": 2, "all": 3}  # hotpath.codes.FREE


def _free_code(free) -> int:
    try:
        return _FREE_CODE[free]
    except (KeyError, TypeError):
        raise InvalidInputError(f"free must be one of {sorted(_FREE)}, got {bounded_repr(free)}") from None


def _solution(robot, ws):
    """The kernel's solution array (the Python kernels hand over a new array; native buffers are copied)."""
    return ws.q if robot.kernels.backend == "python" else np.array(ws.q)


def solve_closure(robot, data, q0, free="passive_platform", *, tol=1e-11, max_iter=60, max_step=0.5,
                  jacobian_at_solution=False):
    """Newton solve of Phi(q) = 0 over the ``free`` velocity coordinates, from q0.

    ``free``: ``"passive_platform"`` (FGM), ``"actuated_passive"`` (IGM), ``"passive"``
    or ``"all"`` (least-squares Gauss-Newton when the system is not square). Steps are
    capped at ``max_step`` (rad or m, infinity norm) and taken with ``pin.integrate``.
    Returns the closed configuration (a new array); raises
    :class:`~parallel_ctc.errors.ConvergenceError` with the residual reached. One
    kinematics pass per iteration (``computeJointJacobians``, which includes the forward
    kinematics): the residual from it, the Jacobian only when a step is needed. With
    ``jacobian_at_solution`` the Jacobian is evaluated at every iterate, so that on return
    the workspace (``data.phi`` and ``data.K_full`` with the Python backend) holds Phi and K
    at the solution (cheaper than a separate evaluation when the caller needs K there).
    """
    return _solve_closure(robot, data, np.array(q0, dtype=float), free, _free_code(free), tol, max_iter, max_step,
                          jacobian_at_solution)


def _solve_closure(robot, data, q, free, code, tol, max_iter, max_step, jacobian_at_solution):
    """:func:`solve_closure` on q (a float array of the caller's, not kept by it)."""
    if q.shape != (robot.model.nq,) or not all(map(math.isfinite, q.tolist())):
        raise InvalidInputError(
            f"configuration must be a finite vector of size nq={robot.model.nq}, got shape {q.shape}"
        )
    ws = robot.workspace(data)
    status, it, r = robot.kernels.solve_closure(ws, q, code, float(tol), int(max_iter), float(max_step),
                                                bool(jacobian_at_solution))
    if status:
        raise ConvergenceError(
            f"closure solve ({free}) did not converge in {max_iter} iterations: residual {r:.3e} (tolerance {tol:.1e}); "
            "the configuration is probably out of the workspace, or start from a closer guess",
            residual=r,
            iterations=max_iter,
        )
    return _solution(robot, ws)


def least_squares_closure(robot, data, q0, free="passive_platform", *, max_iter=40, tol=1e-14):
    """Minimise ||Phi(q)|| over the ``free`` coordinates (Levenberg-Marquardt) from q0.

    For inputs with no exact closed configuration nearby, e.g. measured actuator positions
    just beyond the fold of the FGM at a Type-2 singularity (encoder noise, elastic
    closures): the result is the closest configuration (at the fold itself). Returns
    ``(q, residual)`` with the max-norm residual reached; the workspace (``data.phi`` /
    ``data.K_full`` with the Python backend) then holds Phi and K at q.
    """
    code = _free_code(free)
    ws = robot.workspace(data)
    r = robot.kernels.least_squares_closure(ws, np.array(q0, dtype=float), code, int(max_iter), float(tol))
    return _solution(robot, ws), r


# ------------------------------------------------------------------------ mode labels
def _sign(x: float) -> int:
    return 1 if x > 0 else (-1 if x < 0 else 0)


def _label_columns(robot):
    """Per closure: the leg columns (v-indices) of its working-mode block, or None (cached).

    A joint that supports both closure frames (the platform, or frame 2's body, hanging from
    the leg: a CAD export's tree) moves them together: its column of the translation rows is
    ``w x (p1 - p2)``, zero at a closed configuration, so it is left out. What remains labels
    the closure when the block is square; otherwise the closure gets no label.
    """
    cols = robot.__dict__.get("_wm_cols")
    if cols is None:
        model = robot.model
        cols = []
        for c, rows in zip(robot.closures, robot.closure_rows):
            both = set()
            for i in model.supports[model.frames[c.frame2_id].parentJoint]:
                if i:
                    j = model.joints[i]
                    both.update(range(j.idx_v, j.idx_v + j.nv))
            own = [v for v in c.leg_joints if v not in both]
            cols.append(own if (len(own) == len(rows) and len(rows) > 0) else None)
        robot._wm_cols = cols
    return cols


def working_mode(robot, data, q, K=None) -> tuple[int, ...]:
    """Working-mode label: per closure with a square leg block, sign det(dPhi_i/d(leg joints)).

    For an RR leg of a planar robot this is the elbow orientation (sign of sin of the
    distal angle). Constant as long as no leg (Type-1 or leg) singularity is crossed.
    Joints that move both frames of a closure are not part of its block (see
    :func:`_label_columns`): a leg whose block is degenerate by structure gets no label,
    rather than the sign of a determinant of rounding errors (~1e-18).
    """
    if K is None:
        K = closure_jacobian(robot, data, q)
    out = []
    for rows, cols in zip(robot.closure_rows, _label_columns(robot)):
        if cols is not None:
            out.append(_sign(float(np.linalg.det(K[np.ix_(rows, cols)]))))
    return tuple(out)


# ------------------------------------------------------------------------ FGM / IGM
def _check_vec(v, n, what, names=None):
    """v as a finite (n,) float vector with entries of magnitude at most MAX_ENTRY (InvalidInputError
    naming ``what`` otherwise); a float64 (n,) array passes as is."""
    if type(v) is np.ndarray and v.dtype == np.float64 and v.shape == (n,):
        lim = MAX_ENTRY
        if all(-lim <= x <= lim for x in v.tolist()):  # NaN fails both comparisons
            return v
    if isinstance(v, (str, bytes)):
        raise InvalidInputError(f"{what} must be {n} numbers, got the text {bounded_repr(v)}")
    try:
        v = np.asarray(v, dtype=float).ravel()
    except (TypeError, ValueError, OverflowError):
        raise InvalidInputError(f"{what} must be {n} numbers, got {bounded_repr(v)}") from None
    if v.shape != (n,):
        extra = f" ({', '.join(names)})" if names else ""
        raise InvalidInputError(f"{what} needs {n} values{extra}, got {v.size}: {bounded_repr(v.tolist())}")
    if not np.all(np.isfinite(v)):
        raise InvalidInputError(f"{what} must be finite, got {bounded_repr(v.tolist())}")
    if np.any(np.abs(v) > MAX_ENTRY):  # beyond, Pinocchio's products overflow (H5)
        raise InvalidInputError(f"{what} = {bounded_repr(v.tolist())}: an entry exceeds {MAX_ENTRY:g} in magnitude")
    return v


def close_actuated(robot, data, q_a, guess=None, *, tol=1e-11, max_iter=60):
    """The closed configuration q (nq,) with actuated coordinates q_a, from ``guess``'s basin.

    The FGM without the choice of an assembly mode (Newton from ``guess``, default the
    robot's reference); :func:`parallel_ctc.kinematics.forward_geometry` adds that choice.
    """
    q_a = _check_vec(q_a, robot.n, "actuated coordinates q_a", robot.actuated_joints)
    q0 = np.array(robot.q_ref if guess is None else guess, dtype=float)
    if q0.shape != (robot.model.nq,):
        raise InvalidInputError(f"guess must have nq={robot.model.nq} entries, got shape {q0.shape}")
    q0[robot.idx_qa] = q_a
    return _solve_closure(robot, data, q0, "passive_platform", 0, tol, max_iter, 0.5, False)


def inverse_geometry(robot, data, x, guess=None, *, working_mode=None, tol=1e-11, max_iter=60):
    """Inverse geometric model: the closed configuration q (nq,) with platform coordinates x.

    ``guess`` defaults to the reference configuration (the reference working mode).
    ``working_mode``: a label of :func:`working_mode` (tuple of +1/-1 per leg); the
    solution with that label is returned (searched among :func:`working_modes`).
    """
    x = _check_vec(x, robot.n, "platform coordinates x")
    q0 = robot.q_ref if guess is None else np.asarray(guess, dtype=float)
    if q0 is None:
        q0 = robot.neutral()
    q0 = robot.set_platform(q0, x)
    try:
        q = solve_closure(robot, data, q0, "actuated_passive", tol=tol, max_iter=max_iter)
    except ConvergenceError:
        if working_mode is None:
            raise
        q = None
    if working_mode is None:
        return q
    working_mode = tuple(int(s) for s in working_mode)
    if q is not None and globals()["working_mode"](robot, data, q) == working_mode:
        return q
    for sol in working_modes(robot, x):
        if globals()["working_mode"](robot, data, sol) == working_mode:
            return sol
    raise ClosureError(
        f"no solution in working mode {working_mode} for platform coordinates {x.tolist()}; "
        f"available: {[globals()['working_mode'](robot, data, s) for s in working_modes(robot, x)]}"
    )


def _geometric_scale(robot) -> float:
    """A length bounding the mechanism's size (m): the sum of the joint placement offsets (cached).

    Used for the range of a prismatic coordinate whose limits the description does not give.
    """
    sc = robot.__dict__.get("_geometric_scale")
    if sc is None:
        m = robot.model
        sc = float(sum(np.linalg.norm(m.jointPlacements[i].translation) for i in range(1, m.njoints)))
        sc += float(sum(np.linalg.norm(f.placement.translation) for f in m.frames))
        sc = max(sc, robot.characteristic_length, 1e-3)
        robot._geometric_scale = sc
    return sc


def joint_range(robot, jid) -> tuple[float, float]:
    """Seeding range (lo, hi) of the 1-DoF joint ``jid``, with degenerate limits treated as absent.

    Descriptions often give no limits: Pinocchio then reads lower = upper = 0 (or +-inf,
    or +-1.8e308). A revolute joint with no usable limits ranges over [-pi, pi] (its
    coordinate is periodic, so a range wider than 2 pi is cut to 2 pi); a prismatic one
    over +-:func:`_geometric_scale`.
    """
    m = robot.model
    j = m.joints[jid]
    lo, hi = float(m.lowerPositionLimit[j.idx_q]), float(m.upperPositionLimit[j.idx_q])
    prismatic = "JointModelP" in j.shortname() and "Planar" not in j.shortname()
    scale = _geometric_scale(robot)
    usable = math.isfinite(lo) and math.isfinite(hi) and hi > lo + 1e-9
    if prismatic:
        if not usable or hi - lo > 1e3 * scale:
            return -scale, scale
        return lo, hi
    if not usable or hi - lo > 1e3:
        return -math.pi, math.pi
    return lo, min(hi, lo + 2 * math.pi)


def _platform_box(robot, workspace=True):
    """(lo, hi) (n,) box of platform coordinates for seeding: the workspace box if given (and
    ``workspace``), else the platform joints' ranges (:func:`joint_range`; a free-flyer:
    +-scale in position, +-pi in angles)."""
    if workspace and robot.workspace_lower is not None and robot.workspace_upper is not None:
        return robot.workspace_lower, robot.workspace_upper
    lo, hi = [], []
    scale = _geometric_scale(robot)
    for jid in robot.platform_joint_ids:
        j = robot.model.joints[jid]
        if j.nq == 1:
            a, b = joint_range(robot, jid)
            lo.append(a)
            hi.append(b)
        elif j.shortname() == "JointModelFreeFlyer":
            lo += [-scale] * 3 + [-math.pi] * 3
            hi += [scale] * 3 + [math.pi] * 3
        elif j.shortname() == "JointModelPlanar":
            lo += [-scale, -scale, -math.pi]
            hi += [scale, scale, math.pi]
        else:
            return None, None
    return np.array(lo), np.array(hi)


def _seeds(robot, n_seeds, rng, which):
    """Random seed configurations: passive (and actuated, or platform) coordinates drawn
    uniformly in their ranges (:func:`joint_range`, :func:`_platform_box`)."""
    model = robot.model
    base = robot.q_ref if robot.q_ref is not None else robot.neutral()
    ids = robot.passive_joint_ids + (robot.actuated_joint_ids if which == "igm" else ())
    ranges = [(model.joints[jid].idx_q, *joint_range(robot, jid)) for jid in ids if model.joints[jid].nq == 1]
    # platform seeds alternate between the workspace box and the wider joint ranges (modes
    # outside the workspace, e.g. the mirror image of a Gough-Stewart platform below its base)
    boxes = [_platform_box(robot), _platform_box(robot, workspace=False)] if which == "fgm" else [(None, None)]
    out = []
    for k in range(n_seeds):
        q = np.array(base)
        for iq, a, b in ranges:
            q[iq] = rng.uniform(a, b)
        lo, hi = boxes[k % len(boxes)]
        if lo is not None:
            q = robot.set_platform(q, rng.uniform(lo, hi))
        out.append(q)
    return out


#: most rounds of seeds :func:`assembly_modes` draws (it stops after a round that finds no new mode)
MODE_ROUNDS = 4


def _merge_tolerance(robot, tol):
    """Distance (m, angles times L) below which two closed configurations are one mode.

    Newton stops at a residual ``tol``; near a double root of the closure equations (a
    Type-2 singularity for the FGM) the distance to the root is then ~ sqrt(tol L), not
    tol: solutions closer than 10 sqrt(tol L) cannot be told apart by the solver.
    """
    return max(1e-7, 10.0 * math.sqrt(tol * robot.characteristic_length))


def _dedupe(robot, sols, key, tol=1e-7):
    """Solutions clustered by key distance (single linkage within ``tol``); the member with
    the smallest residual (first found on ties) represents each cluster."""
    keys = [key(q) for q in sols]
    labels = list(range(len(sols)))

    def find(i):
        while labels[i] != i:
            labels[i] = labels[labels[i]]
            i = labels[i]
        return i

    for i in range(len(sols)):
        for k in range(i):
            if _key_distance(robot, keys[i], keys[k]) <= tol:
                labels[find(i)] = find(k)
    groups: dict[int, list[int]] = {}
    for i in range(len(sols)):
        groups.setdefault(find(i), []).append(i)
    return [sols[min(g)] for g in sorted(groups.values(), key=min)]


def assembly_modes(robot, q_a, *, n_seeds=64, seed=0, tol=1e-11, data=None):
    """All distinct FGM solutions for q_a found from the reference, a continuation and random seeds.

    Starting points: the reference configuration; the reference and every assembly mode at
    the reference's q_a (found once and cached) continued along the straight actuated path
    from that q_a to ``q_a`` (each lands in its own mode when no singularity is crossed);
    ``n_seeds`` random seeds with the passive coordinates drawn in their
    ranges and the platform in the workspace box or the joint ranges (degenerate joint
    limits treated as absent, see :func:`joint_range`), and another round of ``n_seeds``
    while the last round found a new mode (at most ``MODE_ROUNDS`` rounds). A solution
    within :func:`_merge_tolerance` of a mode already found (platform pose) is that mode:
    two passive configurations putting the platform at one pose are one mode, and near a
    double root Newton's accuracy is only ~sqrt(tol). Sorted by platform coordinates.
    """
    q_a = _check_vec(q_a, robot.n, "actuated coordinates q_a", robot.actuated_joints)
    n_seeds = check_int("n_seeds", n_seeds, 0, 100000)  # (H5) the package's error, not numpy's
    seed = check_int("seed", seed, 0)
    data = data or robot.create_data()
    rng = np.random.default_rng(seed)
    sols = []
    starts = ([robot.q_ref] if robot.q_ref is not None else []) + _seeds(robot, n_seeds, rng, "fgm")
    if robot.q_ref is not None:
        qa0 = robot.actuated(robot.q_ref)
        known = [robot.q_ref]
        if np.abs(qa0 - q_a).max() > 1e-9:
            known += _reference_modes(robot, n_seeds, seed, tol)
        path = np.linspace(qa0, q_a, 9)[1:-1]
        for k, q0 in enumerate(known):
            try:
                starts.insert(1 + k, continuation(robot, path, q0, kind="fgm", data=data, tol=1e-9)[-1])
            except (ConvergenceError, ClosureError):
                pass
    merge = _merge_tolerance(robot, tol)
    keys: list[np.ndarray] = []

    def solve_all(qs):
        for q0 in qs:
            try:
                q = solve_closure(robot, data, robot.set_actuated(q0, q_a), "passive_platform", tol=tol, max_iter=80)
            except ConvergenceError:
                continue
            k = _platform_key(robot, q)
            if all(_key_distance(robot, k, k2) > merge for k2 in keys):
                sols.append(q)
                keys.append(k)
        return list(sols)

    uniq = solve_all(starts)
    # further rounds of n_seeds seeds while a round still finds a new mode (at most MODE_ROUNDS)
    for _ in range(MODE_ROUNDS - 1):
        if n_seeds == 0:
            break
        count = len(uniq)
        uniq = solve_all(_seeds(robot, n_seeds, rng, "fgm"))
        if len(uniq) == count:
            break
    uniq.sort(key=lambda q: tuple(np.round(robot.platform_coordinates(q), 9)))
    return uniq


def _reference_modes(robot, n_seeds, seed, tol):
    """The assembly modes at the reference's q_a (cached per search setting), to continue from."""
    cache = robot.__dict__.setdefault("_reference_modes", {})
    key = (int(n_seeds), int(seed), float(tol))
    if key not in cache:
        cache[key] = assembly_modes(robot, robot.actuated(robot.q_ref), n_seeds=n_seeds, seed=seed, tol=tol)
    return cache[key]


def _wrap_angle(a):
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a, dtype=float) + np.pi) % (2 * np.pi) - np.pi


def _platform_key(robot, q):
    """A key identifying the platform pose of q, for deduplication.

    Revolute platform coordinates are wrapped to [-pi, pi) (theta and theta + 2 pi are
    the same pose); a free-flyer contributes its position and rotation matrix (a
    quaternion and its opposite are the same rotation).
    """
    q = np.asarray(q, dtype=float)
    if robot.free_flyer:
        out = []
        for i in robot.platform_joint_ids:
            j = robot.model.joints[i]
            qq = q[j.idx_q : j.idx_q + j.nq]
            if j.nq == 7:
                R = pin.Quaternion(qq[6], qq[3], qq[4], qq[5]).normalized().matrix()
                out.extend(qq[:3].tolist() + R.ravel().tolist())
            else:
                out.extend(qq.tolist())
        return np.array(out)
    k = q[robot.idx_qx].copy()
    rot = robot.platform_is_rotation
    k[rot] = _wrap_angle(k[rot])
    return k


def _key_distance(robot, k1, k2):
    """Max-norm distance of two platform keys, angles (and rotation-matrix entries) times L (m)."""
    d = np.abs(k1 - k2)
    L = robot.characteristic_length
    if not robot.free_flyer:
        rot = robot.platform_is_rotation
        d[rot] = L * np.abs(_wrap_angle(k1[rot] - k2[rot]))
    else:
        d = d * _key_weights(robot, len(d))
    return float(np.max(d)) if d.size else 0.0


def _key_weights(robot, size):
    """Weights of a free-flyer platform key: 1 on positions, L on rotation-matrix entries (cached)."""
    w = robot.__dict__.get("_key_w")
    if w is None or len(w) != size:
        w = []
        for i in robot.platform_joint_ids:
            j = robot.model.joints[i]
            w += [1.0] * 3 + [robot.characteristic_length] * 9 if j.nq == 7 else [1.0] * j.nq
        w = np.array(w)
        robot._key_w = w
    return w


def working_modes(robot, x, *, n_seeds=64, seed=0, tol=1e-11, data=None):
    """All distinct IGM solutions for platform coordinates x, one per working-mode label."""
    x = _check_vec(x, robot.n, "platform coordinates x")
    n_seeds = check_int("n_seeds", n_seeds, 0, 100000)
    seed = check_int("seed", seed, 0)
    data = data or robot.create_data()
    rng = np.random.default_rng(seed)
    starts = ([robot.q_ref] if robot.q_ref is not None else []) + _seeds(robot, n_seeds, rng, "igm")
    by_label = {}
    for q0 in starts:
        try:
            q = solve_closure(robot, data, robot.set_platform(q0, x), "actuated_passive", tol=tol, max_iter=80)
        except ConvergenceError:
            continue
        lab = working_mode(robot, data, q)
        by_label.setdefault(lab, q)
    return [by_label[k] for k in sorted(by_label, reverse=True)]


def continuation(robot, path, q0, *, kind="fgm", data=None, tol=1e-11):
    """Solve the FGM (``kind="fgm"``, path of q_a, shape (N, n)) or the IGM (``"igm"``, path of x).

    Starts from the closed configuration ``q0`` and warm-starts each solve with the
    first-order predictor ``q_k + (q_k - q_{k-1})`` (on the manifold), so the solution
    stays on its branch; returns an (N, nq) array.
    """
    if kind not in ("fgm", "igm"):
        raise InvalidInputError(f"kind must be 'fgm' or 'igm', got {kind!r}")
    path = np.atleast_2d(np.asarray(path, dtype=float))
    data = data or robot.create_data()
    out = np.empty((len(path), robot.model.nq))
    prev = None
    cur = np.asarray(q0, dtype=float)
    for k, p in enumerate(path):
        guess = cur if prev is None else pin.integrate(robot.model, cur, pin.difference(robot.model, prev, cur))
        if kind == "fgm":
            q = close_actuated(robot, data, p, guess, tol=tol)
        else:
            q = inverse_geometry(robot, data, p, guess, tol=tol)
        prev, cur = cur, q
        out[k] = q
    return out
