"""An in-process Meshcat "window": keeps the scene here and writes one standalone HTML page.

``meshcat.Visualizer()`` starts a ZeroMQ/websocket server in a subprocess and
asks it for the page (``static_html``). For an offline page nothing needs a
server: :class:`SceneRecorder` takes the same commands (``set_object``,
``set_transform``, ``set_property``, ``set_animation``, ``delete``), keeps
them in Meshcat's own scene tree (the server's logic, so a later command on a
path replaces an earlier one), and :func:`scene_html` packs them with Meshcat's
JavaScript (``viewer/dist/main.min.js``, embedded) into one page that opens
from ``file://`` with no network and no server.

The commands are replayed synchronously, in the order they were sent, with the
animation last (Meshcat's server emits it first, through asynchronous
``fetch`` calls, which leaves the order to the browser).
"""

from __future__ import annotations

import base64
import html
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import meshcat
import umsgpack
from meshcat.servers.tree import SceneTree, find_node

#: Meshcat's bundled viewer (three.js, dat.GUI, msgpack): embedded in every page.
MESHCAT_JS = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"

#: Top-level scene paths that belong to the stage (camera, grid, axes, lights,
#: background) rather than to what was drawn.
STAGE_ROOTS = ("Cameras", "Grid", "Axes", "Lights", "Background")


class SceneRecorder:
    """A Meshcat window that records the scene in this process (no server, no port).

    Pass it as ``meshcat.Visualizer(window=SceneRecorder())``; the visualizer's
    ``static_html()`` then returns :meth:`get_scene`.

    Attributes:
        tree: Meshcat's scene tree of the latest object, transform and
            properties of every path.
        animation: The latest ``set_animation`` command (msgpack bytes), or None.
        n_commands: How many commands were received.
    """

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.animation: bytes | None = None
        self.animation_command: dict[str, Any] | None = None
        self.n_commands = 0
        self.web_url: str | None = None  # no server: Visualizer.url() is None
        self.server_proc = None
        self.overlay_html = ""
        self.title = "multifinger"
        self.extra_js = ""

    # ------------------------------------------------------------------ the window protocol
    def send(self, command: Any) -> None:
        """Record one Meshcat command (anything with ``lower()``)."""
        data = command.lower()
        kind = data["type"]
        path = [p for p in str(data.get("path", "")).split("/") if p]
        blob = umsgpack.packb(data)
        self.n_commands += 1
        if kind == "set_animation":
            self.animation = blob
            self.animation_command = data
            return
        if kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object = blob
            node.properties = []
        elif kind == "set_transform":
            node.transform = blob
        elif kind == "set_property":
            # A later value of the same property replaces the earlier one.
            key = data["property"]
            node.properties = [p for p in node.properties if umsgpack.unpackb(p)["property"] != key]
            node.properties.append(blob)
        else:  # capture_image and friends need a browser: ignore them here
            self.n_commands -= 1

    def get_scene(self) -> str:
        """The standalone HTML page of the recorded scene (``Visualizer.static_html``)."""
        return scene_html(
            self.commands(),
            title=self.title,
            overlay_html=self.overlay_html,
            extra_js=self.extra_js,
        )

    def close(self) -> None:
        """Nothing to close (kept for symmetry with the server window)."""

    # ------------------------------------------------------------------ inspection
    def commands(self, *, content: bool = True) -> list[bytes]:
        """The recorded commands in replay order (msgpack bytes).

        Args:
            content: False keeps only the stage (camera, grid, axes, lights,
                background): the same view with nothing drawn.
        """
        out: list[bytes] = []
        for path, node in _walk_with_paths(self.tree):
            if not content and path and path[0] == "meshcat":  # what was drawn
                continue
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if content and self.animation is not None:
            out.append(self.animation)
        return out

    def properties(self, path: Sequence[str]) -> dict[str, Any]:
        """The properties set on a path, e.g. ``["Cameras", "default", "rotated", "<object>"]``."""
        node = find_node(self.tree, list(path))
        return {d["property"]: d["value"] for d in map(umsgpack.unpackb, node.properties)}

    def transform(self, path: Sequence[str]) -> list[float] | None:
        """The column-major 4x4 matrix set on a path, or None."""
        node = find_node(self.tree, list(path))
        return None if node.transform is None else umsgpack.unpackb(node.transform)["matrix"]

    def has_object(self, path: Sequence[str]) -> bool:
        """Whether an object was set at ``path``."""
        return find_node(self.tree, list(path)).object is not None

    def paths(self) -> list[str]:
        """Every path that holds an object, as ``/a/b/c``."""
        return ["/" + "/".join(p) for p, n in _walk_with_paths(self.tree) if n.object is not None]


def _walk_with_paths(
    tree: Any, prefix: tuple[str, ...] = ()
) -> Iterator[tuple[tuple[str, ...], Any]]:
    yield prefix, tree
    for name, child in list(tree.items()):
        yield from _walk_with_paths(child, (*prefix, name))


def scene_html(
    commands: Sequence[bytes],
    *,
    title: str = "multifinger",
    overlay_html: str = "",
    extra_js: str = "",
) -> str:
    """One HTML page: Meshcat's viewer (embedded) replaying ``commands``.

    Args:
        commands: msgpack-encoded Meshcat commands, replayed in order.
        title: The page title.
        overlay_html: HTML drawn over the 3-D view (e.g. a legend).
        extra_js: JavaScript run after the commands (``viewer`` is defined).
    """
    js = MESHCAT_JS.read_text(encoding="utf-8")
    blobs = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in commands)
    return _TEMPLATE.format(
        title=html.escape(title),
        meshcat_js=js,
        commands=blobs,
        overlay=overlay_html,
        extra_js=extra_js,
    )


# No external resource anywhere: the viewer's code is inline and every command
# is a base64 string decoded in the page.
_TEMPLATE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
  body {{ margin: 0; overflow: hidden; font-family: sans-serif; }}
  #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
  #mf-legend {{ position: absolute; left: 6px; bottom: 6px; max-width: 70vw;
               background: rgba(255, 255, 255, 0.8); color: #111; padding: 4px 8px;
               border-radius: 4px; font-size: 11px; line-height: 1.4; }}
  #mf-legend b {{ font-size: 12px; }}
  #mf-time {{ position: absolute; left: 6px; top: 6px; background: rgba(255, 255, 255, 0.8);
             color: #111; padding: 2px 8px; border-radius: 4px; font-size: 14px;
             font-family: monospace; }}
  .mf-swatch {{ display: inline-block; width: 10px; height: 10px; margin-right: 4px;
                border-radius: 2px; vertical-align: -1px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
{overlay}
<script>
{meshcat_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var mfCommands = [
{commands}
];
function mfDecode(text) {{
  var bin = atob(text);
  var bytes = new Uint8Array(bin.length);
  for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return bytes;
}}
for (var i = 0; i < mfCommands.length; i++) {{
  viewer.handle_command_bytearray(mfDecode(mfCommands[i]));
}}
{extra_js}
</script>
</body>
</html>
"""
