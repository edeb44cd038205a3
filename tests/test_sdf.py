"""SDF import (parallel_ctc.description.sdf_read): poses, joints, inertias, limits, the spanning tree and its
closures, checked against hand-computed poses, plain Pinocchio, finite differences and the built-in five-bar."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pinocchio as pin
import pytest

import parallel_ctc as pc
from parallel_ctc.description.sdf_read import read_sdf
from parallel_ctc.dynamics import general_model

from conftest import DATA, fd_closure_jacobian

SDF = DATA / "sdf"
#: the built-in five-bar's reference angles q1, d1, q2, d2 (rad): the SDF five-bar is drawn there, its q = 0
REF = np.array([1.657340291234442, -0.9225800732005429, 1.4842523623553516, 0.9225800732005424])


def _se3(xyz, rpy=(0.0, 0.0, 0.0)) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.asarray(xyz, dtype=float))


def _frames_at(model, q) -> dict:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return {f.name: data.oMf[i] for i, f in enumerate(model.frames)}


def _write(tmp_path, body: str, name: str = "m", version: str = "1.7"):
    path = tmp_path / f"{name}.sdf"
    path.write_text(f'<?xml version="1.0"?>\n<sdf version="{version}"><model name="{name}">\n'
                    + textwrap.dedent(body) + "\n</model></sdf>\n")
    return path


LINK = '<link name="{}"><inertial><mass>1</mass><inertia><ixx>0.01</ixx><iyy>0.01</iyy><izz>0.01</izz></inertia></inertial>{}</link>'


# ------------------------------------------------------------------ the five-bar against the built-in one
def test_fivebar_sdf_is_the_builtin_fivebar():
    """The built-in five-bar written as SDF 1.6: the same mechanism, kinematics and dynamics to 1e-9."""
    sdf, ref = pc.load_robot(SDF / "fivebar.sdf"), pc.load_robot("fivebar")
    assert (sdf.n, sdf.m, sdf.nc) == (ref.n, ref.m, ref.nc) == (2, 2, 4)
    tip = sdf.closures[0]
    assert (tip.name, tip.kind, tip.rows) == ("tip", "frame", (0, 1))  # a cut revolute: z, rx, ry of the plane dropped
    assert np.array_equal(sdf.actuator_limits, [8.0, 8.0])  # the SDF effort limits
    assert np.allclose(sdf.model.friction[sdf.idx_a], [0.3, 0.37])
    assert np.abs(sdf.q_ref[:4]).max() < 1e-12  # drawn closed at the reference platform [0, 0.15]
    assert np.abs(sdf.platform_coordinates(sdf.q_ref) - [0.0, 0.15]).max() < 1e-12
    d1, d2 = sdf.create_data(), ref.create_data()
    rng = np.random.default_rng(3)
    for x in ([0.0, 0.15], [0.02, 0.14], [-0.02, 0.16]):
        qr = pc.inverse_geometry(ref, d2, np.array(x), guess=ref.q_ref)
        qs = pc.inverse_geometry(sdf, d1, np.array(x), guess=sdf.q_ref)
        assert np.abs(qs[sdf.idx_qa] + REF[[0, 2]] - qr[ref.idx_qa]).max() < 1e-9  # same motor angles
        k1, k2 = pc.analyze(sdf, d1, qs), pc.analyze(ref, d2, qr)
        assert np.abs(k1.J_inv - k2.J_inv).max() < 1e-9 * np.abs(k2.J_inv).max()
        assert abs(k1.delta - k2.delta) < 1e-12 and (k1.type1, k1.type2) == (k2.type1, k2.type2)
        qd_a = rng.normal(size=2)
        g1, g2 = general_model(sdf, d1, qs, qd_a), general_model(ref, d2, qr, qd_a)
        assert np.abs(g1.M - g2.M).max() < 1e-9 * np.abs(g2.M).max()
        assert np.abs(g1.c - g2.c).max() < 1e-9 * max(1.0, np.abs(g2.c).max())


# ------------------------------------------------------------------ the rod-driven leg (SDF 1.7)
def test_rod_leg_poses_inertias_and_limits_against_hand_values():
    """relative_to chains, <frame>s, expressed_in axes, inertial poses and limits, checked by hand."""
    raw = read_sdf(SDF / "rod_leg.sdf")
    assert raw.cuts == ["shin_ball"] and raw.base == "hip" and raw.reversed == []
    poses = _frames_at(raw.model, pin.neutral(raw.model))
    knee_axis = _se3([0, 0, -0.3])
    shin = knee_axis * _se3([0, 0, 0], [0, -0.4, 0])
    expect = {"hip": pin.SE3.Identity(), "thigh": pin.SE3.Identity(), "knee_axis": knee_axis, "shin": shin,
              "crank": _se3([0, 0.05, 0]), "rod": _se3([-0.06, 0.05, 0]), "foot": shin * _se3([0, 0, -0.28]),
              "shin_ball_child": shin * _se3([-0.06, 0, -0.03]), "shin_ball_parent": shin * _se3([-0.06, 0, -0.03])}
    for name, M in expect.items():
        assert np.abs(poses[name].homogeneous - M.homogeneous).max() < 1e-14, name
    # the thigh's inertia: 1 kg at (0, 0, -0.15), its axes turned by Rx(0.1) (in the link frame)
    fid = raw.model.getFrameId("thigh")
    jid = raw.model.frames[fid].parentJoint
    Y = raw.model.inertias[jid].se3Action(raw.model.frames[fid].placement.inverse())  # in the thigh frame
    R = pin.rpy.rpyToMatrix(0.1, 0, 0)
    I = np.array([[0.008, 0.0001, 0], [0.0001, 0.008, 0], [0, 0, 0.001]])
    assert Y.mass == pytest.approx(1.0) and np.allclose(Y.lever, [0, 0, -0.15], atol=1e-15)
    assert np.abs(Y.inertia - R @ I @ R.T).max() < 1e-15
    m = raw.model
    iv = m.joints[m.getJointId("hip_motor")].idx_v
    assert (m.lowerPositionLimit[iv], m.upperPositionLimit[iv]) == (-1.2, 1.2)
    assert (m.upperEffortLimit[iv], m.upperVelocityLimit[iv], m.damping[iv], m.friction[iv]) == (60, 12, 0.2, 0.5)
    assert raw.efforts == {"hip_motor": 60.0, "knee": None, "knee_motor": 40.0, "crank_ball": None}
    with pytest.warns(UserWarning, match="idle motion"):  # the rod's spin (test below)
        robot = pc.load_robot(SDF / "rod_leg.yaml")  # the yaml names the sdf
    assert np.array_equal(robot.actuator_limits, [60.0, 40.0])
    assert robot.position_limits("knee") == (-0.1, 2.4)


def test_rod_leg_closes_with_the_rod_spin_locked_and_exact_jacobians():
    """The ball-ball rod: one idle spin locked; K and J_inv equal their finite differences."""
    with pytest.warns(UserWarning, match="idle motion"):
        robot = pc.load_robot(SDF / "rod_leg.sdf")
    assert (robot.n, robot.m, robot.nc) == (2, 3, 5) and len(robot.idle_motions) == 1
    assert robot.name == "rod_leg"  # the SDF model's name (the YAML has none)
    assert [c.name for c in robot.closures] == ["shin_ball", "virtual_platform"]
    data = robot.create_data()
    q = pc.forward_geometry(robot, data, robot.q_ref[robot.idx_qa] + [0.05, -0.1], assembly_mode=None, guess=robot.q_ref)
    K = pc.closure_jacobian(robot, data, q)
    assert np.abs(K - fd_closure_jacobian(robot, data, q)).max() < 1e-7
    kin = pc.analyze(robot, data, q)
    assert kin.singularity == "none"
    x, h = robot.platform_coordinates(q), 1e-6
    cols = []
    for k in range(robot.n):
        e = np.zeros(robot.n)
        e[k] = h
        qp, qm = (pc.inverse_geometry(robot, data, x + s * e, guess=q) for s in (1, -1))
        cols.append((qp[robot.idx_qa] - qm[robot.idx_qa]) / (2 * h))
    assert np.abs(np.column_stack(cols) - kin.J_inv).max() < 1e-6 * np.abs(kin.J_inv).max()


# ------------------------------------------------------------------ joints, poses, the tree
def test_reversed_tree_joint_keeps_the_sdf_coordinate(tmp_path):
    """A joint met from its child is mounted reversed: at the same q the links are where the same
    joint written the other way round puts them at -q (SDF: the child turns by +q about the axis)."""
    body = """
    {l0}{l1}{l2}
    <joint name="j1" type="revolute"><parent>base</parent><child>a</child><axis><xyz>0 0 1</xyz></axis></joint>
    <joint name="j2" type="{t}"><pose>0.1 0 0 0 0 0</pose><parent>{p}</parent><child>{c}</child>
      <axis><xyz>0.3 1 0.2</xyz></axis></joint>"""
    links = dict(l0=LINK.format("base", ""), l1=LINK.format("a", "<pose>0.2 0 0 0 0 0.3</pose>"),
                 l2=LINK.format("b", "<pose>0.5 0.1 0 0.2 0 0</pose>"))
    Xa, Xb = _se3([0.2, 0, 0], [0, 0, 0.3]), _se3([0.5, 0.1, 0], [0.2, 0, 0])
    M = Xb.inverse() * Xa * _se3([0.1, 0, 0])  # the same joint frame, relative to b
    fwd_pose = " ".join(repr(float(v)) for v in np.r_[M.translation, pin.rpy.matrixToRpy(M.rotation)])
    for jtype in ("revolute", "prismatic", "ball"):
        rev = read_sdf(_write(tmp_path, body.format(t=jtype, p="b", c="a", **links), "rev"))
        fwd = read_sdf(_write(tmp_path, body.format(t=jtype, p="a", c="b", **links).replace(
            "<pose>0.1 0 0 0 0 0</pose>", f"<pose>{fwd_pose}</pose>"), "fwd"))
        assert rev.reversed == ["j2"] and fwd.reversed == []
        for val in (0.3, -0.7):
            qr, qf = pin.neutral(rev.model), pin.neutral(fwd.model)
            if jtype == "ball":
                # b relative to a in both Pinocchio models: the reversed joint's SDF rotation (a relative to b)
                # is the inverse of its Pinocchio one
                qr[1:5] = qf[1:5] = pin.Quaternion(pin.exp3(np.array([0.1, -0.2, val]))).coeffs()
            else:
                qr[1], qf[1] = val, -val
            qr[0] = qf[0] = 0.4
            a, b = _frames_at(rev.model, qr), _frames_at(fwd.model, qf)
            for link in ("a", "b"):
                assert np.abs(a[link].homogeneous - b[link].homogeneous).max() < 1e-12, (jtype, link)


def test_joint_types_and_pose_forms(tmp_path):
    """prismatic along a skew axis, universal (axis then axis2), fixed (merged), continuous (no limits);
    poses in degrees and as quaternions equal to the rpy ones; SDF 1.6 use_parent_model_frame."""
    s = 1 / math.sqrt(2)
    body = f"""
    {LINK.format("base", "")}
    {LINK.format("s", '<pose degrees="true">0 0 0.1 0 0 90</pose>')}
    {LINK.format("u", f'<pose rotation_format="quat_xyzw">0 0 0.1 0 0 {s!r} {s!r}</pose>')}
    {LINK.format("w", '<pose>0.1 0 0.1 0 0 1.5707963267948966</pose>')}
    {LINK.format("c", '<pose>0.1 0 0.1 0 0 1.5707963267948966</pose>')}
    <joint name="slide" type="prismatic"><parent>base</parent><child>s</child>
      <axis><xyz>1 1 0</xyz><use_parent_model_frame>true</use_parent_model_frame></axis></joint>
    <joint name="cardan" type="universal"><parent>s</parent><child>u</child>
      <axis><xyz>0 0 1</xyz></axis><axis2><xyz>1 0 0</xyz></axis2></joint>
    <joint name="weld" type="fixed"><parent>u</parent><child>w</child></joint>
    <joint name="spin" type="continuous"><parent>w</parent><child>c</child><axis><xyz>0 0 1</xyz>
      <limit><lower>-1</lower><upper>1</upper></limit></axis></joint>"""
    raw = read_sdf(_write(tmp_path, body, version="1.6"))
    m = raw.model
    assert [m.names[i] for i in range(1, m.njoints)] == ["slide", "cardan_1", "cardan_2", "spin"]
    assert raw.tree_joints == ["slide", "cardan", "weld", "spin"]
    q = pin.neutral(m)
    q[:4] = [0.2, 0.3, -0.4, 0.5]
    f0, f = _frames_at(m, pin.neutral(m)), _frames_at(m, q)
    # the slider moves s by 0.2 along (1, 1, 0)/sqrt(2), in the model frame
    assert np.allclose(f["s"].translation - f0["s"].translation, 0.2 * np.array([s, s, 0]), atol=1e-15)
    # the degrees and quaternion poses are the rpy pose Rz(pi/2)
    assert np.abs(f0["s"].rotation - pin.rpy.rpyToMatrix(0, 0, math.pi / 2)).max() < 1e-14
    assert np.abs(f0["u"].rotation - pin.rpy.rpyToMatrix(0, 0, math.pi / 2)).max() < 1e-14
    # universal: u relative to s turns by Rz(0.3) then Rx(-0.4), in the joint frame (= u's frame at q = 0)
    rel = f0["u"].rotation.T @ (f["s"].rotation @ f0["s"].rotation.T).T @ f["u"].rotation
    assert np.abs(rel - pin.rpy.rpyToMatrix(0, 0, 0.3) @ pin.rpy.rpyToMatrix(-0.4, 0, 0)).max() < 1e-14
    # fixed: w rides on u; continuous: no position limit
    assert np.abs((f["u"].inverse() * f["w"]).homogeneous - (f0["u"].inverse() * f0["w"]).homogeneous).max() < 1e-14
    iq = m.joints[m.getJointId("spin")].idx_q
    assert m.upperPositionLimit[iq] > 1e300


def test_spanning_tree_is_deterministic_and_documented(tmp_path):
    """Ties go by document order; the actuated joints are never cut; fixed and rigid joints first."""
    text = (SDF / "fivebar.sdf").read_text()
    assert read_sdf(SDF / "fivebar.sdf").cuts == ["tip"]  # the last revolute in the document
    # the tip joint first in the document: the last of the others (d2) closes the loop
    start, end = text.index('    <joint name="tip"'), text.index("</joint>", text.index('<joint name="tip"')) + 8
    tip = text[start:end]
    moved = text[:start] + text[end:]
    moved = moved.replace('    <link name="base">', tip + '\n    <link name="base">')
    (tmp_path / "moved.sdf").write_text(moved)
    assert read_sdf(tmp_path / "moved.sdf").cuts == ["d2"]
    assert read_sdf(tmp_path / "moved.sdf", actuated=["q1", "q2", "d2"]).cuts == ["d1"]  # an actuated joint kept
    assert read_sdf(tmp_path / "moved.sdf", rigid=["d2"], actuated=["q1", "q2"]).cuts == ["d1"]
    assert read_sdf(tmp_path / "moved.sdf", links=["base", "proximal_1", "distal_1", "effector"]).cuts == []


def test_builtin_robots_lists_cassie_leg_only_on_request():
    assert "cassie_leg" not in pc.builtin_robots()
    assert pc.builtin_robots(optional=True) == pc.builtin_robots() + ["cassie_leg"]


def test_model_pose_places_the_model_in_the_world(tmp_path):
    """<model><pose>: every frame moves with the model frame; the mechanism (J_inv) does not change."""
    text = (SDF / "fivebar.sdf").read_text().replace('<model name="fivebar_sdf">',
                                                      '<model name="fivebar_sdf">\n    <pose>0.1 -0.2 0.3 0 0 0</pose>')
    (tmp_path / "moved.sdf").write_text(text)
    a, b = read_sdf(SDF / "fivebar.sdf"), read_sdf(tmp_path / "moved.sdf")
    fa, fb = _frames_at(a.model, pin.neutral(a.model)), _frames_at(b.model, pin.neutral(b.model))
    for name in ("base", "proximal_1", "distal_2", "effector", "tip_child", "tip_parent"):
        assert np.abs(fb[name].translation - fa[name].translation - [0.1, -0.2, 0.3]).max() < 1e-15, name
        assert np.abs(fb[name].rotation - fa[name].rotation).max() < 1e-15


def test_long_chains_and_the_element_cap(tmp_path):
    """A 120-link chain, each link posed relative to the one before; more than 128 links refused."""
    def chain(n):
        links = "".join(f'<link name="l{i}"><pose relative_to="l{i - 1}">0.01 0 0 0 0 0.001</pose>'
                        "<inertial><mass>1</mass></inertial></link>" if i else '<link name="l0"/>' for i in range(n))
        joints = "".join(f'<joint name="j{i}" type="revolute"><parent>l{i - 1}</parent><child>l{i}</child>'
                         "<axis><xyz>0 0 1</xyz></axis></joint>" for i in range(1, n))
        return _write(tmp_path, links + joints, f"chain{n}")

    n = 120
    with pytest.warns(UserWarning, match=r"links \['l0'\] have no <inertial>: SDFormat's default, 1 kg"):
        raw = read_sdf(chain(n))
    assert raw.model.njoints == n
    M = pin.SE3.Identity()  # the tip at zero joint values, composed without a Data
    for i in range(1, raw.model.njoints):
        M = M * raw.model.jointPlacements[i]
    tip = M * raw.model.frames[raw.model.getFrameId(f"l{n - 1}")].placement
    angle = 0.001 * np.arange(n - 1)  # link i sits 0.01 m along link i-1's x axis, turned 0.001 rad more
    assert np.abs(tip.translation[:2] - 0.01 * np.array([np.cos(angle).sum(), np.sin(angle).sum()])).max() < 1e-12
    with pytest.raises(pc.DescriptionError, match="129 <link> elements, more than the 128 read here"):
        read_sdf(chain(129))


def test_reversed_universal_joint_keeps_the_sdf_coordinates(tmp_path):
    """A universal joint met from its child: the child's rotation relative to its parent, in the joint frame,
    is Rz(q1) about axis then about axis2 (SDF semantics) at the joints <name>_1, <name>_2 = q1, q2."""
    body = f"""
    {LINK.format("base", "")}{LINK.format("a", "<pose>0.2 0 0 0 0 0.3</pose>")}
    {LINK.format("b", "<pose>0.5 0.1 0 0.2 0 0</pose>")}
    <joint name="j1" type="revolute"><parent>base</parent><child>a</child><axis><xyz>0 0 1</xyz></axis></joint>
    <joint name="u" type="universal"><pose>0.1 0 0 0.3 0.2 0.1</pose><parent>b</parent><child>a</child>
      <axis><xyz>0 0 1</xyz></axis><axis2><xyz>1 0 0</xyz></axis2></joint>"""
    raw = read_sdf(_write(tmp_path, body, "ru"))
    m = raw.model
    assert raw.reversed == ["u"] and [m.names[i] for i in range(1, m.njoints)] == ["j1", "u_2", "u_1"]
    Xa0, Xb0 = _se3([0.2, 0, 0], [0, 0, 0.3]), _se3([0.5, 0.1, 0], [0.2, 0, 0])
    J = Xa0 * _se3([0.1, 0, 0], [0.3, 0.2, 0.1])  # the joint frame: relative to the child a
    q = pin.neutral(m)
    q1, q2 = 0.4, -0.6
    q[[0, m.joints[m.getJointId("u_1")].idx_q, m.joints[m.getJointId("u_2")].idx_q]] = [0.25, q1, q2]
    f = _frames_at(m, q)
    R_sdf = ((Xb0.inverse() * J).inverse() * f["b"].inverse() * f["a"] * (Xa0.inverse() * J)).rotation
    assert np.abs(R_sdf - pin.rpy.rpyToMatrix(0, 0, q1) @ pin.rpy.rpyToMatrix(q2, 0, 0)).max() < 1e-14
