"""The forward geometric model (FGM): the closed configurations with given actuated coordinates.

For given actuated coordinates q_a a parallel robot has several closed configurations, its
**assembly modes**; the package labels one by the sign of det(J_inv) (:func:`assembly_mode`, the
aspect, 0 at a Type-2 singularity), the label that flips when a Type-2 singularity is crossed with
the working mode kept. :func:`forward_geometry` solves the FGM from a guess (Newton,
:func:`~parallel_ctc.geometry.close_actuated`) and, given a label, returns the solution of that
aspect; :func:`assembly_modes` finds every solution from many seeds.
"""

from __future__ import annotations

import numpy as np
from pinocchio import integrate as _integrate

from ..errors import ClosureError, ConvergenceError
from ..hotpath import codes as _codes
from ..validation import check_configuration, check_int
from ._legacy import data_second
from .closure import CLOSURE_TOL, _check_vec, _closed_or_raise, check_closure_tol, close_actuated, solve_closure
from .continuation import continuation
from .seeding import _key_distance, _merge_tolerance, _platform_key, _seeds

__all__ = ["forward_geometry", "assembly_mode", "assembly_modes", "MODE_ROUNDS"]


def _aspect(robot, data, q, closure_tol) -> int:
    """Sign of delta (of det J_inv) at q from the data's analysis kernel; ClosureError when q is
    farther than ``closure_tol * L`` from the closure (None: not checked)."""
    q = check_configuration(robot, q, "configuration q")
    closure_tol = check_closure_tol(closure_tol)
    ws = robot.workspace(data)
    out = data.kernels.analyze(ws, q, 0.0 if closure_tol is None else closure_tol, False)
    if out.flags & _codes.OPEN:
        _closed_or_raise(robot, out.closure_error, closure_tol, "configuration q")
    return 1 if out.delta > 0 else (-1 if out.delta < 0 else 0)


def assembly_mode(robot, data, q) -> int:
    """Assembly-mode (aspect) label: sign of det(J_inv), +1 or -1 (0 at a singularity).

    Invariant to the choice of N; it flips when a Type-2 singularity is crossed with the
    working mode kept (the crossing this package is about). The same as
    ``analyze(robot, data, q).assembly_mode`` (:func:`parallel_ctc.kinematics.analyze`):
    ClosureError for a q that is not closed to ``geometry.CLOSURE_TOL``.
    """
    return _aspect(robot, data, q, CLOSURE_TOL)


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
    if _aspect(robot, data, q, None) == assembly_mode:
        return q
    q_a = q[robot.idx_qa]
    for sol in assembly_modes(robot, None, q_a):
        if _aspect(robot, data, sol, None) == assembly_mode:
            return sol
    raise ClosureError(f"no assembly mode with sign(det J_inv) = {assembly_mode} found for q_a = {q_a.tolist()}")


#: most rounds of seeds :func:`assembly_modes` draws (it stops after a round that finds no new mode)
MODE_ROUNDS = 4


@data_second
def assembly_modes(robot, data, q_a, *, n_seeds=64, seed=0, tol=1e-11):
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
    double root Newton's accuracy is only ~sqrt(tol). For a robot whose idle motions are locked
    (``idle: lock``, the unlocked tree kept beside it by the loader) the modes of the unlocked tree,
    searched with ``n_seeds // 2`` seeds and moved along their idle motions to the locked values,
    are starts too: locked joints narrow the basins of some modes (the WL16-like leg of Gepetto's
    collection: 3 of its 4 modes with 64 seeds, 4 with 256; 4 from 32 seeds on with these starts,
    about twice the search time). Sorted by platform coordinates. ``data``: the robot's data, or None
    for a fresh one.
    """
    q_a = _check_vec(q_a, robot.n, "actuated coordinates q_a", robot.actuated_joints)
    n_seeds = check_int("n_seeds", n_seeds, 0, 100000) # the package's error, not numpy's
    seed = check_int("seed", seed, 0)
    data = robot.create_data() if data is None else data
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
                starts.insert(1 + k, continuation(robot, data, path, q0, kind="fgm", tol=1e-9)[-1])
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
    twin = robot.__dict__.get("_unlocked")
    if twin is not None:  # idle motions locked: the unlocked mechanism's modes too (wider basins)
        uniq = solve_all(_locked_from_unlocked(robot, q_a, n_seeds, seed, tol))
    uniq.sort(key=lambda q: tuple(np.round(robot.platform_coordinates(q), 9)))
    return uniq


def _locked_from_unlocked(robot, q_a, n_seeds, seed, tol) -> list[np.ndarray]:
    """Starts for a robot with locked idle motions: the assembly modes of its unlocked tree (kept
    beside it by the loader; its Newton steps also move along the idle motions, so they reach
    modes whose basins in the locked tree are narrow), each moved along its idle motions until the
    locked joints are at their locked values and written in the locked tree's coordinates."""
    twin, _, pairs = robot._unlocked
    tdata = twin.create_data("python")
    locked = [(twin.model.getJointId(m.locked_joint), m.locked_value, m.unit == "rad") for m in robot.idle_motions]
    out = []
    for qt in assembly_modes(twin, tdata, q_a, n_seeds=max(8, n_seeds // 2), seed=seed, tol=tol):
        qt = _spin_to(twin, tdata, qt, locked, tol)
        if qt is None:
            continue
        q = np.array(robot.q_ref if robot.q_ref is not None else robot.neutral())
        for d, s, nq in pairs:
            q[s:s + nq] = qt[d:d + nq]
        out.append(q)
    return out


def _joint_value(model, q, jid) -> float:
    j = model.joints[jid]
    return float(np.arctan2(q[j.idx_q + 1], q[j.idx_q])) if j.nq == 2 else float(q[j.idx_q])


def _spin_to(twin, tdata, q, locked, tol, steps: int = 8):
    """q moved along the idle motions of the unlocked tree ``twin`` (closed, actuated coordinates fixed)
    until each locked joint (id, value, periodic) is at its value: Gauss-Newton on [Phi; theta - target]
    over the passive and platform coordinates, the targets moved to the values in ``steps``. None when
    a step does not converge."""
    model = twin.model
    kern, ws = twin.python_kernels, twin.python_workspace(tdata)
    free = np.concatenate([twin.idx_d, twin.idx_x])
    E = np.zeros((len(locked), model.nv))
    for i, (jid, _, _) in enumerate(locked):
        E[i, model.joints[jid].idx_v] = 1.0
    E = E[:, free]
    start = np.array([_joint_value(model, q, jid) for jid, _, _ in locked])
    wrap = np.array([periodic for _, _, periodic in locked])
    delta = np.array([v for _, v, _ in locked]) - start
    delta[wrap] = (delta[wrap] + np.pi) % (2 * np.pi) - np.pi
    for t in np.linspace(1.0 / steps, 1.0, steps):
        target = start + t * delta
        for _ in range(40):
            kern.closure(ws, q, True)
            e = np.array([_joint_value(model, q, jid) for jid, _, _ in locked]) - target
            e[wrap] = (e[wrap] + np.pi) % (2 * np.pi) - np.pi
            r = np.concatenate([ws.phi, e])
            if np.abs(r).max() < tol:
                break
            dx = np.linalg.lstsq(np.vstack([ws.K[:, free], E]), -r, rcond=1e-12)[0]
            dv = np.zeros(model.nv)
            dv[free] = dx
            q = _integrate(model, q, dv)
        else:
            return None
    return q


def _reference_modes(robot, n_seeds, seed, tol):
    """The assembly modes at the reference's q_a (cached per search setting), to continue from."""
    cache = robot.__dict__.setdefault("_reference_modes", {})
    key = (int(n_seeds), int(seed), float(tol))
    if key not in cache:
        cache[key] = assembly_modes(robot, None, robot.actuated(robot.q_ref), n_seeds=n_seeds, seed=seed, tol=tol)
    return cache[key]
