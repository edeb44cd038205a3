"""The closure equations: residual ``Phi(q)``, its Jacobian ``K``, and the Newton solves on them.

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
  and the factor matters (without it K is off dPhi/dv by ~1e-2).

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
with ``pin.integrate`` (so a free-flyer platform is handled on SE(3)): :func:`solve_closure`
over a chosen set of free coordinates, :func:`least_squares_closure` where no exact closure
exists, and :func:`close_actuated` (actuated coordinates fixed: the FGM from a guess, without
the choice of an assembly mode).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ClosureError, ConvergenceError, InvalidInputError
from ..hotpath import codes
from ..validation import MAX_ENTRY, bounded_repr, check_configuration, check_positive

__all__ = ["closure_residual", "closure_jacobian", "closure_residual_and_jacobian", "solve_closure",
           "least_squares_closure", "close_actuated", "closure_error", "check_closed", "check_closure_tol",
           "CLOSURE_TOL"]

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

# The closure kernels (residual, Jacobian, Newton, Levenberg-Marquardt) live in the hot-path layer
# (parallel_ctc.hotpath; the reference implementation: hotpath/python/closure.py); the functions
# below check their arguments, run the data's kernels (data.kernels) on its workspace and raise.


def closure_residual(robot, data, q) -> np.ndarray:
    """Closure residual Phi(q) (nc,): world translation rows (m), relative-rotation rows (rad)."""
    q = check_configuration(robot, q)  # InvalidInputError, not Pinocchio's ValueError
    ws = robot.workspace(data)
    data.kernels.closure(ws, q, False)
    return ws.phi.copy()


def closure_jacobian(robot, data, q) -> np.ndarray:
    """Closure Jacobian K = dPhi/dv (nc, nv) at q, exact also off the closure (see the module notes)."""
    q = check_configuration(robot, q)
    ws = robot.workspace(data)
    data.kernels.closure(ws, q, True)
    return ws.K.copy()


def closure_residual_and_jacobian(robot, data, q):
    """(Phi, K) at q in one kinematics pass (no argument check: the hot path); the arrays are the
    workspace's buffers, overwritten by the next call (copy to keep). With the Python backend they
    are ``data.phi`` and ``data.K_full``."""
    ws = robot.workspace(data)
    data.kernels.closure(ws, q, True)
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
        ws = robot.workspace(data)
        r = data.kernels.closure(ws, q, False).scaled_error
    _closed_or_raise(robot, r, closure_tol, what)


_FREE = {
    "passive_platform": ("idx_d", "idx_x"),
    "actuated_passive": ("idx_a", "idx_d"),
    "passive": ("idx_d",),
    "all": ("idx_a", "idx_d", "idx_x"),
}


def _free_code(free) -> int:
    try:
        return codes.FREE[free]
    except (KeyError, TypeError):
        raise InvalidInputError(f"free must be one of {sorted(_FREE)}, got {bounded_repr(free)}") from None


def _solution(data, ws):
    """The kernel's solution array (the Python kernels hand over a new array; native buffers are copied)."""
    return ws.q if data.kernels.backend == "python" else np.array(ws.q)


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
    status, it, r = data.kernels.solve_closure(ws, q, code, float(tol), int(max_iter), float(max_step),
                                                bool(jacobian_at_solution))
    if status:
        raise ConvergenceError(
            f"closure solve ({free}) did not converge in {max_iter} iterations: residual {r:.3e} (tolerance {tol:.1e}); "
            "the configuration is probably out of the workspace, or start from a closer guess",
            residual=r,
            iterations=max_iter,
        )
    return _solution(data, ws)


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
    r = data.kernels.least_squares_closure(ws, np.array(q0, dtype=float), code, int(max_iter), float(tol))
    return _solution(data, ws), r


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
    if np.any(np.abs(v) > MAX_ENTRY):  # beyond, Pinocchio's products overflow
        raise InvalidInputError(f"{what} = {bounded_repr(v.tolist())}: an entry exceeds {MAX_ENTRY:g} in magnitude")
    return v


def close_actuated(robot, data, q_a, guess=None, *, tol=1e-11, max_iter=60):
    """The closed configuration q (nq,) with actuated coordinates q_a, from ``guess``'s basin.

    The FGM without the choice of an assembly mode (Newton from ``guess``, default the
    robot's reference); :func:`~parallel_ctc.geometry.forward_geometry` adds that choice.
    """
    q_a = _check_vec(q_a, robot.n, "actuated coordinates q_a", robot.actuated_joints)
    q0 = np.array(robot.q_ref if guess is None else guess, dtype=float)
    if q0.shape != (robot.model.nq,):
        raise InvalidInputError(f"guess must have nq={robot.model.nq} entries, got shape {q0.shape}")
    q0[robot.idx_qa] = q_a
    return _solve_closure(robot, data, q0, "passive_platform", 0, tol, max_iter, 0.5, False)


def _close_platform(robot, data, x, guess=None, *, tol=1e-11, max_iter=60):
    """The closed configuration q (nq,) with platform coordinates x, from ``guess``'s basin (the
    IGM without the choice of a working mode; :func:`~parallel_ctc.geometry.inverse_geometry` adds it).

    ``guess`` defaults to the reference configuration (the neutral one for a robot without one).
    """
    x = _check_vec(x, robot.n, "platform coordinates x")
    q0 = robot.q_ref if guess is None else np.asarray(guess, dtype=float)
    if q0 is None:
        q0 = robot.neutral()
    q0 = robot.set_platform(q0, x)
    return solve_closure(robot, data, q0, "actuated_passive", tol=tol, max_iter=max_iter)
