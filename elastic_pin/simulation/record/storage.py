"""Saving a simulation result to one file and loading it back, without pickle.

The file is a NumPy ``.npz`` archive (a zip file): one ``.npy`` member per array field of the
:class:`~elastic_pin.simulation.record.result.SimulationResult` (``time``, ``x``, ``u``,
``contact_force`` and whatever arrays a later version adds), stored bit for bit, and one plain
UTF-8 JSON member ``metadata.json``: the format version, the elastic-pin, Pinocchio and NumPy
versions, the robot (name, parameters and origin,
:mod:`~elastic_pin.simulation.record.robot_record`), the integrator option object's fields, the
sampling period, the other fields of the result (method, step, success, message) and the state and
input labels. One file keeps the arrays and their description together (nothing to lose or mix up
when results are copied around), and the metadata stays readable by any zip tool (``unzip -p
run.npz metadata.json``). A saved file is data from anywhere, so loading trusts nothing in it: only
a regular file is opened (checked before and after opening), its size and every member's
decompressed size are bounded (:data:`MAX_FILE_SIZE`, :data:`MAX_MEMBER_SIZE`), nothing is
unpickled, and the record read must follow the same rules as the record saved
(:mod:`~elastic_pin.simulation.record.record_rules`): dtypes, shapes against the sample count and
the robot's sizes, finite values. The bounded reading itself is
:mod:`~elastic_pin.simulation.record.bounded_zip`.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import os
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..._validation import short_repr
from ..._version import __version__
from ...errors import InvalidArgument
from ...models.base import ActuatedRobot
from ...regular_files import make_parent, output_path
from .bounded_zip import BoundedArchive, positive_size, read_npy
from .record_rules import (
    ARRAY_MEMBERS,
    SCALAR_FIELDS,
    SPECIAL_FIELDS,
    check_record,
    integrator_from,
    integrator_json,
    joint_limits_from,
    joint_limits_json,
    required_fields,
)
from .result import SimulationResult
from .robot_record import (
    RobotRecord,
    check_robot,
    describe_robot,
    from_json,
    rebuild_robot,
    to_json,
)

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "MAX_FILE_SIZE",
    "MAX_MEMBER_SIZE",
    "MAX_METADATA_SIZE",
    "METADATA",
    "load_result",
    "read_metadata",
    "save_result",
]

#: What ``metadata.json`` calls the file format (its ``"format"`` entry).
FORMAT = "elastic-pin simulation result"
#: Version of the file layout; a reader refuses files of a later version.
FORMAT_VERSION = 1
#: Name of the JSON member of the archive.
METADATA = "metadata.json"
#: Largest file :func:`load_result` opens by default, and the most it decompresses from all
#: members together [bytes] (4 GiB).
MAX_FILE_SIZE = 4 << 30
#: Largest decompressed array member :func:`load_result` reads by default [bytes] (1 GiB: a
#: 32-entry state, Dexter's, sampled at 1 kHz for 70 minutes; two_link's 8 for 4.6 hours).
MAX_MEMBER_SIZE = 1 << 30
#: Largest ``metadata.json`` read [bytes] (16 MiB; a record's metadata is a few kB).
MAX_METADATA_SIZE = 16 << 20


def _npz_path(path: str | os.PathLike[str]) -> Path:
    """The file :func:`save_result` writes for ``path``, checked before anything is written."""
    target = output_path(path, example="run.npz")
    if target.suffix != ".npz":
        target = output_path(target.with_name(target.name + ".npz"))
    return target


def save_result(result: SimulationResult, path: str | os.PathLike[str]) -> Path:
    """Write ``result`` to ``path`` (``.npz`` appended when missing); see the module docstring.

    The file is written to a temporary name beside ``path`` first and then renamed, so that a
    failure never leaves a half-written file in its place. The record must follow the rules
    :func:`load_result` checks (:mod:`~elastic_pin.simulation.record.record_rules`), so that every
    file written can be read back.

    Args:
        result: The record.
        path: The file to write; ``.npz`` is appended when it has another suffix. Missing
            folders are made; an existing regular file of that name is replaced.

    Returns:
        The path written.

    Raises:
        InvalidArgument: ``path`` is a directory, a device or FIFO, or lies under a file
            (checked before anything is written), or it cannot be written; a field holds an
            object array, a value JSON cannot represent or breaks the rules above (non-finite
            states, shapes that do not fit the robot).
    """
    if not isinstance(result, SimulationResult):
        raise InvalidArgument(f"`result` must be a SimulationResult, got {type(result).__name__}")
    target = _npz_path(path)
    arrays: dict[str, np.ndarray] = {}
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(result):
        if f.name in SPECIAL_FIELDS:
            continue
        value = getattr(result, f.name)
        if isinstance(value, np.ndarray):
            if value.dtype.hasobject:
                raise InvalidArgument(
                    f"`result.{f.name}` is an object array, which cannot be saved without pickle"
                )
            arrays[f.name] = value
        else:
            try:
                fields[f.name] = to_json(value)
            except InvalidArgument as exc:
                raise InvalidArgument(f"`result.{f.name}` cannot be saved: {exc}") from exc
    check_record(arrays, fields, result.robot, "`result` cannot be saved")
    time = result.time
    metadata = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "elastic_pin_version": __version__,
        "pinocchio_version": pin.__version__,
        "numpy_version": np.__version__,
        "saved": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "robot": describe_robot(result.robot).as_json(),
        "integrator": integrator_json(result.integrator),
        "joint_limits": joint_limits_json(result.joint_limits),
        "t0": to_json(time[0]) if len(time) else None,
        "dt": to_json(result.dt_control),
        "samples": len(time),
        "fields": fields,
        "arrays": {k: {"dtype": v.dtype.str, "shape": list(v.shape)} for k, v in arrays.items()},
        "state_labels": list(result.state_labels),
        "input_labels": list(result.input_labels),
    }
    text = json.dumps(metadata, indent=1, allow_nan=False)
    scratch: str | None = None
    make_parent(target)
    try:
        fd, scratch = tempfile.mkstemp(suffix=".npz", prefix=f".{target.name}.", dir=target.parent)
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)  # type: ignore[arg-type]
        with zipfile.ZipFile(scratch, "a") as archive:
            archive.writestr(METADATA, text)
        os.replace(scratch, target)
    except OSError as exc:
        raise InvalidArgument(
            f"`path` {str(target)!r} cannot be written: {exc.strerror or exc}"
        ) from exc
    finally:
        if scratch is not None and os.path.lexists(scratch):
            Path(scratch).unlink(missing_ok=True)
    return target


# -- loading ---------------------------------------------------------------------------------


def _archive(source: Path, max_file_size: int) -> BoundedArchive:
    return BoundedArchive(source, max_file_size, "a saved elastic-pin result")


def _metadata_of(archive: BoundedArchive) -> dict[str, Any]:
    shown = archive.shown
    if METADATA not in archive.names():
        raise InvalidArgument(
            f"`path` {shown} is not a saved elastic-pin result (it has no `{METADATA}`)"
        )
    blob = archive.read(METADATA, MAX_METADATA_SIZE, "MAX_METADATA_SIZE")
    try:
        metadata = json.loads(blob.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise InvalidArgument(
            f"`path` {shown} is not a saved elastic-pin result (`{METADATA}`: {exc})"
        ) from exc
    if not isinstance(metadata, dict) or metadata.get("format") != FORMAT:
        raise InvalidArgument(f"`path` {shown} is not a saved elastic-pin result")
    version = metadata.get("format_version")
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise InvalidArgument(
            f"`path` {shown} has format version {version!r}; this release reads up to "
            f"{FORMAT_VERSION}: a newer file needs a newer elastic-pin"
        )
    return metadata


def read_metadata(
    path: str | os.PathLike[str], *, max_file_size: int = MAX_FILE_SIZE
) -> dict[str, Any]:
    """The parsed ``metadata.json`` of a saved result (at most :data:`MAX_METADATA_SIZE`
    bytes; the file is checked as :func:`load_result` checks it).

    Raises:
        InvalidArgument: Not a regular file, over ``max_file_size`` bytes, not a saved
            elastic-pin result, or one of a later format version.
    """
    source = Path(path).expanduser()
    with _archive(source, positive_size("max_file_size", max_file_size)) as archive:
        return _metadata_of(archive)


def _entry(metadata: Mapping[str, Any], key: str, kind: type, shown: str) -> Any:
    if key not in metadata:
        raise InvalidArgument(f"{shown}: `{key}` is missing from `{METADATA}`")
    value = metadata[key]
    if not isinstance(value, kind):
        raise InvalidArgument(
            f"{shown}: `{key}` in `{METADATA}` must be a {kind.__name__}, got {short_repr(value)}"
        )
    return value


def _robot_for(record_data: Any, robot: ActuatedRobot | None, shown: str) -> ActuatedRobot:
    record = RobotRecord.from_json(record_data, f"{shown}: `robot`")
    if robot is None:
        return rebuild_robot(record, shown)
    if not isinstance(robot, ActuatedRobot):
        raise InvalidArgument(f"`robot` must be an elastic-pin robot, got {type(robot).__name__}")
    check_robot(robot, record)
    return robot


def _arrays_of(
    archive: BoundedArchive, listed: Mapping[str, Any], max_member_size: int, shown: str
) -> dict[str, np.ndarray]:
    """The array members this release knows (a later release's are left in the file), each
    checked against its entry in the metadata."""
    arrays: dict[str, np.ndarray] = {}
    missing = sorted((required_fields() & {m.name for m in ARRAY_MEMBERS}) - set(listed))
    if missing:
        raise InvalidArgument(
            f"{shown}: `{missing[0]}` is missing (not in `{METADATA}`'s `arrays`)"
        )
    for member in ARRAY_MEMBERS:
        if member.name not in listed:
            continue
        data = archive.read(f"{member.name}.npy", max_member_size, "`max_member_size`")
        value = read_npy(data, member.name, shown)
        del data
        entry = listed[member.name]
        declared = entry if isinstance(entry, dict) else {}
        actual = {"dtype": value.dtype.str, "shape": list(value.shape)}
        if {k: declared.get(k) for k in actual} != actual:
            raise InvalidArgument(
                f"{shown}: `{member.name}` is declared in `{METADATA}` as {short_repr(entry)}, "
                f"the member holds dtype {actual['dtype']} and shape {tuple(value.shape)}"
            )
        arrays[member.name] = value
    return arrays


def load_result(
    path: str | os.PathLike[str],
    robot: ActuatedRobot | None = None,
    *,
    max_file_size: int = MAX_FILE_SIZE,
    max_member_size: int = MAX_MEMBER_SIZE,
) -> SimulationResult:
    """Read a result written by
    :meth:`~elastic_pin.simulation.record.result.SimulationResult.save`.

    Every array comes back bit for bit. The robot is rebuilt from the record: a bundled robot
    by its name, one loaded from a parameter file from the file's recorded content (even when
    the file has moved; its URDF must still exist), one built in code from its URDF and its
    recorded constants; the rebuilt robot's parameters are checked against the recorded ones.

    The file is not trusted. Only a regular file is opened (a directory, device, FIFO or
    socket is refused before it is opened, and the opened file is checked again); a member
    is refused when it declares or decompresses to more than ``max_member_size`` bytes, and
    all of them together may not decompress to more than ``max_file_size``; nothing is
    unpickled. The record read must follow the rules a saved one follows
    (:mod:`~elastic_pin.simulation.record.record_rules`): real floating-point arrays of the shapes
    the sample count and the robot give, finite, ``time`` increasing, ``success`` a bool, a
    known integrator and joint-limit entry. Every failure is an
    :class:`~elastic_pin.errors.InvalidArgument` naming the path and the member.

    Args:
        path: The ``.npz`` file.
        robot: The robot to attach instead of rebuilding one (needed when the record cannot
            be rebuilt, e.g. an arm built from a bare ``pin.Model`` or a user-defined spring
            law); it is checked against the recorded parameters.
        max_file_size: Largest file read, and most bytes decompressed from all its members
            together [bytes]; default :data:`MAX_FILE_SIZE` (4 GiB).
        max_member_size: Largest decompressed array member read [bytes]; default
            :data:`MAX_MEMBER_SIZE` (1 GiB, 70 minutes of a 32-entry state at 1 kHz). Raise
            it to read longer records.

    Raises:
        InvalidArgument: Not a regular file, over a size bound, not a saved result, or a
            record that breaks the rules above (the message names the member); the robot
            cannot be rebuilt (the message says why and how to pass one); or ``robot`` differs
            from the recorded one.
    """
    file_bound = positive_size("max_file_size", max_file_size)
    member_bound = positive_size("max_member_size", max_member_size)
    source = Path(path).expanduser()
    with _archive(source, file_bound) as archive:
        shown = archive.shown
        metadata = _metadata_of(archive)
        fields = dict(_entry(metadata, "fields", dict, shown))
        listed = _entry(metadata, "arrays", dict, shown)
        robot = _robot_for(_entry(metadata, "robot", dict, shown), robot, shown)
        arrays = _arrays_of(archive, listed, member_bound, shown)
    check_record(arrays, fields, robot, shown)
    samples = metadata.get("samples")
    if samples != len(arrays["time"]):
        raise InvalidArgument(
            f"{shown}: `samples` in `{METADATA}` is {short_repr(samples)}, `time` holds "
            f"{len(arrays['time'])}"
        )
    values: dict[str, Any] = dict(arrays)
    known = {f.name for f in dataclasses.fields(SimulationResult)}
    for name, value in fields.items():
        if name not in known or name in SPECIAL_FIELDS:
            continue  # a field of a later release: kept in the file, not in this object
        values[name] = float(from_json(value)) if SCALAR_FIELDS.get(name) == "step" else value
    return SimulationResult(
        robot=robot,
        integrator=integrator_from(metadata.get("integrator"), shown),
        joint_limits=joint_limits_from(metadata.get("joint_limits"), shown),
        **values,
    )
