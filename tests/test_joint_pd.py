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
