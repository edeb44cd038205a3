"""Meshcat without a server: the optional dependency, and a window that records the scene in-process.

meshcat (the ``viz`` extra) is imported inside the functions, so importing this module
works without it; :func:`_require_meshcat` raises
:class:`~parallel_ctc.errors.MissingDependencyError` with the install command.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InvalidInputError, MissingDependencyError

INSTALL_HINT = 'pip install "parallel_ctc[viz]"'


def _require_meshcat():
    """Import meshcat (the ``viz`` extra) or raise MissingDependencyError with the hint."""
    try:
        import meshcat  # noqa: F401
        import meshcat.geometry  # noqa: F401
        from pinocchio.visualize import MeshcatVisualizer  # noqa: F401
    except ImportError as exc:
        raise MissingDependencyError(
            f"the Meshcat viewer needs the optional 'viz' dependencies (meshcat), which are not "
            f"installed ({exc}); install them with: {INSTALL_HINT}"
        ) from None
    import meshcat as _m

    return _m


class _RecordingWindow:
    """A meshcat window without a server: it keeps the scene tree in-process.

    Duck-types ``meshcat.visualizer.ViewerWindow`` for ``send`` and ``get_scene``: it
    stores each command exactly as meshcat's server does, and ``get_scene`` builds the
    same self-contained page as the server's ``get_scene`` (viewer JavaScript inlined,
    commands as base64 msgpack blobs replayed in tree order).
    """

    server_proc = None
    web_url = None

    def __init__(self):
        from meshcat.servers.tree import SceneTree  # the optional viz extra

        self._new_tree = SceneTree
        self.tree = SceneTree()

    def send(self, command) -> None:
        import umsgpack  # meshcat's dependency (the optional viz extra)
        from meshcat.servers.tree import find_node

        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        blob = umsgpack.packb(data)
        if kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = self._new_tree()
            return
        node = find_node(self.tree, path)
        if kind == "set_transform":
            node.transform = blob
        elif kind == "set_object":
            node.object = blob
            node.properties = []
        elif kind == "set_property":
            node.properties.append(blob)
        elif kind == "set_animation":
            node.animation = blob
        else:  # pragma: no cover - commands meshcat's python client does not send
            raise InvalidInputError(f"offline meshcat window cannot record a '{kind}' command")

    def get_scene(self) -> str:
        return _scene_html(self.tree)

    def close(self) -> None:
        pass


def _scene_html(tree, title: str = "parallel_ctc") -> str:
    """The self-contained page of a meshcat scene tree (what meshcat's server builds)."""
    from meshcat.servers.tree import walk  # the optional viz extra
    from meshcat.servers.zmqserver import VIEWER_ROOT, create_command

    cmds = []
    for node in walk(tree):
        if node.object is not None:
            cmds.append(create_command(node.object))
        for p in node.properties:
            cmds.append(create_command(p))
        if node.transform is not None:
            cmds.append(create_command(node.transform))
        if node.animation is not None:
            cmds.append(create_command(node.animation))
    js = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
    return (
        "<!DOCTYPE html>\n<html>\n<head><meta charset=utf-8><title>" + title + "</title></head>\n<body>\n"
        '<div id="meshcat-pane"></div>\n<script>\n' + js + "\n</script>\n<script>\n"
        'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
        + "".join(cmds)
        + "\n</script>\n<style>body {margin: 0;} #meshcat-pane {width: 100vw; height: 100vh; overflow: hidden;}</style>\n"
        "</body>\n</html>\n"
    )
