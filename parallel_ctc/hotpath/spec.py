"""What the hot-path kernels know of a robot: plain arrays and numbers, built once per robot.

:func:`build_spec` reads a robot (any object with the attributes of
:class:`parallel_ctc.description.ParallelRobot`; nothing is imported from the modules above
this layer) and precomputes the structure the kernels use: the closure frames and rows, the
block structure of ``K_d`` for the closed-form left null space, the homogenising scales of the
proximity metric (kinematics notes), the joint friction of the model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["RobotSpec", "ClosureSpec", "build_spec"]


@dataclass(frozen=True)
class ClosureSpec:
    """One loop closure: frame ``frame1_id`` (leg tip) on ``frame2_id`` (platform).

    ``kind`` ``"point"`` or ``"frame"``; ``rows`` the kept rows of ``[p1 - p2, log3(R2^T R1)]``
    (0-5); ``leg_joints`` the v-indices of the leg's joints; ``offset`` its first row in the
    stacked residual.
    """

    frame1_id: int
    frame2_id: int
    kind: str
    rows: tuple
    leg_joints: tuple
    offset: int


@dataclass(frozen=True)
class RobotSpec:
    """The robot as the kernels see it (shapes in the field comments; read-only)."""

    model: Any  # pin.Model of the virtual tree
    name: str
    n: int
    m: int
    nc: int
    nq: int
    nv: int
    idx_a: np.ndarray  # (n,) int64, v-indices of the actuated coordinates
    idx_d: np.ndarray  # (m,) passive
    idx_x: np.ndarray  # (n,) platform
    idx_qa: np.ndarray  # (n,) q-indices of the actuated coordinates
    L: float  # characteristic length (m)
    eps: float  # switching threshold on |delta|
    alpha: float  # sigma goes from 1 to 0 between eps and alpha eps
    actuated_is_prismatic: np.ndarray  # (n,) bool
    platform_is_rotation: np.ndarray  # (n,) bool
    free_flyer: bool
    closures: tuple  # of ClosureSpec
    closure_rows: tuple  # per closure: (len(rows),) int64 rows in the stacked residual
    row_scale: np.ndarray | None  # (nc,) 1 on translation rows, L on rotation rows; None if all 1
    point_only: bool  # no rotation row kept
    has_angle_chain: bool  # two or more 1-DoF rotation platform coordinates (Euler-type angles)
    kd_blocks: tuple | None  # per closure (rows, passive cols) when K_d is block diagonal, else None
    b_monomial: bool  # B is a permuted diagonal matrix (one actuator per closure block)
    s_a: np.ndarray  # (n,) 1 for prismatic actuators, L for revolute ones
    s_x_inv: np.ndarray  # (n,) 1/L for rotation platform coordinates, 1 for translations
    friction: np.ndarray  # (nv,) Coulomb friction of the model's joints
    damping: np.ndarray  # (nv,) viscous damping
    body_joint_ids: tuple  # joints whose twists show a locked motion moving a body (legs + platform body)
    n_idle: int = 0  # idle motions kept (``idle: keep``): K_d has rank m - n_idle, nc = m + n - n_idle


def _block_plan(robot):
    """Per-closure block structure of K_d (rows, passive cols), or None (kinematics._block_plan)."""
    pos = {int(v): k for k, v in enumerate(robot.idx_d)}
    used = set()
    plan = []
    model = robot.model
    for c, rows in zip(robot.closures, robot.closure_rows):
        # a frame2 moved by a passive joint (a loop cut between two legs, as SDF and MJCF write them)
        # puts that joint's column in this closure's rows too: K_d is not block diagonal by closure
        for i in model.supports[model.frames[c.frame2_id].parentJoint]:
            if any(v in pos for v in range(model.joints[i].idx_v, model.joints[i].idx_v + model.joints[i].nv)):
                return None
        cols = [pos[v] for v in c.leg_joints if v in pos]
        if any(k in used for k in cols) or len(rows) != len(cols) + 1 or len(rows) not in (1, 2, 3):
            return None
        used.update(cols)
        plan.append((np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)))
    if len(used) != robot.m:
        return None
    return tuple(plan)


def build_spec(robot) -> RobotSpec:
    """The :class:`RobotSpec` of ``robot`` (a ParallelRobot or an object with its attributes)."""
    model = robot.model
    L = float(robot.characteristic_length)
    closures = []
    for c, rows in zip(robot.closures, robot.closure_rows):
        closures.append(ClosureSpec(int(c.frame1_id), int(c.frame2_id), str(c.kind), tuple(int(r) for r in c.rows),
                                    tuple(int(v) for v in c.leg_joints), int(rows[0]) if len(rows) else 0))
    nc = int(robot.nc)
    r = np.ones(nc)
    for c, rows in zip(robot.closures, robot.closure_rows):
        for k, row in zip(rows, c.rows):
            if row >= 3:
                r[k] = L
    row_scale = None if np.all(r == 1.0) else r
    point_only = not any(c.kind == "frame" and any(rr >= 3 for rr in c.rows) for c in robot.closures)
    rot = [i for i in robot.platform_joint_ids if model.joints[i].nv == 1 and "JointModelR" in model.joints[i].shortname()]
    n_idle = max(int(robot.m) + int(robot.n) - int(robot.nc), 0)
    blocks = _block_plan(robot) if not n_idle else None
    idx_a = set(int(i) for i in robot.idx_a)
    acts = [sorted(set(c.leg_joints) & idx_a) for c in robot.closures]
    b_mono = bool(blocks is not None and len(blocks) == robot.n and all(len(a) == 1 for a in acts)
                  and len({a[0] for a in acts}) == robot.n)
    s_a = np.where(np.asarray(robot.actuated_is_prismatic, dtype=bool), 1.0, L)
    s_x_inv = np.where(np.asarray(robot.platform_is_rotation, dtype=bool), 1.0 / L, 1.0)
    body = list(robot.actuated_joint_ids) + list(robot.passive_joint_ids)
    if not all(str(j).startswith("virtual_platform_") for j in robot.platform_joints):
        body.append(robot.platform_joint_ids[-1])
    return RobotSpec(
        model=model, name=str(robot.name), n=int(robot.n), m=int(robot.m), nc=nc, nq=int(model.nq), nv=int(model.nv),
        idx_a=np.asarray(robot.idx_a, dtype=np.int64), idx_d=np.asarray(robot.idx_d, dtype=np.int64),
        idx_x=np.asarray(robot.idx_x, dtype=np.int64), idx_qa=np.asarray(robot.idx_qa, dtype=np.int64),
        L=L, eps=float(robot.eps), alpha=float(robot.alpha),
        actuated_is_prismatic=np.asarray(robot.actuated_is_prismatic, dtype=bool),
        platform_is_rotation=np.asarray(robot.platform_is_rotation, dtype=bool), free_flyer=bool(robot.free_flyer),
        closures=tuple(closures), closure_rows=tuple(np.asarray(x, dtype=np.int64) for x in robot.closure_rows),
        row_scale=row_scale, point_only=point_only, has_angle_chain=len(rot) >= 2, kd_blocks=blocks,
        b_monomial=b_mono, s_a=s_a, s_x_inv=s_x_inv,
        friction=np.array(model.friction, dtype=float), damping=np.array(model.damping, dtype=float),
        body_joint_ids=tuple(int(j) for j in body), n_idle=n_idle,
    )
