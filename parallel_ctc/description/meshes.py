"""Mesh files of a URDF: where they are looked up, which may be read, the visual geometry.

Mesh files are read only from the description's folders (:func:`mesh_roots`) unless
``load_robot(allow_external_meshes=True)``; the others, and those found nowhere, are left out of
the visual model before Pinocchio opens any of them (:func:`_build_visual`).
"""

from __future__ import annotations

import re
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import pinocchio as pin

from ..errors import DescriptionError
from ..validation import short_path


#: the start and end tags of a URDF's root element (a namespace prefix allowed): Pinocchio reads the
#: first <robot> element and nothing around it
_ROOT_START = re.compile(r"<(?:[A-Za-z_][\w.-]*:)?robot[\s/>]")
_ROOT_END = re.compile(r"</(?:[A-Za-z_][\w.-]*:)?robot\s*>")
_ENTITY = re.compile(r"&(?!(?:amp|lt|gt|quot|apos);)([A-Za-z_][\w.-]*);")
_CHARREF = re.compile(r"&#(?:x([0-9A-Fa-f]+)|([0-9]+));")
_BARE_AMP = re.compile(r"&(?!#?\w[\w.-]*;)")


def _xml_char(m) -> str:
    """A character reference kept when XML allows the character, else U+FFFD (Pinocchio's reader
    takes ``&#1;``, XML 1.0 does not)."""
    code = int(m.group(1), 16) if m.group(1) else int(m.group(2))
    ok = code in (0x9, 0xA, 0xD) or 0x20 <= code <= 0xD7FF or 0xE000 <= code <= 0xFFFD or 0x10000 <= code <= 0x10FFFF
    return m.group(0) if ok else "\ufffd"


def _parse_urdf(text: str, upath: Path) -> ET.Element:
    """The URDF document as the mesh checks must see it, the way Pinocchio's reader takes it:
    the first ``<robot>`` element only (content before and after it ignored, a second root too), a
    default or prefixed namespace ignored (tags and attributes by local name), an entity XML does
    not define kept as its text (``&nbsp;``, a bare ``&``), a character reference XML forbids (``&#1;``) as
    U+FFFD. A document that still does not parse is a DescriptionError: the check fails closed,
    it never lets a file through unread."""
    start = _ROOT_START.search(text)
    end = _ROOT_END.search(text, start.start()) if start else None
    if start and end:
        text = text[start.start(): end.end()]
    text = _BARE_AMP.sub("&amp;", text)  # a bare '&' (Pinocchio's reader keeps it)
    text = _CHARREF.sub(_xml_char, _ENTITY.sub(r"&amp;\1;", text))  # undefined entities: their text
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise DescriptionError(f"{upath.name}: not well-formed XML ({exc}); the mesh files it names cannot be "
                               "checked, so it is not loaded: fix the file") from None
    for el in root.iter():
        if isinstance(el.tag, str) and "}" in el.tag:
            el.tag = el.tag.split("}", 1)[1]
        for key in [k for k in el.attrib if "}" in k]:
            el.attrib[key.split("}", 1)[1]] = el.attrib.pop(key)
    return root


def _drop_visuals(text: str, filenames, upath: Path) -> str | None:
    """The URDF text without the <visual> elements whose mesh is one of ``filenames`` (None: none found)."""
    names = {filenames} if isinstance(filenames, str) else set(filenames)
    root = _parse_urdf(text, upath)
    removed = 0
    for link in root.iter("link"):
        for vis in list(link.findall("visual")):
            mesh = vis.find("geometry/mesh")
            if mesh is not None and mesh.get("filename") in names:
                link.remove(vis)
                removed += 1
    return ET.tostring(root, encoding="unicode") if removed else None


def _some(names, k: int = 5) -> str:
    """The first ``k`` names (each bounded), then how many more."""
    return ", ".join(short_path(n, 120) for n in names[:k]) + (f" and {len(names) - k} more" if len(names) > k else "")


def mesh_roots(*files) -> tuple[Path, ...]:
    """The folders mesh files may be read from: those of the description's files.

    ``files`` are the robot's URDF and closure YAML paths (``None`` ignored); each folder
    is resolved (symbolic links followed). ``package://`` paths resolve in the URDF's
    folder and its parent (:func:`load_robot`); a mesh they find is read only if it lies
    in one of these folders too. Used by :func:`load_robot` and ``viz.check_mesh_paths``:
    one rule for reading and for embedding meshes.
    """
    roots: list[Path] = []
    for f in files:
        if f is not None:
            r = Path(f).resolve().parent
            if r not in roots:
                roots.append(r)
    return tuple(roots)


def mesh_is_inside(path, roots) -> bool:
    """Whether the file ``path`` (resolved, symbolic links followed) lies in one of ``roots``."""
    real = Path(path).resolve()
    return any(real == r or r in real.parents for r in roots)


def _package_dirs(upath: Path) -> list[str]:
    """Where ``package://`` and relative mesh paths are looked up: beside the URDF, then its parent folder."""
    return [str(upath.parent), str(upath.parent.parent)]


def _mesh_file(filename: str, dirs: list[str]) -> Path | None:
    """The file a URDF mesh ``filename`` names, found as Pinocchio 4.1 finds it
    (``retrieveResourcePath``) but only in ``dirs``: ``package://``/``model://`` and
    relative paths in each of ``dirs`` in turn, ``file://`` and absolute paths as given.
    None when it is found nowhere there, or for a scheme Pinocchio does not read.
    """
    scheme, sep, rest = filename.partition("://")
    if sep and scheme == "file":
        p = Path(rest)
        return p if p.exists() else None
    if sep and scheme not in ("package", "model"):
        return None
    rel = rest if sep else filename
    if not sep and Path(rel).is_absolute():
        return Path(rel) if Path(rel).exists() else None
    for d in dirs:
        if Path(d, rel).exists():
            return Path(d, rel)
    return None


def _restrict_meshes(text: str, upath: Path, roots) -> tuple[str | None, list[str], list[str]]:
    """Left out before Pinocchio reads any mesh: the visuals whose file is outside ``roots``.

    Returns ``(URDF text without them or None when none is left out, external filenames,
    filenames found nowhere in the package folders)``; the latter are left out too (else
    Pinocchio would look for them in ``ROS_PACKAGE_PATH``, outside the description).
    """
    root = _parse_urdf(text, upath)
    dirs = _package_dirs(upath)
    external: list[str] = []
    missing: list[str] = []
    for link in root.iter("link"):
        for vis in link.findall("visual"):
            mesh = vis.find("geometry/mesh")
            name = None if mesh is None else mesh.get("filename")
            if not name or name in external or name in missing:
                continue
            scheme, sep, _ = name.partition("://")
            if sep and scheme not in ("package", "model", "file"):
                continue  # Pinocchio refuses the scheme itself: no visuals (see _build_visual)
            found = _mesh_file(name, dirs)
            if found is None:
                missing.append(name)
            elif not mesh_is_inside(found, roots):
                external.append(name)
    if not external and not missing:
        return None, [], []
    return _drop_visuals(text, external + missing, upath), external, missing


def _build_visual(model, upath: Path, roots=None):
    """Visual GeometryModel of the URDF; meshes that do not resolve, or that lie outside
    ``roots`` (:func:`mesh_roots`; ``None``: no restriction), are left out and listed.

    Returns ``(visual or None, missing mesh file names, external mesh file names, URDF
    text used or None)``; the text (the URDF without the visuals left out) rebuilds the
    geometry for a converted model. Meshes are looked up beside the URDF and in its parent
    folder (``package://``). With ``roots`` no mesh file outside them is ever opened.
    """
    dirs = _package_dirs(upath)
    text: str | None = None
    missing: list[str] = []
    external: list[str] = []
    if roots is not None:
        text, external, missing = _restrict_meshes(upath.read_text(encoding="utf-8", errors="replace"), upath, roots)
    for _ in range(1000):
        try:
            if text is None:
                geom = pin.buildGeomFromUrdf(model, str(upath), pin.GeometryType.VISUAL, package_dirs=dirs)
            else:
                geom = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL, package_dirs=dirs)
            return geom, missing, external, text
        except ValueError as exc:
            m = re.search(r"Mesh (.+?) could not be found", str(exc))
            if m is None:
                break
            missing.append(m.group(1))
            text = _drop_visuals(text if text is not None else upath.read_text(encoding="utf-8", errors="replace"),
                                 m.group(1), upath)
            if text is None:
                break
        except Exception:  # pragma: no cover - any other geometry failure: no visuals
            break
    return None, missing, external, None


def _rebuild_visual(model, upath: Path, text: str | None):
    dirs = _package_dirs(upath)
    try:
        if text is None:
            return pin.buildGeomFromUrdf(model, str(upath), pin.GeometryType.VISUAL, package_dirs=dirs)
        return pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL, package_dirs=dirs)
    except Exception:  # pragma: no cover - the first build succeeded, so does this one
        return None


def _warn_left_out(upath: Path, missing: list[str], external: list[str], roots) -> None:
    """One ``UserWarning`` for the meshes not found and one for those outside ``roots`` (not read)."""
    # stacklevel 4: the warning names the line of load_robot (-> _load -> _load_urdf -> here)
    if missing:
        warnings.warn(
            f"{upath.name}: {len(missing)} mesh file(s) not found, their visuals are left out: {_some(missing)} "
            f"(looked beside the URDF and in its parent folder)", UserWarning, stacklevel=4,
        )
    if external:
        warnings.warn(
            f"{upath.name}: {len(external)} mesh file(s) outside the description's folder "
            f"({', '.join(short_path(r, 80) for r in roots)}) are not read, their visuals are left out: "
            f"{_some(external)}; pass allow_external_meshes=True (--allow-external-meshes) to read them",
            UserWarning, stacklevel=4,
        )


def collada_images(dae) -> list[Path]:
    """The image files a Collada mesh names (every ``<init_from>``, any namespace), resolved against
    the mesh's folder; the viewer embeds them in a page with the mesh. A file that does not parse
    names none (the viewer then fails on it, embedding nothing)."""
    dae = Path(dae)
    try:
        root = ET.parse(dae).getroot()
    except (ET.ParseError, OSError):
        return []
    out = []
    for el in root.iter():
        if isinstance(el.tag, str) and el.tag.rsplit("}", 1)[-1] == "init_from" and (el.text or "").strip():
            ref = el.text.strip()
            ref = ref[len("file://"):] if ref.startswith("file://") else ref
            p = Path(ref)
            out.append(p if p.is_absolute() else dae.parent / p)
    return out
