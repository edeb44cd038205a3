"""Round trips through SDF (parallel_ctc.description.sdf_write, and the SDF import of load_robot).

URDF+YAML -> SDF -> load and SDF -> URDF+YAML -> load on the four built-in robots, the fixtures of
the other conventions and example-robot-data's Cassie leg: the closed reference configuration
(every body frame's world placement: SDF joint values are 0 at the reference, so joint values are
not compared), J_inv and the general model (17) agree to 1e-9 relative. The SDF file itself is
checked without any reader: its poses close every loop, its masses are the model's.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import parallel_ctc as pc
from parallel_ctc.description.sdf_write import export_sdf, sdf_text
from parallel_ctc.description.urdf_write import export_urdf
from parallel_ctc.errors import DescriptionError

from test_export_urdf import BUILTIN, DATA, RTOL, _load, same_robot

sdf_import = pytest.importorskip("parallel_ctc.description.sdf_sidecar", reason="this tree has no SDF import yet")

FIXTURES = ["gepetto_fivebar.yaml", "cad/cardan_fivebar/robot.yaml", "cad/rod_fivebar_continuous.yaml",
            "cad/weld_fivebar.yaml", "kin/foot5.yaml", "kin/gs_euler.yaml", "kin/fivebar_nolimits.yaml"]


def _cassie():
    try:
        metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install \"parallel_ctc[robots]\")")
    try:
        return _load("cassie_leg")
    except pc.RobotNotFoundError as exc:  # pragma: no cover - a tree without the built-in leg
        pytest.skip(f"no built-in cassie_leg here: {exc}")


@pytest.mark.parametrize("name", BUILTIN + FIXTURES)
def test_urdf_to_sdf_and_back(name, tmp_path):
    robot = _load(DATA / name if name.endswith(".yaml") else name)
    export_sdf(robot, tmp_path / "r.sdf")
    back = _load(tmp_path / "r.sdf")
    # the Gough-Stewart platform comes back as a frame with coordinates [x y z rx ry rz]: at its
    # level reference their rates are the free-flyer's velocity, so J_inv is the same matrix
    same_robot(robot, back)
    assert back.platform_joints == robot.platform_joints or robot.free_flyer or robot.closures[-1].name == "virtual_platform"


def test_sdf_to_urdf_and_back(tmp_path):
    for name in BUILTIN:
        export_sdf(_load(name), tmp_path / name / "r.sdf")
        from_sdf = _load(tmp_path / name / "r.sdf")
        out = export_urdf(from_sdf, tmp_path / name / "urdf")
        same_robot(from_sdf, _load(out.yaml))


def test_cassie_leg_sdf_to_urdf_and_back_to_sdf(tmp_path):
    leg = _cassie()
    out = export_urdf(leg, tmp_path / "urdf")
    back = _load(out.yaml)
    same_robot(leg, back)
    text = out.yaml.read_text()
    assert "rows:" in text and all(c.name in text for c in leg.closures if c.name != "virtual_platform")
    assert "frame: left-foot" in text  # the platform frame and its coordinates, the virtual closure left to the loader
    export_sdf(back, tmp_path / "again.sdf")
    same_robot(leg, _load(tmp_path / "again.sdf"))
    # MJCF has no weld with a free rotation: the foot's five coordinates [x y z ry rz] cannot go there
    from parallel_ctc.mjcf import export_mjcf

    with pytest.raises(DescriptionError, match="closure 'virtual_platform'.*drops rows \\['rx'\\]"):
        export_mjcf(back, tmp_path / "leg.xml")
    assert not (tmp_path / "leg.xml").exists()


def _poses(root):
    """World placement (model frame) of every link of an SDF model written with model-frame link poses."""
    out = {}
    for link in root.iter("link"):
        v = [float(t) for t in link.find("pose").text.split()]
        out[link.get("name")] = pin.SE3(pin.rpy.rpyToMatrix(*v[3:]), np.array(v[:3]))
    return out


def test_the_sdf_file_closes_every_loop_at_its_poses(tmp_path):
    """Read with plain XML: the closing joints' frames are at the same place in both links (the loops
    are closed at the poses of the file), the masses are the model's, every link has an inertial."""
    for name in BUILTIN:
        robot = _load(name)
        root = ET.fromstring(sdf_text(robot))
        assert root.get("version") == "1.7"
        links = _poses(root)
        assert all(link.find("inertial/mass") is not None for link in root.iter("link"))
        total = sum(float(link.find("inertial/mass").text) for link in root.iter("link"))
        assert total == pytest.approx(sum(I.mass for I in robot.model.inertias), rel=1e-12)
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, robot.q_ref)
        joints = {j.get("name"): j for j in root.iter("joint")}
        for c in robot.closures:
            j = joints[c.name]
            assert j.get("type") == "ball"
            child, parent = j.find("child").text, j.find("parent").text
            v = [float(t) for t in j.find("pose").text.split()]
            oJ = links[child] * pin.SE3(pin.rpy.rpyToMatrix(*v[3:]), np.array(v[:3]))
            p2 = data.oMf[robot.model.getFrameId(c.frame2)].translation
            assert np.abs(oJ.translation - p2).max() < 1e-12  # the joint frame is on frame2 at the poses
            assert parent in links and child in links


def test_sdf_limits_are_relative_to_the_reference(tmp_path):
    robot = _load("delta")
    root = ET.fromstring(sdf_text(robot))
    j = next(j for j in root.iter("joint") if j.get("name") == "theta1")
    lo, hi = robot.position_limits("theta1")
    q0 = robot.q_ref[robot.model.joints[robot.joint_id("theta1")].idx_q]
    assert float(j.find("axis/limit/lower").text) == pytest.approx(lo - q0, abs=1e-15)
    assert float(j.find("axis/limit/upper").text) == pytest.approx(hi - q0, abs=1e-15)
    free = _load(DATA / "kin/fivebar_nolimits.yaml")
    root = ET.fromstring(sdf_text(free))
    unlimited = [n for n in free.model.names[1:] if not math.isfinite(free.position_limits(n)[0])]
    assert unlimited and all(j.find("axis/limit/lower") is None for j in root.iter("joint") if j.get("name") in unlimited)


def test_sdf_refusals(tmp_path, capsys):
    from parallel_ctc.cli import main

    from parallel_ctc.description.sdf_write import _sdf_joint_kind

    model = pin.Model()
    for k, jm in enumerate((pin.JointModelPlanar(), pin.JointModelFreeFlyer())):
        model.addJoint(k, jm, pin.SE3.Identity(), f"j{k}")
    with pytest.raises(DescriptionError, match="joint 'j0' is a planar joint"):
        _sdf_joint_kind(model, 1)
    with pytest.raises(DescriptionError, match="joint 'j1' is a free-flyer below another joint"):
        _sdf_joint_kind(model, 2)
    assert main(["export", "fivebar", "--sdf", str(tmp_path / "f.xml")]) == 2
    assert ".sdf" in capsys.readouterr().err
    (tmp_path / "f.yaml").write_text("name: not a sidecar\n")
    assert main(["export", "fivebar", "--sdf", str(tmp_path / "f.sdf")]) == 2
    err = capsys.readouterr().err
    assert "is not an SDF sidecar" in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.yaml"]  # nothing written, the YAML kept
    assert main(["export", "fivebar", "--sdf", str(tmp_path)]) == 2
    assert main(["export", "fivebar", "--sdf", str(tmp_path / "g.sdf")]) == 0
    assert "wrote" in capsys.readouterr().out
    same_robot(_load("fivebar"), _load(tmp_path / "g.sdf"))
    assert main(["export", "fivebar", "--sdf", str(tmp_path / "h.sdf"), "--no-sidecar"]) == 0
    assert (tmp_path / "h.sdf").is_file() and not (tmp_path / "h.yaml").exists()


@pytest.mark.parametrize("name", ["sdf/fivebar.yaml", "sdf/rod_leg.yaml", "sdf/cassie_leg.yaml"])
def test_the_sdf_fixtures_go_to_urdf_and_back(name, tmp_path):
    """The SDF import's fixtures (an SDF five-bar, a rod-driven leg with its tilting hinges, the Cassie leg
    as URDF + closures) written as URDF + YAML and as SDF and read back."""
    path = DATA / name
    if not path.is_file():
        pytest.skip(f"no fixture {name} in this tree")
    robot = _load(path)
    back = _load(export_urdf(robot, tmp_path / "u").yaml)
    same_robot(robot, back)
    export_sdf(robot, tmp_path / "s.sdf")
    same_robot(robot, _load(tmp_path / "s.sdf"))
