"""MJCF import (load_robot("robot.xml")): closures from connect/weld, actuators, the YAML beside it.

The round trip export -> import gives the same robot: the same closed reference, the same
kinematics (J_inv, delta) and dynamics (tree mass matrix, general model (17)) at closed
configurations. The reader needs Pinocchio only (no mujoco).
"""

from __future__ import annotations

import textwrap

import numpy as np
import pinocchio as pin
import pytest

import parallel_ctc as pc
from parallel_ctc import mjcf
from parallel_ctc.dynamics import general_model, state_from_platform
from parallel_ctc.errors import DescriptionError, InvalidInputError, RobotNotFoundError
from parallel_ctc.geometry import closure_residual, solve_closure
from parallel_ctc.kinematics import analyze

ROBOTS = ["fivebar", "3rrr", "gough_stewart", "delta"]


def _closed_samples(robot, k, seed=5):
    data = robot.create_data()
    rng = np.random.default_rng(seed)
    out = [robot.q_ref]
    scale = 0.05
    while len(out) < k:
        dq = rng.uniform(-scale, scale, robot.model.nv)
        try:
            out.append(solve_closure(robot, data, pin.integrate(robot.model, robot.q_ref, dq)))
        except pc.ClosureError:
            continue
    return out


@pytest.mark.parametrize("name", ROBOTS)
def test_round_trip_same_kinematics_and_dynamics(name, tmp_path):
    robot = pc.load_robot(name)
    path = tmp_path / f"{name}.xml"
    mjcf.export_mjcf(robot, path)
    back = pc.load_robot(path)
    assert back.yaml_path == tmp_path / f"{name}.yaml"
    assert (back.n, back.m, back.nc) == (robot.n, robot.m, robot.nc)
    assert back.actuated_joints == robot.actuated_joints and back.platform_joints == robot.platform_joints
    assert [c.rows for c in back.closures] == [c.rows for c in robot.closures]  # z of planar loops dropped again
    assert [c.kind for c in back.closures] == [c.kind for c in robot.closures]
    assert np.array_equal(back.actuator_limits, robot.actuator_limits)
    assert (back.eps, back.alpha, back.characteristic_length) == (robot.eps, robot.alpha, robot.characteristic_length)
    assert np.abs(back.q_ref - robot.q_ref).max() < 1e-12
    assert np.array_equal(back.model.friction, robot.model.friction)
    d1, d2 = robot.create_data(), back.create_data()
    p1, p2 = robot.model.createData(), back.model.createData()
    rng = np.random.default_rng(1)
    for q in _closed_samples(robot, 3):
        assert np.abs(closure_residual(back, d2, q) - closure_residual(robot, d1, q)).max() < 1e-14
        k1, k2 = analyze(robot, d1, q), analyze(back, d2, q)
        assert abs(k1.delta - k2.delta) < 1e-12 and np.abs(k1.J_inv - k2.J_inv).max() < 1e-9 * np.abs(k1.J_inv).max()
        # the only change: the MJCF lower bounds on massless bodies (Pinocchio's parser applies
        # <compiler boundmass boundinertia> too), MIN_MASS kg at lever arms below 1 m
        bound = 10 * (mjcf.MIN_MASS + mjcf.MIN_INERTIA)
        M1, M2 = pin.crba(robot.model, p1, q), pin.crba(back.model, p2, q)
        assert np.abs(np.triu(M1) - np.triu(M2)).max() < bound
        qd_a = rng.normal(size=robot.n)
        g1, g2 = general_model(robot, d1, q, qd_a), general_model(back, d2, q, qd_a)
        assert np.abs(g1.M - g2.M).max() < 100 * bound
        assert np.abs(g1.c - g2.c).max() < 100 * bound * max(1.0, np.abs(g1.c).max())


# a five-bar written by hand: two chains from the world (Pinocchio alone would read only the first),
# the distal tips joined by a body connect (MuJoCo defines it in qpos0, so the bodies are placed at
# a closed configuration: the built-in five-bar's reference, REF_ANGLES), a virtual platform on a tip site
REF_ANGLES = {"q1": 1.657340291234442, "d1": -0.9225800732005429, "q2": 1.4842523623553516, "d2": 0.9225800732005424}


def _zquat(a):
    return f"{float(np.cos(a / 2))!r} 0 0 {float(np.sin(a / 2))!r}"


HAND = f"""\
<mujoco model="hand_fivebar">
  <compiler angle="radian"/>
  <worldbody>
    <body name="proximal_1" pos="-0.059 0 0" quat="{_zquat(REF_ANGLES['q1'])}">
      <joint name="q1" type="hinge" axis="0 0 1" frictionloss="0.3"/>
      <inertial pos="0 0 0" mass="1e-6" diaginertia="0.00685 0.00685 0.0137"/>
      <body name="distal_1" pos="0.09 0 0" quat="{_zquat(REF_ANGLES['d1'])}">
        <joint name="d1" type="hinge" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-9 1e-9 1e-9"/>
        <site name="tip_1" pos="0.09 0 0"/>
      </body>
    </body>
    <body name="proximal_2" pos="0.059 0 0" quat="{_zquat(REF_ANGLES['q2'])}">
      <joint name="q2" type="hinge" axis="0 0 1" frictionloss="0.37"/>
      <inertial pos="0 0 0" mass="1e-6" diaginertia="0.00725 0.00725 0.0145"/>
      <body name="distal_2" pos="0.09 0 0" quat="{_zquat(REF_ANGLES['d2'])}">
        <joint name="d2" type="hinge" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-9 1e-9 1e-9"/>
      </body>
    </body>
  </worldbody>
  <equality>
    <connect name="elbow" body1="distal_1" body2="distal_2" anchor="0.09 0 0"/>
  </equality>
  <actuator>
    <motor joint="q1" ctrlrange="-4 4" gear="2"/>
    <motor joint="q2" forcerange="-8 8"/>
  </actuator>
</mujoco>
"""
HAND_YAML = """\
mjcf: hand.xml
platform: {frame: tip_1, coordinates: [x, y]}
reference:
  platform: [0.0, 0.15]
  characteristic_length: 0.09
singularity: {eps: 0.03, alpha: 4.0}
"""
OFFSET = np.array([REF_ANGLES["q1"], REF_ANGLES["q2"]])  # hand q_a = built-in q_a - OFFSET


def _write(tmp_path, xml=HAND, yaml=HAND_YAML, name="hand"):
    (tmp_path / f"{name}.xml").write_text(textwrap.dedent(xml))
    if yaml is not None:
        (tmp_path / f"{name}.yaml").write_text(yaml)
    return tmp_path / f"{name}.xml"


def test_hand_written_two_chain_model(tmp_path):
    """Two top-level chains and a body-to-body connect: the closure is at the anchor, in qpos0."""
    path = _write(tmp_path)
    hand = pc.load_robot(path)
    ref = pc.load_robot("fivebar")
    assert hand.name == "hand_fivebar" and hand.actuated_joints == ("q1", "q2")
    assert hand.model.nq == 6 and (hand.n, hand.m, hand.nc) == (2, 2, 4)  # both chains + the virtual platform
    elbow = hand.closures[0]
    assert elbow.name == "elbow" and elbow.kind == "point" and elbow.rows == (0, 1)  # z of the planar loop dropped
    assert np.allclose(hand.actuator_limits, [8.0, 8.0])  # ctrlrange x gear, forcerange
    assert np.allclose(hand.model.friction[hand.idx_a], [0.3, 0.37])
    # same geometry as the built-in five-bar: the platform of the same motor angles
    assert np.abs(hand.q_ref[hand.idx_qa]).max() < 1e-9  # qpos0 is the closed reference
    for qa in ([1.66, 1.48], [1.6, 1.3], [1.75, 1.55]):
        x1 = ref.platform_coordinates(pc.forward_geometry(ref, ref.create_data(), qa, assembly_mode=-1))
        x2 = hand.platform_coordinates(pc.forward_geometry(hand, hand.create_data(), np.array(qa) - OFFSET,
                                                            assembly_mode=None, guess=hand.q_ref))
        assert np.abs(x1 - x2).max() < 1e-10
    # the platform passed on the call instead of the YAML
    (tmp_path / "hand.yaml").unlink()
    with pytest.raises(DescriptionError, match="no platform given"):
        pc.load_robot(path)
    with pytest.raises(DescriptionError, match="virtual platform|platform joints|mobility|actuat|rows"):
        pc.load_robot(path, platform=["d1"])  # a passive joint is no platform: refused by the loader's checks


def test_site_weld_and_platform_keyword(tmp_path):
    """A 1-DoF loop closed by a weld between sites: a frame closure; platform joints passed to load_robot."""
    xml = """\
    <mujoco model="slider">
      <compiler angle="radian"/>
      <worldbody>
        <body name="arm" pos="0 0 0">
          <joint name="a" type="slide" axis="1 0 0"/>
          <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
          <site name="arm_tip" pos="0.1 0 0"/>
        </body>
        <body name="plat" pos="0.1 0 0">
          <joint name="px" type="slide" axis="1 0 0"/>
          <inertial pos="0 0 0" mass="2" diaginertia="1 1 1"/>
          <site name="plat_site"/>
        </body>
      </worldbody>
      <equality><weld site1="arm_tip" site2="plat_site"/></equality>
      <actuator><motor joint="a"/></actuator>
    </mujoco>
    """
    path = _write(tmp_path, xml, None, "slider")
    robot = pc.load_robot(path, platform=["px"])
    assert robot.closures[0].kind == "frame" and robot.closures[0].rows == (0,)  # only x moves: the rest vanish
    assert robot.actuator_limits is None and robot.yaml_path == path
    with pytest.raises(InvalidInputError, match="list of joint names"):
        pc.load_robot(path, platform="px")
    with pytest.raises(InvalidInputError, match="platform= is for MJCF"):
        pc.load_robot("fivebar", platform=["x", "y"])


def _bad(tmp_path, old, new, match, exc=DescriptionError):
    assert old in HAND
    path = _write(tmp_path, HAND.replace(old, new))
    with pytest.raises(exc, match=match):
        pc.load_robot(path)


BAD = [
    ("</mujoco>", "", r"malformed XML at line \d+"),
    ("<equality>", "<tendon><fixed name='tie'><joint joint='q1' coef='1'/></fixed></tendon><equality>",
     r"tendon <fixed name='tie'> is not supported"),
    ('<connect name="elbow"', '<joint name="couple" joint1="q1" joint2="q2"/><connect name="elbow"',
     r"equality <joint name='couple'> is not supported"),
    ('body2="distal_2"', 'body2="distal_9"', r"equality <connect name='elbow'>: body2 'distal_9' does not exist"),
    ('anchor="0.09 0 0"/>', 'anchor="0.09 0 0" active="false"/>', r"<connect name='elbow'> is inactive"),
    ('<connect name="elbow" body1="distal_1" body2="distal_2"', '<connect name="elbow" site1="tip_1" site2="nope"',
     r"site2 'nope' does not exist"),
    ('<motor joint="q2" forcerange="-8 8"/>', '<motor tendon="t2"/>', r"actuator <motor> #2 acts through \['tendon'\]"),
    ('<motor joint="q2" forcerange="-8 8"/>', '<motor joint="q9"/>', r"joint 'q9' does not exist"),
    ('<motor joint="q2" forcerange="-8 8"/>', '<motor joint="q1"/>', r"joint 'q1' is driven by two actuators"),
    ('<motor joint="q2" forcerange="-8 8"/>', '<motor joint="q2" forcerange="-8 4"/>', r"forcerange \[-8, 4\].*symmetric"),
    ('<motor joint="q2" forcerange="-8 8"/>', '<motor joint="q2"/>', r"joints \['q2'\] have no force range"),
    ('<joint name="d1" type="hinge" axis="0 0 1"/>', '<joint name="d1" type="hinge" axis="0 0 1"/><joint name="d1b" type="hinge" axis="0 1 0"/>',
     r"body 'distal_1' has 2 joints \['d1', 'd1b'\].*composite"),
    ('<joint name="q1" type="hinge" axis="0 0 1"', '<joint name="q1" type="hinge" axis="0 0 1" ref="0.1"',
     r"ref other than 0"),
    ('<compiler angle="radian"/>', '<compiler angle="radian"/><include file="other.xml"/>', r"<include file='other.xml'> is not supported"),
    ('<mujoco model="hand_fivebar">', '<robot name="x">', r"malformed|not <mujoco>"),
    ('<body name="proximal_2" pos="0.059 0 0"', '<body name="proximal_2" pos="0.059 zero 0"',
     r"<body name='proximal_2'> pos='0.059 zero 0' is not 3 finite number"),
    # a class defined twice made the class chain a cycle: the reader hung, 1.1 GB
    ('<compiler angle="radian"/>', '<compiler angle="radian"/><default><default class="a"><default class="b">'
     '<default class="a"/></default></default></default>', r"default class 'a' is defined twice"),
    ('<compiler angle="radian"/>', '<compiler angle="radian"/><default><joint ref="abc"/></default>',
     r"default class 'main': <joint> ref='abc' is not 1 finite number"),
    ('<motor joint="q1" ctrlrange="-4 4" gear="2"/>', '<motor joint="q1" ctrlrange="-4 4" gear=""/>',
     r"actuator <motor> #1 gear='' is not 1 to 6 finite numbers"),
    ('<motor joint="q1" ctrlrange="-4 4" gear="2"/>', '<motor joint="q1" ctrlrange="-4 four" gear="2"/>',
     r"actuator <motor> ctrlrange='-4 four' is not 2 finite number"),
    # a second <tendon> section after an empty one was accepted silently
    ("<equality>", "<tendon/><tendon><fixed name='tie'><joint joint='q1' coef='1'/></fixed></tendon><equality>",
     r"tendon <fixed name='tie'> is not supported"),
]


@pytest.mark.parametrize("old,new,match", BAD, ids=[b[2][:30] for b in BAD])
def test_bad_mjcf_names_the_element(tmp_path, old, new, match):
    _bad(tmp_path, old, new, match)


def test_bad_yaml_beside(tmp_path):
    path = _write(tmp_path, yaml="urdf: hand.urdf\nactuated: [q1]\n")
    with pytest.raises(DescriptionError, match="no 'mjcf' key"):
        pc.load_robot(path)
    _write(tmp_path, yaml=HAND_YAML.replace("mjcf: hand.xml", "mjcf: other.xml"))
    with pytest.raises(DescriptionError, match="names 'other.xml', not 'hand.xml'"):
        pc.load_robot(path)
    _write(tmp_path, yaml=HAND_YAML + "closures: []\n")
    with pytest.raises(DescriptionError, match=r"unknown keys \['closures'\]"):
        pc.load_robot(path)
    with pytest.raises(RobotNotFoundError, match="does not exist"):
        pc.load_robot(tmp_path / "missing.xml")
    # the YAML alone (its mjcf key) loads the robot too
    _write(tmp_path)
    assert pc.load_robot(tmp_path / "hand.yaml").name == "hand_fivebar"


def test_mujoco_loads_the_hand_written_model_like_pinocchio(tmp_path):
    """The body connect of MuJoCo and the imported point closure agree: MuJoCo's constraint
    residual at a closed configuration of the imported robot is zero."""
    mujoco = pytest.importorskip("mujoco")
    path = _write(tmp_path)
    robot = pc.load_robot(path)
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    for qa in ([0.0, 0.0], [-0.05, 0.1]):
        q = pc.forward_geometry(robot, robot.create_data(), qa, guess=robot.q_ref)
        for j in ("q1", "d1", "q2", "d2"):
            d.qpos[m.joint(j).qposadr[0]] = q[robot.model.joints[robot.model.getJointId(j)].idx_q]
        mujoco.mj_forward(m, d)
        assert np.abs(d.efc_pos[d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY]).max() < 1e-12


def test_every_equality_and_actuator_section_is_read(tmp_path):
    """MuJoCo reads every <equality> and <actuator> section: a model that splits them (an empty
    first section, the closure and the second motor in later ones) is the same robot. Only the
    first section was read: "no <connect> or <weld> equality" for a model that has one."""
    split = (HAND.replace("<equality>", "<equality/><equality>")
             .replace('    <motor joint="q2" forcerange="-8 8"/>\n  </actuator>',
                      '  </actuator>\n  <actuator>\n    <motor joint="q2" forcerange="-8 8"/>\n  </actuator>'))
    assert split.count("<actuator>") == 2
    one = pc.load_robot(_write(tmp_path, HAND, name="hand"))
    two = pc.load_robot(_write(tmp_path, split, HAND_YAML.replace("hand.xml", "split.xml"), name="split"))
    assert two.actuated_joints == one.actuated_joints
    assert [c.name for c in two.closures] == [c.name for c in one.closures] and "elbow" in [c.name for c in two.closures]
    np.testing.assert_array_equal(two.actuator_limits, one.actuator_limits)
    np.testing.assert_allclose(two.q_ref, one.q_ref, atol=1e-12)
