"""Motor limits: the parameter-file keys, the robot's attributes, and the saturation that
``simulate(..., torque_limit="robot" | "urdf")`` applies."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin.robot_schema import validate_robot_file
from elastic_pin.simulation.saturation import Saturation, saturation_from

ROTOR = """<robot name="rotor">
  <link name="base"/>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
  </joint>
  <link name="arm"><inertial><origin xyz="0.25 0 0"/><mass value="0.01"/>
    <inertia ixx="1e-6" iyy="2.08333e-4" izz="2.08333e-4" ixy="0" ixz="0" iyz="0"/>
  </inertial></link>
</robot>"""


def bundled(name: str) -> dict[str, Any]:
    source = ep.robot_spec(name).source
    assert source is not None
    return json.loads(source.read_text())


def write(tmp_path: Path, name: str, data: dict[str, Any]) -> Path:
    spec = ep.robot_spec(name)
    shutil.copy(spec.urdf, tmp_path / spec.urdf.name)
    path = tmp_path / f"my_{name}.json"
    path.write_text(json.dumps(data, indent=2))
    return path


def push(value: float, nu: int):
    return lambda t, m: np.full(nu, value)


# -- parameter files -------------------------------------------------------------------------
def test_bundled_robots_carry_their_motor_limits() -> None:
    two_link = ep.load_robot("two_link")
    assert two_link.motor_torque_limit is not None and two_link.motor_speed_limit is not None
    assert two_link.motor_torque_limit.tolist() == [27.0, 12.75]
    assert two_link.motor_speed_limit.tolist() == [7.9, 8.6]
    dexter = ep.load_robot("dexter")
    assert dexter.motor_torque_limit is not None and dexter.motor_torque_limit.shape == (8,)
    # Every drive holds the arm against gravity everywhere, at least at its peak torque.
    rng = np.random.default_rng(1)
    gravity = np.array(
        [dexter.arm.gravity(dexter.arm.random_configuration(rng)) for _ in range(200)]
    )
    assert np.all(np.abs(gravity).max(axis=0) < dexter.motor_torque_limit)
    vsa = ep.load_robot("two_link_vsa")
    assert vsa.motor_torque_limit is None and vsa.motor_speed_limit is None
    for name in ("two_link", "dexter"):
        for joint in bundled(name)["joints"]:
            assert "datasheet class" in joint["motor_torque_limit_reason"]
            assert "datasheet class" in joint["motor_speed_limit_reason"]


def test_antagonistic_limits_are_per_motor_alpha_then_beta(tmp_path: Path) -> None:
    data = bundled("two_link_vsa")
    data["joints"][0] |= {
        "motor_torque_limit": [30.0, 31.0],
        "motor_torque_limit_reason": "test: α and β differ",
        "motor_speed_limit": 18.0,
        "motor_speed_limit_reason": "test: one number for both",
    }
    data["joints"][1] |= {
        "motor_torque_limit": 12.0,
        "motor_torque_limit_reason": "test",
        "motor_speed_limit": [19.0, 20.0],
        "motor_speed_limit_reason": "test",
    }
    robot = ep.load_robot(write(tmp_path, "two_link_vsa", data))
    assert robot.motor_torque_limit is not None and robot.motor_speed_limit is not None
    # u = [α1, α2, β1, β2]
    assert robot.motor_torque_limit.tolist() == [30.0, 12.0, 31.0, 12.0]
    assert robot.motor_speed_limit.tolist() == [18.0, 19.0, 18.0, 20.0]


def test_a_file_round_trips_its_limits(tmp_path: Path) -> None:
    data = bundled("two_link")
    for joint, (tau, speed) in zip(data["joints"], [(11.5, 3.25), (4.0, 6.5)], strict=True):
        joint["motor_torque_limit"], joint["motor_speed_limit"] = tau, speed
    robot = ep.load_robot(write(tmp_path, "two_link", data))
    assert robot.motor_torque_limit is not None and robot.motor_speed_limit is not None
    assert robot.motor_torque_limit.tolist() == [11.5, 4.0]
    assert robot.motor_speed_limit.tolist() == [3.25, 6.5]
    stripped = bundled("two_link")
    for joint in stripped["joints"]:
        for key in ("motor_torque_limit", "motor_speed_limit"):
            del joint[key], joint[key + "_reason"]
    robot = ep.load_robot(write(tmp_path, "two_link", stripped))
    assert robot.motor_torque_limit is None and robot.motor_speed_limit is None


@pytest.mark.parametrize(
    ("name", "joint", "key", "value", "path"),
    [
        ("two_link", 0, "motor_torque_limit", -27.0, "joints[0].motor_torque_limit"),
        ("two_link", 1, "motor_speed_limit", 0.0, "joints[1].motor_speed_limit"),
        ("two_link", 0, "motor_torque_limit", "27", "joints[0].motor_torque_limit"),
        ("two_link", 0, "motor_torque_limit", True, "joints[0].motor_torque_limit"),
        ("two_link", 0, "motor_torque_limit", [27.0, 27.0], "joints[0].motor_torque_limit"),
        ("two_link", 1, "motor_speed_limit", None, "joints[1].motor_speed_limit"),
        ("two_link_vsa", 0, "motor_torque_limit", [1.0, 2.0, 3.0], "joints[0].motor_torque_limit"),
        ("two_link_vsa", 1, "motor_torque_limit", [1.0, -2.0], "joints[1].motor_torque_limit[1]"),
    ],
)
def test_bad_limits_name_the_key(
    tmp_path: Path, name: str, joint: int, key: str, value: object, path: str
) -> None:
    data = bundled(name)
    for entry in data["joints"]:  # a valid limit everywhere, then the bad one
        entry.setdefault(key, 10.0)
        entry.setdefault(key + "_reason", "test")
    data["joints"][joint][key] = value
    with pytest.raises(ep.ParameterFileError) as info:
        ep.load_robot(write(tmp_path, name, data))
    assert info.value.key == path and f"`{path}`" in str(info.value)


def test_a_limit_needs_its_reason_and_every_joint() -> None:
    data = bundled("two_link")
    del data["joints"][1]["motor_speed_limit_reason"]
    with pytest.raises(ep.ParameterFileError) as info:
        validate_robot_file(data, "two_link.json")
    assert info.value.key == "joints[1].motor_speed_limit_reason"
    data = bundled("two_link")
    del data["joints"][1]["motor_torque_limit"], data["joints"][1]["motor_torque_limit_reason"]
    with pytest.raises(ep.ParameterFileError, match="for every joint or for none") as info:
        validate_robot_file(data, "two_link.json")
    assert info.value.key == "joints[1].motor_torque_limit"


def test_set_motor_limits_checks_its_arguments() -> None:
    robot = ep.load_robot("two_link")
    with pytest.raises(ep.InvalidArgument, match=r"`torque_limit` must have shape \(2,\)"):
        robot.set_motor_limits(torque_limit=[1.0, 2.0, 3.0])
    with pytest.raises(ep.InvalidArgument, match="`speed_limit` must be positive"):
        robot.set_motor_limits(torque_limit=1.0, speed_limit=[1.0, -1.0])
    robot.set_motor_limits(torque_limit=5.0)
    assert robot.motor_torque_limit is not None and robot.motor_torque_limit.tolist() == [5.0, 5.0]
    assert robot.motor_speed_limit is None


# -- saturation ------------------------------------------------------------------------------
def test_robot_limits_clip_exactly_and_the_drive_only_brakes_beyond_its_speed() -> None:
    robot = ep.load_robot("two_link")
    assert robot.motor_torque_limit is not None and robot.motor_speed_limit is not None
    tau, omega = robot.motor_torque_limit, robot.motor_speed_limit
    x0 = robot.rest_state(ep.robot_spec("two_link").start_configuration)
    res = ep.simulate(
        robot, lambda t, m: np.array([1000.0, -1000.0]), x0, t_final=0.5, torque_limit="robot"
    )
    speed = res.x[:, robot.layout.motor_velocities]
    assert res.u[0].tolist() == [tau[0], -tau[1]]  # exactly the limits, at rest
    fast = np.abs(speed) >= omega
    assert fast.any(axis=0).all()  # both motors reach their limits within 0.5 s
    # At or beyond its speed limit a motor gets no torque that speeds it up ...
    assert np.all(res.u[fast] * speed[fast] <= 0.0)
    # ... and below it the full (clipped) torque.
    assert np.array_equal(np.abs(res.u[~fast]), np.broadcast_to(tau, res.u.shape)[~fast])


def test_a_motor_stops_accelerating_at_its_speed_limit(tmp_path: Path) -> None:
    """A rotor driven by 1000 N·m (clipped to 27 N·m) levels off at its 7.9 rad/s.

    The link is light (I = 8.3e-4 kg·m², 0.6 % of the rotor's B = 0.142 kg·m²), so the spring
    barely drives the rotor and its acceleration is the drive's, at most τ/B = 190 rad/s². The
    torque is held over a sample, so the last push, started just below the limit, can carry the
    rotor at most dt·τ/B = 0.19 rad/s beyond it; 2 % on top covers the spring's share.
    """
    path = tmp_path / "rotor.urdf"
    path.write_text(ROTOR)
    robot = ep.ElasticJointRobot(ep.load_arm(path), stiffness=500.0, motor_inertia=0.142)
    robot.set_motor_limits(torque_limit=27.0, speed_limit=7.9)
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    dt = 1e-3
    res = ep.simulate(robot, push(1000.0, 1), x0, 1.0, dt, torque_limit="robot")
    speed = res.x[:, 3]
    tolerance = 1.02 * dt * 27.0 / 0.142
    assert speed.max() <= 7.9 + tolerance
    assert abs(speed[500:].mean() - 7.9) < tolerance  # levelled off, not stopped
    # Without the speed limit the same rotor reaches 27/0.1428 ≈ 189 rad/s after 1 s.
    free = ep.simulate(robot, push(1000.0, 1), x0, 1.0, dt, torque_limit=27.0)
    assert free.x[-1, 3] == pytest.approx(27.0 / (0.142 + 8.33e-4), rel=1e-3)


def test_urdf_limits_are_the_effort_limits() -> None:
    robot = ep.load_robot("two_link")
    res = ep.simulate(robot, push(1e4, 2), robot.rest_state([0.3, 0.5]), 0.01, torque_limit="urdf")
    effort = robot.arm.model.effortLimit
    assert effort.tolist() == [40.0, 20.0]
    assert np.array_equal(res.u, np.broadcast_to(effort, res.u.shape))
    dexter = ep.load_robot("dexter")
    saturate = saturation_from(dexter, "urdf")
    assert saturate is not None and saturate.speed is None
    assert saturate.torque.tolist() == [120.0, 120.0, 60.0, 60.0, 30.0, 30.0, 5.0, 5.0]


def test_limits_that_cannot_apply_are_refused() -> None:
    vsa = ep.load_robot("two_link_vsa")
    with pytest.raises(ep.InvalidArgument, match=r"`torque_limit` 'urdf'.*4 motors for 2 joints"):
        saturation_from(vsa, "urdf")
    with pytest.raises(ep.InvalidArgument, match=r"no `motor_torque_limit`.*set_motor_limits"):
        saturation_from(vsa, "robot")
    with pytest.raises(ep.InvalidArgument, match="no `motor_torque_limit`"):
        ep.simulate(
            vsa, None, vsa.rest_state([0.3, 0.5], [20.0, 10.0]), 0.01, torque_limit="robot"
        )
    arm = ep.load_arm("two_link")
    coupled = ep.ElasticJointRobot(
        arm, stiffness=500.0, motor_inertia=0.1, coupling=[[1.0, 0.0], [1.0, 1.0]]
    )
    with pytest.raises(ep.InvalidArgument, match="coupled"):
        saturation_from(coupled, "urdf")
    pendulum = ep.load_arm(
        ep.example_robot_data_dir()
        / "double_pendulum_description/urdf/double_pendulum_continuous.urdf"
    )  # its URDF gives effort="0"
    robot = ep.ElasticJointRobot(pendulum, stiffness=100.0, motor_inertia=0.01)
    with pytest.raises(
        ep.InvalidArgument, match=r"joints \['joint1', 'joint2'\].*allows no torque"
    ):
        saturation_from(robot, "urdf")
    for bad in ("motor", True, -1.0, [1.0, 2.0, 3.0]):
        with pytest.raises(ep.InvalidArgument, match="`torque_limit`"):
            saturation_from(ep.load_robot("two_link"), bad)


def test_no_limit_and_a_number_keep_their_meaning() -> None:
    robot = ep.load_robot("two_link")
    assert saturation_from(robot, None) is None
    saturate = saturation_from(robot, 5.0)
    assert isinstance(saturate, Saturation) and saturate.speed is None
    x = np.zeros(robot.nx)
    x[robot.layout.motor_velocities] = 100.0  # far beyond any speed: a number clips torque only
    assert saturate(np.array([7.0, -3.0]), x).tolist() == [5.0, -3.0]
