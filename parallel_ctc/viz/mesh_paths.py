"""Which mesh files a view may read: those inside the description's folders (a static page embeds them)."""

from __future__ import annotations

import os
from pathlib import Path

from ..description.meshes import collada_images, mesh_is_inside
from ..description import mesh_roots as _description_mesh_roots
from ..errors import InvalidInputError


def mesh_roots(robot) -> list[Path]:
    """The folders meshes may be read from (``description.mesh_roots``: those of the robot's
    URDF and closure YAML; the URDF's ``package://`` paths resolve inside the URDF's folder)."""
    return list(_description_mesh_roots(getattr(robot, "urdf_path", None), getattr(robot, "yaml_path", None)))


def check_mesh_paths(robot, visual, *, allow_external: bool = False) -> None:
    """Refuse a visual mesh file outside :func:`mesh_roots` (symbolic links resolved), and a
    robot whose external meshes ``load_robot`` left out (``robot.external_meshes``).

    A viewer reads every mesh a URDF names and a static page embeds it, so an
    absolute ``filename="/home/.../secret.stl"`` would copy any local file into the
    page. Raises :class:`InvalidInputError` naming the geometry, the file and the fix
    (``allow_external_meshes=True``, ``--allow-external-meshes`` on the command line).
    """
    if allow_external:
        return
    roots = mesh_roots(robot)
    where = ", ".join(str(r) for r in roots) or "no description folder"
    left_out = tuple(getattr(robot, "external_meshes", ()) or ())
    if left_out: # load_robot did not read them: a page without them would be incomplete
        mp = str(left_out[0])
        shown = mp if len(mp) <= 120 else "..." + mp[-117:]
        raise InvalidInputError(
            f"mesh '{shown}' is outside the description's folder ({where}) and was not read by load_robot; "
            "meshes are read only from there unless you pass --allow-external-meshes "
            "(allow_external_meshes=True to load_robot and to the viewer)")
    if visual is None:
        return
    for g in visual.geometryObjects:
        mp = str(getattr(g, "meshPath", "") or "")
        # primitives have meshPath "" or "BOX", "CYLINDER", ...; a mesh may be a bare relative name
        # ("secret.stl" from filename="file://secret.stl", read from the working folder)
        if not mp or not (os.path.isabs(mp) or os.sep in mp or os.path.isfile(mp)):
            continue
        if not mesh_is_inside(mp, roots):
            shown = mp if len(mp) <= 120 else "..." + mp[-117:]
            raise InvalidInputError(
                f"mesh '{shown}' of visual '{g.name}' is outside the description's folder ({where}); "
                "meshes are read only from there unless you pass --allow-external-meshes "
                "(allow_external_meshes=True)")
        if mp.lower().endswith(".dae"):
            for img in collada_images(mp):
                if not mesh_is_inside(img, roots):
                    s = str(img) if len(str(img)) <= 120 else "..." + str(img)[-117:]
                    raise InvalidInputError(
                        f"image '{s}' of the Collada mesh '{Path(mp).name}' (visual '{g.name}') is outside the "
                        f"description's folder ({where}); a page embeds a mesh's images: move it inside, or pass "
                        "--allow-external-meshes (allow_external_meshes=True)")
