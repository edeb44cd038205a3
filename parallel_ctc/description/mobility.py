"""The reference configuration of a description and the mobility check at it.

The loader closes the reference (the inverse geometry at ``reference.platform``, else closing
the seed) and checks that the closure Jacobian K has full row rank there and that the mobility
``nv - rank(K)`` equals the number of actuators.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ClosureError, DescriptionError, MobilityError, UnknownNameError
from ..geometry import closure_jacobian, inverse_geometry, solve_closure
from ..validation import bounded_repr
from .idle import _moving_joints, _null_basis, _sample_closed
from .model import ParallelRobot


def _close_reference(robot: ParallelRobot, ypath: Path, *, square: bool = True, guess=None) -> np.ndarray:
    """A closed configuration at ``reference`` (IGM at reference.platform, else closing from the seed).

    ``square=False`` (a description with idle motions, fewer rows than unknowns) solves by
    minimum-norm Gauss-Newton steps. ``guess`` replaces neutral + seed as the start.
    """
    ref = robot.options.get("reference") or {}
    if guess is None:
        q0 = robot.neutral()
        for j, val in (ref.get("seed") or {}).items():
            if j not in robot._joint_ids:
                raise UnknownNameError(
                    f"{ypath.name}: reference.seed names unknown joint {bounded_repr(j)}; valid joints: {sorted(robot._joint_ids)}"
                )
            jm = robot.model.joints[robot._joint_ids[j]]
            if jm.nv != 1:
                raise DescriptionError(
                    f"{ypath.name}: reference.seed.{j}: joint '{j}' has {jm.nv} DoF; seed only 1-DoF joints"
                )
            if jm.nq == 2:  # a continuous joint: (cos, sin) of the angle
                q0[jm.idx_q : jm.idx_q + 2] = (np.cos(val), np.sin(val))
            else:
                q0[jm.idx_q] = val
    else:
        q0 = np.array(guess, dtype=float)
    data = robot.create_data()
    if "platform" in ref:
        x = np.asarray(ref["platform"], dtype=float)
        q0 = robot.set_platform(q0, x)
        try:
            if square:
                return inverse_geometry(robot, data, x, guess=q0, working_mode=None)
            return solve_closure(robot, data, q0, free="actuated_passive", max_iter=100)
        except ClosureError as exc:
            raise ClosureError(
                f"{ypath.name}: the reference configuration cannot be closed ({exc}); "
                "give a reachable reference.platform and a reference.seed near a closed configuration"
            ) from exc
    try:
        return solve_closure(robot, data, q0, free="passive_platform", max_iter=100)
    except ClosureError as exc:
        raise ClosureError(f"{ypath.name}: the reference configuration cannot be closed ({exc}); add 'reference.platform'") from exc


def _rank(K: np.ndarray) -> int:
    """Numerical rank of K (singular values above a tolerance scaled by its size and largest one)."""
    sv = np.linalg.svd(K, compute_uv=False)
    tol = max(K.shape) * np.finfo(float).eps * (sv[0] if sv.size else 1.0) * 1e4
    return int(np.sum(sv > tol))


def _check_reference(robot: ParallelRobot, ypath: Path, *, guess=None, verify_samples: bool = False,
                     idle: int = 0) -> None:
    """Close the reference configuration and check the mobility at it.

    With ``verify_samples`` (after locking idle motions, or keeping them) the rank of K is also
    checked at two more closed configurations near the reference. ``idle``: the number of idle
    motions kept (``idle: keep``), which the mobility nv - rank(K) = n + idle includes.
    """
    q = _close_reference(robot, ypath, guess=guess, square=not idle)
    data = robot.create_data()
    K = closure_jacobian(robot, data, q)
    rank = _rank(K)
    if rank < robot.nc:
        hint = ""
        Z = _null_basis(K[:, robot.idx_d])
        if Z.size:
            idle = _moving_joints(Z, robot.passive_joints_v)
            hint = (f"; joints {bounded_repr(idle, 200)} also move with the actuated joints and the platform still "
                    "(an idle motion, locked once the redundant rows are dropped)")
        raise MobilityError(
            f"{ypath.name}: the closure Jacobian has {robot.nc} rows but rank {rank} at the reference configuration: "
            f"{robot.nc - rank} row(s) are redundant; drop them (a planar loop keeps rows [x, y]) or move the reference "
            f"away from a singularity{hint}"
        )
    mobility = robot.model.nv - rank
    if mobility != robot.n + idle:
        kept = f" + {idle} idle motion(s) kept" if idle else ""
        raise MobilityError(
            f"{ypath.name}: mobility nv - rank(K) = {robot.model.nv} - {rank} = {mobility} but {robot.n} actuators "
            f"are declared{kept}"
        )
    if verify_samples:
        rng = np.random.default_rng(7)
        for qs in _sample_closed(robot, data, q, 2, "passive_platform", rng):
            r = _rank(closure_jacobian(robot, data, qs))
            if r < robot.nc:
                what = ("keeping the idle motions" if idle else
                        f"locking the idle motions ({', '.join(m.locked_joint for m in robot.idle_motions)})")
                raise MobilityError(
                    f"{ypath.name}: after {what} "
                    f"the closure Jacobian has rank {r} < {robot.nc} at a closed configuration near the reference: "
                    "a locked joint does not remove its motion everywhere; describe the mechanism without the duplicated joints"
                )
    robot.q_ref = q
    robot.q_ref.setflags(write=False)
