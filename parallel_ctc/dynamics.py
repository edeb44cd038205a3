"""Dynamic models of parallel robots from the virtual tree (eqs. 1-2, 4-6, 9-17, 21, 25 and section 3.3).

Pinocchio computes the dynamics of the virtual tree (legs + free platform, see
``docs/dynamic-models.md``): ``f = rnea(q, v, a) + f_friction(v)`` (nv,), split into
``(f_a, f_d, f_x)``. The closure forces ``lambda`` (nc,) act through the closure
Jacobian: ``f_a = tau + K_a^T lambda``, ``f_d = K_d^T lambda``, ``f_x = K_x^T lambda``.
Writing ``lambda = K_d^{T+} f_d + N^T mu`` eliminates the passive joints:

    w_b = f_a - K_a^T K_d^{T+} f_d        (n,)  wrench on the actuated joints (eq. 4)
    w_p = f_x - K_x^T K_d^{T+} f_d        (n,)  wrench on the platform       (eq. 5)
    tau = w_b - B^T mu,   A^T mu = w_p                                       (eqs. 1, 2)

so that, away from Type-2 singularities, ``tau = w_b + J_inv^-T w_p`` (eq. 6). Only
``K_d^+`` is used, which never degenerates at a Type-2 singularity. With massless
distal links and frictionless passive joints ``f_d = 0``, and the split reduces to the
paper's ``w_b = M_q qdd + c_q`` and ``w_p = M_x xdd + c_x`` (eqs. 14, 15, 28).

Units: torques N m (revolute actuators) or N (prismatic), platform wrenches in the
platform velocity coordinates (N for translations, N m for rotations; Pinocchio's
LOCAL free-flyer velocity for a Gough-Stewart platform), accelerations rad/s^2 or m/s^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .constraints import pinocchio_constraints  # re-exported: the plant's constraint models
from .errors import InvalidInputError, SingularityError
from .validation import bounded_repr, check_configuration
from .geometry import CLOSURE_TOL, _check_vec, _closed_or_raise, check_closure_tol
from .hotpath import codes as _codes
from .hotpath.python import idle as _idle_kernels
from .hotpath.python.small import solve as _solve
from .hotpath.python.small import svd_small as _svd_small
from .kinematics import TYPE1_TOL, KinematicsReport, RANK_TOL, report_from_workspace

__all__ = [
    "tree_forces",
    "friction_forces",
    "closure_drift",
    "state_from_platform",
    "state_from_actuated",
    "Wrenches",
    "wrenches",
    "inverse_dynamics",
    "TreeTerms",
    "tree_terms",
    "GeneralModel",
    "general_model",
    "SimplifiedModel",
    "simplified_model",
    "criterion",
    "criterion_along",
    "smooth_step",
    "transition",
    "sigma_function",
    "projector_G",
    "minimum_norm_torque",
    "torque_family",
    "pinocchio_constraints",
]


# ------------------------------------------------------------------------------ tree level
def _tree_vec(robot, x, name):
    """x as nq (``name`` "configuration ...") or nv finite float entries: InvalidInputError naming
    ``name``, the expected size and the size given (checked before Pinocchio sees it: its own
    ValueError names neither)."""
    if name.startswith("configuration"):
        return check_configuration(robot, x, name)
    n = robot.model.nv
    if not (type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (n,)):
        try:
            shape = np.shape(x)
        except ValueError:  # ragged: check_configuration says so
            shape = None
        if shape is not None and len(shape) == 1 and shape[0] != n:
            raise InvalidInputError(f"{name} must have nv={n} entries (one per velocity coordinate of the tree "
                                    f"'{robot.name}'), got {shape[0]}")
    return check_configuration(robot, x, name, n)


def friction_forces(robot, v) -> np.ndarray:
    """Joint friction (nv,) from the URDF ``<dynamics friction= damping=>``: fs sign(v) + fv v.

    ``sign(0) = 0`` as in the paper's eq. (28). v (nv,) finite, rad/s or m/s (InvalidInputError otherwise).
    """
    v = _tree_vec(robot, v, "velocity v")
    m = robot.model
    return m.friction * np.sign(v) + m.damping * v


def tree_forces(robot, data, q, v, a) -> np.ndarray:
    """Tree inverse dynamics f = M_t(q) a + h_t(q, v) + friction(v) (nv,), gravity from the model.

    q (nq,), v (nv,), a (nv,) finite: InvalidInputError naming the argument otherwise."""
    q, v, a = (_tree_vec(robot, x, name) for x, name in ((q, "configuration q"), (v, "velocity v"),
                                                            (a, "acceleration a")))
    f = pin.rnea(robot.model, data.pin_data, q, v, a).copy()
    f += friction_forces(robot, v)
    return f


def closure_drift(robot, data, q, v) -> np.ndarray:
    """Drift term gamma = Kdot v (nc,) of the closure: d^2 Phi/dt^2 = K a + gamma.

    Classical accelerations of the closure frames at zero joint acceleration
    (LOCAL_WORLD_ALIGNED), m/s^2 and rad/s^2. The rotation rows ``log3(R2^T R1)`` of a
    frame closure have the rate ``M (w1 - w2)`` with ``M = Jlog3(R) R1^T`` (see geometry),
    so their drift is ``Jlog3(R) R1^T (alpha1 - alpha2 - w1 x (w1 - w2)) + dJlog3[delta] delta``
    with ``delta = R1^T (w1 - w2)``; the last term (zero when R = I, i.e. at a closed full
    weld) is a central difference of Jlog3 along ``R exp(t delta)`` (hot-path kernel
    ``closure_drift``, hotpath/python/models.py). q (nq,), v (nv,) finite (InvalidInputError otherwise).
    """
    q, v = _tree_vec(robot, q, "configuration q"), _tree_vec(robot, v, "velocity v")
    ws = robot.python_workspace(data)
    return robot.python_kernels.closure_drift(ws, q, v).copy()


def _scales(robot):
    """(s_a, s_x_inv) (n,): 1 or L per actuator (prismatic or revolute), 1/L or 1 per platform
    coordinate (rotation or translation): the homogenising scales of kinematics' J_h."""
    L = robot.characteristic_length
    return (np.where(robot.actuated_is_prismatic, 1.0, L), np.where(robot.platform_is_rotation, 1.0 / L, 1.0))


def _kernel_state(robot, data, q, kin, closure_tol):
    """(kernels, workspace, report) with the analyze at q in the workspace.

    Without ``kin``: the robot's kernels analyze q (closure checked to ``closure_tol``); with it,
    the Python kernels' workspace is loaded with the report's blocks (the report vouches for q).
    """
    if kin is None:
        q = check_configuration(robot, q, "configuration q")
        closure_tol = check_closure_tol(closure_tol)
        ws = robot.workspace(data)
        kern = data.kernels
        out = kern.analyze(ws, q, 0.0 if closure_tol is None else closure_tol, False)
        if out.flags & _codes.OPEN:
            _closed_or_raise(robot, out.closure_error, closure_tol, "configuration q")
        return kern, ws, report_from_workspace(robot, ws, q, out)
    check_configuration(robot, q, "configuration q")  # the report vouches for closure, not for q's entries
    kern, ws = robot.python_kernels, robot.python_workspace(data)
    n, m = robot.n, robot.m
    ws.Kp[:, :n], ws.Kp[:, n:n + m], ws.Kp[:, n + m:] = kin.K_a, kin.K_d, kin.K_x
    # rebound, not written into: a report of these kernels may hold the previous arrays
    ws.N, ws.A, ws.B = (np.array(a, dtype=float) for a in (kin.N, kin.A, kin.B))
    if kin.J_inv is not None:
        ws.J_inv = np.array(kin.J_inv, dtype=float)
    return kern, ws, kin


def _solve_square(M, rhs, what):
    try:
        x = _solve(M, rhs)
    except np.linalg.LinAlgError:
        raise SingularityError(f"{what}: the matrix is singular") from None
    if not np.all(np.isfinite(x)):
        raise SingularityError(f"{what}: the solve gave non-finite values")
    return x


def _inverse_checked(H, what):
    """H^-1 of a small square H, or SingularityError when H is singular to RANK_TOL.

    ``np.linalg.solve`` only fails on an exactly singular matrix: at a (numerically)
    singular configuration it returns finite values of order 1e12 and more. The 1-norm
    condition number (within a factor n of the 2-norm one) is compared with 1 / RANK_TOL.
    """
    try:
        Hi = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        raise SingularityError(f"{what}: the matrix is singular") from None
    cond = np.linalg.norm(H, 1) * np.linalg.norm(Hi, 1)
    if not np.isfinite(cond) or cond * RANK_TOL > 1.0:
        raise SingularityError(f"{what}: the matrix is singular (condition number {cond:.1e})")
    return Hi


def _complement(robot, known) -> np.ndarray:
    """The velocity indices not in ``known`` (robot.idx_x or robot.idx_a), computed once per robot
    and index set (np.setdiff1d was a third of each call of the planner's dense effort samples)."""
    cache = robot.__dict__.setdefault("_complements", {})
    key = np.asarray(known).tobytes()
    other = cache.get(key)
    if other is None:
        other = cache[key] = np.setdiff1d(np.arange(robot.model.nv), known)
    return other


def _closed_state(robot, data, q, known, rate, acc, what, closure_tol=CLOSURE_TOL, v_idle=None):
    """(v, a) with the ``known`` velocity coordinates set to (rate, acc), the others from
    K v = 0 and K a + Kdot v = 0 (one inverse of the other columns of K, condition-checked).
    q must be nq finite numbers (InvalidInputError) and closed to ``closure_tol`` (ClosureError,
    see :func:`~parallel_ctc.kinematics.analyze`; checked on the same kinematics pass)."""
    q = check_configuration(robot, q, "configuration q")
    closure_tol = check_closure_tol(closure_tol)
    kern, ws = robot.python_kernels, robot.python_workspace(data)
    _, r_closure = kern.closure(ws, q, True)
    if closure_tol is not None:
        _closed_or_raise(robot, r_closure, closure_tol, "configuration q")
    K = ws.K.copy()
    other = _complement(robot, known)
    if kern.n_idle:
        return _closed_state_idle(robot, kern, ws, q, K, known, other, rate, acc, what, v_idle)
    if v_idle is not None:
        raise InvalidInputError(f"v_idle: robot '{robot.name}' keeps no idle motion (only 'idle: keep' carries them); "
                                "leave v_idle out")
    Hi = _inverse_checked(K[:, other], what)
    Kk = K[:, known]
    v = np.zeros(robot.model.nv)
    v[known] = rate
    v[other] = Hi @ (-Kk @ rate)
    gamma = kern.closure_drift(ws, q, v)
    a = np.zeros(robot.model.nv)
    a[known] = acc
    a[other] = Hi @ (-Kk @ acc - gamma)
    return v, a


def _closed_state_idle(robot, kern, ws, q, K, known, other, rate, acc, what, v_idle):
    """(v, a) of :func:`_closed_state` with idle motions kept (``idle: keep``): minimum-norm rates plus
    ``v_idle``, idle accelerations from the idle dynamics (hotpath/python/idle.py, ``closed_state``)."""
    v_idle = None if v_idle is None else _tree_vec(robot, v_idle, "idle velocity v_idle")
    out = _idle_kernels.closed_state(kern, ws, q, K, known, other, rate, acc, v_idle)
    if out is None:
        raise SingularityError(f"{what}: the matrix is singular")
    if out is False:
        raise InvalidInputError("v_idle must be a tree velocity along the idle motions (K v_idle = 0 with the "
                                "actuated and platform parts zero); take it from idle_directions(robot, data, q)")
    return out


def state_from_platform(robot, data, q, xd, xdd, *, closure_tol=CLOSURE_TOL, v_idle=None):
    """Closed velocity and acceleration (v, a) (nv,) from platform rates (xd, xdd) (n,) at closed q.

    Solves ``[K_a K_d] [qd_a; qd_d] = -K_x xd`` and the second-order relation
    ``K a + Kdot v = 0`` (eq. 16) for the actuated and passive parts. Defined through
    Type-2 singularities (only ``[K_a K_d]``, which is singular at Type-1 / leg
    singularities, is inverted). Raises :class:`SingularityError` where ``[K_a K_d]`` is
    singular (condition number above 1 / ``RANK_TOL``).

    With idle motions kept (``idle: keep``) the rates are the minimum-norm ones plus ``v_idle``
    (nv,), a velocity along the idle motions (default none), and the idle accelerations follow
    from the idle dynamics ``Z^T (M_t a + h) = 0`` (exact whatever the inertia along them).
    """
    xd = _vec(xd, robot.n, "platform velocity xd")
    xdd = _vec(xdd, robot.n, "platform acceleration xdd")
    return _closed_state(robot, data, q, robot.idx_x, xd, xdd,
                         "velocity from the platform (Type-1 or leg singularity)", closure_tol, v_idle)


def state_from_actuated(robot, data, q, qd_a, qdd_a, *, closure_tol=CLOSURE_TOL, v_idle=None):
    """Closed (v, a) (nv,) from actuated rates (qd_a, qdd_a) (n,) at closed q.

    Undefined at a Type-2 singularity, where ``[K_d K_x]`` is singular: raises
    :class:`SingularityError` (condition number above 1 / ``RANK_TOL``). ``v_idle``: see
    :func:`state_from_platform`.
    """
    qd_a = _vec(qd_a, robot.n, "actuated velocity qd_a")
    qdd_a = _vec(qdd_a, robot.n, "actuated acceleration qdd_a")
    return _closed_state(robot, data, q, robot.idx_a, qd_a, qdd_a,
                         "velocity from the actuators (Type-2 singularity)", closure_tol, v_idle)


def _check_regular(kin: KinematicsReport, what: str) -> None:
    """SingularityError where (6)/(17) are undefined: Type 2, Type 1, coordinate singularity."""
    if kin.type2:
        raise SingularityError(f"{what} is undefined at a Type-2 singularity (delta = {kin.delta:.2e})")
    if kin.coordinates:
        raise SingularityError(f"{what} is undefined at a {kin.hint}")
    if kin.type1 or kin.J_inv is None:
        d = "" if kin.t_1 is None else f", lost actuated direction t_1 = {np.round(kin.t_1, 4).tolist()}"
        raise SingularityError(
            f"{what} is undefined at a Type-1 (serial) singularity (beta = {kin.beta:.1e} <= {TYPE1_TOL:g}{d}): "
            "a leg is stretched or folded; keep the platform inside the workspace"
        )


def _vec(x, n, what):
    """x as a finite (n,) float vector (InvalidInputError naming ``what`` otherwise)."""
    return _check_vec(x, n, what)


# ------------------------------------------------------------------------------ w_b, w_p
@dataclass(frozen=True)
class Wrenches:
    """w_b (n,) on the actuated joints and w_p (n,) on the platform (eqs. 4, 5, 14, 15).

    ``f`` (nv,) is the tree inverse dynamics, ``lambda_d`` (nc,) = K_d^{T+} f_d the
    minimum-norm closure forces balancing the passive joints, ``kin`` the kinematics
    report at q.
    """

    w_b: np.ndarray
    w_p: np.ndarray
    f: np.ndarray
    lambda_d: np.ndarray
    kin: KinematicsReport


def wrenches(robot, data, q, v, a, *, kin: KinematicsReport | None = None, closure_tol=CLOSURE_TOL) -> Wrenches:
    """w_b and w_p from a consistent tree state (q, v, a) (nq,), (nv,), (nv,).

    Without ``kin`` (the report at q, which then vouches for q) q must be closed: see
    :func:`~parallel_ctc.kinematics.analyze` for ``closure_tol`` (ClosureError otherwise;
    None for a configuration open on purpose). The same holds for every model below.
    """
    v, a = _tree_vec(robot, v, "velocity v"), _tree_vec(robot, a, "acceleration a")
    kern, ws, kin = _kernel_state(robot, data, q, kin, closure_tol)
    kern.wrenches(ws, np.asarray(q, dtype=float), v, a)
    return Wrenches(w_b=np.array(ws.w_b), w_p=np.array(ws.w_p), f=np.array(ws.f), lambda_d=np.array(ws.lam), kin=kin)


_IRREGULAR = _codes.TYPE2 | _codes.COORDINATES | _codes.TYPE1 | _codes.TYPE1_EXACT


def inverse_dynamics(robot, data, q, v, a, *, kin=None, closure_tol=CLOSURE_TOL) -> np.ndarray:
    """Inverse dynamic model (6): tau = w_b + J_inv^-T w_p = w_b - B^T A^-T w_p (n,).

    Raises :class:`~parallel_ctc.errors.SingularityError` at a Type-2 singularity, where
    (6) is undefined (use :func:`minimum_norm_torque`, eq. 13). q (nq,), v (nv,), a (nv,) must be
    finite and of these sizes (InvalidInputError naming the argument, before any singularity test).
    """
    v = _tree_vec(robot, v, "velocity v")
    a = _tree_vec(robot, a, "acceleration a")
    if kin is None:
        # the hot path: the kernels' analyze and (6) on the workspace, no report unless irregular
        q = check_configuration(robot, q, "configuration q")
        closure_tol = check_closure_tol(closure_tol)
        ws = robot.workspace(data)
        kern = data.kernels
        out = kern.analyze(ws, q, 0.0 if closure_tol is None else closure_tol, False)
        if out.flags & _codes.OPEN:
            _closed_or_raise(robot, out.closure_error, closure_tol, "configuration q")
        if out.flags & _IRREGULAR:
            kin = report_from_workspace(robot, ws, q, out)
    else:
        kern, ws, kin = _kernel_state(robot, data, q, kin, closure_tol)
    if kin is not None:
        if kin.type2:
            raise SingularityError(
                "the inverse dynamic model (6) is undefined at a Type-2 singularity; use minimum_norm_torque (13)"
            )
        _check_regular(kin, "the inverse dynamic model (6)")
    if kern.inverse_dynamics(ws, np.asarray(q, dtype=float), v, a):
        raise SingularityError("A^T mu = w_p (Type-2 singularity): the matrix is singular (or the solve is not finite)")
    return np.array(ws.tau)


# ------------------------------------------------------------------------------ (17)
@dataclass(frozen=True)
class GeneralModel:
    """General dynamic model (17): tau = M qdd_a + c, with (16) xdd = J_inv^-1 qdd_a + b'.

    M (n, n) = W^T M_t W, c (n,) = W^T (M_t a_0 + h_t + friction), W (nv, n) the
    admissible-velocity basis (K W = 0, actuated block I), a_0 (nv,) the drift acceleration
    (zero actuated part), b' (n,) = its platform part.
    """

    M: np.ndarray
    c: np.ndarray
    W: np.ndarray
    a0: np.ndarray
    b_prime: np.ndarray
    v: np.ndarray
    kin: KinematicsReport

    def torque(self, qdd_a) -> np.ndarray:
        """tau = M qdd_a + c (n,)."""
        return self.M @ np.asarray(qdd_a, dtype=float) + self.c


@dataclass(frozen=True)
class TreeTerms:
    """Tree quantities at a closed state (q, v) shared by the general and simplified models:
    the closure drift gamma = Kdot v (nc,), M_t (nv, nv) and h = rnea(q, v, 0) + friction (nv,)."""

    gamma: np.ndarray
    Mt: np.ndarray
    h: np.ndarray


def tree_terms(robot, data, q, v) -> TreeTerms:
    """Compute :class:`TreeTerms` once, to pass to :func:`general_model` and :func:`simplified_model`.

    M_t from ``crba`` (its upper triangle, mirrored), gamma from :func:`closure_drift`. q (nq,), v (nv,)
    finite (InvalidInputError otherwise)."""
    q, v = _tree_vec(robot, q, "configuration q"), _tree_vec(robot, v, "velocity v")
    ws = robot.python_workspace(data)
    robot.python_kernels.tree_terms(ws, q, v)
    return TreeTerms(gamma=np.array(ws.gamma), Mt=np.array(ws.Mt), h=np.array(ws.h))


def _tree_terms_into(robot, kern, ws, q, v, terms):
    """The tree terms at (q, v) in the workspace: ``terms`` copied in, or computed by the kernel."""
    if terms is None:
        kern.tree_terms(ws, q, v)
    else:
        ws.gamma[:], ws.Mt[:], ws.h[:] = terms.gamma, terms.Mt, terms.h


def general_model(robot, data, q, qd_a=None, *, v=None, kin=None, terms: TreeTerms | None = None,
                  closure_tol=CLOSURE_TOL) -> GeneralModel:
    """The general model (17) at closed q with actuated velocity qd_a (or full closed v).

    Undefined at a Type-2 singularity (raises :class:`SingularityError`). ``terms`` (with
    ``v``): :func:`tree_terms` at the same (q, v), to share them with :func:`simplified_model`.
    ``closure_tol``: see :func:`wrenches` (used only without ``kin``).
    """
    kern, ws, kin = _kernel_state(robot, data, q, kin, closure_tol)
    _check_regular(kin, "the general model (17)")
    if v is not None:
        v = _tree_vec(robot, v, "velocity v")
    if terms is not None and v is None:
        raise InvalidInputError("general_model: 'terms' are evaluated at a velocity, so pass that v too")
    q = np.asarray(q, dtype=float)
    n = robot.n
    if v is None:
        # v = W qd_a first (the admissible-velocity basis, one solve), then the model at that v
        qd_a = _vec(qd_a, n, "actuated velocity qd_a")
        H = np.hstack((kin.K_d, kin.K_x))
        if H.shape[0] < H.shape[1]:  # idle motions kept: the minimum-norm rates (no idle velocity)
            Wdx = -np.linalg.lstsq(H, kin.K_a, rcond=RANK_TOL)[0]
        else:
            Wdx = _solve_square(H, -kin.K_a, "admissible velocities (Type-2 singularity)")
        W = np.zeros((robot.model.nv, n))
        W[robot.idx_a, :] = np.eye(n)
        W[np.concatenate([robot.idx_d, robot.idx_x])] = Wdx
        v = W @ qd_a
        what = "drift acceleration (Type-2 singularity)"
    else:
        what = "admissible velocities (Type-2 singularity)"
    _tree_terms_into(robot, kern, ws, q, v, terms)
    if kern.general_model(ws, v):
        raise SingularityError(f"{what}: the matrix is singular (or the solve gave non-finite values)")
    a0 = np.array(ws.a0)
    return GeneralModel(M=np.array(ws.M), c=np.array(ws.c), W=np.array(ws.W), a0=a0, b_prime=a0[robot.idx_x].copy(),
                        v=v, kin=kin)


# ------------------------------------------------------------------------------ (21)
@dataclass(frozen=True)
class SimplifiedModel:
    """Simplified model (21)-(22): tau' = w_b = M_q u + c_q, finite through Type-2 singularities.

    w_b is evaluated with the actuated acceleration u, the platform acceleration of the
    plan ``xdd_plan`` and the passive accelerations from the closure in the least-squares
    sense (``a_d = -K_d^+ (K_a u + K_x xdd_plan + Kdot v)``), so only K_d^+ appears.
    M_q (n, n), c_q (n,).
    """

    M_q: np.ndarray
    c_q: np.ndarray
    kin: KinematicsReport

    def torque(self, u) -> np.ndarray:
        return self.M_q @ np.asarray(u, dtype=float) + self.c_q


def simplified_model(robot, data, q, v, xdd_plan=None, *, kin=None, terms: TreeTerms | None = None,
                     closure_tol=CLOSURE_TOL) -> SimplifiedModel:
    """M_q and c_q of (21) at the closed state (q, v) with the planned platform acceleration.

    ``terms``: :func:`tree_terms` at the same (q, v), to share them with :func:`general_model`.
    ``closure_tol``: see :func:`wrenches` (used only without ``kin``).
    """
    v = _tree_vec(robot, v, "velocity v")
    kern, ws, kin = _kernel_state(robot, data, q, kin, closure_tol)
    n = robot.n
    xdd = np.zeros(n) if xdd_plan is None else _vec(xdd_plan, n, "planned platform acceleration")
    _tree_terms_into(robot, kern, ws, np.asarray(q, dtype=float), v, terms)
    kern.simplified_model(ws, xdd)
    return SimplifiedModel(M_q=np.array(ws.Mq), c_q=np.array(ws.cq), kin=kin)


# ------------------------------------------------------------------------------ (9)
def criterion(robot, data, q, v, a, *, kin=None, closure_tol=CLOSURE_TOL) -> float:
    """Degeneracy criterion (9): t_s^T w_p (N or N m), which must vanish at a Type-2 crossing."""
    w = wrenches(robot, data, q, v, a, kin=kin, closure_tol=closure_tol)
    return float(w.kin.t_s @ w.w_p)


def criterion_along(robot, data, Q, V, A) -> np.ndarray:
    """Criterion (9) t_s^T w_p (N,) along sampled closed states Q (N, nq), V and A (N, nv).

    :meth:`parallel_ctc.planning.CrossingPlan.sample` gives such states for a planned
    trajectory (its ``criterion`` field is this function's result).
    """
    Q, V, A = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (Q, V, A))
    if not (len(Q) == len(V) == len(A)):
        raise InvalidInputError(f"Q, V, A need the same number of samples, got {len(Q)}, {len(V)}, {len(A)}")
    return np.array([criterion(robot, data, q, v, a) for q, v, a in zip(Q, V, A)])


# ------------------------------------------------------------------------------ section 3.3
def smooth_step(t: float) -> float:
    """C-infinity monotonic step: 0 for t <= 0, 1 for t >= 1, exp(-1/t) / (exp(-1/t) + exp(-1/(1-t))).

    t NaN: InvalidInputError (the step of an undefined argument is undefined)."""
    if t != t:
        raise InvalidInputError("smooth_step: t is NaN; expected a real number (inf counts as beyond 1)")
    if t <= 0.0:
        return 0.0
    if t >= 1.0:
        return 1.0
    a = math.exp(-1.0 / t)
    b = math.exp(-1.0 / (1.0 - t))
    return a / (a + b)


def transition(abs_delta: float, eps: float, alpha: float) -> float:
    """Attenuation g in [0, 1]: 0 for |delta| < eps, 1 for |delta| >= alpha eps, smooth between."""
    if not (0.0 < eps < math.inf and 1.0 < alpha < math.inf):  # also refuses NaN
        raise InvalidInputError(f"need eps > 0 and alpha > 1 (finite), got eps={bounded_repr(eps)}, alpha={bounded_repr(alpha)}")
    if not abs_delta == abs_delta:  # NaN would give a NaN attenuation (and sigma)
        raise InvalidInputError("transition: |delta| is NaN; the kinematics that produced it had non-finite input")
    return smooth_step((abs_delta - eps) / ((alpha - 1.0) * eps))


def sigma_function(delta: float, eps: float, alpha: float) -> float:
    """The switching function sigma of (24)/(27): 1 near (|delta| < eps), 0 far (>= alpha eps)."""
    return 1.0 - transition(abs(delta), eps, alpha)


def projector_G(robot, kin: KinematicsReport, eps=None, alpha=None) -> np.ndarray:
    """G = J_inv^{T+} J_inv^T with the smooth attenuation of section 3.3 (n, n).

    With the SVD of the homogenised ``J_h^T = V S U^T`` (see :mod:`parallel_ctc.kinematics`),
    ``G = S_a^-1 U diag(g_i) U^T S_a`` where ``g_i = transition(s_i / s_max, eps, alpha)``:
    every singular value whose ratio to the largest falls below ``alpha eps`` is
    attenuated, so a rank loss k > 1 is handled like k = 1. Far from singularity G = I;
    for |delta| < eps it is the projector that removes the torque direction producing no
    platform force (``J_inv^T (I - G) = 0`` at the singularity). For actuators of one kind
    (all revolute or all prismatic) G is symmetric.
    """
    eps = robot.eps if eps is None else float(eps)
    alpha = robot.alpha if alpha is None else float(alpha)
    n = robot.n
    if kin.J_inv is None:
        raise SingularityError("G is undefined at a Type-1 singularity (J_inv does not exist)")
    delta = getattr(kin, "delta", None)
    if delta is not None and abs(delta) >= alpha * eps and eps > 0 and alpha > 1:
        # every ratio s_i / s_max >= |delta| >= alpha eps: every g_i is 1 (fast path, same result)
        return np.eye(n)
    s_a, s_x_inv = _scales(robot)
    J_h = (s_a[:, None] * kin.J_inv) * s_x_inv[None, :]
    s, U = _svd_small(J_h.T)  # right singular vectors of J_h^T = left singular vectors of J_h
    smax = s[0]
    g = np.array([transition(si / smax if smax > 0 else 0.0, eps, alpha) for si in s])
    if np.all(g == 1.0):
        return np.eye(n)
    G_h = (U * g[None, :]) @ U.T
    return (G_h / s_a[None, :]) * s_a[:, None] if not np.all(s_a == s_a[0]) else G_h


def _exact_solution(robot, data, q, v, a, kin, what, closure_tol=CLOSURE_TOL):
    """(tau* of (13), the exact projector G = J_inv^{T+} J_inv^T) at a consistent state."""
    w = wrenches(robot, data, q, v, a, kin=kin, closure_tol=closure_tol)
    J = w.kin.J_inv
    if J is None:
        raise SingularityError(f"{what} is undefined at a Type-1 singularity")
    JTp = np.linalg.pinv(J.T, rcond=RANK_TOL)
    G = JTp @ J.T
    return G @ w.w_b + JTp @ w.w_p, G


def minimum_norm_torque(robot, data, q, v, a, *, kin=None, closure_tol=CLOSURE_TOL) -> np.ndarray:
    """tau* = G w_b + J_inv^{T+} w_p (13), the exact solution with zero overconstraint.

    Here the pseudo-inverse is the exact Moore-Penrose one (singular values below
    ``RANK_TOL`` relative are dropped); (13) is exact at a Type-2 singularity when the
    criterion (9) holds and equals (6) away from it.
    """
    return _exact_solution(robot, data, q, v, a, kin, "tau* (13)", closure_tol)[0]


def torque_family(robot, data, q, v, a, eta, *, kin=None, closure_tol=CLOSURE_TOL) -> np.ndarray:
    """All exact solutions (12): tau* + (I - G) eta, with the overconstraint eta (n,)."""
    eta = _vec(eta, robot.n, "overconstraint eta")
    tau, G = _exact_solution(robot, data, q, v, a, kin, "the family (12)", closure_tol)
    return tau + (np.eye(robot.n) - G) @ eta
