"""The viewer under hostile input: foreign Host and Origin headers, bad paths, unknown options.

The live server answers only requests that name this machine: a web page reaching it through
a DNS name rebound to 127.0.0.1 sends ``Host: evil.example:PORT`` (and a matching ``Origin``)
and is refused with 403 on every route. The requests are written by hand on a raw socket, so
the headers are exactly those a browser under such a page would send.
"""

from __future__ import annotations

import socket
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from viz_pages import animation_tracks, scene_commands

import elastic_pin as ep
from elastic_pin.viz import server

_KEY = "dGhlIHNhbXBsZSBub25jZQ=="  # RFC 6455's sample Sec-WebSocket-Key


@pytest.fixture(scope="module")
def live_port() -> Iterator[int]:
    """The web port of one live viewer, shared by the requests below."""
    viewer = ep.Viewer(ep.load_robot("two_link"), live=True)
    assert viewer.url is not None
    try:
        yield int(viewer.url.split(":")[2].split("/")[0])
    finally:
        viewer.close()


def _status(port: int, path: str, host: str, origin: str | None, websocket: bool) -> int:
    """The HTTP status the server answers a GET of ``path`` with these headers."""
    lines = [f"GET {path} HTTP/1.1", f"Host: {host}"]
    if origin is not None:
        lines.append(f"Origin: {origin}")
    if websocket:
        lines += [
            "Upgrade: websocket",
            "Connection: Upgrade",
            f"Sec-WebSocket-Key: {_KEY}",
            "Sec-WebSocket-Version: 13",
        ]
    else:
        lines.append("Connection: close")
    with socket.create_connection(("127.0.0.1", port), timeout=10.0) as s:
        s.sendall(("\r\n".join(lines) + "\r\n\r\n").encode("ascii"))
        head = b""
        while b"\r\n" not in head:
            chunk = s.recv(4096)
            if not chunk:
                break
            head += chunk
    return int(head.split(b" ", 2)[1])


# (path, websocket upgrade, status for a loopback Host): the page, a static file, the websocket.
_ROUTES = [("/static/", False, 200), ("/static/main.min.js", False, 200), ("/", True, 101)]


@pytest.mark.parametrize(("path", "websocket", "ok"), _ROUTES)
@pytest.mark.parametrize(
    "name", ["evil.example", "127.0.0.1.evil.example", "localhost.evil.example", "10.1.2.3"]
)
def test_a_rebound_dns_name_is_refused_on_every_route(
    live_port: int, path: str, websocket: bool, ok: int, name: str
) -> None:
    # The page of a rebinding attack is same-origin with its own name: Origin matches Host.
    host = f"{name}:{live_port}"
    assert _status(live_port, path, host, f"http://{host}", websocket) == 403
    assert _status(live_port, path, host, None, websocket) == 403
    assert _status(live_port, path, name, None, websocket) == 403  # no port either


@pytest.mark.parametrize(("path", "websocket", "ok"), _ROUTES)
@pytest.mark.parametrize("name", ["127.0.0.1", "localhost", "LocalHost", "[::1]"])
def test_loopback_names_are_served(
    live_port: int, path: str, websocket: bool, ok: int, name: str
) -> None:
    host = f"{name}:{live_port}"
    assert _status(live_port, path, host, f"http://{host}", websocket) == ok
    assert _status(live_port, path, host, None, websocket) == ok


def test_another_local_port_is_served_as_through_an_ssh_tunnel(live_port: int) -> None:
    """``ssh -L 8000:127.0.0.1:PORT`` makes the browser send Host localhost:8000."""
    tunnel = "localhost:8000" if live_port != 8000 else "localhost:8001"
    assert _status(live_port, "/static/", tunnel, None, False) == 200
    assert _status(live_port, "/", tunnel, f"http://{tunnel}", True) == 101


@pytest.mark.parametrize(("path", "websocket", "ok"), _ROUTES)
@pytest.mark.parametrize(
    "origin", ["http://evil.example:{port}", "null", "file://", "http://127.0.0.1.evil.example"]
)
def test_a_foreign_origin_is_refused_on_every_route(
    live_port: int, path: str, websocket: bool, ok: int, origin: str
) -> None:
    host = f"127.0.0.1:{live_port}"
    assert _status(live_port, path, host, origin.format(port=live_port), websocket) == 403


def test_the_websocket_wants_its_origin_to_be_its_host(live_port: int) -> None:
    """A page of another loopback origin (another port) may not drive the websocket."""
    host = f"127.0.0.1:{live_port}"
    assert _status(live_port, "/", host, f"http://localhost:{live_port}", True) == 403
    assert _status(live_port, "/", host, "http://127.0.0.1:1", True) == 403


def test_an_unknown_route_is_refused_before_it_is_looked_up(live_port: int) -> None:
    assert _status(live_port, "/nothing", f"127.0.0.1:{live_port}", None, False) == 404
    assert _status(live_port, "/nothing", f"evil.example:{live_port}", None, False) == 403


@pytest.mark.parametrize(
    ("netloc", "local"),
    [
        ("127.0.0.1:7000", True),
        ("127.0.0.1", True),
        ("127.1.2.3:7000", True),  # all of 127.0.0.0/8 is loopback
        ("LOCALHOST:7000", True),
        ("[::1]:7000", True),
        ("[::1]", True),
        ("::1", False),  # an IPv6 address in a Host header needs its brackets
        ("[127.0.0.1]:7000", False),
        ("[localhost]", False),
        ("localhost.:7000", False),  # the trailing dot makes it a DNS name
        ("127.0.0.1:7000:8000", False),
        ("127.0.0.1:x", False),
        ("user@127.0.0.1:7000", False),
        ("0.0.0.0:7000", False),
        ("[::]:7000", False),
        ("", False),
    ],
)
def test_which_host_headers_name_this_machine(netloc: str, local: bool) -> None:
    assert server.names_this_machine(netloc) is local


def test_the_refusal_says_which_header_is_foreign() -> None:
    assert server.refusal("127.0.0.1:7000", None) is None
    assert server.refusal("localhost:7000", "http://localhost:7000") is None
    assert "Host" in str(server.refusal("evil.example:7000", "http://evil.example:7000"))
    assert "Origin" in str(server.refusal("127.0.0.1:7000", "http://evil.example:7000"))
    assert "Origin" in str(server.refusal("127.0.0.1:7000", "http://[::1"))  # malformed
    assert "Origin" in str(server.refusal("127.0.0.1:7000", "ftp://127.0.0.1"))


# -- export paths ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def swing(two_link_robot: ep.ElasticJointRobot) -> ep.SimulationResult:
    x0 = two_link_robot.rest_state(np.array([0.3, -0.2]))
    return ep.simulate(two_link_robot, None, x0, t_final=0.05)


def test_exporting_to_a_folder_is_refused_before_the_replay_is_built(
    swing: ep.SimulationResult, tmp_path: Path
) -> None:
    viewer = ep.Viewer(swing.robot)
    with pytest.raises(ep.InvalidArgument, match=r"`path`.*folder") as info:
        viewer.export_html(swing, tmp_path)
    assert str(tmp_path) in str(info.value)
    loaded = [c["type"] for c in scene_commands(viewer.static_html())]
    assert "set_animation" not in loaded  # the replay was never built
    with pytest.raises(ep.InvalidArgument, match=r"`path`.*folder"):
        ep.export_html(swing, tmp_path)


def test_exporting_under_a_file_is_refused(swing: ep.SimulationResult, tmp_path: Path) -> None:
    plain = tmp_path / "notes.txt"
    plain.write_text("not a folder")
    with pytest.raises(ep.InvalidArgument, match=r"`path`.*notes\.txt.*not a folder"):
        ep.export_html(swing, plain / "replay.html")
    assert plain.read_text() == "not a folder"


def test_exporting_creates_missing_folders(swing: ep.SimulationResult, tmp_path: Path) -> None:
    out = ep.export_html(swing, tmp_path / "new" / "deeper" / "replay.html")
    assert out == tmp_path / "new" / "deeper" / "replay.html"
    assert animation_tracks(scene_commands(out.read_text(encoding="utf-8")))


def test_a_path_that_is_no_path_is_named(swing: ep.SimulationResult) -> None:
    with pytest.raises(ep.InvalidArgument, match="`path`"):
        ep.export_html(swing, 3)  # type: ignore[arg-type]


# -- options -----------------------------------------------------------------------------------


def test_an_unknown_viewer_option_is_named_before_a_server_starts(
    capfd: pytest.CaptureFixture[str],
) -> None:
    robot = ep.load_robot("two_link")
    with pytest.raises(ep.InvalidArgument, match=r"`colour`.*deflection_scale") as info:
        ep.Viewer(robot, live=True, colour="red")  # type: ignore[call-arg]
    assert "background" in str(info.value)  # the accepted options are listed
    assert isinstance(info.value, ep.UnknownOption) and isinstance(info.value, TypeError)
    assert "live viewer at" not in capfd.readouterr().err  # no server was started
    with pytest.raises(ep.InvalidArgument, match="positional"):
        ep.Viewer(robot, None)  # type: ignore[call-arg]
    with pytest.raises(ep.InvalidArgument, match="`robot`"):
        ep.Viewer()  # type: ignore[call-arg]


def test_unknown_export_options_are_named_before_anything_is_written(
    swing: ep.SimulationResult, tmp_path: Path
) -> None:
    out = tmp_path / "replay.html"
    with pytest.raises(ep.InvalidArgument, match=r"`colour`.*fps.*deflection_scale"):
        ep.export_html(swing, out, colour="red")
    viewer = ep.Viewer(swing.robot)
    with pytest.raises(ep.InvalidArgument, match=r"`colour`.*fps"):
        viewer.export_html(swing, out, colour="red")
    with pytest.raises(ep.InvalidArgument, match=r"`frames`.*fps"):
        viewer.play(swing, frames=3)  # type: ignore[call-arg]
    assert not out.exists()
