"""Saving a simulation result to one file and loading it back, without pickle.

The file is a NumPy ``.npz`` archive (a zip file): one ``.npy`` member per array field of the
:class:`~elastic_pin.simulation.result.SimulationResult` (``time``, ``x``, ``u``,
``contact_force`` and whatever arrays a later version adds), stored bit for bit, and one plain
UTF-8 JSON member ``metadata.json``: the format version, the elastic-pin, Pinocchio and NumPy
versions, the robot (name, parameters and origin, :mod:`~elastic_pin.simulation.robot_record`),
the integrator option object's fields, the sampling period, the other fields of the result
(method, step, success, message) and the state and input labels. One file keeps the arrays and
their description together (nothing to lose or mix up when results are copied around), and the
metadata stays readable by any zip tool (``unzip -p run.npz metadata.json``). Nothing is
pickled: ``numpy.load(path, allow_pickle=False)`` reads every member, and object arrays are
refused when saving.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .._version import __version__
from ..errors import InvalidArgument
from ..models.base import ActuatedRobot
from .exponential import Exponential
from .integrators import RK4, Adaptive, Integrator
from .result import SimulationResult
from .robot_record import (
    RobotRecord,
    check_robot,
    describe_robot,
    from_json,
    rebuild_robot,
    to_json,
)
from .stops import JointStops

__all__ = ["FORMAT", "FORMAT_VERSION", "METADATA", "load_result", "read_metadata", "save_result"]

#: What ``metadata.json`` calls the file format (its ``"format"`` entry).
FORMAT = "elastic-pin simulation result"
#: Version of the file layout; a reader refuses files of a later version.
FORMAT_VERSION = 1
#: Name of the JSON member of the archive.
METADATA = "metadata.json"

_INTEGRATORS: dict[str, type[RK4] | type[Adaptive] | type[Exponential]] = {
    "rk4": RK4,
    "adaptive": Adaptive,
    "exponential": Exponential,
}
# Fields stored in their own metadata entries.
_SPECIAL = ("robot", "integrator", "joint_limits")


def _npz_path(path: str | os.PathLike[str]) -> Path:
    target = Path(path).expanduser()
    return target if target.suffix == ".npz" else target.with_name(target.name + ".npz")


def _integrator_json(integrator: Integrator | None) -> dict[str, Any] | None:
    if integrator is None:
        return None
    return {"name": integrator.name, **to_json(dataclasses.asdict(integrator))}


def _integrator_from(data: dict[str, Any] | None) -> Integrator | None:
    if data is None:
        return None
    fields = {k: from_json(v) for k, v in data.items() if k != "name"}
    return _INTEGRATORS[data["name"]](**fields)


def _joint_limits_json(joint_limits: str | JointStops | None) -> Any:
    if joint_limits is None or isinstance(joint_limits, str):
        return joint_limits
    return {"stops": to_json(dataclasses.asdict(joint_limits))}


def _joint_limits_from(data: Any) -> str | JointStops | None:
    if data is None or isinstance(data, str):
        return data
    fields = {k: from_json(v) for k, v in data["stops"].items()}
    return JointStops(**fields)


def save_result(result: SimulationResult, path: str | os.PathLike[str]) -> Path:
    """Write ``result`` to ``path`` (``.npz`` appended when missing); see the module docstring.

    The file is written to a temporary name beside ``path`` first and then renamed, so that a
    failure never leaves a half-written file in its place.

    Returns:
        The path written.

    Raises:
        InvalidArgument: A field holds an object array or a value JSON cannot represent.
    """
    if not isinstance(result, SimulationResult):
        raise InvalidArgument(f"`result` must be a SimulationResult, got {type(result).__name__}")
    target = _npz_path(path)
    arrays: dict[str, np.ndarray] = {}
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(result):
        if f.name in _SPECIAL:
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
    time = result.time
    metadata = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "elastic_pin_version": __version__,
        "pinocchio_version": pin.__version__,
        "numpy_version": np.__version__,
        "saved": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "robot": describe_robot(result.robot).as_json(),
        "integrator": _integrator_json(result.integrator),
        "joint_limits": _joint_limits_json(result.joint_limits),
        "t0": to_json(time[0]) if len(time) else None,
        "dt": to_json(result.dt_control),
        "samples": len(time),
        "fields": fields,
        "arrays": {k: {"dtype": v.dtype.str, "shape": list(v.shape)} for k, v in arrays.items()},
        "state_labels": list(result.state_labels),
        "input_labels": list(result.input_labels),
    }
    text = json.dumps(metadata, indent=1, allow_nan=False)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, scratch = tempfile.mkstemp(suffix=".npz", prefix=f".{target.name}.", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)  # type: ignore[arg-type]
        with zipfile.ZipFile(scratch, "a") as archive:
            archive.writestr(METADATA, text)
        os.replace(scratch, target)
    except BaseException:
        Path(scratch).unlink(missing_ok=True)
        raise
    return target


def read_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The parsed ``metadata.json`` of a saved result.

    Raises:
        InvalidArgument: Not a saved elastic-pin result, or one of a later format version.
    """
    source = Path(path).expanduser()
    try:
        with zipfile.ZipFile(source) as archive:
            text = archive.read(METADATA).decode("utf-8")
        metadata = json.loads(text)
    except (OSError, KeyError, zipfile.BadZipFile, UnicodeDecodeError, ValueError) as exc:
        raise InvalidArgument(
            f"`path` {str(source)!r} is not a saved elastic-pin result ({exc})"
        ) from exc
    if not isinstance(metadata, dict) or metadata.get("format") != FORMAT:
        raise InvalidArgument(f"`path` {str(source)!r} is not a saved elastic-pin result")
    version = metadata.get("format_version")
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise InvalidArgument(
            f"`path` {str(source)!r} has format version {version!r}; this release reads up to "
            f"{FORMAT_VERSION}: a newer file needs a newer elastic-pin"
        )
    return metadata


def load_result(
    path: str | os.PathLike[str], robot: ActuatedRobot | None = None
) -> SimulationResult:
    """Read a result written by :meth:`~elastic_pin.simulation.result.SimulationResult.save`.

    Every array comes back bit for bit. The robot is rebuilt from the record: a bundled robot
    by its name, one loaded from a parameter file from the file's recorded content (even when
    the file has moved; its URDF must still exist), one built in code from its URDF and its
    recorded constants; the rebuilt robot's parameters are checked against the recorded ones.

    Args:
        path: The ``.npz`` file.
        robot: The robot to attach instead of rebuilding one (needed when the record cannot
            be rebuilt, e.g. an arm built from a bare ``pin.Model`` or a user-defined spring
            law); it is checked against the recorded parameters.

    Raises:
        InvalidArgument: Not a saved result; the robot cannot be rebuilt (the message says why
            and how to pass one); or ``robot`` differs from the recorded one.
    """
    source = Path(path).expanduser()
    metadata = read_metadata(source)
    record = RobotRecord.from_json(metadata["robot"])
    if robot is None:
        robot = rebuild_robot(record, str(source))
    else:
        if not isinstance(robot, ActuatedRobot):
            raise InvalidArgument(
                f"`robot` must be an elastic-pin robot, got {type(robot).__name__}"
            )
        check_robot(robot, record)
    with np.load(source, allow_pickle=False) as archive:
        arrays = {name: archive[name] for name in metadata["arrays"]}
    known = {f.name: f for f in dataclasses.fields(SimulationResult)}
    values: dict[str, Any] = {}
    for name, value in {**metadata["fields"], **arrays}.items():
        if name not in known:
            continue  # a field of a later release: kept in the file, not in this object
        wanted = known[name].type
        is_float = isinstance(wanted, str) and wanted.split(" ")[0] == "float"
        values[name] = float(from_json(value)) if is_float and value is not None else value
    result = SimulationResult(
        robot=robot,
        integrator=_integrator_from(metadata["integrator"]),
        joint_limits=_joint_limits_from(metadata.get("joint_limits")),
        **values,
    )
    if result.x.shape[1:] != (robot.nx,) or result.u.shape[1:] != (robot.nu,):
        raise InvalidArgument(
            f"{source}: the states {result.x.shape} or inputs {result.u.shape} do not fit robot "
            f"{robot.name!r} (nx = {robot.nx}, nu = {robot.nu})"
        )
    return result
