"""Bundled robots and parameter files: the schema, its error messages, and the numbers loaded."""

from __future__ import annotations

import copy
import json
import math
import re
import shutil
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin.robot_schema import SCHEMAS, Key, validate_robot_file
from elastic_pin.schema_types import Number, Version

DOCS = Path(__file__).resolve().parent.parent / "docs" / "parameter_files.md"


def bundled(name: str) -> dict[str, Any]:
    """The bundled file as it is on disk, parsed independently of the library."""
    source = ep.robot_spec(name).source
    assert source is not None
    return json.loads(source.read_text())


def write(tmp_path: Path, name: str, data: dict[str, Any]) -> Path:
    """``data`` as a user's file in ``tmp_path``, with a copy of the bundled robot's URDF."""
    spec = ep.robot_spec(name)
    shutil.copy(spec.urdf, tmp_path / spec.urdf.name)
    path = tmp_path / f"my_{name}.json"
    path.write_text(json.dumps(data, indent=2))
    return path


# -- the bundled files -----------------------------------------------------------------------
@pytest.mark.parametrize("name", ["two_link", "dexter", "dexter_cable", "two_link_vsa"])
def test_every_bundled_file_follows_schema_1(name: str) -> None:
    assert name in ep.robot_names()
    data = bundled(name)
    assert data["schema"] == 1
    validate_robot_file(data, f"{name}.json")
    spec = ep.robot_spec(name)
    assert spec.source is not None and spec.source.name == f"{name}.json"
    assert spec.raw["schema"] == 1 and spec.kind == data["kind"]


def test_bundled_robot_names() -> None:
    assert set(ep.robot_names()) == {"two_link", "dexter", "dexter_cable", "two_link_vsa"}
    with pytest.raises(ep.UnknownRobot, match="no_such_robot"):
        ep.load_robot("no_such_robot")


def test_shipped_parameters_are_the_papers(robot) -> None:
    if robot.name == "dexter":
        table1 = [1e5, 1e5, 6.34e3, 3.60e3, 2.69e3, 1.69e3, 1.23e2, 2.06e2]
        assert robot.joint_stiffness.tolist() == table1
    assert np.all(robot.motor_inertia > 0)
    assert robot.arm.joint_names == [j["name"] for j in bundled(robot.name)["joints"]]
    assert np.all(robot.arm.model.armature == 0)


@pytest.mark.parametrize("name", ["two_link", "dexter"])
def test_elastic_robots_carry_the_numbers_of_their_files(name: str) -> None:
    data = bundled(name)
    robot = ep.load_robot(name)
    assert isinstance(robot, ep.ElasticJointRobot)
    for key, values in (
        ("stiffness", robot.joint_stiffness),
        ("motor_inertia", robot.motor_inertia),
        ("motor_damping", robot.motor_damping),
        ("link_damping", robot.link_damping),
    ):
        assert values.tolist() == [j[key] for j in data["joints"]], key
    assert data["coupling"] is None and robot.coupling is None
    spec = ep.robot_spec(name)
    assert spec.start_configuration.tolist() == data["start_configuration"]
    assert robot.arm.tool_frame == spec.tool_frame == data["tool_frame"]
    assert spec.start_stiffness is None
    if name == "two_link":  # the values before the files had a schema
        assert robot.joint_stiffness.tolist() == [500.0, 300.0]
        assert robot.motor_inertia.tolist() == [0.142, 0.034]
        assert robot.motor_damping.tolist() == [0.1, 0.03]
        assert robot.link_damping.tolist() == [0.02, 0.01]


def test_antagonistic_robot_carries_the_numbers_of_its_file() -> None:
    data = bundled("two_link_vsa")
    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    joints = data["joints"]
    assert robot.motor_radius.tolist() == [j["motor_radius"] for j in joints] == [0.02, 0.02]
    assert robot.joint_radius.tolist() == [j["joint_radius"] for j in joints] == [0.04, 0.04]
    assert robot.link_damping.tolist() == [j["link_damping"] for j in joints] == [0.02, 0.01]
    # Per motor: every α motor, then every β motor; one number in the file means both.
    assert robot.motor_inertia.tolist() == 2 * [j["motor_inertia"] for j in joints]
    assert robot.motor_damping.tolist() == 2 * [j["motor_damping"] for j in joints]
    assert robot.motor_inertia.tolist() == [0.026] * 4
    assert robot.spring.law == "exponential" == joints[0]["spring"]["law"]
    constants = robot.spring.parameters()
    for key in ("k", "b"):
        assert constants[key].tolist() == [j["spring"][key] for j in joints], key
    assert constants["k"].tolist() == [2000.0, 2000.0] and constants["b"].tolist() == [10.0, 10.0]
    spec = ep.robot_spec("two_link_vsa")
    assert spec.start_stiffness is not None
    assert spec.start_stiffness.tolist() == data["start_stiffness"] == [20.0, 10.0]


def test_bundled_two_link_vsa_spec() -> None:
    robot = ep.load_robot("two_link_vsa")
    spec = ep.robot_spec("two_link_vsa")
    assert spec.kind == "antagonistic" and spec.urdf.name == "two_link.urdf"
    assert spec.start_stiffness is not None and spec.start_stiffness.shape == (2,)
    assert ep.robot_spec("two_link").start_stiffness is None
    assert robot.arm.joint_names == ep.load_arm("two_link").joint_names
    # Every constant has its reason.
    raw = spec.raw
    for entry in raw["joints"]:
        for key in ("motor_radius", "joint_radius", "motor_inertia", "motor_damping"):
            assert len(entry[f"{key}_reason"]) > 20, key
        assert len(entry["link_damping_reason"]) > 20
        for key in entry["spring"]:
            if not key.endswith("_reason") and key != "working_range":
                assert len(entry["spring"][f"{key}_reason"]) > 20, key
    for key in ("start_configuration", "start_stiffness"):
        assert len(raw[f"{key}_reason"]) > 20


# -- users' files ----------------------------------------------------------------------------
def test_robot_from_a_parameter_file(tmp_path) -> None:
    spec = ep.robot_spec("two_link_vsa")
    raw = {k: v for k, v in spec.raw.items() if k != "urdf"}
    raw["urdf"] = str(spec.urdf)
    raw["joints"][1] = dict(raw["joints"][1])
    raw["joints"][1]["spring"] = {
        "law": "sinh",
        "k": 200.0,
        "k_reason": "a test of another law",
        "a": 20.0,
        "a_reason": "a test of another law",
    }
    raw["joints"][1]["motor_inertia"] = [0.02, 0.03]  # α, β motors
    path = tmp_path / "vsa.json"
    path.write_text(json.dumps(raw))
    robot = ep.load_robot(path)
    assert isinstance(robot, ep.AntagonisticRobot)
    assert robot.motor_inertia.tolist() == [0.026, 0.02, 0.026, 0.03]
    assert "SinhSpring" in repr(robot.spring)
    del raw["joints"][0]["spring"]
    path.write_text(json.dumps(raw))
    with pytest.raises(ep.InvalidArgument, match=r"`joints\[0\]\.spring` is missing"):
        ep.load_robot(path)


def test_a_relative_urdf_is_found_beside_the_file(tmp_path) -> None:
    data = bundled("two_link")
    assert data["urdf"] == "two_link.urdf"
    path = write(tmp_path, "two_link", data)
    spec = ep.robot_spec(path)
    assert spec.urdf == (tmp_path / "two_link.urdf").resolve() and spec.source == path
    robot = ep.load_robot(path)
    assert isinstance(robot, ep.ElasticJointRobot)
    assert robot.joint_stiffness.tolist() == [500.0, 300.0]


# -- one defect each -------------------------------------------------------------------------
Edit = Callable[[dict[str, Any]], None]


def joint(i: int, key: str, value: object) -> Edit:
    def edit(data: dict[str, Any]) -> None:
        data["joints"][i][key] = value

    return edit


def top(key: str, value: object) -> Edit:
    def edit(data: dict[str, Any]) -> None:
        data[key] = value

    return edit


def spring(i: int, key: str, value: object) -> Edit:
    def edit(data: dict[str, Any]) -> None:
        data["joints"][i]["spring"][key] = value

    return edit


def delete(*where: str | int) -> Edit:
    def edit(data: dict[str, Any]) -> None:
        obj: Any = data
        for step in where[:-1]:
            obj = obj[step]
        del obj[where[-1]]

    return edit


def rename(i: int, old: str, new: str) -> Edit:
    def edit(data: dict[str, Any]) -> None:
        data["joints"][i][new] = data["joints"][i].pop(old)

    return edit


def swap_joints(data: dict[str, Any]) -> None:
    data["joints"].reverse()


def add_joint(data: dict[str, Any]) -> None:
    data["joints"].append(dict(data["joints"][-1], name="joint3"))
    data["start_configuration"].append(0.0)


# (robot, defect, key path named in the message, text of the bad value in the message)
DEFECTS = {
    "missing key": (
        "two_link",
        delete("joints", 1, "stiffness"),
        "joints[1].stiffness",
        "missing",
    ),
    "unknown key (typo)": (
        "two_link",
        rename(1, "stiffness", "stifness"),
        "joints[1].stifness",
        "got 300.0",
    ),
    "unknown top-level key": ("dexter", top("tool_fame", "tool"), "tool_fame", '"tool"'),
    "string for a number": (
        "dexter",
        joint(2, "stiffness", "6340"),
        "joints[2].stiffness",
        '"6340"',
    ),
    "bool for a number": (
        "two_link",
        joint(0, "motor_damping", True),
        "joints[0].motor_damping",
        "true",
    ),
    "negative stiffness": (
        "two_link",
        joint(1, "stiffness", -300.0),
        "joints[1].stiffness",
        "-300.0",
    ),
    "zero inertia": ("two_link", joint(0, "motor_inertia", 0.0), "joints[0].motor_inertia", "0.0"),
    "NaN": ("two_link", joint(1, "link_damping", math.nan), "joints[1].link_damping", "NaN"),
    "infinite start": (
        "dexter",
        top("start_configuration", [math.inf] * 8),
        "start_configuration[0]",
        "Infinity",
    ),
    "start of wrong length": (
        "two_link",
        top("start_configuration", [0.3]),
        "start_configuration",
        "[0.3]",
    ),
    "coupling of wrong shape": (
        "two_link",
        top("coupling", [[1.0, 0.0]]),
        "coupling",
        "[[1.0, 0.0]]",
    ),
    "coupling entry not a number": (
        "two_link",
        top("coupling", [[1.0, 0.0], [None, 1.0]]),
        "coupling[1][0]",
        "null",
    ),
    "singular coupling": (
        "two_link",
        top("coupling", [[1.0, 2.0], [2.0, 4.0]]),
        "coupling",
        "invertible",
    ),
    "missing reason": (
        "two_link",
        delete("joints", 0, "motor_inertia_reason"),
        "joints[0].motor_inertia_reason",
        "0.142",
    ),
    "empty reason": (
        "dexter",
        top("start_configuration_reason", ""),
        "start_configuration_reason",
        '""',
    ),
    "reason of nothing": (
        "dexter",
        joint(0, "friction_reason", "why"),
        "joints[0].friction_reason",
        '"why"',
    ),
    "missing schema": ("two_link", delete("schema"), "schema", "this release reads versions 1"),
    "unknown schema version": ("two_link", top("schema", 2), "schema", "got 2"),
    "schema as a string": ("two_link_vsa", top("schema", "1"), "schema", '"1"'),
    "unknown kind": ("two_link", top("kind", "elastic"), "kind", '"elastic"'),
    "joint not in the URDF": ("two_link", joint(1, "name", "elbow"), "joints[1].name", '"elbow"'),
    "joints out of the URDF's order": ("two_link", swap_joints, "joints[0].name", '"joint2"'),
    "joint the URDF lacks": ("two_link", add_joint, "joints", '"joint3"'),
    "repeated joint": ("two_link", joint(1, "name", "joint1"), "joints[1].name", '"joint1"'),
    "tool frame not in the URDF": (
        "two_link",
        top("tool_frame", "flange"),
        "tool_frame",
        "'flange'",
    ),
    "URDF not found": ("two_link", top("urdf", "nowhere.urdf"), "urdf", "'nowhere.urdf'"),
    "key of the other kind": (
        "two_link",
        top("start_stiffness", [20.0, 10.0]),
        "start_stiffness",
        "[20.0, 10.0]",
    ),
    "coupling on an antagonistic robot": (
        "two_link_vsa",
        top("coupling", None),
        "coupling",
        "null",
    ),
    "missing start stiffness": (
        "two_link_vsa",
        delete("start_stiffness"),
        "start_stiffness",
        "missing",
    ),
    "missing spring": (
        "two_link_vsa",
        delete("joints", 0, "spring"),
        "joints[0].spring",
        "missing",
    ),
    "negative spring constant": (
        "two_link_vsa",
        spring(0, "k", -2000.0),
        "joints[0].spring.k",
        "-2000",
    ),
    "unknown law": ("two_link_vsa", spring(1, "law", "cubic"), "joints[1].spring.law", "'cubic'"),
    "constant the law lacks": ("two_link_vsa", spring(1, "c", 1.0), "joints[1].spring.c", "1.0"),
    "constant without reason": (
        "two_link_vsa",
        delete("joints", 1, "spring", "b_reason"),
        "joints[1].spring.b_reason",
        "10.0",
    ),
    "three motor inertias": (
        "two_link_vsa",
        joint(0, "motor_inertia", [0.1, 0.2, 0.3]),
        "joints[0].motor_inertia",
        "[0.1, 0.2, 0.3]",
    ),
    "negative β damping": (
        "two_link_vsa",
        joint(1, "motor_damping", [0.05, -0.05]),
        "joints[1].motor_damping[1]",
        "-0.05",
    ),
}


@pytest.mark.parametrize(("name", "edit", "key", "shown"), DEFECTS.values(), ids=DEFECTS.keys())
def test_a_defect_is_reported_with_file_key_and_value(
    tmp_path: Path, name: str, edit: Edit, key: str, shown: str
) -> None:
    data = copy.deepcopy(bundled(name))
    edit(data)
    path = write(tmp_path, name, data)
    with pytest.raises(ep.ParameterFileError) as info:
        ep.load_robot(path)
    message = str(info.value)
    assert message.startswith(f"parameter file {path}")
    assert f"`{key}`" in message
    assert shown in message
    assert info.value.source == str(path) and info.value.key == key
    assert isinstance(info.value, ep.InvalidArgument) and isinstance(info.value, ValueError)


def test_the_first_defect_is_named_even_before_the_urdf_is_read(tmp_path: Path) -> None:
    data = bundled("two_link")
    data["joints"][0]["stiffness"] = "500"
    data["urdf"] = "nowhere.urdf"
    path = tmp_path / "robot.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ep.ParameterFileError, match=r"`joints\[0\]\.stiffness` must be a posi"):
        ep.robot_spec(path)


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ('{"schema": 1, "schema": 1}', r"`schema` is given twice in one object, got 1 and 1"),
        ('{"schema": 1,', "cannot be read as JSON"),
        ("[1, 2]", r"the file must be a JSON object, got \[1, 2\]"),
    ],
)
def test_files_that_are_not_one_json_object(tmp_path: Path, text: str, pattern: str) -> None:
    path = tmp_path / "robot.json"
    path.write_text(text)
    with pytest.raises(ep.ParameterFileError, match=pattern):
        ep.load_robot(path)


def test_validate_a_parsed_file_without_a_urdf() -> None:
    data = bundled("dexter")
    data["urdf"] = "not/needed/to/exist.urdf"
    validate_robot_file(data, "generated parameters")
    data["joints"][7]["motor_inertia"] = -0.011
    with pytest.raises(
        ep.ParameterFileError,
        match=r"^parameter file generated parameters: `joints\[7\]\.motor_inertia` must be a "
        r"positive number, got -0\.011$",
    ):
        ep.validate_robot_file(data, "generated parameters")


def test_a_second_schema_version_sits_beside_the_first(monkeypatch: pytest.MonkeyPatch) -> None:
    v1 = SCHEMAS[1]
    friction = Key(
        "friction", Number("non-negative"), unit="N·m", required=False, reason=True, doc="test"
    )
    v2 = replace(
        v1,
        version=2,
        top_level=tuple(
            replace(k, value=Version(2)) if k.name == "schema" else k for k in v1.top_level
        ),
        joint=(*v1.joint, friction),
    )
    monkeypatch.setitem(SCHEMAS, 2, v2)
    data = bundled("two_link")
    data["joints"][0].update(friction=0.1, friction_reason="a test of version 2")
    with pytest.raises(ep.ParameterFileError, match=r"`joints\[0\]\.friction` is not a key"):
        validate_robot_file(data, "f.json")
    data["schema"] = 2
    validate_robot_file(data, "f.json")
    del data["schema"]
    with pytest.raises(ep.ParameterFileError, match="this release reads versions 1, 2"):
        validate_robot_file(data, "f.json")


# -- the documentation -----------------------------------------------------------------------
@pytest.mark.skipif(not DOCS.is_file(), reason="docs/ is not beside the tests")
def test_the_documentation_names_every_key_and_its_unit() -> None:
    text = DOCS.read_text()
    for schema in SCHEMAS.values():
        for key in (*schema.top_level, *schema.joint):
            assert f"`{key.name}`" in text, key.name
            if key.unit:
                assert key.unit in text, (key.name, key.unit)
    for law in (ep.LinearSpring, ep.QuadraticSpring, ep.ExponentialSpring, ep.SinhSpring):
        assert f'"{law.law}"' in text, law.law


@pytest.mark.skipif(not DOCS.is_file(), reason="docs/ is not beside the tests")
def test_the_documentation_examples_load(tmp_path: Path) -> None:
    examples = re.findall(r"```json\n(.*?)```", DOCS.read_text(), flags=re.DOTALL)
    assert len(examples) >= 2
    for i, example in enumerate(examples):
        data = json.loads(example)
        name = "two_link_vsa" if data["kind"] == "antagonistic" else "two_link"
        path = write(tmp_path, name, data)
        robot = ep.load_robot(path)
        assert robot.n == len(data["joints"]) == 2, i


@pytest.mark.skipif(not DOCS.is_file(), reason="docs/ is not beside the tests")
def test_the_documented_messages_are_the_real_ones(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (block,) = re.findall(r"```text\n(.*?)```", DOCS.read_text(), flags=re.DOTALL)
    documented = block.strip().splitlines()
    monkeypatch.chdir(tmp_path)
    messages = []
    for edit in (joint(1, "stiffness", -300.0), rename(1, "stiffness", "stifness")):
        data = bundled("two_link")
        edit(data)
        write(tmp_path, "two_link", data).rename("my_arm.json")
        with pytest.raises(ep.ParameterFileError) as info:
            ep.load_robot("my_arm.json")
        messages.append(str(info.value))
    assert messages == documented
