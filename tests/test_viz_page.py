"""The exported page: one self-contained file that replays the scene in order."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import umsgpack
from viz_pages import scene_commands

import elastic_pin as ep
from elastic_pin.viz import page

_EXTERNAL = re.compile(
    r"""(?:\b(?:src|href|action|poster|data)\s*=\s*["']?\s*(?:https?:)?//)"""
    r"""|(?:url\(\s*["']?\s*(?:https?:)?//)|(?:@import)|(?:<link\b)|(?:<script[^>]*\bsrc\s*=)""",
    re.I,
)


def test_exported_replay_is_one_self_contained_file(
    two_link_swing: ep.SimulationResult, tmp_path: Path
) -> None:
    path = ep.export_html(two_link_swing, tmp_path / "sub" / "replay.html")
    html = path.read_text(encoding="utf-8")
    assert html.startswith("<!DOCTYPE html>")
    assert _EXTERNAL.search(html) is None, _EXTERNAL.search(html)
    # The viewer's script is inlined, and the only URLs left are XML namespace names.
    assert "MeshCat.Viewer" in html
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", html))
    assert urls <= {"http://www.w3.org/1999/xhtml"}, urls
    commands = scene_commands(html)
    assert sum(c["type"] == "set_animation" for c in commands) == 1
    assert commands[-1]["type"] == "set_animation"  # played once every node exists


def test_the_page_escapes_its_title_and_keeps_the_commands_in_order() -> None:
    blobs = [
        base64.b64encode(umsgpack.packb({"type": "delete", "path": f"/p{i}"})).decode()
        for i in range(3)
    ]
    html = page.page_html("<b>arm & co</b>", blobs, "elastic_pin")
    assert "<title>&lt;b&gt;arm &amp; co&lt;/b&gt;</title>" in html
    assert [c["path"] for c in scene_commands(html)] == ["/p0", "/p1", "/p2"]
    # The inlined meshcat bundle cannot end its <script> early: only the page's own tags do.
    assert html.count("</script") == 2
    assert 'getObjectByName("elastic_pin")' in html
