"""First-order kinematics and singularity analysis of a closed configuration (eq. 3, 7).

At a closed configuration the closure Jacobian splits as ``K = [K_a K_d K_x]``
(columns of the actuated, passive and platform velocity coordinates). With ``N``
(n, nc) an orthonormal basis of the left null space of ``K_d`` (``N K_d = 0``),
multiplying ``K v = 0`` by N eliminates the passive rates:

    A = N K_x,   B = N K_a,   A xd + B qd_a = 0   (eq. 3),   J_inv = -B^-1 A

so that ``qd_a = J_inv xd``. N is defined up to an invertible factor T (A -> TA,
B -> TB); J_inv and everything derived from it are invariant.

Singularities (``KinematicsReport.singularity``, priority leg > type2 > coordinates > type1 >
near_type2 / near_coordinates > none):

- ``leg``: K_d loses column rank (N is then not defined);
- ``type2`` (parallel): A is singular, ``t_s`` spans null(A) (eq. 7), and the mechanism
  with its actuators locked is not rigid: a motion with qd_a = 0 and K v = 0 moves a leg
  body (or the platform body);
- ``coordinates``: A is singular but every such locked motion moves no body, only the
  platform coordinates (Euler angles at gimbal lock, e.g. rz = +-pi/2 in an rx-rz-ry
  chain). Not a Type-2 singularity: the models and controllers refuse it with a hint to
  choose other coordinates, and never switch models for it;
- ``type1`` (serial): ``beta <= TYPE1_TOL``, with ``beta = sigma_min(B_n)`` the Type-1
  proximity of :func:`type1_proximity` (B normalised so that it is dimensionless and
  independent of N and of units; 0 where B loses rank: a stretched or folded RR leg, a
  UPS leg at zero length) and ``t_1`` the lost actuated direction (B t_1 = 0). The
  general model (6)/(17) is undefined there as at Type 2. A ratio of B's singular values
  cannot serve: when all legs are stretched B ~ 0 with cond(B) = 1 (issue 9), and a
  boundary pose found by Newton is a double root, accurate to ~sqrt(tol) only, so an
  exact rank test never fires; beta has a fixed scale (column norms 1) and TYPE1_TOL sits
  above that resolution.
- ``near_type2``: none of the above, but ``|delta| < robot.eps`` (the robot's switching
  threshold eps, YAML ``singularity.eps``): the configuration is within the band where the
  multi-model controllers use the simplified model only (sigma = 1). A point of the Type-2
  locus typed with 6 digits (the five-bar's (0, 0.084493) m, delta ~ -4e-6) is reported so,
  while ``type2`` is kept for the rank loss to RANK_TOL (|delta| <= 1e-9). For a robot with
  an Euler-angle chain whose small |delta| comes from the coordinates (the weakest locked
  motion is mostly a self-motion of the angles, :func:`coordinate_weakness` below
  COORDINATE_WEAKNESS_TOL) the status is ``near_coordinates`` instead, as the controllers
  stop there rather than switch models.

Closure. ``analyze`` refuses a configuration that is not closed (ClosureError): the largest
closure residual must be at most ``closure_tol * L`` (``geometry.CLOSURE_TOL`` = 1e-6 by
default; rotation rows times L), read from the same forward kinematics as K. A caller
that works on purpose at an open configuration (an elastic plant, an estimate beyond the
fold) passes ``closure_tol=None``.

Proximity metric. With ``L`` the robot's characteristic length (YAML
``reference.characteristic_length``), the homogenised inverse Jacobian
``J_h = S_a J_inv S_x^-1`` expresses revolute actuator rates as ``L qd`` and platform
angular rates as ``L omega``, so that it is dimensionless (m/s to m/s). Then

    delta = sign(det J_inv) * sigma_min(J_h) / sigma_max(J_h)      (dimensionless, in [-1, 1])

It is invariant to the choice of N and of units, 0 at a Type-2 singularity (and
tends to 0 at a Type-1 one, where J_inv blows up), its sign is the assembly-mode
(aspect) label, and near a Type-2 singularity |delta| is proportional to the
distance to it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ._linalg import solve as _solve
from .errors import ClosureError
from .geometry import CLOSURE_TOL, _jacobian_from_data, assembly_modes, check_closed, close_actuated, closure_row_scale

__all__ = ["KinematicsReport", "analyze", "forward_geometry", "assembly_mode", "split_jacobian", "left_null_space", "type1_proximity",
           "locked_motions", "coordinate_weakness", "has_angle_chain", "RANK_TOL", "TYPE1_TOL",
           "COORDINATE_WEAKNESS_TOL", "CLOSURE_TOL", "STATUSES"]

#: every value of ``KinematicsReport.singularity``
STATUSES = ("none", "near_type2", "near_coordinates", "type1", "coordinates", "type2", "leg")

#: relative singular-value threshold below which a matrix is called rank deficient
RANK_TOL = 1e-9

#: threshold on the Type-1 proximity beta below which the report says ``type1``. A closed
#: configuration on the workspace boundary is a double root of the closure equations, which
#: Newton solves only to ~sqrt(tol) (about 1e-5 rad of elbow angle with tol = 1e-11): beta
#: is then ~1e-5, not 0, and the threshold must sit well above that resolution. With
#: beta = 1e-3 the actuator rates are ~1e3 times the (homogenised) platform rate; for the
#: five-bar that is an elbow angle of 2e-3 rad, 0.1 um inside the boundary.
TYPE1_TOL = 1e-3

#: relative size of the leg and platform twists below which a locked motion moves no body
RIGID_TOL = 1e-6

#: below this :func:`coordinate_weakness`, a small |delta| comes from the platform coordinates
#: (near gimbal lock), not from the mechanism: the controllers stop instead of switching models
COORDINATE_WEAKNESS_TOL = 0.5

_COORD_HINT = (
    "coordinate singularity: the platform coordinates (Euler angles) are singular here although the "
    "mechanism with its actuators locked is rigid; this is not a Type-2 singularity: choose other platform "
    "coordinates (another angle order, or fewer angles away from gimbal lock) for motions through this pose"
)
_TYPE1_HINT = (
    "Type-1 (serial) singularity: a leg is stretched or folded, the actuators can move along t_1 without "
    "moving the platform; the inverse dynamic model is undefined: keep the platform inside the workspace"
)


_NEAR_HINT = (
    "near a Type-2 singularity: |delta| = {d:.1e} < eps = {eps:g} (the switching threshold) but the rank is "
    "not lost; the general model (6)/(17) grows like 1/|delta| here and the multi-model controllers use the "
    "simplified model (21) only"
)
_NEAR_COORD_HINT = (
    "near a coordinate singularity: |delta| = {d:.1e} < eps = {eps:g} because the platform's Euler angles "
    "approach gimbal lock, not because of the mechanism; the controllers stop here: choose other platform "
    "coordinates for motions through this pose"
)


class _Probe:
    """The fields of a report that :func:`coordinate_weakness` reads (q and the K blocks)."""

    __slots__ = ("q", "K_a", "K_d", "K_x")

    def __init__(self, q, K_a, K_d, K_x):
        self.q, self.K_a, self.K_d, self.K_x = q, K_a, K_d, K_x


@dataclass(frozen=True)
class KinematicsReport:
    """First-order kinematics at a closed configuration ``q``.

    Shapes: K_a (nc, n), K_d (nc, m), K_x (nc, n), N (n, nc), A and B (n, n), J_inv
    (n, n) or None at a Type-1 singularity, t_s (n,) unit vector in platform velocity
    coordinates (m/s and rad/s components). ``singularity`` is ``"none"``, ``"near_type2"``,
    ``"near_coordinates"``, ``"type1"``, ``"type2"``, ``"coordinates"`` or ``"leg"``
    (priority leg > type2 > coordinates > type1 > near_type2 / near_coordinates > none);
    ``rank_loss`` counts the vanishing singular values of J_h (0 away from Type 2).
    ``type2`` means the rank loss itself (a singular value of J_h or A below RANK_TOL =
    1e-9 relative, so |delta| <= 1e-9); ``near_type2`` (also the bool field) means
    ``0 < |delta| < robot.eps``, the robot's switching threshold (YAML ``singularity.eps``,
    0.02 unless the description says otherwise), outside every exact singularity: e.g. a
    Type-2 point typed with 6 digits. ``near_coordinates``: the same band, but the small
    |delta| comes from the platform's Euler angles (coordinate_weakness <
    COORDINATE_WEAKNESS_TOL), not from the mechanism.
    ``beta`` (dimensionless, [0, 1]) is the Type-1 proximity, ``t_1`` (n,) the lost
    actuated direction at Type 1 (unit, in qd_a units, largest component positive),
    ``coordinates`` flags a coordinate singularity and ``hint`` says what to do at one.
    ``type1`` is True where beta <= TYPE1_TOL; ``J_inv`` is None only where B is singular
    to RANK_TOL.
    """

    q: np.ndarray
    K_a: np.ndarray
    K_d: np.ndarray
    K_x: np.ndarray
    N: np.ndarray
    A: np.ndarray
    B: np.ndarray
    J_inv: np.ndarray | None
    delta: float
    t_s: np.ndarray
    rank_loss: int
    singularity: str
    type1: bool
    type2: bool
    leg: bool
    cond_A: float
    cond_B: float
    cond_J: float
    singular_values: np.ndarray  # of J_h, descending
    beta: float = 1.0  # Type-1 proximity sigma_min(B_n), dimensionless in [0, 1]
    t_1: np.ndarray | None = None  # at Type 1: unit actuated-velocity direction with B t_1 = 0
    coordinates: bool = False  # A singular but the locked mechanism rigid (coordinate singularity)
    hint: str = ""  # what to do at a singularity ("" elsewhere)
    near_type2: bool = False  # |delta| < robot.eps outside every exact singularity (see the docstring)

    @property
    def assembly_mode(self) -> int:
        """Sign of det(J_inv) (+1/-1), 0 exactly at a singularity."""
        return 1 if self.delta > 0 else (-1 if self.delta < 0 else 0)

    def as_dict(self) -> dict:
        def arr(a):
            return None if a is None else np.asarray(a).tolist()

        return {
            "A": arr(self.A), "B": arr(self.B), "J_inv": arr(self.J_inv), "delta": float(self.delta),
            "t_s": arr(self.t_s), "rank_loss": int(self.rank_loss), "singularity": self.singularity,
            "cond_A": _finite(self.cond_A), "cond_B": _finite(self.cond_B), "cond_J": _finite(self.cond_J),
            "beta": float(self.beta), "t_1": arr(self.t_1), "type1": bool(self.type1), "type2": bool(self.type2),
            "leg": bool(self.leg), "coordinates": bool(self.coordinates), "hint": self.hint,
            "near_type2": bool(self.near_type2),
        }


_REPORT_DEFAULTS = {f.name: f.default for f in dataclasses.fields(KinematicsReport)
                    if f.default is not dataclasses.MISSING}


_row_scale = closure_row_scale


def _orthonormal_rows(N):
    """Rows spanning the row space of N (k, nc), orthonormal (QR)."""
    Q, _ = np.linalg.qr(np.asarray(N, dtype=float).T)
    return Q.T


def type1_proximity(robot, K_a, K_d, N, *, orthonormal=True, B=None):
    """Type-1 proximity ``beta`` and the normalised input matrix ``B_n`` (n, n).

    With the closure rows homogenised (rotation rows times the characteristic length L,
    so every row is a length), ``N_h`` an orthonormal basis of the left null space of the
    homogenised K_d and ``D`` the norms of the homogenised columns of K_a,

        B_n = N_h K_a,h D^-1,     beta = sigma_min(B_n)      (dimensionless, in [0, 1])

    Column j of B_n is the part of actuator j's effect on the closures that the passive
    joints cannot absorb, relative to the whole effect; beta = 0 exactly where B (eq. 3)
    loses rank (Type 1). Invariant to the choice of N (only its row space is used), to
    the units of each actuator (column scaling) and of lengths. For a five-bar or 3-RRR
    RR leg B_n is diagonal with entries sin(angle at the leg tip between the distal link
    and the line to the motor axis), 0 stretched or folded; for a UPS leg it is 1.
    ``N`` (n, nc) is the basis used for A and B; ``orthonormal`` says whether it is; ``B``
    (n, n) = N K_a may be passed to save its product. Returns ``(beta, B_n, D)``; on the
    five-bar fast path B_n and D are None when beta > TYPE1_TOL (not needed there).
    """
    r = _row_scale(robot)
    if r is None and orthonormal and B is not None and B.shape == (2, 2):
        # five-bar hot path: float arithmetic only
        c0, c1 = K_a.T.tolist()
        d0, d1 = math.hypot(*c0), math.hypot(*c1)
        if min(d0, d1) > 1e-12 * max(d0, d1):
            b11, b12, b21, b22 = B.ravel().tolist()
            beta = _sv2(b11 / d0, b12 / d1, b21 / d0, b22 / d1)[1]
            if beta > TYPE1_TOL:  # B_n and D are needed only for t_1
                return float(beta), None, None
            D = np.array([d0, d1])
            return float(beta), B / D, D
    if r is None:
        Ka = K_a
        Nh = N if orthonormal else _orthonormal_rows(N)
    else:
        Ka = r[:, None] * K_a
        Nh = _orthonormal_rows(N / r[None, :])
    D = np.sqrt((Ka * Ka).sum(axis=0))
    Dmax = float(D.max()) if D.size else 0.0
    if float(D.min()) > 1e-12 * Dmax:
        Bn = (B if (r is None and orthonormal and B is not None) else Nh @ Ka) / D
    else:
        keep = D > 1e-12 * max(Dmax, 1e-300)
        Bn = (Nh @ Ka) * np.where(keep, 1.0 / np.where(keep, D, 1.0), 0.0)[None, :]
    if Bn.shape == (2, 2):
        beta = _sv2(*Bn.ravel().tolist())[1]
    elif orthonormal and r is None and _b_is_monomial(robot):
        # one actuated joint per closure block: B is a permuted diagonal matrix
        beta = float(np.abs(Bn).max(axis=0).min())
    else:
        beta = float(np.linalg.svd(Bn, compute_uv=False)[-1])
    return float(beta), Bn, D


def _b_is_monomial(robot):
    """True when N has one row per closure block and each closure's leg holds exactly one
    actuated joint, a different one each (five-bar, 3-RRR, 6-UPS): B is then a permuted
    diagonal matrix (cached)."""
    flag = robot.__dict__.get("_b_monomial")
    if flag is None:
        blocks = _block_plan(robot)
        acts = [sorted(set(c.leg_joints) & set(int(i) for i in robot.idx_a)) for c in robot.closures]
        flag = (blocks is not None and len(blocks) == robot.n and all(len(a) == 1 for a in acts)
                and len({a[0] for a in acts}) == robot.n)
        robot._b_monomial = flag
    return flag


def _lost_direction(Bn, D):
    """Unit actuated-velocity direction t_1 (n,) with B t_1 ~ 0 (largest component positive)."""
    _, _, Vt = np.linalg.svd(Bn)
    v = Vt[-1]
    keep = D > 1e-12 * max(float(D.max()), 1e-300)
    u = np.where(keep, v / np.where(keep, D, 1.0), v)
    u = u / float(np.linalg.norm(u))
    k = int(np.argmax(np.abs(u)))
    return -u if u[k] < 0 else u


def locked_motions(robot, K, k):
    """The k motions (nv, k) of the mechanism with its actuators locked closest to K v = 0.

    Right singular vectors of ``[K_d K_x]`` (velocities with qd_a = 0) for its k smallest
    singular values, embedded in the tree velocity; at a singularity with rank loss k they
    span the locked mechanism's infinitesimal motions.
    """
    cols = np.concatenate([robot.idx_d, robot.idx_x]).astype(int)
    _, _, Vt = np.linalg.svd(K[:, cols])
    Z = np.zeros((robot.model.nv, k))
    Z[cols] = Vt[-k:].T
    return Z


def _moves_no_body(robot, data, q, Z):
    """True when no locked motion in Z (nv, k) moves a body of the mechanism.

    Checked on the twists (LOCAL_WORLD_ALIGNED joint Jacobians, homogenised with L) of
    every leg body (actuated and passive joints) and, for a platform given by URDF joints,
    of the platform body. A virtual platform (``platform: {frame: ...}``) is massless
    bookkeeping: its only physical content is the closure rows, which K Z = 0 already
    keeps at rest (its spin about a free axis of a partial rotation set is not a motion).
    """
    model, pd = robot.model, data.pin_data
    pin.computeJointJacobians(model, pd, q)
    L = robot.characteristic_length
    ids = list(robot.actuated_joint_ids) + list(robot.passive_joint_ids)
    if not all(str(j).startswith("virtual_platform_") for j in robot.platform_joints):
        ids.append(robot.platform_joint_ids[-1])
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    zs = np.sqrt(np.sum(Z[robot.idx_d] ** 2, axis=0) + np.sum(Z[robot.idx_x] ** 2, axis=0))
    for jid in ids:
        T = pin.getJointJacobian(model, pd, jid, lwa) @ Z  # (6, k)
        size = np.sqrt(np.sum(T[:3] ** 2, axis=0)) + L * np.sqrt(np.sum(T[3:] ** 2, axis=0))
        if np.any(size > RIGID_TOL * L * np.maximum(zs, 1e-300)):
            return False
    return True


def has_angle_chain(robot) -> bool:
    """True when two or more platform coordinates are 1-DoF rotations (Euler-type angles), the
    only platform coordinates that can be singular (a free-flyer's velocity never is; cached)."""
    flag = robot.__dict__.get("_angle_chain")
    if flag is None:
        m = robot.model
        rot = [i for i in robot.platform_joint_ids
               if m.joints[i].nv == 1 and "JointModelR" in m.joints[i].shortname()]
        flag = len(rot) >= 2
        robot._angle_chain = flag
    return flag


def coordinate_weakness(robot, data, kin) -> float:
    """How much of the weakest locked motion is a motion of the mechanism (dimensionless).

    With ``z`` the locked motion (qd_a = 0) of smallest ``|K z|`` (:func:`locked_motions`),
    the largest homogenised twist of a body it moves (legs; the platform body unless it is
    virtual), divided by ``|z|``. Near a Type-2 singularity the weak motion moves the
    legs and this is O(1); near a coordinate singularity it is mostly a self-motion of the
    angles and this vanishes with the distance to it (0 exactly there). ``kin``: the
    report at the configuration.
    """
    K = np.zeros((robot.nc, robot.model.nv))
    K[:, robot.idx_a], K[:, robot.idx_d], K[:, robot.idx_x] = kin.K_a, kin.K_d, kin.K_x
    z = locked_motions(robot, K, 1)[:, 0]
    model, pd = robot.model, data.pin_data
    pin.computeJointJacobians(model, pd, kin.q)
    L = robot.characteristic_length
    ids = list(robot.actuated_joint_ids) + list(robot.passive_joint_ids)
    if not all(str(j).startswith("virtual_platform_") for j in robot.platform_joints):
        ids.append(robot.platform_joint_ids[-1])
    worst = 0.0
    for jid in ids:
        T = pin.getJointJacobian(model, pd, jid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED) @ z
        worst = max(worst, float(np.linalg.norm(T[:3])) / L + float(np.linalg.norm(T[3:])))
    return worst / max(float(np.linalg.norm(z)), 1e-300)


def _finish(robot, data, q, K, K_a, K_d, K_x, N, A, B, leg, orthonormal, J_inv, delta, t, rank_loss,
            type1_exact, type2, cond_A, cond_B, cond_J, s):
    """Type-1 proximity, coordinate-singularity check, status; the report."""
    beta, Bn, D = type1_proximity(robot, K_a, K_d, N, orthonormal=orthonormal, B=B)
    type1 = bool(type1_exact or beta <= TYPE1_TOL)
    t_1 = _lost_direction(Bn, D) if type1 else None
    coordinates = False
    if type2 and not leg and data is not None:
        Z = locked_motions(robot, K, max(rank_loss, 1))
        if _moves_no_body(robot, data, q, Z):
            coordinates, type2 = True, False
    near = near_coord = False
    if not (leg or type2 or coordinates or type1) and abs(delta) < robot.eps:
        near = True
        if data is not None and has_angle_chain(robot):
            probe = _Probe(q, K_a, K_d, K_x)
            if coordinate_weakness(robot, data, probe) < COORDINATE_WEAKNESS_TOL:
                near, near_coord = False, True
    if leg:
        sing = "leg"
    elif type2:
        sing = "type2"
    elif coordinates:
        sing = "coordinates"
    elif type1:
        sing = "type1"
    elif near:
        sing = "near_type2"
    elif near_coord:
        sing = "near_coordinates"
    else:
        sing = "none"
    if coordinates:
        hint = _COORD_HINT
    elif type1 and not leg:
        hint = _TYPE1_HINT
    elif near:
        hint = _NEAR_HINT.format(d=abs(delta), eps=robot.eps)
    elif near_coord:
        hint = _NEAR_COORD_HINT.format(d=abs(delta), eps=robot.eps)
    else:
        hint = ""
    return _report(
        q=q.copy(), K_a=K_a, K_d=K_d, K_x=K_x, N=N, A=A, B=B, J_inv=J_inv, delta=float(delta), t_s=t,
        rank_loss=rank_loss, singularity=sing, type1=type1, type2=bool(type2), leg=leg, cond_A=float(cond_A),
        cond_B=float(cond_B), cond_J=float(cond_J), singular_values=np.asarray(s, dtype=float),
        beta=beta, t_1=t_1, coordinates=coordinates, hint=hint, near_type2=near,
    )


def _report(**fields) -> "KinematicsReport":
    """A KinematicsReport built without the frozen dataclass's per-field ``object.__setattr__``
    (about 3 us of the five-bar's analyze); same object as ``KinematicsReport(**fields)``,
    the fields not given take their defaults (tests/test_kinematics.py compares the two)."""
    rep = object.__new__(KinematicsReport)
    d = rep.__dict__
    d.update(_REPORT_DEFAULTS)
    d.update(fields)
    return rep


def _finite(x):
    return float(x) if np.isfinite(x) else None


def split_jacobian(robot, K):
    """(K_a, K_d, K_x) column blocks of the closure Jacobian K (nc, nv)."""
    return K[:, robot.idx_a], K[:, robot.idx_d], K[:, robot.idx_x]


def _split_views(robot, K):
    """(K_a, K_d, K_x) as column blocks of one permuted copy of K (one gather, cached perm)."""
    perm = getattr(robot, "_adx_perm", None)
    if perm is None:
        perm = np.concatenate([robot.idx_a, robot.idx_d, robot.idx_x]).astype(int)
        robot._adx_perm = perm
    Kp = K[:, perm]
    n, m = robot.n, robot.m
    return Kp[:, :n], Kp[:, n : n + m], Kp[:, n + m :]


def _sv2(a, b, c, d):
    """Singular values (s_max, s_min) of the 2x2 matrix [[a, b], [c, d]] (closed form)."""
    p, r, t = a * a + c * c, a * b + c * d, b * b + d * d
    half = 0.5 * (p + t)
    disc = math.sqrt(max(0.25 * (p - t) ** 2 + r * r, 0.0))
    s_max = math.sqrt(half + disc)
    det = abs(a * d - b * c)
    s_min = det / s_max if s_max > 0 else 0.0  # s_max s_min = |det|, exact near rank loss
    return s_max, s_min


def _analyze_2(robot, data, q, K, K_a, K_d, K_x, N, A, B, leg, orthonormal) -> "KinematicsReport":
    """:func:`analyze` for n = 2 with closed-form 2x2 algebra (same results, no LAPACK calls)."""
    a11, a12, a21, a22 = A.ravel().tolist()
    b11, b12, b21, b22 = B.ravel().tolist()
    sA = _sv2(a11, a12, a21, a22)
    sB = _sv2(b11, b12, b21, b22)
    cond_A = sA[0] / sA[1] if sA[1] > 0 else math.inf
    cond_B = sB[0] / sB[1] if sB[1] > 0 else math.inf
    type1 = sB[1] <= RANK_TOL * max(sB[0], 1e-300)
    typeA = sA[1] <= RANK_TOL * max(sA[0], 1e-300)
    s_a, s_x_inv = _scales(robot)
    if type1:
        J_inv = None
        delta = 0.0
        s = np.zeros(2)
        _, sv, Vt = np.linalg.svd(A)
        t = Vt[-1]
        rank_loss = int(np.sum(sv <= RANK_TOL * max(sv[0], 1e-300)))
        cond_J = math.inf
    else:
        detB = b11 * b22 - b12 * b21
        # J_inv = -B^-1 A
        j11 = -(b22 * a11 - b12 * a21) / detB
        j12 = -(b22 * a12 - b12 * a22) / detB
        j21 = -(-b21 * a11 + b11 * a21) / detB
        j22 = -(-b21 * a12 + b11 * a22) / detB
        J_inv = np.array([[j11, j12], [j21, j22]])
        sa0, sa1 = float(s_a[0]), float(s_a[1])
        sx0, sx1 = float(s_x_inv[0]), float(s_x_inv[1])
        J_h = np.array([[sa0 * j11 * sx0, sa0 * j12 * sx1], [sa1 * j21 * sx0, sa1 * j22 * sx1]])
        s, V = _svd_small(J_h)
        s0, s1 = float(s[0]), float(s[1])
        rank_loss = int(s1 <= RANK_TOL * max(s0, 1e-300))
        t = s_x_inv * V[:, -1]
        det = j11 * j22 - j12 * j21
        ratio = s1 / s0 if s0 > 0 else 0.0
        delta = math.copysign(ratio, det) if det != 0 else 0.0
        cond_J = s0 / s1 if s1 > 0 else math.inf
    t = t / math.sqrt(float(t @ t))
    if abs(t[1]) > abs(t[0]):
        if t[1] < 0:
            t = -t
    elif t[0] < 0:
        t = -t
    type2 = rank_loss > 0 or typeA
    rank_loss = max(rank_loss, int(typeA))
    if not (type1 or type2 or leg) and orthonormal and abs(delta) >= robot.eps and _row_scale(robot) is None:
        # regular configuration (the hot path): beta of type1_proximity in float arithmetic
        c0, c1 = K_a.T.tolist()
        d0, d1 = math.hypot(*c0), math.hypot(*c1)
        if d0 > 1e-12 * d1 and d1 > 1e-12 * d0:
            beta = _sv2(b11 / d0, b12 / d1, b21 / d0, b22 / d1)[1]
            if beta > TYPE1_TOL:
                return _report(
                    q=q.copy(), K_a=K_a, K_d=K_d, K_x=K_x, N=N, A=A, B=B, J_inv=J_inv, delta=float(delta), t_s=t,
                    rank_loss=rank_loss, singularity="none", type1=False, type2=False, leg=False,
                    cond_A=float(cond_A), cond_B=float(cond_B), cond_J=float(cond_J), singular_values=s, beta=beta,
                )
    return _finish(robot, data, q, K, K_a, K_d, K_x, N, A, B, leg, orthonormal, J_inv, delta, t, rank_loss,
                   bool(type1), type2, cond_A, cond_B, cond_J, s)


def _block_plan(robot):
    """Per-closure block structure of K_d, if any (cached).

    Returns a list of (rows, passive_cols) with disjoint passive columns covering all
    of idx_d and each block having exactly one more row than columns, or None.
    """
    plan = getattr(robot, "_kd_blocks", "unset")
    if plan != "unset":
        return plan
    pos = {int(v): k for k, v in enumerate(robot.idx_d)}
    used = set()
    plan = []
    for c, rows in zip(robot.closures, robot.closure_rows):
        cols = [pos[v] for v in c.leg_joints if v in pos]
        if any(k in used for k in cols) or len(rows) != len(cols) + 1 or len(rows) not in (1, 2, 3):
            plan = None
            break
        used.update(cols)
        plan.append((np.asarray(rows), np.asarray(cols, dtype=int)))
    if plan is not None and len(used) != robot.m:
        plan = None
    robot._kd_blocks = plan
    return plan


def _null_plan(robot):
    """Index arrays of the closed-form left null space (cached), or None.

    Groups the K_d blocks of :func:`_block_plan` by size: 1 row (no passive column), 2
    rows (1 column: the perpendicular) and 3 rows (2 columns: the cross product).
    """
    plan = getattr(robot, "_null_plan_cache", "unset")
    if plan != "unset":
        return plan
    blocks = _block_plan(robot)
    if blocks is None:
        plan = None
    else:
        g1 = [(i, rows[0]) for i, (rows, cols) in enumerate(blocks) if len(rows) == 1]
        g2 = [(i, rows[0], rows[1], cols[0]) for i, (rows, cols) in enumerate(blocks) if len(rows) == 2]
        g3 = [(i, *rows, *cols) for i, (rows, cols) in enumerate(blocks) if len(rows) == 3]

        def cols_of(g, k):
            return np.array([t[k] for t in g], dtype=int)

        plan = {
            "g1": tuple(cols_of(g1, k) for k in range(2)) if g1 else None,
            "g2": tuple(cols_of(g2, k) for k in range(4)) if g2 else None,
            "g3": tuple(cols_of(g3, k) for k in range(6)) if g3 else None,
            "ncols": max([len(c) for _, c in blocks] + [0]),
            # every block 2 rows x 1 passive column: the float path of left_null_space
            "g2_only": (tuple((int(i), int(r0), int(r1), int(c)) for i, r0, r1, c in g2)
                        if g2 and not g1 and not g3 else None),
        }
    robot._null_plan_cache = plan
    return plan


def left_null_space(robot, K_d):
    """Orthonormal basis N (n, nc) of the left null space of K_d (N K_d = 0).

    Uses a closed form (perpendicular / cross product) when K_d is block diagonal by
    closure with one more row than columns per block (legs of the five-bar, 3-RRR,
    6-UPS); otherwise the SVD. Returns (N, leg_singular) where leg_singular is True when
    K_d loses column rank (a leg singularity).
    """
    plan = _null_plan(robot)
    nc, m = K_d.shape
    if plan is not None and plan["g2_only"] is not None:
        # planar point closures, one passive column each (five-bar, 3-RRR): float arithmetic
        Kl = K_d.tolist()
        scale = max(max(max(row), -min(row)) for row in Kl) if m else 1.0
        tol = RANK_TOL * max(scale, 1e-300)
        rows = [[0.0] * nc for _ in range(robot.n)]
        leg_sing = False
        for i, r0, r1, c in plan["g2_only"]:
            u, w = -Kl[r1][c], Kl[r0][c]
            nn = math.hypot(u, w)
            if nn <= tol:
                leg_sing, nn = True, 1.0
            row = rows[i]
            row[r0], row[r1] = u / nn, w / nn
        return np.array(rows), leg_sing
    if plan is not None:
        N = np.zeros((robot.n, nc))
        scale = max(float(max(K_d.max(), -K_d.min())), 1e-300) if K_d.size else 1.0
        leg_sing = False
        if plan["g1"] is not None:
            i, r0 = plan["g1"]
            N[i, r0] = 1.0
        if plan["g2"] is not None:
            i, r0, r1, c = plan["g2"]
            u, w = -K_d[r1, c], K_d[r0, c]
            nn = np.sqrt(u * u + w * w)
            if nn.min() <= RANK_TOL * scale:
                leg_sing = True
                nn = np.where(nn <= RANK_TOL * scale, 1.0, nn)
            N[i, r0] = u / nn
            N[i, r1] = w / nn
        if plan["g3"] is not None:
            i, r0, r1, r2, c0, c1 = plan["g3"]
            a0, a1, a2 = K_d[r0, c0], K_d[r1, c0], K_d[r2, c0]
            b0, b1, b2 = K_d[r0, c1], K_d[r1, c1], K_d[r2, c1]
            x, y, z = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
            nn = np.sqrt(x * x + y * y + z * z)
            if nn.min() <= RANK_TOL * scale * scale:
                leg_sing = True
                nn = np.where(nn <= RANK_TOL * scale * scale, 1.0, nn)
            N[i, r0] = x / nn
            N[i, r1] = y / nn
            N[i, r2] = z / nn
        return N, leg_sing
    if m == 0:
        return np.eye(nc), False
    U, s, _ = np.linalg.svd(K_d, full_matrices=True)
    leg_sing = bool(s[-1] <= RANK_TOL * s[0]) if s.size else False
    return U[:, m:].T.copy(), leg_sing


def _scales(robot):
    sc = getattr(robot, "_h_scales", None)
    if sc is None:
        L = robot.characteristic_length
        s_a = np.where(robot.actuated_is_prismatic, 1.0, L)
        s_x_inv = np.where(robot.platform_is_rotation, 1.0 / L, 1.0)
        sc = (s_a, s_x_inv)
        robot._h_scales = sc
    return sc


def _svd_small(M):
    """Singular values (descending) and right singular vectors (columns) of a small square M."""
    if M.shape == (2, 2):
        a, b, c, d = np.asarray(M, dtype=float).ravel().tolist()
        # M^T M = [[p, r], [r, s]]
        p, r, s = a * a + c * c, a * b + c * d, b * b + d * d
        tr = p + s
        disc = math.sqrt(max(0.25 * (p - s) ** 2 + r * r, 0.0))
        l1 = tr / 2 + disc
        # smallest eigenvalue from det(M)^2 / l1 (no cancellation near rank loss; tr/2 - disc
        # would leave sigma_min with an absolute error of sqrt(eps) sigma_max)
        dm = a * d - b * c
        l2 = dm * dm / l1 if l1 > 0 else 0.0
        # eigenvector of the smallest eigenvalue l2
        if abs(r) > 1e-300 * max(tr, 1e-300):
            x, y = (r, l2 - p) if abs(l2 - p) > abs(l2 - s) else (l2 - s, r)
        else:
            x, y = (1.0, 0.0) if p <= s else (0.0, 1.0)
        nv2 = math.sqrt(x * x + y * y)
        x, y = x / nv2, y / nv2
        return np.array([math.sqrt(l1), math.sqrt(l2)]), np.array([[-y, x], [x, y]])
    _, s, Vt = np.linalg.svd(M)
    return s, Vt.T


def analyze(robot, data, q, *, K=None, N=None, closure_tol=CLOSURE_TOL) -> KinematicsReport:
    """Kinematics and singularity report at the closed configuration q (nq,).

    ``K`` may be given (nc, nv) to skip its computation; ``N`` (n, nc) may be given to
    use another basis of the left null space of K_d (any invertible combination: the
    invariant outputs J_inv, delta, t_s do not change).

    Raises InvalidInputError for a q that is not nq finite numbers and ClosureError for a
    q that is not closed: the largest closure residual (m, rotation rows times L) must be
    at most ``closure_tol * L`` (dimensionless, default ``geometry.CLOSURE_TOL`` = 1e-6).
    When K is computed here the residual comes from the same forward kinematics (about
    2 us); with K given it costs a forward kinematics pass, so a caller that has checked
    the closure itself, or works at an open q on purpose (elastic closures, an estimate
    beyond the fold), passes ``closure_tol=None``.
    """
    from .validation import check_configuration

    q = check_configuration(robot, q, "configuration q")  # nq finite values, else InvalidInputError
    if K is None:
        model, pd = robot.model, data.pin_data
        pin.computeJointJacobians(model, pd, q)  # includes the forward kinematics
        # getFrameJacobian also places its frame (data.oMf) for the closure frames, which is
        # all that the residual below and the rotation rows of K read
        K = _jacobian_from_data(robot, data, np.empty((robot.nc, model.nv)))
        check_closed(robot, data, q, closure_tol, fresh=True)
    else:
        check_closed(robot, data, q, closure_tol)
    K_a, K_d, K_x = _split_views(robot, K)
    orthonormal = N is None
    if N is None:
        N, leg = left_null_space(robot, K_d)
    else:
        N = np.asarray(N, dtype=float)
        leg = False
    A = N @ K_x
    B = N @ K_a
    n = robot.n
    if n == 2:
        return _analyze_2(robot, data, q, K, K_a, K_d, K_x, N, A, B, leg, orthonormal)
    sB = np.linalg.svd(B, compute_uv=False)
    sA = np.linalg.svd(A, compute_uv=False)
    cond_B = sB[0] / sB[-1] if sB[-1] > 0 else math.inf
    cond_A = sA[0] / sA[-1] if sA[-1] > 0 else math.inf
    type1 = bool(sB[-1] <= RANK_TOL * max(sB[0], 1e-300))
    s_a, s_x_inv = _scales(robot)
    if type1:
        J_inv = None
        delta = 0.0
        s = np.zeros(n)
        # t_s: null direction of A if any, else the weakest direction of A
        _, sv, Vt = np.linalg.svd(A)
        t = Vt[-1]
        rank_loss = int(np.sum(sv <= RANK_TOL * max(sv[0], 1e-300)))
        cond_J = math.inf
    else:
        J_inv = -_solve(B, A)
        J_h = (s_a[:, None] * J_inv) * s_x_inv[None, :]
        s, V = _svd_small(J_h)
        rank_loss = int(np.sum(s <= RANK_TOL * max(s[0], 1e-300)))
        t = s_x_inv * V[:, -1]
        det = float(np.linalg.det(J_inv)) if n > 2 else float(J_inv[0, 0] * J_inv[1, 1] - J_inv[0, 1] * J_inv[1, 0]) if n == 2 else float(J_inv[0, 0])
        ratio = s[-1] / s[0] if s[0] > 0 else 0.0
        delta = math.copysign(ratio, det) if det != 0 else 0.0
        cond_J = s[0] / s[-1] if s[-1] > 0 else math.inf
    t = t / math.sqrt(float(t @ t))
    k = int(np.argmax(np.abs(t)))
    if t[k] < 0:
        t = -t
    type2 = rank_loss > 0 or bool(sA[-1] <= RANK_TOL * max(sA[0], 1e-300))
    rank_loss = max(rank_loss, int(np.sum(sA <= RANK_TOL * max(sA[0], 1e-300))))
    return _finish(robot, data, q, K, K_a, K_d, K_x, N, A, B, leg, orthonormal, J_inv, delta, t, rank_loss,
                   type1, type2, cond_A, cond_B, cond_J, s)


# ------------------------------------------------------------------------ FGM with the aspect
def assembly_mode(robot, data, q) -> int:
    """Assembly-mode (aspect) label: sign of det(J_inv), +1 or -1 (0 at a singularity).

    Invariant to the choice of N; it flips when a Type-2 singularity is crossed with the
    working mode kept (the crossing this package is about).
    """
    return analyze(robot, data, q).assembly_mode


def forward_geometry(robot, data, q_a, guess=None, *, assembly_mode=None, tol=1e-11, max_iter=60):
    """Forward geometric model: the closed configuration q (nq,) with actuated coordinates q_a.

    ``guess``: a configuration to start from (default: the robot's reference). With
    ``assembly_mode`` (+1/-1, the sign of det J_inv) the solution of that aspect is
    returned, searching the assembly modes if the guess leads to the other one.
    """
    q = close_actuated(robot, data, q_a, guess, tol=tol, max_iter=max_iter)
    if assembly_mode is None:
        return q
    # the solver's own solutions: closed to its tol (the caller's choice), so no second closure check
    if analyze(robot, data, q, closure_tol=None).assembly_mode == assembly_mode:
        return q
    q_a = q[robot.idx_qa]
    for sol in assembly_modes(robot, q_a):
        if analyze(robot, data, sol, closure_tol=None).assembly_mode == assembly_mode:
            return sol
    raise ClosureError(f"no assembly mode with sign(det J_inv) = {assembly_mode} found for q_a = {q_a.tolist()}")
