"""The public names DESIGN.md fixes exist with their documented signatures and meanings."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import control


def parameters(fn) -> list[str]:
    return list(inspect.signature(fn).parameters)


def test_fixed_names_and_signatures() -> None:
    arm = ep.load_arm("two_link")
    assert arm.model.nv == arm.nv == 2
    assert parameters(ep.ElasticJointRobot)[:6] == [
        "arm",
        "stiffness",
        "motor_inertia",
        "motor_damping",
        "link_damping",
        "coupling",
    ]
    assert parameters(ep.AntagonisticRobot)[:7] == [
        "arm",
        "spring",
        "motor_radius",
        "joint_radius",
        "motor_inertia",
        "motor_damping",
        "link_damping",
    ]
    assert parameters(ep.simulate)[:6] == [
        "robot",
        "controller",
        "x0",
        "t_final",
        "dt_control",
        "environment",
    ]
    assert inspect.signature(ep.simulate).parameters["dt_control"].default == 1e-3
    assert parameters(ep.ExponentialSpring)[:2] == ["k", "b"]
    assert parameters(ep.QuadraticSpring)[:3] == ["k2", "k1", "k0"]
    assert parameters(ep.SinhSpring)[:2] == ["k", "a"]
    assert parameters(control.CartesianCompliance)[:6] == [
        "robot",
        "x_d",
        "K_P",
        "K_D",
        "q_d",
        "gravity",
    ]
    assert parameters(control.FeedbackLinearization)[:3] == [
        "robot",
        "position_reference",
        "stiffness_reference",
    ]


def test_the_design_example_runs() -> None:
    robot = ep.load_robot("dexter")
    assert robot.arm.nv == 8
    q = ep.robot_spec("dexter").start_configuration
    x = robot.state(q, np.zeros(8), q, np.zeros(8))
    q2, _, theta, _ = robot.split(x)
    assert np.array_equal(q2, q) and np.array_equal(theta, q)
    dx = robot.dynamics(x, np.zeros(8))
    assert dx.shape == (32,)
    assert np.isfinite(robot.energy(x))
    x0 = robot.rest_state(q)
    res = ep.simulate(robot, None, x0, t_final=0.01, dt_control=1e-3, environment=None)
    for name in ("time", "x", "u", "q", "theta", "tool_pose", "contact_force"):
        assert len(getattr(res, name)) == 11, name
    vsa = ep.load_robot("two_link_vsa")
    assert isinstance(vsa, ep.AntagonisticRobot)
    x_vsa = vsa.rest_state([-1.0, 0.5], [20.0, 10.0])
    assert np.allclose(vsa.stiffness(x_vsa), [20.0, 10.0], rtol=1e-9)
    assert issubclass(ep.InvalidArgument, ep.ElasticPinError)
    assert issubclass(ep.InvalidArgument, ValueError)


def lifecycle_objects() -> dict[str, object]:
    robot = ep.load_robot("two_link")
    vsa = ep.load_robot("two_link_vsa")
    q_d = np.array([0.3, 0.6])
    return {
        "CartesianCompliance": control.CartesianCompliance(
            robot, robot.arm.tool_pose(q_d)[[0, 2]], 100.0, 1.0, q_d=q_d
        ),
        "JointPD": control.JointPD(robot, q_d, 50.0, 1.0, gravity="static"),
        "FeedbackLinearization": control.FeedbackLinearization(vsa, [0.1, 0.2], [20.0, 10.0]),
        "FilteredSensors": control.FilteredSensors(vsa, 1e-3, 200.0),
    }


@pytest.mark.parametrize(
    "name",
    [
        "CartesianCompliance",
        "JointPD",
        "FeedbackLinearization",
        "FilteredSensors",
    ],
)
def test_controllers_and_sensor_models_have_a_reset(name: str) -> None:
    """The simulator's lifecycle protocols: a call and a no-argument reset()."""
    obj = lifecycle_objects()[name]
    protocol = ep.simulation.SensorModel if name == "FilteredSensors" else ep.simulation.Controller
    assert isinstance(obj, protocol)
    assert not inspect.signature(obj.reset).parameters  # type: ignore[attr-defined]
    obj.reset()  # type: ignore[attr-defined]
