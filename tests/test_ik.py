"""Pseudo-inverse inverse kinematics and path tracking (control/ik.py, Zollo §5)."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import control

XD_DEXTER = np.array([0.75, -0.06, 0.35, 0.0, -np.pi / 4, 0.0])


@pytest.fixture(scope="module")
def dexter() -> ep.ElasticJointRobot:
    return ep.load_robot("dexter")


@pytest.fixture(scope="module")
def dexter_q_d(dexter) -> np.ndarray:
    q0 = ep.robot_spec("dexter").start_configuration
    path = control.QuinticLine(dexter.arm.tool_pose(q0), XD_DEXTER, 10.0)
    return control.track_path(dexter.arm, path, np.linspace(0, 10, 101), q0)[-1]


def test_dexter_reaches_zollo_pose_along_the_line(dexter, dexter_q_d) -> None:
    q0 = ep.robot_spec("dexter").start_configuration
    start = dexter.arm.tool_pose(q0)
    assert np.allclose(start[:3], [0.65, 0.45, 0.0], atol=1e-3)  # Zollo §5 x_0
    path = control.QuinticLine(start, XD_DEXTER, 10.0)
    qs = control.track_path(dexter.arm, path, np.linspace(0, 10, 101), q0)
    for t, q in zip(np.linspace(0, 10, 101), qs, strict=True):
        e = control.task_error(path(t), dexter.arm.tool_pose(q), (0, 1, 2, 3, 4, 5))
        assert np.max(np.abs(e)) < 1e-9
        sv = np.linalg.svd(dexter.arm.geometric_jacobian(q), compute_uv=False)
        assert sv[-1] > 0.1  # well away from singularities all along
        assert np.all(q > dexter.arm.lower_limits + 0.3)
        assert np.all(q < dexter.arm.upper_limits - 0.3)
    assert np.allclose(qs[-1], dexter_q_d)


def test_solve_ik_null_space_keeps_redundant_solution_near_rest(dexter) -> None:
    q0 = ep.robot_spec("dexter").start_configuration
    res = control.solve_ik(dexter.arm, dexter.arm.tool_pose(q0), q0 + 0.05)
    # The start pose is reached, and the self-motion is resolved towards q_rest = q_start.
    assert res.error < 1e-10
    J = dexter.arm.analytic_jacobian(res.q)
    N = np.eye(8) - np.linalg.pinv(J) @ J
    assert np.linalg.norm(N @ (q0 + 0.05 - res.q)) < 1e-9
