"""URDF + closure export (parallel_ctc.description.urdf_write, closure_write; ``export --urdf``).

Every robot written and read back is the same robot: the same joints (names, types, placements,
inertias, limits present or absent, friction, damping), the same closed reference configuration
(every frame's world placement), the same J_inv and the same general model (17), to 1e-9
relative; for robots loaded from URDF + YAML, Gepetto's keys and MJCF, with idle motions locked.
Bad input: one line, exit status 2, nothing written.
"""

from __future__ import annotations

import os
import shutil
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import parallel_ctc as pc
from parallel_ctc.description.urdf_write import export_urdf, urdf_tree
from parallel_ctc.dynamics import general_model
from parallel_ctc.errors import DescriptionError, InvalidInputError
from parallel_ctc.kinematics import analyze

DATA = Path(__file__).parent / "data"
BUILTIN = ["fivebar", "3rrr", "delta", "gough_stewart"]
RTOL = 1e-9


def _load(path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # idle-motion and missing-mesh notices of the fixtures
        return pc.load_robot(path, **kw)


def _rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))


def _unique_frames(model) -> dict[str, int]:
    """name -> frame id of the body-fixed frames whose name no other frame has (an MJCF body and site may
    share one). Joint frames are left out: they sit where the joint is before it moves, and an SDF file's
    joints are 0 at the reference (so they differ there while every body is in the same place)."""
    names = [f.name for f in model.frames]
    return {nm: i for i, nm in enumerate(names) if names.count(nm) == 1 and model.frames[i].type != pin.FrameType.JOINT}


def same_robot(a, b, rtol=RTOL, *, frames=True) -> dict:
    """Differences between two robots at their reference configurations (asserted below rtol): the
    world placement of every frame both have (m, over L), J_inv and the general model (17) (M, c at a
    nonzero actuated velocity, relative)."""
    assert a.actuated_joints == b.actuated_joints and a.n == b.n
    out = {}
    if frames:
        da, db = a.model.createData(), b.model.createData()
        pin.framesForwardKinematics(a.model, da, a.q_ref)
        pin.framesForwardKinematics(b.model, db, b.q_ref)
        ia, ib = _unique_frames(a.model), _unique_frames(b.model)
        names = set(ia) & set(ib)
        assert len(names) >= a.nc // 3
        err = 0.0
        for nm in names:
            Ma, Mb = da.oMf[ia[nm]], db.oMf[ib[nm]]
            err = max(err, np.abs(Ma.translation - Mb.translation).max() / a.characteristic_length,
                      np.abs(Ma.rotation - Mb.rotation).max())
        out["frames"] = err
    ka, kb = analyze(a, a.create_data(), a.q_ref), analyze(b, b.create_data(), b.q_ref)
    out["J_inv"] = _rel(ka.J_inv, kb.J_inv)
    qd = np.linspace(0.2, -0.3, a.n)
    ga, gb = general_model(a, a.create_data(), a.q_ref, qd), general_model(b, b.create_data(), b.q_ref, qd)
    out["M"], out["c"] = _rel(ga.M, gb.M), _rel(ga.c, gb.c)
    assert all(v <= rtol for v in out.values()), out
    return out


def same_joints(a, b) -> None:
    """Joint by joint (by name): type, placement, inertia, limits (absent stays absent), friction, damping."""
    ma, mb = a.model, b.model
    assert sorted(ma.names) == sorted(mb.names)
    for i in range(1, ma.njoints):
        k = mb.getJointId(ma.names[i])
        ja, jb = ma.joints[i], mb.joints[k]
        assert ja.shortname() == jb.shortname(), ma.names[i]
        assert ma.jointPlacements[i].isApprox(mb.jointPlacements[k], 1e-12)
        assert ma.inertias[i].isApprox(mb.inertias[k], 1e-12)
        if ja.nq == 1:
            la, lb = a.position_limits(i), b.position_limits(k)
            assert la == pytest.approx(lb, rel=1e-12, abs=0) or (np.isinf(la[0]) and np.isinf(lb[0]))
        for attr in ("upperDryFrictionLimit", "damping", "upperEffortLimit"):
            va = np.asarray(getattr(ma, attr))[ja.idx_v : ja.idx_v + ja.nv]
            vb = np.asarray(getattr(mb, attr))[jb.idx_v : jb.idx_v + jb.nv]
            huge = np.finfo(float).max  # how URDF writes an infinite effort (it needs a number)
            assert np.allclose(np.minimum(va, huge), np.minimum(vb, huge), rtol=1e-12, atol=0), (ma.names[i], attr)


def _trip(robot, folder):
    out = export_urdf(robot, folder)
    assert out.urdf.is_file() and out.yaml.is_file()
    return _load(out.yaml), out


@pytest.mark.parametrize("name", BUILTIN)
def test_builtin_robots_come_back_the_same(name, tmp_path):
    robot = _load(name)
    back, out = _trip(robot, tmp_path / "x")
    same_joints(robot, back)
    same_robot(robot, back)
    ET.parse(out.urdf)  # well-formed for a strict XML parser (no '--' in a comment)
    doc = yourdfpy.URDF.load(str(out.urdf), build_scene_graph=True, load_meshes=False)
    assert doc.base_link == "base" and len(doc.robot.joints) >= robot.model.njoints - 1
    assert not back.idle_motions  # the delta's six spins were locked: the tree written is the reduced one
    assert [c.rows for c in back.closures] == [c.rows for c in robot.closures]
    assert back.options["singularity"] == robot.options["singularity"]
    assert np.array_equal(back.actuator_limits, robot.actuator_limits)
    assert np.array_equal(back.workspace_lower, robot.workspace_lower)
    assert np.allclose(back.platform_coordinates(back.q_ref), robot.platform_coordinates(robot.q_ref), rtol=0, atol=1e-12)


@pytest.mark.parametrize("path", [
    "gepetto_fivebar.yaml",  # Gepetto's keys, auto rows, a virtual platform
    "virtual_platform_fivebar.yaml",
    "cad/cardan_fivebar/robot.yaml",  # CARDAN and FIXED conversions
    "cad/rod_fivebar_continuous.yaml",  # continuous joints, idle spins locked
    "cad/weld_fivebar.yaml",
    "cad/turned_weld_fivebar.yaml",
    "kin/foot5.yaml",  # a partial rotation set (5-DoF tool)
    "kin/gs_euler.yaml",
    "kin/fivebar_nolimits.yaml",
])
def test_robots_of_every_convention_come_back_the_same(path, tmp_path):
    robot = _load(DATA / path)
    back, _ = _trip(robot, tmp_path / "x")
    same_robot(robot, back)
    if not robot.closures or robot.closures[-1].name != "virtual_platform":
        same_joints(robot, back)


def test_absent_limits_stay_absent(tmp_path):
    robot = _load(DATA / "kin/fivebar_nolimits.yaml")
    free = [j for j in robot.model.names[1:] if not np.isfinite(robot.position_limits(j)[0])]
    assert free
    back, out = _trip(robot, tmp_path / "x")
    assert [j for j in back.model.names[1:] if not np.isfinite(back.position_limits(j)[0])] == free
    joints = {j.name: j for j in urdf_tree(robot).urdf.robot.joints}
    assert all(joints[j].limit.lower is None and joints[j].limit.upper is None for j in free)


def test_spherical_joints_are_written_as_the_loader_reads_them(tmp_path):
    """A spherical joint (no URDF type) is a continuous joint converted back by joint_type SPHERICAL."""
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(DATA / "cad/spherical_fivebar.urdf", src / "s.urdf")
    text = (DATA / "cad/spherical_fivebar.yaml").read_text()
    (src / "s.yaml").write_text("idle: keep\n" + text)
    try:
        robot = _load(src / "s.yaml")
    except DescriptionError as exc:
        pytest.skip(f"this loader does not keep idle motions: {exc}")
    assert robot.model.joints[robot.joint_id("b1")].shortname() == "JointModelSpherical"
    tree = urdf_tree(robot)
    assert set(tree.spherical) == {"b1", "b2"}
    back, out = _trip(robot, tmp_path / "x")
    assert "joint_type: [SPHERICAL, SPHERICAL]" in out.yaml.read_text()
    assert back.model.joints[back.joint_id("b1")].shortname() == "JointModelSpherical"
    # the kept spins are not seeded (quaternions are not): the reference closes to 1e-9 all the same
    same_robot(robot, back)


def test_urdf_through_mjcf_and_back(tmp_path):
    """URDF+YAML -> MJCF -> URDF+YAML on the built-in robots. The URDF leg is exact on the robot
    read from MJCF; against the source, kinematics agree to 1e-9 and the dynamics too once the
    source has the inertias the MJCF file holds (MuJoCo's floor for massless bodies, 1e-9 kg and
    1e-12 kg m^2, and the triangle-inequality fix of docs/mujoco.md: the only change of the trip)."""
    from parallel_ctc.mjcf import export_mjcf

    for name in BUILTIN:
        robot = _load(name)
        xml = tmp_path / name / f"{name}.xml"
        export_mjcf(robot, xml)
        from_mjcf = _load(xml)
        back, _ = _trip(from_mjcf, tmp_path / name / "urdf")
        same_joints(from_mjcf, back)
        same_robot(from_mjcf, back)
        kin = same_robot(robot, back, rtol=np.inf)
        assert kin["frames"] <= RTOL and kin["J_inv"] <= RTOL, (name, kin)
        model = pin.Model(robot.model)
        for i in range(1, model.njoints):
            model.inertias[i] = back.model.inertias[back.model.getJointId(model.names[i])].copy()
        same_robot(robot.with_model(model), back)


def test_meshes_are_copied_and_named_relative_to_the_urdf(tmp_path):
    robot = _load(DATA / "cad/rod_fivebar.yaml")
    meshes = [g.meshPath for g in robot.visual_model.geometryObjects if g.meshPath.endswith(".stl")]
    assert meshes
    back, out = _trip(robot, tmp_path / "x")
    assert out.meshes and all(p.is_file() and not p.is_symlink() for p in out.meshes)
    assert {p.read_bytes() for p in out.meshes} == {Path(m).read_bytes() for m in meshes}
    text = out.urdf.read_text()
    assert 'filename="meshes/' in text and str(DATA) not in text
    moved = shutil.move(str(tmp_path / "x"), str(tmp_path / "elsewhere"))  # the folder is self-contained
    again = _load(Path(moved) / out.yaml.name)
    assert not again.missing_meshes and len(again.visual_model.geometryObjects) == len(back.visual_model.geometryObjects)


def test_external_meshes_are_refused_unless_allowed(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    shutil.copy(DATA / "cad/meshes/base.stl", outside / "secret.stl")
    src = tmp_path / "desc"
    src.mkdir()
    text = (DATA / "cad/rod_fivebar.urdf").read_text().replace("package://meshes/base.stl", str(outside / "secret.stl"))
    (src / "r.urdf").write_text(text)
    shutil.copy(DATA / "cad/rod_fivebar.yaml", src / "r.yaml")
    robot = _load(src / "r.yaml", allow_external_meshes=True)
    with pytest.raises(InvalidInputError, match="secret.stl.*outside the description's folder"):
        export_urdf(robot, tmp_path / "x")
    assert not (tmp_path / "x").exists()
    out = export_urdf(robot, tmp_path / "y", allow_external_meshes=True)
    assert any(p.name == "secret.stl" for p in out.meshes)
    from parallel_ctc.cli import main

    assert main(["export", str(src / "r.yaml"), "--urdf", str(tmp_path / "z")]) == 2  # left out at load
    assert not (tmp_path / "z").exists()
    assert main(["export", str(src / "r.yaml"), "--urdf", str(tmp_path / "z"), "--allow-external-meshes"]) == 0
    assert (tmp_path / "z" / "meshes").is_dir()


def test_cli_export_urdf(tmp_path, capsys):
    from parallel_ctc.cli import main

    assert main(["export", "delta", "--urdf", str(tmp_path / "out")]) == 0
    said = capsys.readouterr().out
    assert "wrote" in said and "idle motions locked as loaded: ball_top_1a_spin" in said
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["delta.urdf", "delta.yaml"]
    same_robot(_load("delta"), _load(tmp_path / "out" / "delta.yaml"))
    assert main(["export", "fivebar", "--urdf", str(tmp_path / "out")]) == 0  # into an existing folder
    assert (tmp_path / "out" / "fivebar.urdf").is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no staging folder left beside


def test_bad_export_folders_one_line_exit_2_nothing_written(tmp_path, capsys):
    from parallel_ctc.cli import main

    a_file = tmp_path / "a_file"
    a_file.write_text("keep")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (tmp_path / "link").symlink_to(elsewhere)
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "fivebar.yaml").symlink_to(elsewhere / "victim.yaml")
    cases = [(a_file, "exists and is not a folder"), (a_file / "sub", "is a file, so no folder can be created"),
             (tmp_path / "link", "is a symbolic link"), (taken, "is a symbolic link")]
    for target, message in cases:
        assert main(["export", "fivebar", "--urdf", str(target)]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err
    assert a_file.read_text() == "keep" and not list(elsewhere.iterdir())
    assert sorted(p.name for p in taken.iterdir()) == ["fivebar.yaml"]  # the URDF was not written either
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "elsewhere", "link", "taken"]


def test_a_failed_export_leaves_the_folder_as_it_was(tmp_path, monkeypatch):
    """A failure at the second rename into an existing folder puts the first file back."""
    from parallel_ctc.description import urdf_write

    robot = _load("fivebar")
    out = export_urdf(robot, tmp_path / "x")
    before = {p.name: p.read_text() for p in (tmp_path / "x").iterdir()}
    real, calls = urdf_write.os.replace, []

    def fail(src, dst):
        calls.append(dst)
        if len(calls) == 3:  # urdf aside, urdf in, yaml aside: fails
            raise OSError(28, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(urdf_write.os, "replace", fail)
    with pytest.raises(OSError):
        export_urdf(robot.with_model(robot.model), tmp_path / "x")
    monkeypatch.undo()
    assert {p.name: p.read_text() for p in (tmp_path / "x").iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x"]
    assert out.yaml.read_text() == before["fivebar.yaml"]


def test_joint_types_urdf_cannot_express_are_refused():
    robot = _load("fivebar")
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelUniversal(np.array([1.0, 0, 0]), np.array([0, 1.0, 0])), pin.SE3.Identity(), "u")
    model.appendBodyToJoint(jid, pin.Inertia.Zero(), pin.SE3.Identity())
    fake = robot.with_model(robot.model)
    fake.model = model
    with pytest.raises(DescriptionError, match="joint 'u' is a JointModelUniversal, which URDF cannot express"):
        urdf_tree(fake)


def test_the_builtin_urdfs_are_validated_by_yourdfpy():
    """robots/generate.py has every URDF it writes read and validated by yourdfpy (a joint without its
    <limit> is refused, naming the file)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("generate", Path(__file__).parents[1] / "robots" / "generate.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    urdf, _ = gen.fivebar()
    assert gen.validate("fivebar", urdf) == urdf
    broken = urdf.replace('<limit lower="-6.28318530718" upper="6.28318530718" effort="8" velocity="100"/>', "", 1)
    assert broken != urdf
    with pytest.raises(ValueError, match=r"fivebar.urdf is not a valid URDF: .*<limit> of a \(prismatic, revolute\) joint is missing"):
        gen.validate("fivebar", broken)


def test_a_collada_mesh_is_copied_with_its_images(tmp_path):
    """The images a Collada mesh names (<init_from>) are copied beside it, at the same relative place;
    one outside the description's folder is refused unless allowed."""
    robot = _load("fivebar")
    desc = Path(robot.yaml_path).parent
    src = tmp_path / "desc"
    shutil.copytree(desc, src, ignore=shutil.ignore_patterns("*.py", "__pycache__"))
    (src / "m").mkdir()
    (src / "m" / "tex").mkdir()
    (src / "m" / "tex" / "skin.png").write_bytes(b"png")
    (src / "m" / "arm.dae").write_text('<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema"><library_images>'
                                       '<image id="i"><init_from>tex/skin.png</init_from></image></library_images></COLLADA>')
    robot = _load(src / "fivebar.yaml")
    visual = pin.GeometryModel(robot.visual_model)
    go = pin.GeometryObject("arm_mesh", robot.joint_id("q1"), pin.SE3.Identity(), coal.Ellipsoid(0.1, 0.1, 0.1))
    go.meshPath = str(src / "m" / "arm.dae")
    visual.addGeometryObject(go)
    robot.visual_model = visual
    out = export_urdf(robot, tmp_path / "x")
    names = sorted(p.relative_to(tmp_path / "x").as_posix() for p in out.meshes)
    assert names == ["meshes/m/arm.dae", "meshes/m/tex/skin.png"]
    assert 'filename="meshes/m/arm.dae"' in out.urdf.read_text()
    (src / "m" / "arm.dae").write_text('<COLLADA><image><init_from>/etc/hostname</init_from></image></COLLADA>')
    with pytest.raises(InvalidInputError, match="image '/etc/hostname' of the Collada mesh 'arm.dae'"):
        export_urdf(robot, tmp_path / "y")
    assert not (tmp_path / "y").exists()


def test_a_writable_folder_in_a_read_only_one_is_exported_into(tmp_path, monkeypatch):
    """DIR writable, its parent not: the staging folder goes inside DIR (and is gone afterwards)."""
    out = tmp_path / "ro" / "out"
    out.mkdir(parents=True)
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == out.parent.absolute() else real(p, mode))
    res = export_urdf(_load("fivebar"), out)
    monkeypatch.undo()
    assert sorted(p.name for p in out.iterdir()) == ["fivebar.urdf", "fivebar.yaml"] and res.yaml.is_file()
    assert sorted(p.name for p in out.parent.iterdir()) == ["out"]
