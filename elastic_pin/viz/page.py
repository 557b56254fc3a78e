"""The self-contained HTML page of a scene: meshcat's viewer script and the scene, inlined.

:func:`page_html` writes the page that :meth:`~elastic_pin.viz.viewer.Viewer.export_html`
saves and :meth:`~elastic_pin.viz.viewer.Viewer.static_html` returns: meshcat's bundled
three.js viewer (:func:`viewer_script`) inlined in a ``<script>``, then the scene as a list of
base64 msgpack commands that the page decodes and replays into the viewer. So the file needs
neither a server nor the network. Once replayed, the page writes the number of meshes under
the scene's root into ``<body data-elastic-pin-meshes="...">``, for tests and tools to check
what a browser built.
"""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["page_html", "viewer_script"]


def viewer_script() -> str:
    """meshcat's bundled browser viewer (``viewer/dist/main.min.js`` of the installed meshcat)."""
    import meshcat  # imported, guarded, by elastic_pin.viz.scene before any page is made

    path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return path.read_text(encoding="utf-8")


def page_html(title: str, commands: list[str], root: str) -> str:
    """The page replaying ``commands`` (base64 msgpack meshcat commands, in order).

    Args:
        title: The page's title (escaped here).
        commands: The scene, as meshcat's ``static_html`` would replay it.
        root: Name of the scene node whose meshes the page counts.
    """
    script = viewer_script().replace("</script", "<\\/script")
    safe_title = title.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{safe_title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{script}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = {json.dumps(commands)};
  for (var i = 0; i < commands.length; i++) {{
    var raw = atob(commands[i]);
    var bytes = new Uint8Array(raw.length);
    for (var j = 0; j < raw.length; j++) {{ bytes[j] = raw.charCodeAt(j); }}
    viewer.handle_command_bytearray(bytes);
  }}
  var root = viewer.scene.getObjectByName("{root}");
  var meshes = 0;
  if (root) {{ root.traverse(function (o) {{ if (o.isMesh) {{ meshes += 1; }} }}); }}
  document.body.setAttribute("data-elastic-pin-meshes", String(meshes));
}})();
</script>
</body>
</html>
"""
