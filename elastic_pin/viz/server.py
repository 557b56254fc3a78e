"""The live viewer's Meshcat server: on 127.0.0.1 only, for this machine's pages only, and never
outliving its parent.

meshcat 0.3.2's ``meshcat-server`` binds its ZeroMQ socket to 127.0.0.1 but its web server to
every interface (``app.listen(port)`` with no address), so any machine on the network could
watch the scene; it answers a request whatever its ``Host`` header names, so a web page whose
DNS name is rebound to 127.0.0.1 could read the scene and drive the websocket; and, started in
a session of its own, it keeps serving after its parent dies of a signal.
:func:`start_server` instead runs this module as a child process that

- serves the page and its websocket on 127.0.0.1 only (the same bridge as meshcat's, with the
  address given to ``listen``), and ZeroMQ on ``tcp://127.0.0.1``;
- answers only requests whose ``Host`` names the loopback interface and whose ``Origin``, if
  any, does too (:func:`refusal`); every other request, on every route, gets 403. The
  websocket also keeps Tornado's own rule that its ``Origin`` be its ``Host``;
- reads a pipe from its parent and exits when the pipe ends, which happens whenever the parent
  ends, however it ends: normal exit, exception, SIGTERM, SIGHUP, even SIGKILL (the kernel
  closes the parent's end of the pipe). ``close()`` stops it at once.

:class:`LiveServer` is the parent's handle: the URLs, the process, and the
``ViewerWindow``-like ``send``/``get_scene`` that :class:`~elastic_pin.viz.viewer.Viewer` uses.
"""

from __future__ import annotations

import atexit
import contextlib
import ipaddress
import os
import subprocess
import sys
import webbrowser
from typing import Any
from urllib.parse import urlsplit

from ..errors import ElasticPinError

__all__ = [
    "HOST",
    "LOOPBACK_NAMES",
    "LiveServer",
    "main",
    "names_this_machine",
    "refusal",
    "start_server",
]

#: The only address the live viewer listens on.
HOST = "127.0.0.1"
#: The host names, besides loopback IP addresses, that the live viewer answers to.
LOOPBACK_NAMES = ("localhost",)
_STARTUP_TIMEOUT = 30.0  # [s]


class LiveServer:
    """A running loopback Meshcat server and the ZeroMQ connection to it.

    Attributes:
        process: The server's process.
        zmq_url: Its ZeroMQ address (``tcp://127.0.0.1:PORT``).
        web_url: The page to open (``http://127.0.0.1:PORT/static/``).
    """

    def __init__(self, process: subprocess.Popen[bytes], zmq_url: str, web_url: str) -> None:
        import zmq

        self.process = process
        self.zmq_url = zmq_url
        self.web_url = web_url
        self.zmq_socket: zmq.Socket[Any] = zmq.Context.instance().socket(zmq.REQ)
        self.zmq_socket.connect(zmq_url)
        atexit.register(self.close)

    def send(self, command: Any) -> None:
        """Forward one meshcat command (``SetObject``, ``SetTransform``...) to the browsers."""
        import umsgpack

        data = command.lower()
        self.zmq_socket.send_multipart(
            [data["type"].encode("utf-8"), data["path"].encode("utf-8"), umsgpack.packb(data)]
        )
        self.zmq_socket.recv()

    def get_scene(self) -> str:
        """The page the server would give a browser now (meshcat's static HTML)."""
        self.zmq_socket.send(b"get_scene")
        return str(self.zmq_socket.recv().decode("utf-8"))

    def open(self) -> None:
        """Open the page in the default web browser."""
        webbrowser.open(self.web_url, new=2)

    @property
    def running(self) -> bool:
        """Whether the server process is still alive."""
        return self.process.poll() is None

    def close(self) -> None:
        """Stop the server and close the connection (idempotent)."""
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        if self.process.stdin is not None:
            self.process.stdin.close()
        self.zmq_socket.close(linger=0)
        atexit.unregister(self.close)


def names_this_machine(netloc: str) -> bool:
    """Whether ``netloc`` (a ``Host`` header, ``name[:port]``) names the loopback interface.

    True for :data:`LOOPBACK_NAMES` (any case) and loopback IP addresses (``127.0.0.1`` and the
    rest of 127.0.0.0/8, ``[::1]``), with any port or none; false for every other name, even one
    that resolves to 127.0.0.1: that is what a page of a rebound DNS name sends. The port is not
    compared with the server's: it protects nothing against rebinding (the attacker's page uses
    the server's port anyway), and a browser behind ``ssh -L 8000:127.0.0.1:PORT`` names 8000.
    """
    name = netloc.strip().lower()
    head, colon, port = name.rpartition(":")
    if colon and port.isdigit() and (head.endswith("]") or ":" not in head):
        name = head
    bracketed = name.startswith("[") and name.endswith("]")
    if bracketed:
        name = name[1:-1]
    elif ":" in name:
        return False  # an IPv6 address without brackets, or a malformed port
    if name in LOOPBACK_NAMES and not bracketed:
        return True
    try:
        address = ipaddress.ip_address(name)
    except ValueError:
        return False
    return address.is_loopback and bracketed == (address.version == 6)


def refusal(host: str, origin: str | None) -> str | None:
    """Why the live server refuses a request with these headers, or ``None`` if it serves it.

    Args:
        host: The request's ``Host`` header.
        origin: Its ``Origin`` header, ``None`` when absent (a browser sends one with every
            websocket and cross-origin request).
    """
    if not names_this_machine(host):
        return (
            "the Host header does not name this machine; the live viewer answers only "
            "127.0.0.1, localhost and [::1]"
        )
    if origin is None:
        return None
    try:
        parts = urlsplit(origin.strip())
    except ValueError:
        parts = None
    if (
        parts is None
        or parts.scheme not in ("http", "https")
        or not names_this_machine(parts.netloc)
    ):
        return (
            "the Origin header is not a page of this machine; the live viewer answers only "
            "pages of 127.0.0.1, localhost and [::1]"
        )
    return None


def start_server() -> LiveServer:
    """Start a loopback Meshcat server as a child process tied to this one.

    Raises:
        ElasticPinError: The server did not start (its error output is in the message).
    """
    # The child gets the read end of a pipe as stdin and a session of its own (so a Ctrl-C in
    # the terminal reaches the parent only, which then ends it by closing the pipe).
    process = subprocess.Popen(
        [sys.executable, "-u", "-m", __name__],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    assert process.stdout is not None
    urls: dict[str, str] = {}
    while len(urls) < 2:
        line = process.stdout.readline().decode("utf-8", "replace").strip()
        if not line:
            break
        key, _, value = line.partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
    if len(urls) < 2:
        process.kill()
        _, err = process.communicate(timeout=_STARTUP_TIMEOUT)
        tail = "\n".join(err.decode("utf-8", "replace").strip().splitlines()[-5:])
        raise ElasticPinError(f"the live Meshcat server did not start: {tail}")
    return LiveServer(process, urls["zmq_url"], urls["web_url"])


def main() -> None:
    """Serve until the parent's pipe (this process's stdin) ends."""
    import tornado.httpserver
    import tornado.httputil
    import tornado.ioloop
    import tornado.routing
    import tornado.web
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    def headers_refusal(request: tornado.httputil.HTTPServerRequest) -> str | None:
        return refusal(request.host, request.headers.get("Origin"))

    class Foreign(tornado.routing.Matcher):
        """Matches the requests that :func:`refusal` refuses, whatever their path."""

        def match(self, request: tornado.httputil.HTTPServerRequest) -> dict[str, Any] | None:
            return None if headers_refusal(request) is None else {}

    class Refused(tornado.web.RequestHandler):
        """403 for any method, with the reason in plain text."""

        def prepare(self) -> None:
            raise tornado.web.HTTPError(403)

        def write_error(self, status_code: int, **kwargs: Any) -> None:
            self.set_header("Content-Type", "text/plain; charset=utf-8")
            self.finish(f"{status_code}: {headers_refusal(self.request)}\n")

    class LoopbackApplication(tornado.web.Application):
        def listen(
            self, port: int, address: str | None = None, **kwargs: Any
        ) -> tornado.httpserver.HTTPServer:
            # meshcat calls app.listen(port), which means every interface.
            del address
            return super().listen(port, HOST, **kwargs)

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self) -> tornado.web.Application:
            # The first rule sees every request before meshcat's routes (the page, the static
            # files, the websocket, its 404) do.
            rules = [
                tornado.routing.Rule(Foreign(), Refused),
                tornado.routing.Rule(tornado.routing.AnyMatches(), super().make_app()),
            ]
            return LoopbackApplication(rules)

    bridge = LoopbackBridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    sys.stdout.flush()
    # From here on nobody reads our output: send it nowhere rather than fill a pipe.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    loop = tornado.ioloop.IOLoop.current()
    stdin = sys.stdin.fileno()

    def parent_gone(fd: int, events: int) -> None:
        del events
        if not os.read(fd, 4096):
            loop.stop()

    loop.add_handler(stdin, parent_gone, tornado.ioloop.IOLoop.READ)
    with contextlib.suppress(KeyboardInterrupt):  # a Ctrl-C sent to the server alone
        bridge.run()


if __name__ == "__main__":
    main()
