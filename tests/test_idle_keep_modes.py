"""Assembly modes of a six-DoF leg with six rods (tests/data/idle/rod_hexa), against an independent search.

The package's :func:`~parallel_ctc.geometry.assembly_modes` (multistart seeds over every passive
joint's range, deduplicated by platform pose) must find the modes that a multistart written
here from plain Pinocchio and scipy finds on the unlocked URDF (least squares on the closure
equations over the passive angles and the platform pose, exponential coordinates for its
rotation), one to one by pose, with the rods' spins locked (the default) and kept, and its
count must not change when the seed count doubles. The seeds themselves cover each passive
joint's range, continuous revolutes over a full turn.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import least_squares

import parallel_ctc as pc
from parallel_ctc.geometry.seeding import _seeds, joint_range

DATA = Path(__file__).resolve().parent / "data" / "idle"
CAD = Path(__file__).resolve().parent / "data" / "cad"
OFFSET = np.array([0.1, -0.2, 0.15, 0.05, -0.1, 0.2])  # actuated offset from the reference (rad): no symmetry left


def hexa(policy: str) -> pc.ParallelRobot:
    text = (DATA / "rod_hexa.yaml").read_text().replace("urdf: rod_hexa.urdf", f"urdf: {DATA / 'rod_hexa.urdf'}")
    folder = Path(tempfile.mkdtemp(prefix="idle_modes_"))
    (folder / "rod_hexa.yaml").write_text(text + f"idle: {policy}\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the lock's inertia warning
        return pc.load_robot(folder / "rod_hexa.yaml", backend="python")


def pose_key(position, rotation):
    return np.concatenate([position, 0.2 * np.asarray(rotation).ravel()])  # rotation entries times L = 0.2 m


def independent_modes(q_a, n_starts=60, seed=1):
    """Distinct platform poses closing the unlocked URDF at actuated angles q_a (plain Pinocchio + scipy)."""
    model = pin.buildModelFromUrdf(str(DATA / "rod_hexa.urdf"))
    data = model.createData()
    act = [model.getJointId(f"m{k}") for k in range(1, 7)]
    plat = model.getJointId("platform_joint")
    pas = [i for i in range(1, model.njoints) if i not in act and i != plat]
    iq_p = [model.joints[i].idx_q for i in pas]
    iv_p = [model.joints[i].idx_v for i in pas]
    iq_x = model.joints[plat].idx_q
    tips = [model.getFrameId(f"tip_{k}") for k in range(1, 7)]
    corners = [model.frames[model.getFrameId(f"p{k}")].placement.translation for k in range(1, 7)]
    q = pin.neutral(model)
    q[[model.joints[i].idx_q for i in act]] = q_a

    def tips_at(z):
        q[iq_p] = z[:18]
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)

    def residual(z):
        tips_at(z)
        R = pin.exp3(z[21:24])
        return np.concatenate([data.oMf[f].translation - (z[18:21] + R @ c) for f, c in zip(tips, corners)])

    def jacobian(z):
        tips_at(z)
        R, Jr = pin.exp3(z[21:24]), pin.Jexp3(z[21:24])
        J = np.zeros((18, 24))
        for k, (f, c) in enumerate(zip(tips, corners)):
            J[3 * k:3 * k + 3, :18] = pin.getFrameJacobian(model, data, f, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3, iv_p]
            J[3 * k:3 * k + 3, 18:21] = -np.eye(3)
            J[3 * k:3 * k + 3, 21:24] = R @ pin.skew(c) @ Jr  # d(R c)/dw = -R [c]x Jr(w)
        return J

    rng = np.random.default_rng(seed)
    keys = []
    for _ in range(n_starts):
        z0 = np.concatenate([rng.uniform(-np.pi, np.pi, 18), rng.uniform(-0.4, 0.4, 3), rng.uniform(-1.8, 1.8, 3)])
        sol = least_squares(residual, z0, jac=jacobian, method="trf", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
        if np.abs(residual(sol.x)).max() > 1e-10:
            continue
        k = pose_key(sol.x[18:21], pin.exp3(sol.x[21:24]))
        if all(np.abs(k - k2).max() > 1e-6 for k2 in keys):
            keys.append(k)
    return keys


def package_keys(robot, sols):
    data = robot.model.createData()
    jid = robot.model.getJointId("platform_joint")
    out = []
    for q in sols:
        pin.forwardKinematics(robot.model, data, q)
        out.append(pose_key(data.oMi[jid].translation, data.oMi[jid].rotation))
    return out


def matched(a, b, tol=1e-6):
    """True when the pose keys a and b are the same set (one to one within tol)."""
    return len(a) == len(b) and all(any(np.abs(x - y).max() < tol for y in b) for x in a)


@pytest.mark.slow
def test_assembly_modes_of_the_rod_hexa_match_an_independent_multistart():
    lock, keep = hexa("lock"), hexa("keep")
    q_a = lock.actuated(lock.q_ref) + OFFSET
    ref = independent_modes(q_a)
    assert len(ref) >= 4  # several modes: the search has something to find
    for robot in (lock, keep):
        data = robot.create_data()
        counts = []
        for n in (32, 64):  # the count is stable when the seed count doubles
            sols = pc.geometry.assembly_modes(robot, data, q_a, n_seeds=n)
            counts.append(len(sols))
            assert matched(package_keys(robot, sols), ref), (robot.idle_motions[0].kept, len(sols), len(ref))
        assert counts[0] == counts[1]


@pytest.mark.parametrize("name,policy", [("rod_fivebar_continuous.yaml", "lock"), ("spherical_fivebar.yaml", "keep")])
def test_the_seeds_cover_every_passive_joint(name, policy, tmp_path):
    """Over 64 seeds each passive 1-DoF joint spans its seeding range to within 10 % at both ends;
    a continuous revolute ((cos, sin) coordinates) spans a full turn; a spherical joint's quaternion
    (kept with idle: keep, where the spin inside it is not replaced) takes both signs of every component."""
    (tmp_path / name).write_text((CAD / name).read_text() + f"idle: {policy}\nurdf: {CAD / name.replace('.yaml', '.urdf')}\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        r = pc.load_robot(tmp_path / name, backend="python")
    kinds = {r.model.joints[j].nq for j in r.passive_joint_ids}
    assert (2 if policy == "lock" else 4) in kinds  # continuous revolutes / spherical joints present
    seeds = np.array(_seeds(r, 64, np.random.default_rng(0), "fgm"))
    model = r.model
    for jid in r.passive_joint_ids:
        j = model.joints[jid]
        col = seeds[:, j.idx_q:j.idx_q + j.nq]
        if j.nq == 1:
            lo, hi = joint_range(r, jid)
            assert col.min() < lo + 0.1 * (hi - lo) and col.max() > hi - 0.1 * (hi - lo), model.names[jid]
        elif j.nq == 2:  # continuous: the angle over [-pi, pi]
            ang = np.arctan2(col[:, 1], col[:, 0])
            assert ang.min() < -0.9 * np.pi and ang.max() > 0.9 * np.pi, model.names[jid]
            assert np.allclose(np.hypot(col[:, 0], col[:, 1]), 1.0)
        else:  # spherical
            assert (col.min(axis=0) < -0.5).all() and (col.max(axis=0) > 0.5).all(), model.names[jid]
            assert np.allclose(np.linalg.norm(col, axis=1), 1.0)


def test_unlocked_modes_moved_to_the_locked_values_close_the_locked_tree():
    """The starts a locked robot takes from its unlocked tree: each mode of the unlocked mechanism,
    spun along its idle motions until the locked joints reach their locked values, is a closed
    configuration of the locked tree with the same platform pose (the idle motions move no platform)."""
    from parallel_ctc.geometry.closure import closure_residual
    from parallel_ctc.geometry.forward import _locked_from_unlocked

    lock = hexa("lock")
    twin = lock._unlocked[0]
    q_a = lock.actuated(lock.q_ref) + OFFSET
    starts = _locked_from_unlocked(lock, q_a, 32, 0, 1e-11)
    modes = pc.geometry.assembly_modes(twin, twin.create_data("python"), q_a, n_seeds=16)
    assert len(starts) == len(modes) >= 4
    data = lock.create_data()
    for q in starts:
        assert np.abs(closure_residual(lock, data, q)).max() < 1e-9
        assert np.abs(lock.actuated(q) - q_a).max() < 1e-12
    assert matched(package_keys(lock, starts), package_keys(twin, modes))
