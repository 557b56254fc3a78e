"""Gravity compensation shared by the regulation laws (Zollo eqs. 6, 7, 11, 26, 30)."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import control


def laws(robot: ep.ElasticJointRobot, q_d: np.ndarray):
    x_d = robot.arm.tool_pose(q_d)
    task = control.default_task(robot.arm)
    m = len(task)
    for gravity in ("constant", "online", "static"):
        yield control.CartesianCompliance(
            robot,
            x_d[list(task)],
            np.full(m, 300.0),
            np.full(robot.n, 2.0),
            q_d=q_d,
            gravity=gravity,
        )
        yield control.JointPD(
            robot, q_d, np.full(robot.n, 50.0), np.full(robot.n, 2.0), gravity=gravity
        )


@pytest.mark.parametrize("name", ["two_link", "dexter"])
def test_desired_configuration_is_closed_loop_equilibrium(name: str) -> None:
    """Eqs. 11 and 30: (q_d, θ_d = q_d + K⁻¹g(q_d)) is an equilibrium of every law."""
    robot = ep.load_robot(name)
    rng = np.random.default_rng(5)
    q_d = robot.arm.random_configuration(rng) * 0.5
    for law in laws(robot, q_d):
        x = robot.rest_state(q_d)
        assert np.allclose(x[2 * robot.n : 3 * robot.n], law.theta_d, rtol=0, atol=1e-15)
        u = law(0.0, robot.measure(x))
        # Residual O(K·eps) on Dexter's stiff joints, see test_rest_state_is_equilibrium.
        assert np.linalg.norm(robot.dynamics(x, u)) < 1e-9, law
