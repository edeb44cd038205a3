"""Descriptions as CAD exports give them (tests/data/cad/, written by its generate.py).

Idle internal motions (rods spinning between ball joints written as three revolutes, a
duplicated coaxial revolute welded at a cut) are found, named and locked; the locked
robots give the J_inv, A, B and torques of independent descriptions of the same
mechanisms; Gepetto joint conversions are honoured; motions that are not idle, and
mechanisms out of scope, are refused with messages that say why.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from numpy.testing import assert_allclose

import parallel_ctc as pc
from parallel_ctc.dynamics import friction_forces, inverse_dynamics, state_from_platform
from parallel_ctc.geometry import closure_residual


CAD = Path(__file__).resolve().parent / "data" / "cad"
POSES = ([0.0, 0.15], [0.02, 0.13], [-0.03, 0.14], [0.03, 0.12])
_CACHE: dict[str, pc.ParallelRobot] = {}


def load(name: str) -> pc.ParallelRobot:
    if name not in _CACHE:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # rod_fivebar's missing rod meshes (tested below)
            _CACHE[name] = pc.load_robot(name if name in pc.builtin_robots() else CAD / name)
    return _CACHE[name]


def closed_at(robot, x):
    data = robot.create_data()
    q = pc.inverse_geometry(robot, data, x, guess=robot.q_ref)
    return q, data


# ------------------------------------------------------------------------ idle motions found and named
def test_rod_spins_are_found_named_and_locked():
    r = load("rod_fivebar.yaml")
    assert [m.locked_joint for m in r.idle_motions] == ["b1_x", "b2_x"]
    assert [set(m.joints) for m in r.idle_motions] == [{"b1_z", "b1_y", "b1_x"}, {"b2_z", "b2_y", "b2_x"}]
    assert "b1_x" not in r.model.names and "b2_x" not in r.model.names
    assert (r.n, r.m, r.nc) == (2, 4, 6)
    text = r.summary()
    assert "idle motions (2" in text and "locked b1_x" in text and "locked b2_x" in text


def test_continuous_ball_revolutes_give_the_same_idle_motions():
    r, ref = load("rod_fivebar_continuous.yaml"), load("rod_fivebar.yaml")
    assert r.model.joints[r.model.getJointId("b1_z")].nq == 2  # (cos, sin): Pinocchio's unbounded revolute
    assert [(m.joints, m.locked_joint) for m in r.idle_motions] == [(m.joints, m.locked_joint) for m in ref.idle_motions]
    for m, m_ref in zip(r.idle_motions, ref.idle_motions):
        assert_allclose(m.direction, m_ref.direction, atol=1e-8)
        assert abs(m.locked_value - m_ref.locked_value) < 1e-8  # an angle, not the cosine


def test_rod_spin_direction_is_the_rod_axis():
    """The recorded direction (rates of b_y, b_x at the reference) is the spin about the rod axis:
    the rod is along (cos 30, sin 30, 0) of b_x's frame, so with b_y = b_x = 0 the spin is
    0.5 * (y axis) + 0.866 * (x axis), and b_z (about z, normal to the rod) does not move."""
    r = load("rod_fivebar.yaml")
    for m in r.idle_motions:
        d = dict(zip(m.joints, m.direction))
        k = m.locked_joint[1]
        assert_allclose([abs(d[f"b{k}_z"]), d[f"b{k}_y"], d[f"b{k}_x"]], [0.0, 0.5, np.sqrt(3) / 2], atol=1e-8)
        assert abs(m.locked_value) < 1e-6 and m.unit == "rad"


def test_the_idle_direction_moves_nothing_in_the_unlocked_model():
    """Independent of the loader: in the raw URDF model, moving along the recorded direction
    leaves the tips and the actuated joints still (second order in the step)."""
    r = load("rod_fivebar.yaml")
    full = pin.buildModelFromUrdf(str(CAD / "rod_fivebar.urdf"))
    q = pin.neutral(full)
    for i in range(1, r.model.njoints):
        q[full.joints[full.getJointId(r.model.names[i])].idx_q] = r.q_ref[r.model.joints[i].idx_q]
    for m in r.idle_motions:
        q[full.joints[full.getJointId(m.locked_joint)].idx_q] = m.locked_value
    data = full.createData()

    def tips(qq):
        pin.framesForwardKinematics(full, data, qq)
        return np.concatenate([data.oMf[full.getFrameId(f"tip_{k}")].translation for k in (1, 2)])

    t0 = tips(q)
    for m in r.idle_motions:
        for h in (1e-3, 1e-4):
            dv = np.zeros(full.nv)
            for j, c in zip(m.joints, m.direction):
                dv[full.joints[full.getJointId(j)].idx_v] = h * c
            moved = np.abs(tips(pin.integrate(full, q, dv)) - t0).max()
            assert moved < 1e-3 * h  # first-order motion of the tips is zero
        # a motion of the locked joint alone does move the tip (the lock is not vacuous)
        dv = np.zeros(full.nv)
        dv[full.joints[full.getJointId(m.locked_joint)].idx_v] = 1e-3
        assert np.abs(tips(pin.integrate(full, q, dv)) - t0).max() > 1e-5


def test_weld_duplicate_revolutes_turn_together():
    r = load("weld_fivebar.yaml")
    (m,) = r.idle_motions
    assert set(m.joints) == {"e1", "e2"}
    d = dict(zip(m.joints, m.direction))
    assert_allclose([d["e1"], d["e2"]], [np.sqrt(0.5), np.sqrt(0.5)], atol=1e-9)
    assert m.locked_joint in ("e1", "e2") and m.locked_joint not in r.model.names


def test_a_gepetto_6d_loop_keeps_the_rows_of_the_geometry_convention():
    """Rows found at load time are those of Phi = [p1 - p2, log3(R2^T R1)] (frame 2's axes):
    the welded frames are turned by Rx(pi/2), so the cut revolutes turn about their y axis and
    ry is kept (in world axes it would be rz, a row that is identically zero in Phi)."""
    r = load("turned_weld_fivebar.yaml")
    loop = r.closures[0]
    assert (loop.frame1, loop.frame2, loop.kind, loop.rows) == ("cut_1", "cut_2", "frame", (0, 1, 4))
    assert [m.locked_joint for m in r.idle_motions] == ["e1"] and (r.n, r.m, r.nc) == (2, 3, 5)
    # K = dPhi/dv by central differences off the closure (a perturbed configuration)
    q, data = closed_at(r, [0.02, 0.13])
    q = pin.integrate(r.model, q, np.random.default_rng(5).uniform(-0.1, 0.1, r.model.nv))
    K = pc.closure_jacobian(r, data, q)
    h, fd = 1e-6, np.zeros_like(K)
    for j in range(r.model.nv):
        e = np.zeros(r.model.nv)
        e[j] = h
        fd[:, j] = (closure_residual(r, data, pin.integrate(r.model, q, e))
                    - closure_residual(r, data, pin.integrate(r.model, q, -e))) / (2 * h)
    assert_allclose(K, fd, atol=1e-8)


@pytest.mark.parametrize("name", ["rod_fivebar.yaml", "rod_fivebar_continuous.yaml", "weld_fivebar.yaml", "cardan_fivebar",
                                  "spherical_fivebar.yaml", "turned_weld_fivebar.yaml"])
def test_the_locked_model_closes_and_has_full_rank(name):
    r = load(name)
    for x in POSES:
        q, data = closed_at(r, x)
        assert np.abs(closure_residual(r, data, q)).max() < 1e-10
        K = pc.closure_jacobian(r, data, q)
        assert np.linalg.matrix_rank(K) == r.nc == r.m + r.n
        assert_allclose(r.platform_coordinates(q), x, atol=1e-10)


# ------------------------------------------------------------------------ against independent descriptions
PAIRS = [("rod_fivebar.yaml", "rod_fivebar_planar.yaml"), ("rod_fivebar_continuous.yaml", "rod_fivebar_planar.yaml"),
         ("cardan_fivebar", "rod_fivebar_planar.yaml"),
         ("spherical_fivebar.yaml", "rod_fivebar_planar.yaml"), ("weld_fivebar.yaml", "fivebar"),
         ("turned_weld_fivebar.yaml", "fivebar")]


@pytest.mark.parametrize("name,ref", PAIRS, ids=[p[0] for p in PAIRS])
def test_kinematics_equal_an_independent_description(name, ref):
    r, p = load(name), load(ref)
    for x in POSES:
        q, d = closed_at(r, x)
        qp, dp = closed_at(p, x)
        assert_allclose(r.actuated(q), p.actuated(qp), atol=1e-9)  # the same working mode
        kr, kp = pc.analyze(r, d, q), pc.analyze(p, dp, qp)
        assert_allclose(kr.J_inv, kp.J_inv, rtol=1e-9, atol=1e-9)
        # A and B are defined up to one invertible factor T (A -> T A, B -> T B)
        T = kr.B @ np.linalg.inv(kp.B)
        assert_allclose(kr.A, T @ kp.A, atol=1e-9)
        assert_allclose(kr.delta, kp.delta, atol=1e-9)


@pytest.mark.parametrize("name,ref", PAIRS, ids=[p[0] for p in PAIRS])
def test_torques_equal_an_independent_description(name, ref):
    """Thin rods (no inertia about their axis) and point masses on the spin axes: locking the
    spin changes no kinetic energy, so the actuator torques are those of the planar model."""
    r, p = load(name), load(ref)
    rng = np.random.default_rng(3)
    for x in POSES:
        xd, xdd = rng.uniform(-0.3, 0.3, 2), rng.uniform(-2.0, 2.0, 2)
        q, d = closed_at(r, x)
        qp, dp = closed_at(p, x)
        v, a = state_from_platform(r, d, q, xd, xdd)
        vp, ap = state_from_platform(p, dp, qp, xd, xdd)
        tau = inverse_dynamics(r, d, q, v, a)
        tau_p = inverse_dynamics(p, dp, qp, vp, ap)
        tau_p = tau_p - friction_forces(p, vp)[p.idx_a]  # the built-in five-bar has motor friction, the fixture none
        assert np.abs(friction_forces(r, v)).max() == 0.0
        assert np.abs(tau_p).max() > 1e-3  # a real load, not two zeros
        assert_allclose(tau, tau_p, rtol=1e-9, atol=1e-10)


# ------------------------------------------------------------------------ motions that are not idle
def test_a_motion_that_moves_the_platform_is_a_mobility_error_naming_joints():
    with pytest.raises(pc.MobilityError) as info:
        pc.load_robot(CAD / "coupled_fivebar.yaml")
    msg = str(info.value)
    assert "['d1', 'd2', 'x', 'y'] move together with the platform" in msg
    assert "not an idle motion" in msg and "actuated joints locked" in msg


def test_a_motion_idle_only_in_the_plane_is_not_locked():
    """Without the z rows the rods also tilt out of the plane: idle to first order while they
    lie in it, coupled to the tips elsewhere; never silently locked."""
    with warnings.catch_warnings(), pytest.raises(pc.MobilityError) as info:
        warnings.simplefilter("ignore", UserWarning)
        pc.load_robot(CAD / "tilting_fivebar.yaml")
    msg = str(info.value)
    assert "not an idle motion" in msg and "b1_y" in msg and "b2_x" in msg
    assert "at some" in msg and "but not at others" in msg


def test_idle_keep_carries_the_rod_spins_and_gives_the_planar_kinematics_and_torques(tmp_path):
    """idle: keep locks nothing: the rod spins stay in the tree (nc = m + n - k) and, the rods carrying
    no inertia about their axis, J_inv and the torques are those of the planar description."""
    text = (CAD / "rod_fivebar.yaml").read_text() + "idle: keep\nurdf: " + str(CAD / "rod_fivebar.urdf") + "\n"
    (tmp_path / "r.yaml").write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        r = pc.load_robot(tmp_path / "r.yaml", backend="python")
    assert [m.kept for m in r.idle_motions] == [True, True] and "b1_x" in r.model.names
    assert (r.n, r.m, r.nc) == (2, 6, 6)
    assert "kept" in r.idle_motions[0].describe()
    p = load("rod_fivebar_planar.yaml")
    x = POSES[1]
    q, d = closed_at(r, x)
    qp, dp = closed_at(p, x)
    assert_allclose(pc.analyze(r, d, q).J_inv, pc.analyze(p, dp, qp).J_inv, rtol=1e-9, atol=1e-9)
    v, a = state_from_platform(r, d, q, [0.1, -0.2], [1.0, 0.5])
    vp, ap = state_from_platform(p, dp, qp, [0.1, -0.2], [1.0, 0.5])
    tau_p = inverse_dynamics(p, dp, qp, vp, ap) - friction_forces(p, vp)[p.idx_a]
    assert_allclose(inverse_dynamics(r, d, q, v, a), tau_p, rtol=1e-9, atol=1e-10)


def test_idle_policy_is_validated(tmp_path):
    (tmp_path / "r.yaml").write_text((CAD / "rod_fivebar_planar.yaml").read_text()
                                     + f"idle: maybe\nurdf: {CAD / 'rod_fivebar_planar.urdf'}\n")
    with pytest.raises(pc.DescriptionError, match=r"idle = 'maybe' is not one of \['lock', 'keep'\]"):
        pc.load_robot(tmp_path / "r.yaml")


# ------------------------------------------------------------------------ Gepetto joint conversions
def test_cardan_and_fixed_conversions_rebuild_the_model():
    r = load("cardan_fivebar")
    assert r.name == "cardan_fivebar"  # robot.yaml takes its folder's name
    names = list(r.model.names)
    assert {"b1_X", "b1_Y", "b2_X", "b2_Y"} <= set(names)
    assert not {"b1", "b2", "adjust_1", "adjust_2"} & set(names)
    assert r.model.joints[r.model.getJointId("b1_X")].shortname() == "JointModelRX"
    assert r.model.joints[r.model.getJointId("b1_Y")].shortname() == "JointModelRY"
    assert r.joint_conversions == (("b1", "CARDAN"), ("b2", "CARDAN"), ("adjust_1", "FIXED"), ("adjust_2", "FIXED"))
    assert r.idle_motions == ()
    # the rod keeps its inertia (the body of b1 now hangs on b1_Y)
    raw = pin.buildModelFromUrdf(str(CAD / "cardan_fivebar" / "robot.urdf"))
    I_old = raw.inertias[raw.getJointId("b1")]
    I_new = r.model.inertias[r.model.getJointId("b1_Y")]
    assert_allclose(I_new.mass, I_old.mass)
    assert_allclose(I_new.lever, I_old.lever, atol=1e-15)
    assert_allclose(I_new.inertia, I_old.inertia, atol=1e-15)
    assert_allclose(r.model.lowerPositionLimit[r.model.joints[r.model.getJointId("q1")].idx_q], -6.283)


def test_spherical_conversion_and_the_spin_inside_it():
    """SPHERICAL gives a 3-DoF joint; the rod spin then lies inside it and is locked by
    replacing that joint with two revolutes normal to the rod at its closed orientation."""
    r = load("spherical_fivebar.yaml")
    assert [(m.locked_joint, m.joints, m.replaced_by) for m in r.idle_motions] == [
        ("b1", ("b1[2]",), ("b1_u", "b1_v")), ("b2", ("b2[2]",), ("b2_u", "b2_v"))]
    assert_allclose([abs(m.direction[0]) for m in r.idle_motions], 1.0)  # the rod lies along the joint's z
    assert r.passive_joints == ("b1_u", "b1_v", "b2_u", "b2_v")
    data = r.model.createData()
    q = r.q_ref
    pin.computeJointJacobians(r.model, data, q)
    pin.framesForwardKinematics(r.model, data, q)
    rod = data.oMf[r.model.getFrameId("tip_1")].translation - data.oMi[r.model.getJointId("b1_v")].translation
    for name in ("b1_u", "b1_v"):
        jid = r.model.getJointId(name)
        assert r.model.joints[jid].shortname() == "JointModelRevoluteUnaligned"
        axis = pin.getJointJacobian(r.model, data, jid, pin.ReferenceFrame.WORLD)[3:, r.model.joints[jid].idx_v]
        assert abs(axis @ rod) < 1e-12  # normal to the rod: its spin is gone
    assert "spin of spherical joint b1 locked" in r.summary()
    raw = pc.load_robot(CAD / "spherical_fivebar.yaml", check=False)
    assert raw.q_ref is not None  # idle motions are resolved even without the check


def test_revolute_and_spherical_idle_motions_together(tmp_path):
    """Without FIXED, each adjust_k revolute and its ball counter-rotate (a second idle motion
    per leg, locked at adjust_k) besides the rod spin inside the ball (replaced)."""
    text = (CAD / "spherical_fivebar.yaml").read_text().replace("[b1, b2, adjust_1, adjust_2]", "[b1, b2]")
    text = text.replace("[SPHERICAL, SPHERICAL, FIXED, FIXED]", "[SPHERICAL, SPHERICAL]")
    (tmp_path / "s.yaml").write_text(text + f"urdf: {CAD / 'spherical_fivebar.urdf'}\n")
    r = pc.load_robot(tmp_path / "s.yaml")  # adjust_k + spherical counter-rotation: lockable (adjust_k)
    assert {m.locked_joint for m in r.idle_motions} == {"adjust_1", "adjust_2", "b1", "b2"}
    p = load("rod_fivebar_planar.yaml")
    q, d = closed_at(r, [0.02, 0.13])
    qp, dp = closed_at(p, [0.02, 0.13])
    assert_allclose(pc.analyze(r, d, q).J_inv, pc.analyze(p, dp, qp).J_inv, rtol=1e-9, atol=1e-9)


def _gepetto(tmp_path, extra: str) -> Path:
    text = (CAD / "cardan_fivebar" / "robot.yaml").read_text()
    text = "\n".join(line for line in text.splitlines() if not line.startswith(("joint_name", "joint_type")))
    (tmp_path / "g.yaml").write_text(text + f"\nurdf: {CAD / 'cardan_fivebar' / 'robot.urdf'}\n" + extra)
    return tmp_path / "g.yaml"


def test_unknown_joint_type_lists_the_valid_ones(tmp_path):
    with pytest.raises(pc.DescriptionError) as info:
        pc.load_robot(_gepetto(tmp_path, "joint_name: [b1]\njoint_type: [BALL]\n"))
    msg = str(info.value)
    assert "joint_type 'BALL' of joint 'b1' is not supported" in msg
    assert "['CARDAN', 'FIXED', 'SPHERICAL', 'UJOINT']" in msg


def test_conversion_of_an_unknown_joint(tmp_path):
    with pytest.raises(pc.UnknownNameError, match=r"joint_name names unknown joint 'b9'; valid joints: \['q1'"):
        pc.load_robot(_gepetto(tmp_path, "joint_name: [b9]\njoint_type: [FIXED]\n"))


def test_conversion_lists_of_different_lengths(tmp_path):
    with pytest.raises(pc.DescriptionError, match="'joint_name' has 2 entries but 'joint_type' has 1"):
        pc.load_robot(_gepetto(tmp_path, "joint_name: [b1, b2]\njoint_type: [CARDAN]\n"))


# ------------------------------------------------------------------------ out of scope
@pytest.mark.parametrize("fname,fragments", [
    ("biped.yaml", ["'hip_l' hangs from the platform joint 'root'", "legged robot", "out of scope", "Covered mechanisms"]),
    ("biped_virtual.yaml", ["'root' is a floating joint that is not the platform", "biped with two",
                            "one fixed base and one platform"]),
    ("two_platforms.yaml", ["actuated joint 'q3'", "'second'", "several end bodies", "one platform"]),
])
def test_several_end_effectors_are_out_of_scope(fname, fragments):
    with pytest.raises(pc.DescriptionError) as info:
        pc.load_robot(CAD / fname)
    msg = str(info.value)
    for frag in fragments:
        assert frag in msg, msg
    assert not isinstance(info.value, pc.MobilityError)


def test_check_names_the_idle_motions(capsys):
    from parallel_ctc.cli import main

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        assert main(["check", str(CAD / "weld_fivebar.yaml")]) == 0
        out = capsys.readouterr().out
        assert "idle motion of [e1, e2]: locked e" in out
        assert main(["check", str(CAD / "rod_fivebar.yaml"), "--json"]) == 0
    import json

    d = json.loads(capsys.readouterr().out)
    assert [m["locked_joint"] for m in d["idle_motions"]] == ["b1_x", "b2_x"]
    assert d["missing_meshes"] == ["package://meshes/rod_1.stl", "package://meshes/rod_2.stl"]


def test_fixtures_are_what_the_generator_writes():
    import importlib.util

    spec = importlib.util.spec_from_file_location("cad_generate", CAD / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    for name, text in gen.FILES.items():
        assert (CAD / name).read_text() == text, f"{name} differs from tests/data/cad/generate.py's output"


def test_idle_motions_spread_over_two_spherical_joints_are_refused(tmp_path):
    """Two co-located SPHERICAL joints (adjust_1 and b1) counter-rotate about any axis: such a
    motion lies in two multi-DoF joints, which no lock of a whole joint removes."""
    text = (CAD / "spherical_fivebar.yaml").read_text().replace(
        "[SPHERICAL, SPHERICAL, FIXED, FIXED]", "[SPHERICAL, CARDAN, SPHERICAL, FIXED]")
    (tmp_path / "s.yaml").write_text(text + f"urdf: {CAD / 'spherical_fivebar.urdf'}\n")
    with pytest.raises(pc.DescriptionError) as info:
        pc.load_robot(tmp_path / "s.yaml")
    msg = str(info.value)
    assert "not inside one spherical joint" in msg and "adjust_1[0]" in msg and "b1[0]" in msg


def test_a_redundant_row_beside_an_idle_motion_names_both(tmp_path):
    """The weld with its identically zero z row kept: the counts match (nc = m + n) but K is
    rank deficient; the message asks to drop the row and names the idle motion too."""
    text = (CAD / "weld_fivebar.yaml").read_text().replace("rows: [x, y, rz]", "rows: [x, y, z, rz]")
    (tmp_path / "w.yaml").write_text(text + f"urdf: {CAD / 'weld_fivebar.urdf'}\n")
    with pytest.raises(pc.MobilityError) as info:
        pc.load_robot(tmp_path / "w.yaml")
    msg = str(info.value)
    assert "1 row(s) are redundant" in msg and "joints ['e1', 'e2'] also move" in msg
    assert "add closures or rows" not in msg
