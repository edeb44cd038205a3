"""Meshcat without a server: the optional dependency, and a window that records the scene in-process.

meshcat (the ``viz`` extra) is imported inside the functions, so importing this module
works without it; :func:`_require_meshcat` raises
:class:`~parallel_ctc.errors.MissingDependencyError` with the install command.
"""

from __future__ import annotations

import html
from pathlib import Path

from ..errors import InvalidInputError, MissingDependencyError

INSTALL_HINT = 'pip install "parallel_ctc[viz]"'
#: the title of a page nobody named (pages written by :mod:`~parallel_ctc.viz.pages` always are)
DEFAULT_TITLE = "parallel_ctc"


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
        #: the page's <title> and heading, and the overlay (legend, time readout) of :func:`page_overlay`
        self.title = DEFAULT_TITLE
        self.overlay = ""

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
        return _scene_html(self.tree, self.title, self.overlay)

    def close(self) -> None:
        pass


def page_overlay(title: str, legend=(), clock=None) -> str:
    """HTML (and script) drawn over the Meshcat pane: the page's heading ``title``, a legend of the
    colours ``legend`` [(RGB in [0, 1], text)], and, with ``clock`` = {"t0": s, "frames": [s per frame],
    "delta": [dimensionless per frame] or None}, a readout of the animation's time (and delta) that
    follows meshcat's animator (``viewer.animator.time``, the clip time from 0) on every frame."""
    import json

    items = "".join(
        f'<div class="pc-item"><span class="pc-swatch" style="background:#{_hex6(rgb)}"></span>{html.escape(text)}</div>'
        for rgb, text in legend)
    out = ('<div id="pc-overlay"><div id="pc-title">' + html.escape(title) + "</div>"
           + (f'<div id="pc-legend">{items}</div>' if items else "")
           + ('<div id="pc-clock">t = 0.000 s</div>' if clock is not None else "") + "</div>\n")
    out += ("<style>#pc-overlay {position: absolute; left: 8px; top: 8px; background: rgba(255,255,255,0.88); "
            "font: 13px sans-serif; padding: 6px 9px; border: 1px solid #bbb; border-radius: 4px; max-width: 42vw;} "
            "#pc-title {font-weight: bold; margin-bottom: 4px;} .pc-item {margin: 1px 0;} "
            ".pc-swatch {display: inline-block; width: 12px; height: 12px; margin-right: 6px; vertical-align: -1px; "
            "border: 1px solid #777;} #pc-clock {margin-top: 4px; font-family: monospace;}</style>\n")
    if clock is not None:
        data = json.dumps({"t0": float(clock["t0"]), "frames": [round(float(v), 6) for v in clock["frames"]],
                           "delta": None if clock.get("delta") is None else [round(float(v), 5) for v in clock["delta"]]})
        out += ("<script>\n(function () {\nvar pc = " + data + ";\nvar el = document.getElementById('pc-clock');\n"
                "function tick() {\n  var a = viewer.animator, tc = a ? a.time : 0;\n"
                "  var k = Math.min(pc.frames.length - 1, Math.max(0, Math.round(tc * pc.fps)));\n"
                "  var txt = 't = ' + (pc.t0 + tc).toFixed(3) + ' s';\n"
                "  if (pc.delta) { txt += ', delta = ' + pc.delta[k].toFixed(3); }\n"
                "  el.textContent = txt; window.requestAnimationFrame(tick);\n}\n"
                "window.requestAnimationFrame(tick);\n})();\n</script>\n").replace("pc.fps", str(float(clock["fps"])))
    return out


def _hex6(rgb) -> str:
    return "".join(f"{int(round(255 * min(max(float(c), 0.0), 1.0))):02x}" for c in rgb[:3])


def _scene_html(tree, title: str = DEFAULT_TITLE, overlay: str = "") -> str:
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
        "<!DOCTYPE html>\n<html>\n<head><meta charset=utf-8><title>" + html.escape(title) + "</title></head>\n<body>\n"
        '<div id="meshcat-pane"></div>\n<script>\n' + js + "\n</script>\n<script>\n"
        'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
        + "".join(cmds)
        + "\n</script>\n<style>body {margin: 0;} #meshcat-pane {width: 100vw; height: 100vh; overflow: hidden;}</style>\n"
        + overlay + "</body>\n</html>\n"
    )
