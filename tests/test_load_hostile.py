"""Loading files that are not what they claim: `ep.load_result` refuses each with an
`ep.InvalidArgument` naming the path or the member, fast and in bounded memory.

Files that are not regular files (devices, FIFOs, directories), files and zip members over the
size bounds (zip bombs, headers that lie about a member's size) and genuine records with one
member rewritten (a short, all-NaN or text ``x``, an object array, ``success="yes"``, a missing
member, a tampered integrator or joint-limit entry). Cases that would read without end if the
guard regressed run in a child process under an address-space limit and a timeout.
"""

from __future__ import annotations

import io
import json
import os
import socket
import struct
import subprocess
import sys
import textwrap
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import control
from elastic_pin.simulation.record.storage import read_metadata

# The child's address space: enough for Python, NumPy and Pinocchio (about 1 GB mapped), far
# too little to read /dev/zero for long; a regression ends in a MemoryError, not the machine.
ISOLATED_MEMORY = 2 << 30


def run_isolated(body: str, timeout: float = 60.0) -> str:
    """Run ``body`` in a child Python under :data:`ISOLATED_MEMORY` and ``timeout`` [s]; its
    stdout (the test fails if the child fails or does not finish)."""
    code = (
        "import resource\n"
        f"resource.setrlimit(resource.RLIMIT_AS, ({ISOLATED_MEMORY}, {ISOLATED_MEMORY}))\n"
        "import elastic_pin as ep\n" + textwrap.dedent(body)
    )
    # From the tests' folder, so that the child imports the installed package, not a checkout.
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=Path(__file__).parent,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


REFUSE = """
try:
    ep.load_result({path!r})
except ep.InvalidArgument as exc:
    print("refused:", exc)
"""


@pytest.fixture(scope="module")
def genuine(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real saved record: two_link under a joint PD law for 0.05 s."""
    robot = ep.load_robot("two_link")
    law = control.JointPD(robot, [0.4, 0.6], [60.0, 60.0], [5.0, 5.0])
    res = ep.simulate(robot, law, robot.rest_state([0.3, 0.5]), 0.05)
    return res.save(tmp_path_factory.mktemp("genuine") / "run.npz")


def members(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


def write_zip(
    path: Path, content: dict[str, bytes], compression: int = zipfile.ZIP_STORED
) -> Path:
    with zipfile.ZipFile(path, "w", compression=compression) as archive:
        for name, blob in content.items():
            archive.writestr(name, blob)
    return path


def npy(value: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, value, allow_pickle=True)
    return buffer.getvalue()


def array_of(content: dict[str, bytes], name: str) -> np.ndarray:
    return np.load(io.BytesIO(content[f"{name}.npy"]), allow_pickle=False)


def declare_size(path: Path, member: str, size: int) -> None:
    """Rewrite the uncompressed size the central directory declares for ``member``."""
    blob = bytearray(path.read_bytes())
    at = 0
    while (at := blob.find(b"PK\x01\x02", at)) >= 0:
        name_length = struct.unpack_from("<H", blob, at + 28)[0]
        if blob[at + 46 : at + 46 + name_length].decode() == member:
            struct.pack_into("<I", blob, at + 24, size)
            path.write_bytes(bytes(blob))
            return
        at += 4
    raise AssertionError(f"{member} not in {path}")


# -- not a regular file ---------------------------------------------------------------------


def test_dev_zero_is_refused_fast_in_bounded_memory() -> None:
    out = run_isolated(REFUSE.format(path="/dev/zero"))
    assert "refused:" in out and "/dev/zero" in out and "not a regular file" in out


def test_a_symlink_to_a_device_is_refused(tmp_path: Path) -> None:
    link = tmp_path / "innocent.npz"
    link.symlink_to("/dev/zero")
    out = run_isolated(REFUSE.format(path=str(link)))
    assert "refused:" in out and "innocent.npz" in out and "character device" in out


def test_a_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.npz"
    os.mkfifo(fifo)
    out = run_isolated(REFUSE.format(path=str(fifo)), timeout=30.0)
    assert "refused:" in out and "pipe.npz" in out and "FIFO" in out


def test_a_directory_and_a_socket_are_refused(tmp_path: Path) -> None:
    folder = tmp_path / "folder.npz"
    folder.mkdir()
    with pytest.raises(ep.InvalidArgument, match=r"folder\.npz.*is a directory, not a regular"):
        ep.load_result(folder)
    with pytest.raises(ep.InvalidArgument, match=r"folder\.npz.*not a regular file"):
        read_metadata(folder)
    server = socket.socket(socket.AF_UNIX)
    try:
        server.bind(str(tmp_path / "s.npz"))
        with pytest.raises(ep.InvalidArgument, match=r"s\.npz.*is a socket"):
            ep.load_result(tmp_path / "s.npz")
    finally:
        server.close()


def test_a_missing_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(ep.InvalidArgument, match=r"missing\.npz.*does not exist"):
        ep.load_result(tmp_path / "missing.npz")


# -- sizes -----------------------------------------------------------------------------------


def test_the_file_size_is_bounded(genuine: Path) -> None:
    size = genuine.stat().st_size
    with pytest.raises(
        ep.InvalidArgument, match=rf"run\.npz.*{size} bytes.*max_file_size` = 1000"
    ):
        ep.load_result(genuine, max_file_size=1000)
    assert len(ep.load_result(genuine, max_file_size=size).time) == 51


def test_a_member_declared_over_the_bound_is_refused_before_it_is_read(genuine: Path) -> None:
    with pytest.raises(ep.InvalidArgument, match=r"member `x.npy` declares 3\d\d\d bytes.*2000"):
        ep.load_result(genuine, max_member_size=2000)
    with pytest.raises(ep.InvalidArgument, match="max_member_size"):
        ep.load_result(genuine, max_member_size=-1)


def test_a_zip_bomb_member_is_refused(genuine: Path, tmp_path: Path) -> None:
    """64 MB of zeros deflated to 64 kB: over a 1 MB bound, refused from its declared size."""
    content = members(genuine)
    content["x.npy"] = bytes(64 << 20)
    bomb = write_zip(tmp_path / "bomb.npz", content, zipfile.ZIP_DEFLATED)
    assert bomb.stat().st_size < 1 << 20
    with pytest.raises(ep.InvalidArgument, match=r"bomb\.npz.*member `x.npy` declares 67108864"):
        ep.load_result(bomb, max_member_size=1 << 20)


def test_a_member_declaring_more_than_the_default_bound_is_refused(
    genuine: Path, tmp_path: Path
) -> None:
    bomb = write_zip(tmp_path / "huge.npz", members(genuine))
    declare_size(bomb, "u.npy", 0xFFFF0000)
    out = run_isolated(REFUSE.format(path=str(bomb)))
    assert "refused:" in out and "member `u.npy` declares 4294901760 bytes" in out


def test_a_header_that_understates_a_member_is_refused(genuine: Path, tmp_path: Path) -> None:
    """The central directory says 200 bytes; the member inflates to 8 MB."""
    content = members(genuine)
    content["x.npy"] = bytes(8 << 20)
    liar = write_zip(tmp_path / "liar.npz", content, zipfile.ZIP_DEFLATED)
    declare_size(liar, "x.npy", 200)
    with pytest.raises(ep.InvalidArgument, match=r"liar\.npz.*member `x.npy`"):
        ep.load_result(liar)


def test_a_npy_header_that_overstates_the_array_is_refused(genuine: Path, tmp_path: Path) -> None:
    """A 200-byte member whose header claims 10**11 samples: no allocation of its shape."""
    content = members(genuine)
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (10**11, 8)}
    )
    content["x.npy"] = header.getvalue() + bytes(64)
    path = write_zip(tmp_path / "shape.npz", content)
    out = run_isolated(REFUSE.format(path=str(path)))
    assert "refused:" in out and "`x`" in out and "(100000000000, 8)" in out


def test_a_directory_of_many_members_is_refused_before_it_is_parsed(
    genuine: Path, tmp_path: Path
) -> None:
    """Each member costs Python objects when the directory is parsed: 5000 empty ones are
    refused from the count the end record declares."""
    content = members(genuine)
    content.update({f"pad{i}": b"" for i in range(5000)})
    crowded = write_zip(tmp_path / "crowded.npz", content)
    with pytest.raises(ep.InvalidArgument, match=r"crowded\.npz.*declares 5008 members.*1024"):
        ep.load_result(crowded)


def test_a_zip64_directory_of_many_members_is_refused(tmp_path: Path) -> None:
    """Over 65535 members the count is in the zip64 end record: it is read there."""
    crowded = write_zip(tmp_path / "zip64.npz", {f"p{i}": b"" for i in range(70000)})
    with pytest.raises(ep.InvalidArgument, match=r"declares 70000 members in a directory of 3"):
        ep.load_result(crowded)


def test_not_a_zip_is_named(tmp_path: Path) -> None:
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip at all" * 10)
    with pytest.raises(ep.InvalidArgument, match=r"junk\.npz.*not a saved elastic-pin result"):
        ep.load_result(junk)


# -- tampered members ------------------------------------------------------------------------


def tampered(
    genuine: Path, where: Path, change: Callable[[dict[str, bytes], dict[str, Any]], None]
) -> Path:
    """``genuine`` with ``change(content, metadata)`` applied, written to ``where``."""
    content = members(genuine)
    metadata = json.loads(content.pop("metadata.json"))
    change(content, metadata)
    content["metadata.json"] = json.dumps(metadata).encode()
    return write_zip(where, content)


def set_array(name: str, value: Callable[[np.ndarray], np.ndarray]) -> Callable[..., None]:
    def change(content: dict[str, bytes], metadata: dict[str, Any]) -> None:
        new = value(array_of(content, name))
        content[f"{name}.npy"] = npy(new)
        if not new.dtype.hasobject:
            metadata["arrays"][name] = {"dtype": new.dtype.str, "shape": list(new.shape)}

    return change


def drop_member(name: str, from_metadata: bool) -> Callable[..., None]:
    def change(content: dict[str, bytes], metadata: dict[str, Any]) -> None:
        del content[f"{name}.npy"]
        if from_metadata:
            del metadata["arrays"][name]

    return change


def set_metadata(*keys: str, value: Any = None, delete: bool = False) -> Callable[..., None]:
    def change(content: dict[str, bytes], metadata: dict[str, Any]) -> None:
        target = metadata
        for key in keys[:-1]:
            target = target[key]
        if delete:
            del target[keys[-1]]
        else:
            target[keys[-1]] = value

    return change


TAMPERINGS: dict[str, tuple[Callable[..., None], str]] = {
    "x shorter than time": (set_array("x", lambda x: x[:-1]), r"`x` has shape \(50, 8\)"),
    "x longer than time": (set_array("x", lambda x: np.vstack([x, x[-1:]])), r"`x` has shape"),
    "x with too few columns": (set_array("x", lambda x: x[:, :7]), r"`x` has shape \(51, 7\)"),
    "x all NaN": (set_array("x", lambda x: np.full_like(x, np.nan)), r"`x`.*not finite"),
    "x one inf": (set_array("x", lambda x: np.where(x == x[7, 2], np.inf, x)), "`x`.*finite"),
    "x as strings": (set_array("x", lambda x: x.astype(str)), r"`x`.*dtype <U\d+"),
    "x as an object array": (set_array("x", lambda x: x.astype(object)), "`x`.*object"),
    "x as a scalar": (set_array("x", lambda x: np.float64(1.0)), r"`x` has shape \(\)"),
    "u complex": (set_array("u", lambda u: u + 1j), "`u`.*complex"),
    "time NaN": (set_array("time", lambda t: np.where(t > 0.02, np.nan, t)), "`time`"),
    "time backwards": (set_array("time", lambda t: t[::-1].copy()), "`time`.*increasing"),
    "time 2-D": (set_array("time", lambda t: t[:, None]), "`time` has shape"),
    "contact force rows": (set_array("contact_force", lambda f: f[:, :2]), "`contact_force`"),
    "peak force negative": (set_array("peak_contact_force", lambda p: p - 1.0), "`peak_contact"),
    "joint limit flag 5": (set_array("at_joint_limit", lambda a: a + 5), "`at_joint_limit`"),
    "joint limit flag float": (
        set_array("at_joint_limit", lambda a: a.astype(float)),
        "`at_joint_limit`.*dtype",
    ),
    "u missing from the zip": (drop_member("u", from_metadata=False), "member `u.npy`.*missing"),
    "u missing everywhere": (drop_member("u", from_metadata=True), "`u`.*missing"),
    "metadata shape differs": (
        set_metadata("arrays", "x", "shape", value=[51, 9]),
        r"`x`.*\[51, 9\].*\(51, 8\)",
    ),
    "success yes": (set_metadata("fields", "success", value="yes"), "`success`.*'yes'"),
    "message a number": (set_metadata("fields", "message", value=3), "`message`"),
    "step a string": (set_metadata("fields", "step", value="fast"), "`step`.*'fast'"),
    "dt_control negative": (set_metadata("fields", "dt_control", value=-1.0), "`dt_control`"),
    "method missing": (set_metadata("fields", "method", delete=True), "`method`.*missing"),
    "integrator unknown": (set_metadata("integrator", value={"name": "euler"}), "`integrator`"),
    "integrator no name": (set_metadata("integrator", value={"step": 0.1}), "`integrator`"),
    "integrator bad field": (
        set_metadata("integrator", value={"name": "rk4", "stride": 3}),
        "`integrator`.*stride",
    ),
    "integrator bad value": (
        set_metadata("integrator", value={"name": "rk4", "step": -1.0}),
        "`integrator`",
    ),
    "integrator a list": (set_metadata("integrator", value=[1, 2]), "`integrator`"),
    "joint_limits word": (set_metadata("joint_limits", value="sideways"), "`joint_limits`"),
    "joint_limits no stops": (set_metadata("joint_limits", value={"x": 1}), "`joint_limits`"),
    "joint_limits bad field": (
        set_metadata("joint_limits", value={"stops": {"hardness": 1.0}}),
        "`joint_limits`.*hardness",
    ),
    "joint_limits bad value": (
        set_metadata("joint_limits", value={"stops": {"stiffness_ratio": -2.0}}),
        "`joint_limits`",
    ),
    "robot missing": (set_metadata("robot", delete=True), "`robot`.*missing"),
    "robot kind missing": (set_metadata("robot", "kind", delete=True), "`robot`"),
    "robot origin garbled": (set_metadata("robot", "origin", value={"how": 4}), "`robot`"),
    "robot content garbled": (
        set_metadata("robot", "origin", "content", value={"joints": 3}),
        "`robot`",
    ),
    "fields a list": (set_metadata("fields", value=[]), "`fields`"),
    "arrays missing": (set_metadata("arrays", delete=True), "`arrays`"),
}


@pytest.mark.parametrize("case", sorted(TAMPERINGS))
def test_a_tampered_record_is_refused_naming_the_member(
    case: str, genuine: Path, tmp_path: Path
) -> None:
    change, message = TAMPERINGS[case]
    path = tampered(genuine, tmp_path / "tampered.npz", change)
    with pytest.raises(ep.InvalidArgument, match=message) as err:
        ep.load_result(path)
    assert "tampered.npz" in str(err.value)


def test_the_untampered_copy_loads(genuine: Path, tmp_path: Path) -> None:
    """The tampering helper itself changes nothing when told to change nothing."""
    path = tampered(genuine, tmp_path / "same.npz", lambda content, metadata: None)
    back, original = ep.load_result(path), ep.load_result(genuine)
    assert np.array_equal(back.x, original.x) and back.success is True
    assert back.message == original.message and back.integrator == original.integrator


def test_a_robot_passed_in_does_not_skip_the_checks(genuine: Path, tmp_path: Path) -> None:
    path = tampered(genuine, tmp_path / "short.npz", set_array("u", lambda u: u[:-3]))
    with pytest.raises(ep.InvalidArgument, match=r"`u` has shape \(48, 2\)"):
        ep.load_result(path, robot=ep.load_robot("two_link"))
