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
  cannot serve: when all legs are stretched B ~ 0 with cond(B) = 1, and a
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
from dataclasses import dataclass

import numpy as np

from .errors import InvalidInputError
from .geometry import CLOSURE_TOL, _closed_or_raise, check_closure_tol
from .geometry import assembly_mode, forward_geometry  # noqa: F401  (their home is geometry.forward)
from .hotpath import codes as _codes
from .hotpath.python import Workspace as _PyWorkspace
from .hotpath.python import analysis as _an
from .validation import check_configuration, check_vector

__all__ = ["KinematicsReport", "analyze", "forward_geometry", "assembly_mode", "split_jacobian", "left_null_space", "type1_proximity",
           "locked_motions", "idle_directions", "coordinate_weakness", "has_angle_chain", "platform_speed", "RANK_TOL", "TYPE1_TOL",
           "COORDINATE_WEAKNESS_TOL", "CLOSURE_TOL", "STATUSES"]

#: every value of ``KinematicsReport.singularity``
STATUSES = ("none", "near_type2", "near_coordinates", "type1", "coordinates", "type2", "leg")

#: relative singular-value threshold below which a matrix is called rank deficient (1e-9)
RANK_TOL = _an.RANK_TOL

#: threshold on the Type-1 proximity beta below which the report says ``type1``. A closed
#: configuration on the workspace boundary is a double root of the closure equations, which
#: Newton solves only to ~sqrt(tol) (about 1e-5 rad of elbow angle with tol = 1e-11): beta
#: is then ~1e-5, not 0, and the threshold must sit well above that resolution. With
#: beta = 1e-3 the actuator rates are ~1e3 times the (homogenised) platform rate; for the
#: five-bar that is an elbow angle of 2e-3 rad, 0.1 um inside the boundary. (1e-3)
TYPE1_TOL = _an.TYPE1_TOL

#: relative size of the leg and platform twists below which a locked motion moves no body (1e-6)
RIGID_TOL = _an.RIGID_TOL

#: below this :func:`coordinate_weakness`, a small |delta| comes from the platform coordinates
#: (near gimbal lock), not from the mechanism: the controllers stop instead of switching models (0.5)
COORDINATE_WEAKNESS_TOL = _an.COORDINATE_WEAKNESS_TOL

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


# The kernels (K blocks, N, A, B, J_inv, delta, t_s, beta and the classification) live in the
# hot-path layer (parallel_ctc.hotpath; the reference implementation: hotpath/python/analysis.py);
# analyze checks its arguments, runs the robot's kernels and builds the report from their buffers.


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
    return _an.type1_proximity(robot.python_kernels, np.asarray(K_a, dtype=float), K_d, np.asarray(N, dtype=float),
                               orthonormal, None if B is None else np.asarray(B, dtype=float))


def locked_motions(robot, K, k):
    """The k motions (nv, k) of the mechanism with its actuators locked closest to K v = 0.

    Right singular vectors of ``[K_d K_x]`` (velocities with qd_a = 0) for its k smallest
    singular values, embedded in the tree velocity; at a singularity with rank loss k they
    span the locked mechanism's infinitesimal motions.
    """
    kern = robot.python_kernels
    return _an.locked_motions(kern, np.asarray(K, dtype=float)[:, kern.dx_cols], int(k))


def idle_directions(robot, data, q) -> np.ndarray:
    """Orthonormal basis (nv, k) of the idle motions kept at q (``idle: keep``; k = 0 otherwise).

    The null space of K_d (the passive rates that move neither the actuated joints nor the
    platform) embedded in the tree velocity, from the SVD of K_d at q (rad/s or m/s per unit);
    a velocity ``Z @ s`` can be passed as ``v_idle`` to the dynamics' state functions.
    """
    q = check_configuration(robot, q, "configuration q")
    k = robot.python_kernels.n_idle
    Z = np.zeros((robot.model.nv, k))
    if k:
        ws = robot.python_workspace(data)
        robot.python_kernels.jacobian_only(ws, q)
        _, _, Vt = np.linalg.svd(ws.K[:, robot.idx_d])
        Z[robot.idx_d] = Vt[robot.m - k:].T
    return Z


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
    kern = robot.python_kernels
    ws = robot.python_workspace(data)
    return _an.coordinate_weakness(kern, ws.pin_data, kin.q, kin.K_a, kin.K_d, kin.K_x)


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


def left_null_space(robot, K_d):
    """Orthonormal basis N (n, nc) of the left null space of K_d (N K_d = 0).

    Uses a closed form (perpendicular / cross product) when K_d is block diagonal by
    closure with one more row than columns per block (legs of the five-bar, 3-RRR,
    6-UPS); otherwise the SVD. Returns (N, leg_singular) where leg_singular is True when
    K_d loses column rank (a leg singularity).
    """
    kern = robot.python_kernels
    return _an.left_null_space(robot.n, kern.nplan, np.asarray(K_d, dtype=float))


def _hint(robot, flags, delta) -> str:
    if flags & _codes.COORDINATES:
        return _COORD_HINT
    if flags & _codes.TYPE1 and not flags & _codes.LEG:
        return _TYPE1_HINT
    if flags & _codes.NEAR:
        return _NEAR_HINT.format(d=abs(delta), eps=robot.eps)
    if flags & _codes.NEAR_COORDINATES:
        return _NEAR_COORD_HINT.format(d=abs(delta), eps=robot.eps)
    return ""


def report_from_workspace(robot, ws, q, out, fresh=None) -> KinematicsReport:
    """The full :class:`KinematicsReport` of a kernel's ``analyze`` result ``out`` (its return
    tuple) from the workspace's buffers. ``fresh``: the kernel rebinds its output arrays at every
    call (the Python kernels: the report keeps them as they are); otherwise they are copied."""
    flags, delta, rank_loss, beta, cond_A, cond_B, cond_J = out[:7]
    if fresh is None:
        fresh = isinstance(ws, _PyWorkspace)
    cp = _same if fresh else np.array
    n, m = robot.n, robot.m
    Kp = np.array(ws.Kp)
    rep = object.__new__(KinematicsReport)
    if not flags:  # regular: the other fields keep their defaults
        fields = {"q": np.array(q), "K_a": Kp[:, :n], "K_d": Kp[:, n:n + m], "K_x": Kp[:, n + m:], "N": cp(ws.N),
                  "A": cp(ws.A), "B": cp(ws.B), "J_inv": cp(ws.J_inv), "delta": delta, "t_s": cp(ws.t_s),
                  "rank_loss": rank_loss, "singularity": "none", "type1": False, "type2": False, "leg": False,
                  "cond_A": cond_A, "cond_B": cond_B, "cond_J": cond_J, "singular_values": cp(ws.sv), "beta": beta,
                  "t_1": None, "coordinates": False, "hint": "", "near_type2": False}
    else:
        type1 = bool(flags & _codes.TYPE1)
        fields = {"q": np.array(q), "K_a": Kp[:, :n], "K_d": Kp[:, n:n + m], "K_x": Kp[:, n + m:], "N": cp(ws.N),
                  "A": cp(ws.A), "B": cp(ws.B), "J_inv": None if flags & _codes.TYPE1_EXACT else cp(ws.J_inv),
                  "delta": delta, "t_s": cp(ws.t_s), "rank_loss": rank_loss, "singularity": _codes.status_of(flags),
                  "type1": type1, "type2": bool(flags & _codes.TYPE2), "leg": bool(flags & _codes.LEG),
                  "cond_A": cond_A, "cond_B": cond_B, "cond_J": cond_J, "singular_values": cp(ws.sv), "beta": beta,
                  "t_1": cp(ws.t_1) if type1 else None, "coordinates": bool(flags & _codes.COORDINATES),
                  "hint": _hint(robot, flags, delta), "near_type2": bool(flags & _codes.NEAR)}
    object.__setattr__(rep, "__dict__", fields)  # the frozen dataclass's fields, without 25 __setattr__ calls
    return rep


def _same(a):
    return a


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
    q = check_configuration(robot, q, "configuration q")  # nq finite values, else InvalidInputError
    closure_tol = check_closure_tol(closure_tol)
    tol = 0.0 if closure_tol is None else closure_tol
    if K is None and N is None:
        ws = robot.workspace(data)
        out = data.kernels.analyze(ws, q, tol, False)
    else:  # another K or N: the reference kernels
        ws = robot.python_workspace(data)
        if K is not None:
            K = np.asarray(K, dtype=float)
            if K.shape != ws.K.shape:
                raise InvalidInputError(f"K must be the closure Jacobian (nc, nv) = {ws.K.shape}, got shape {K.shape}")
            np.copyto(ws.K, K)
        out = robot.python_kernels.analyze(ws, q, tol, K is not None, N=None if N is None else np.asarray(N, dtype=float))
    if out.flags & _codes.OPEN:
        _closed_or_raise(robot, out.closure_error, closure_tol, "configuration q")
    rep = report_from_workspace(robot, ws, q, out)
    if rep.leg and robot.__dict__.get("_unlocked") is not None:
        rep = _leg_against_unlocked(robot, rep)
    return rep


def _leg_against_unlocked(robot, rep: KinematicsReport) -> KinematicsReport:
    """A leg singularity of a locked tree (``idle: lock``) checked against the unlocked mechanism.

    Where a locked joint loses its part in its idle motion, K_d of the locked tree loses rank
    although the mechanism does not: the report is then the unlocked mechanism's (N from the
    rank-revealing split of its K_d; the same closure rows, so the same A, B, J_inv), with the
    locked tree's K blocks and a hint that says so. A leg singularity of the mechanism itself
    is reported as it is.
    """
    from .description.idle import unlocked_configuration  # the loader's module: no cycle at import

    twin = robot._unlocked[0]
    data = twin.__dict__.get("_leg_check_data")
    if data is None:
        data = twin._leg_check_data = twin.create_data("python")
    ru = analyze(twin, data, unlocked_configuration(robot, rep.q), closure_tol=None)
    if ru.leg:
        return rep
    locked = ", ".join(m.locked_joint for m in robot.idle_motions)
    hint = (f"the locked tree is leg-singular here but the mechanism is not (status {ru.singularity!r} from the "
            f"unlocked mechanism): the locked joint(s) {locked} lose their part in the idle motion at this pose, so "
            "the locked model's dynamics is undefined here; load the description with 'idle: keep'")
    return dataclasses.replace(ru, q=rep.q, K_a=rep.K_a, K_d=rep.K_d, K_x=rep.K_x,
                               hint=(ru.hint + "; " if ru.hint else "") + hint)


# ------------------------------------------------------------------------ platform speed
def platform_speed(robot, xd) -> tuple[float | None, float | None]:
    """Speed of the platform velocity coordinates ``xd`` (n,), split by unit: ``(linear, angular)``.

    ``linear`` (m/s) is the norm of the translational components, ``angular`` (rad/s) the norm of
    the rotational ones (``robot.platform_is_rotation``); either is None when the platform has no
    such coordinate (the five-bar: no angular rate; a spherical platform: no linear speed). A
    crossing velocity (the planned xd at a Type-2 point, eq. 9) is reported this way, never as one
    norm over metres and radians together. The angular rate is the norm of the angle rates, the
    platform's angular speed for one rotation axis (the 6-UPS yaw crossing) or a free-flyer's
    angular velocity; for a chain of several Euler angles it is not |omega| in general.
    """
    rot = np.asarray(robot.platform_is_rotation, dtype=bool)
    v = check_vector("xd", xd, rot.size, fix=f"the platform velocity coordinates, {rot.size} values in m/s and rad/s")
    linear = float(np.linalg.norm(v[~rot])) if np.any(~rot) else None
    angular = float(np.linalg.norm(v[rot])) if np.any(rot) else None
    return linear, angular
