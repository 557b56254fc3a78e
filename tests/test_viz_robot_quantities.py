"""The model quantities drawn by the viewer and the plots: the contract first, then fallbacks."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin.viz import robot_quantities as RQ  # noqa: N812


def test_the_quantities_and_the_plots_need_no_meshcat(tmp_path: Path) -> None:
    """The plots of an antagonistic robot's motor side compute q̄ without loading the viewer."""
    code = (
        "import sys\n"
        "import elastic_pin as ep, elastic_pin.viz, elastic_pin.viz.robot_quantities\n"
        "from elastic_pin import plots\n"
        "robot = ep.load_robot('two_link_vsa')\n"
        "x0 = robot.rest_state([0.3, 0.5], [20.0, 10.0])\n"
        "res = ep.simulate(robot, None, x0, t_final=0.02, dt_control=1e-2)\n"
        "assert plots.motor_side_positions(res).shape == (3, 2)\n"
        "assert plots.stiffness_history(res).shape == (3, 2)\n"
        "assert 'meshcat' not in sys.modules, 'meshcat imported'\n"
    )
    # Outside the checkout, whose elastic_pin/ folder would shadow the installed package.
    subprocess.run([sys.executable, "-c", code], cwd=tmp_path, check=True)


def test_ghost_uses_joint_side_motor_positions_with_coupling(
    two_link_robot: ep.ElasticJointRobot,
) -> None:
    C = np.array([[1.0, 0.0], [0.5, 1.0]])
    coupled = ep.ElasticJointRobot(
        two_link_robot.arm, stiffness=400.0, motor_inertia=0.1, coupling=C
    )
    theta = np.array([0.2, 0.3])
    x = coupled.state(np.zeros(2), theta=theta)
    assert np.allclose(RQ.motor_side_configuration(coupled, x), C @ theta)


def test_antagonistic_ghost_is_the_zero_torque_position(
    two_link_vsa: ep.AntagonisticRobot,
) -> None:
    q = np.array([0.3, 0.5])
    x = two_link_vsa.rest_state(q, [20.0, 10.0])
    q_bar = RQ.motor_side_configuration(two_link_vsa, x)
    _, _, alpha, _, beta, _ = two_link_vsa.split(x)
    # Exponential elements: φ = r_j k (e^{bε_α} − e^{bε_β}) vanishes at ε_α = ε_β, that is
    # r_m α + r_j q̄ = r_m β − r_j q̄ (Palli eqs. 37-39, 47).
    closed_form = two_link_vsa.motor_radius * (beta - alpha) / (2.0 * two_link_vsa.joint_radius)
    assert np.allclose(q_bar, closed_form, atol=1e-9)
    z = x.copy()
    z[:2] = q_bar
    assert np.allclose(two_link_vsa.joint_torque(z), 0.0, atol=1e-8)
    # At rest the springs carry gravity, so the commanded position differs from q.
    assert np.all(np.abs(q_bar - q) > 1e-3)


def test_they_are_the_model_contract_and_return_fresh_arrays(
    two_link_robot: ep.ElasticJointRobot, two_link_vsa: ep.AntagonisticRobot
) -> None:
    x_elastic = two_link_robot.state([0.1, -0.2], theta=[0.3, 0.4])
    x_vsa = two_link_vsa.rest_state([0.3, 0.5], [20.0, 10.0])
    for robot, x in ((two_link_robot, x_elastic), (two_link_vsa, x_vsa)):
        q_bar = RQ.motor_side_configuration(robot, x)
        S = RQ.joint_stiffness(robot, x)
        assert np.array_equal(q_bar, robot.commanded_link_position(x))
        assert np.array_equal(S, robot.stiffness(x))
        assert q_bar.shape == S.shape == (robot.n,)
    K = two_link_robot.joint_stiffness.copy()
    RQ.joint_stiffness(two_link_robot, x_elastic)[:] = 0.0
    assert np.array_equal(two_link_robot.joint_stiffness, K)  # the robot's K is not handed out
    assert np.allclose(RQ.joint_stiffness(two_link_vsa, x_vsa), [20.0, 10.0], rtol=1e-9)
    with pytest.raises(ep.InvalidArgument, match="`x`"):
        RQ.motor_side_configuration(two_link_vsa, x_elastic)


def test_only_state_dependent_stiffness_counts_as_variable(
    two_link_robot: ep.ElasticJointRobot, two_link_vsa: ep.AntagonisticRobot
) -> None:
    assert RQ.has_variable_stiffness(two_link_vsa)
    assert not RQ.has_variable_stiffness(two_link_robot)  # constant K
    assert not RQ.has_variable_stiffness(two_link_vsa.arm)  # a rigid arm
