"""Bundled robots and parameter files: reading them and the numbers loaded."""

from __future__ import annotations

import json

import numpy as np
import pytest

import elastic_pin as ep


def test_unknown_robot_name() -> None:
    with pytest.raises(ep.UnknownRobot, match="no_such_robot"):
        ep.load_robot("no_such_robot")


def test_shipped_parameters_are_the_papers(robot) -> None:
    if robot.name == "dexter":
        table1 = [1e5, 1e5, 6.34e3, 3.60e3, 2.69e3, 1.69e3, 1.23e2, 2.06e2]
        assert robot.joint_stiffness.tolist() == table1
    assert np.all(robot.motor_inertia > 0)
    joints = ep.robot_spec(robot.name).raw["joints"]
    assert robot.arm.joint_names == [j["name"] for j in joints]
    assert np.all(robot.arm.model.armature == 0)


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


def test_robot_from_a_parameter_file(tmp_path) -> None:
    spec = ep.robot_spec("two_link_vsa")
    raw = {k: v for k, v in spec.raw.items() if k != "urdf"}
    raw["urdf"] = str(spec.urdf)
    raw["joints"][1] = dict(raw["joints"][1])
    raw["joints"][1]["spring"] = {"law": "sinh", "k": 200.0, "a": 20.0}
    raw["joints"][1]["motor_inertia"] = [0.02, 0.03]  # α, β motors
    path = tmp_path / "vsa.json"
    path.write_text(json.dumps(raw))
    robot = ep.load_robot(path)
    assert isinstance(robot, ep.AntagonisticRobot)
    assert robot.motor_inertia.tolist() == [0.026, 0.02, 0.026, 0.03]
    assert "SinhSpring" in repr(robot.spring)
    del raw["joints"][0]["spring"]
    path.write_text(json.dumps(raw))
    with pytest.raises(ep.InvalidArgument, match=r"no spring for joints \['joint1'\]"):
        ep.load_robot(path)
