"""The joint-space PD laws with gravity compensation (control/joint_pd.py)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_state

import elastic_pin as ep
from elastic_pin import control


def test_static_estimate_law_uses_rest_link_position() -> None:
    robot = ep.load_robot("two_link")
    q_d = np.array([0.3, 0.6])
    law = control.JointPD(robot, q_d, 80.0, 2.0, gravity="static")
    x = random_state(robot, np.random.default_rng(3))
    _, _, theta, dtheta = robot.split(x)
    q_bar = robot.rest_link_position(theta)
    theta_t = theta - robot.arm.gravity(q_d) / robot.joint_stiffness
    expected = 80.0 * (q_d - theta_t) - 2.0 * dtheta + robot.arm.gravity(q_bar)
    assert np.allclose(law(0.0, robot.measure(x)), expected, rtol=1e-9, atol=1e-9)


def test_joint_pd_rejects_a_robot_that_is_not_elastic() -> None:
    with pytest.raises(ep.InvalidArgument, match="`robot`"):
        control.JointPD("two_link", [0.0, 0.0], 1.0, 1.0)  # type: ignore[arg-type]


def test_joint_pd_task_is_the_identity_map() -> None:
    """The joint law is the Cartesian one with x(q) = q: e = q_d − q, J = I."""
    robot = ep.load_robot("two_link")
    law = control.JointPD(robot, [0.3, 0.6], [80.0, 40.0], 2.0, gravity="online")
    e, J = law.task_error(0.0, np.array([0.1, 0.1]))
    assert np.allclose(e, [0.2, 0.5], rtol=0, atol=1e-15) and np.array_equal(J, np.eye(2))
    x = random_state(robot, np.random.default_rng(4))
    _, _, theta, dtheta = robot.split(x)
    theta_t = law.gravity_biased_motor_position(theta)
    e, _ = law.task_error(0.0, theta_t)
    expected = law.K_P @ e - law.K_D @ dtheta + law.gravity_compensation(theta, theta_t)
    assert np.allclose(law(0.0, robot.measure(x)), expected, rtol=1e-14, atol=1e-12)
