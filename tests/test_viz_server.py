"""The live viewer's server: loopback addresses only, and gone when its parent is gone.

The sockets are read from ``/proc`` (the process's socket inodes matched against the kernel's
TCP tables), so these tests run on Linux only.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import elastic_pin as ep

pytestmark = pytest.mark.skipif(
    not Path("/proc/net/tcp").exists(), reason="reads listening sockets from Linux's /proc"
)

_LOOPBACK = {"127.0.0.1", "::1", "::ffff:127.0.0.1"}
_LISTEN = "0A"  # TCP_LISTEN in /proc/net/tcp's `st` column
_GONE_WITHIN = 5.0  # [s]: the server polls nothing; it wakes on the pipe's end at once


def _address(hex_address: str) -> str:
    """An address of /proc/net/tcp or tcp6 (32-bit words in host byte order) as text."""
    raw = bytes.fromhex(hex_address)
    words = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
    if len(words) == 4:
        return socket.inet_ntop(socket.AF_INET, words)
    return socket.inet_ntop(socket.AF_INET6, words)


def listening_sockets(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every TCP socket that process ``pid`` holds in the LISTEN state."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[len("socket:[") : -1])
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not Path(table).exists():
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state == _LISTEN and inode in inodes:
                address, port = local.split(":")
                found.append((_address(address), int(port, 16)))
    return found


def _port_open(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(1.0)
        return s.connect_ex(("127.0.0.1", port)) == 0


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie that no one reaps counts as gone)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _outside_address() -> str | None:
    """An IPv4 address of this machine that is not loopback, if it has one."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("10.254.254.254", 9))  # UDP: no packet is sent
        except OSError:
            return None
        address = s.getsockname()[0]
    return None if address.startswith("127.") or address == "0.0.0.0" else address


def test_the_socket_check_sees_meshcats_own_wildcard_server() -> None:
    """meshcat's own server listens on every interface: the check below must catch that."""
    from meshcat.servers.zmqserver import start_zmq_server_as_subprocess

    proc, _, web_url = start_zmq_server_as_subprocess()
    try:
        addresses = {a for a, _ in listening_sockets(proc.pid)}
        assert addresses - _LOOPBACK, addresses  # e.g. 0.0.0.0 and ::
        assert web_url.startswith("http://127.0.0.1:")  # what it claims
    finally:
        proc.kill()
        proc.wait()


def test_live_viewer_listens_on_loopback_only() -> None:
    viewer = ep.Viewer(ep.load_robot("two_link"), live=True)
    server = viewer.live_server
    assert server is not None and viewer.url is not None
    try:
        sockets = listening_sockets(server.process.pid)
        web_port = int(viewer.url.split(":")[2].split("/")[0])
        zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
        assert {port for _, port in sockets} == {web_port, zmq_port}, sockets
        assert {address for address, _ in sockets} <= _LOOPBACK, sockets
        outside = _outside_address()
        if outside is not None:  # the same port from another interface of this machine
            with socket.socket() as s:
                s.settimeout(2.0)
                assert s.connect_ex((outside, web_port)) != 0
        assert _port_open(web_port)
    finally:
        viewer.close()
    assert not _port_open(web_port)


_PARENT = textwrap.dedent(
    """
    import sys, time
    import elastic_pin as ep
    viewer = ep.Viewer(ep.load_robot("two_link"), live=True)
    print(viewer.live_server.process.pid, viewer.url, flush=True)
    how = sys.argv[1]
    if how == "exit":
        sys.exit(0)
    if how == "exception":
        raise RuntimeError("the parent fails")
    time.sleep(120)
    """
)


@pytest.mark.parametrize("how", ["exit", "exception", "SIGTERM", "SIGHUP", "SIGKILL"])
def test_server_ends_with_its_parent(how: str, tmp_path: Path) -> None:
    # Started outside the checkout, whose elastic_pin/ folder would shadow the installed
    # package (it lacks elastic_pin.urdf, which the wheel maps in).
    parent = subprocess.Popen(
        [sys.executable, "-c", _PARENT, how],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        cwd=tmp_path,
    )
    assert parent.stdout is not None
    pid_text, url = parent.stdout.readline().split()
    server_pid = int(pid_text)
    web_port = int(url.split(":")[2].split("/")[0])
    try:
        if how.startswith("SIG"):
            assert _port_open(web_port)
            parent.send_signal(getattr(signal, how))
        parent.wait(timeout=30)
        deadline = time.monotonic() + _GONE_WITHIN
        # The leader of an exiting process shows "Z" while its other threads still hold its
        # sockets (measured once under load): wait for both, within the same deadline.
        while (_alive(server_pid) or _port_open(web_port)) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(server_pid), f"the server outlived its parent ({how})"
        assert not _port_open(web_port), f"the server's port stayed open ({how})"
    finally:
        if _alive(server_pid):
            os.kill(server_pid, signal.SIGKILL)
        if parent.poll() is None:
            parent.kill()


def _our_servers() -> list[int]:
    """Live server processes that are children of this process."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmdline = (proc / "cmdline").read_bytes()
            stat = (proc / "stat").read_text()
        except OSError:
            continue
        state, ppid = stat.rsplit(")", 1)[1].split()[:2]
        # The parent starts the server as `python -u -m elastic_pin.viz.server`.
        ours = b"\0-m\0elastic_pin.viz.server" in cmdline and int(ppid) == os.getpid()
        if ours and state != "Z":
            found.append(int(proc.name))
    return found


def test_a_viewer_that_fails_to_build_leaves_no_server() -> None:
    robot = ep.load_robot("two_link")
    viewer = ep.Viewer(robot, live=True)
    assert viewer.live_server is not None
    assert _our_servers() == [viewer.live_server.process.pid]  # the helper sees a server
    viewer.close()
    with pytest.raises(ep.InvalidArgument, match="camera"):
        ep.Viewer(robot, live=True, camera=([1.0, 0.0, 0.0], [1.0, 0.0, 0.0]))
    assert _our_servers() == []
