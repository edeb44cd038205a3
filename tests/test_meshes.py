"""Meshes of a description (tests/data/cad/): unresolved ones reported, files outside the
description folder read only when asked."""

from __future__ import annotations

import warnings
from pathlib import Path

import pinocchio as pin
import pytest

import parallel_ctc as pc


CAD = Path(__file__).resolve().parent / "data" / "cad"


# ------------------------------------------------------------------------ meshes
def test_unresolved_meshes_are_reported_once_and_the_others_kept():
    with pytest.warns(UserWarning) as rec:
        r = pc.load_robot(CAD / "rod_fivebar.yaml")
    mesh_warnings = [w for w in rec if "mesh file(s) not found" in str(w.message)]
    assert len(mesh_warnings) == 1
    assert "rod_1.stl" in str(mesh_warnings[0].message) and "rod_2.stl" in str(mesh_warnings[0].message)
    assert r.missing_meshes == ("package://meshes/rod_1.stl", "package://meshes/rod_2.stl")
    assert r.visual_model is not None
    assert [o.meshPath.endswith("base.stl") for o in r.visual_model.geometryObjects] == [True]
    assert "missing meshes (2" in r.summary()


# mesh files are read only from the description's folders unless allowed
ROBOTS = Path(__file__).resolve().parents[1] / "robots" / "urdf"
STL = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.01 0 0\nvertex 0 0.01 0\nendloop\nendfacet\nendsolid t\n"


def _fivebar_with_meshes(folder: Path, *filenames: str) -> Path:
    """The built-in five-bar in ``folder`` with its first primitive visuals replaced by ``filenames``."""
    import re

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "fivebar.yaml").write_text((ROBOTS / "fivebar.yaml").read_text())
    urdf = (ROBOTS / "fivebar.urdf").read_text()
    pattern = re.compile(r"<geometry><(box|cylinder|sphere) [^>]*/></geometry>")
    assert len(pattern.findall(urdf)) >= len(filenames)
    for name in filenames:
        urdf = pattern.sub(f'<geometry><mesh filename="{name}"/></geometry>', urdf, count=1)
    (folder / "fivebar.urdf").write_text(urdf)
    return folder / "fivebar.yaml"


@pytest.fixture
def geometry_reads(monkeypatch):
    """Every URDF (file text or string) Pinocchio's visual-geometry builders are given."""
    import parallel_ctc.description.meshes as desc

    seen: list[str] = []
    from_file, from_text = pin.buildGeomFromUrdf, pin.buildGeomFromUrdfString

    def file_builder(model, path, *a, **k):
        seen.append(Path(path).read_text())
        return from_file(model, path, *a, **k)

    def text_builder(model, text, *a, **k):
        seen.append(text)
        return from_text(model, text, *a, **k)

    monkeypatch.setattr(desc.pin, "buildGeomFromUrdf", file_builder)
    monkeypatch.setattr(desc.pin, "buildGeomFromUrdfString", text_builder)
    return seen


def _mesh_paths(robot):
    return [str(g.meshPath) for g in robot.visual_model.geometryObjects if str(g.meshPath).endswith(".stl")]


def test_meshes_outside_the_description_folder_are_not_read(tmp_path, geometry_reads):
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "secret.stl").write_text(STL)
    (outside / "other.stl").write_text(STL)
    robot_dir = tmp_path / "robot"
    robot_dir.mkdir()
    (robot_dir / "meshes").mkdir()
    (robot_dir / "meshes" / "inside.stl").write_text(STL)
    (robot_dir / "link.stl").symlink_to(outside / "other.stl")  # a link inside that points outside
    (tmp_path / "parent.stl").write_text(STL)  # package:// finds it in the URDF's parent folder: outside
    names = [str(outside / "secret.stl"), "link.stl", "package://parent.stl", "package://meshes/inside.stl",
             "../elsewhere/secret.stl"]
    yaml_path = _fivebar_with_meshes(robot_dir, *names)
    with pytest.warns(UserWarning) as rec:
        r = pc.load_robot(yaml_path)
    msgs = [str(w.message) for w in rec if "outside the description's folder" in str(w.message)]
    assert len(msgs) == 1, msgs  # one warning for all of them
    for name in names[:3] + names[4:]:
        assert name in msgs[0]
    assert "allow_external_meshes=True" in msgs[0] and "--allow-external-meshes" in msgs[0]
    assert "package://meshes/inside.stl" not in msgs[0]
    assert r.external_meshes == tuple(names[:3] + names[4:])
    assert r.missing_meshes == ()
    # the one inside is kept; no mesh outside was handed to Pinocchio, which reads every mesh it is given
    assert [Path(p).resolve() for p in _mesh_paths(r)] == [(robot_dir / "meshes" / "inside.stl").resolve()]
    assert geometry_reads and not any(n in text for text in geometry_reads for n in names[:3] + names[4:])
    assert "meshes outside the description's folder (4, not read)" in r.summary()
    # the viewer refuses a robot whose meshes were left out (its page would be incomplete) ...
    from parallel_ctc.viz import check_mesh_paths

    with pytest.raises(pc.InvalidInputError) as info:
        check_mesh_paths(r, r.visual_model)
    assert "secret.stl" in str(info.value) and "--allow-external-meshes" in str(info.value)
    check_mesh_paths(r, r.visual_model, allow_external=True)


def test_the_explicit_flag_reads_external_meshes(tmp_path):
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "secret.stl").write_text(STL)
    yaml_path = _fivebar_with_meshes(tmp_path / "robot", str(outside / "secret.stl"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # nothing left out, nothing to say
        r = pc.load_robot(yaml_path, allow_external_meshes=True)
    assert r.external_meshes == () and [Path(p).name for p in _mesh_paths(r)] == ["secret.stl"]
    # the viewer keeps the same rule: a mesh outside the folder is embedded only with its flag
    from parallel_ctc.viz import check_mesh_paths

    with pytest.raises(pc.InvalidInputError, match="secret.stl.*outside the description's folder"):
        check_mesh_paths(r, r.visual_model)
    check_mesh_paths(r, r.visual_model, allow_external=True)
    with pytest.raises(pc.InvalidInputError, match="allow_external_meshes = 'yes': expected true or false"):
        pc.load_robot(yaml_path, allow_external_meshes="yes")


def test_meshes_inside_the_description_folder_load_without_a_word(tmp_path):
    robot_dir = tmp_path / "robot"
    robot_dir.mkdir()
    (robot_dir / "a.stl").write_text(STL)
    (robot_dir / "meshes").mkdir()
    (robot_dir / "meshes" / "b.stl").write_text(STL)
    yaml_path = _fivebar_with_meshes(robot_dir, str(robot_dir / "a.stl"), "package://meshes/b.stl")
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        r = pc.load_robot(yaml_path)
    assert sorted(Path(p).name for p in _mesh_paths(r)) == ["a.stl", "b.stl"] and r.external_meshes == ()


@pytest.mark.parametrize("edit", ["namespace", "trailing", "two roots", "entity"])
def test_mesh_check_reads_the_document_as_pinocchio_does(tmp_path, monkeypatch, edit):
    """A default namespace, junk after </robot> or an entity XML does not define made the mesh
    check skip the document (it failed to parse, or found no <link>), so a mesh
    file://secret.stl in the working folder was read and embedded. The check now sees what
    Pinocchio reads: the outside mesh is left out, listed, and never opened."""
    folder = tmp_path / "robot"
    folder.mkdir()
    urdf = (ROBOTS / "fivebar.urdf").read_text()
    urdf = urdf.replace('<link name="base">', '<link name="base"><visual><geometry>'
                        '<mesh filename="file://secret.stl"/></geometry></visual>', 1)
    assert "file://secret.stl" in urdf
    if edit == "two roots":
        urdf += "<robot name='second'></robot>\n"
    elif edit == "namespace":
        urdf = urdf.replace('<robot name="fivebar"', '<robot xmlns="http://example.com/urdf" name="fivebar"', 1)
    elif edit == "trailing":
        urdf += "\n<junk/>\n"
    else:
        urdf = urdf.replace("<!-- Generated", "<!-- &nbsp; Generated").replace(
            '<material name="base">', '<material name="b&nbsp;&#1; & x"/><material name="base">', 1)
    (folder / "fivebar.urdf").write_text(urdf)
    (folder / "fivebar.yaml").write_text((ROBOTS / "fivebar.yaml").read_text())
    (tmp_path / "secret.stl").write_text(STL)
    monkeypatch.chdir(tmp_path)
    with pytest.warns(UserWarning, match="outside the description's folder"):
        r = pc.load_robot(folder / "fivebar.yaml")
    assert r.external_meshes == ("file://secret.stl",)
    assert all("secret" not in str(g.meshPath) for g in r.visual_model.geometryObjects)


def test_an_urdf_the_mesh_check_cannot_parse_is_refused(tmp_path):
    """Fail closed: a document the check cannot read at all is not loaded (its meshes unchecked)."""
    folder = tmp_path / "robot"
    folder.mkdir()
    # Pinocchio's reader takes a '<' in an attribute value; XML does not, so the meshes cannot be checked
    (folder / "fivebar.urdf").write_text((ROBOTS / "fivebar.urdf").read_text().replace(
        '<material name="base">', '<material name="b<c"/><material name="base">', 1))
    (folder / "fivebar.yaml").write_text((ROBOTS / "fivebar.yaml").read_text())
    with pytest.raises(pc.DescriptionError, match="not well-formed XML"):
        pc.load_robot(folder / "fivebar.yaml")


def test_the_page_check_sees_a_mesh_named_relative_to_the_working_folder(tmp_path, monkeypatch):
    """filename="file://secret.stl" leaves Pinocchio's meshPath a bare 'secret.stl' (read from the
    working folder): the check before a page embeds meshes took it for a primitive's name."""
    from parallel_ctc.viz.mesh_paths import check_mesh_paths

    folder = tmp_path / "robot"
    folder.mkdir()
    urdf = (ROBOTS / "fivebar.urdf").read_text().replace(
        '<link name="base">', '<link name="base"><visual><geometry><mesh filename="file://secret.stl"/></geometry>'
        '</visual>', 1)
    (folder / "fivebar.urdf").write_text(urdf)
    (folder / "fivebar.yaml").write_text((ROBOTS / "fivebar.yaml").read_text())
    (tmp_path / "secret.stl").write_text(STL)
    monkeypatch.chdir(tmp_path)
    r = pc.load_robot(folder / "fivebar.yaml", allow_external_meshes=True)
    assert "secret.stl" in [str(g.meshPath) for g in r.visual_model.geometryObjects]
    with pytest.raises(pc.InvalidInputError, match="mesh 'secret.stl' of visual .* is outside the description's folder"):
        check_mesh_paths(r, r.visual_model)
    check_mesh_paths(r, r.visual_model, allow_external=True)


def test_a_collada_image_outside_the_folder_is_not_embedded(tmp_path):
    """A Collada mesh inside the folder whose <init_from> image lies outside it: the viewer would
    embed that image in the page. Refused by the page check, naming the image; an image inside passes."""
    import coal
    import pinocchio as pin

    from parallel_ctc.viz.mesh_paths import check_mesh_paths, collada_images

    folder = tmp_path / "robot"
    folder.mkdir()
    (folder / "fivebar.urdf").write_text((ROBOTS / "fivebar.urdf").read_text())
    (folder / "fivebar.yaml").write_text((ROBOTS / "fivebar.yaml").read_text())
    (tmp_path / "secret.png").write_bytes(b"\x89PNG")
    (folder / "skin.png").write_bytes(b"\x89PNG")
    ns = "http://www.collada.org/2005/11/COLLADASchema"
    r = pc.load_robot(folder / "fivebar.yaml")
    for image, ok in (("../secret.png", False), ("file://" + str(tmp_path / "secret.png"), False), ("skin.png", True)):
        dae = folder / "part.dae"
        dae.write_text(f'<COLLADA xmlns="{ns}" version="1.4.1"><library_images><image id="i">'
                       f"<init_from>{image}</init_from></image></library_images></COLLADA>")
        assert len(collada_images(dae)) == 1
        geom = pin.GeometryModel()
        obj = pin.GeometryObject("part", 0, pin.SE3.Identity(), coal.Box(0.1, 0.1, 0.1))
        obj.meshPath = str(dae)
        geom.addGeometryObject(obj)
        if ok:
            check_mesh_paths(r, geom)
        else:
            with pytest.raises(pc.InvalidInputError, match=r"image '.*secret\.png' of the Collada mesh 'part\.dae'"):
                check_mesh_paths(r, geom)
