"""Zollo's Cartesian compliance law (control/compliance.py, eqs. 6, 7, 26) and its steady
contact force (§4.3)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_state

import elastic_pin as ep
from elastic_pin import control

KP_ONLINE = [330, 330, 330, 12, 12, 12]
KD = [10, 10, 9, 3, 2.5, 2, 0.1, 0.1]


def test_laws_use_motor_measurements_only() -> None:
    robot = ep.load_robot("two_link")
    q_d = np.array([0.2, 0.9])
    law = control.CartesianCompliance(robot, robot.arm.tool_pose(q_d)[[0, 2]], 500.0, 2.0, q_d=q_d)
    x = random_state(robot, np.random.default_rng(2))
    m = robot.measure(x)
    assert m.q is None and m.dq is None
    u1 = law(0.0, m)
    # Changing the (unmeasured) link state does not change the command.
    y = x.copy()
    y[:4] += 0.1
    assert np.array_equal(law(0.0, robot.measure(y)), u1)


def test_online_law_is_eq_26_written_out() -> None:
    """u = Jᵀ(θ̃)K_P(x_d − x(θ̃)) − K_Dθ̇ + g(θ̃), each term from the arm's own methods."""
    robot = ep.load_robot("dexter")
    rng = np.random.default_rng(9)
    q_d = ep.robot_spec("dexter").start_configuration
    x_d = robot.arm.tool_pose(q_d) + np.r_[0.01, -0.02, 0.03, 0.02, -0.01, 0.03]
    KP = np.array(KP_ONLINE, dtype=float)
    for gravity in ("online", "constant"):
        law = control.CartesianCompliance(robot, x_d, KP, KD, q_d=q_d, gravity=gravity)
        x = random_state(robot, rng)
        _, _, theta, dtheta = robot.split(x)
        theta_t = theta - robot.arm.gravity(q_d) / robot.joint_stiffness  # eq. 7
        kin = robot.arm.tool_kinematics(theta_t)
        e = x_d - kin.pose
        g = robot.arm.gravity(theta_t) if gravity == "online" else robot.arm.gravity(q_d)
        expected = kin.analytic_jacobian.T @ (KP * e) - np.asarray(KD) * dtheta + g
        assert np.allclose(law(0.0, robot.measure(x)), expected, rtol=1e-12, atol=1e-10)


def test_coupled_robot_laws_map_through_the_coupling(rng) -> None:
    base = ep.load_robot("dexter")
    C = np.eye(8) + np.tril(rng.uniform(-0.3, 0.3, (8, 8)), -1)
    robot = ep.ElasticJointRobot(base.arm, base.joint_stiffness, base.motor_inertia, coupling=C)
    q_d = ep.robot_spec("dexter").start_configuration
    law = control.CartesianCompliance(robot, robot.arm.tool_pose(q_d), KP_ONLINE, KD, q_d=q_d)
    x = robot.rest_state(q_d)
    assert np.linalg.norm(robot.dynamics(x, law(0.0, robot.measure(x)))) < 1e-9
    # Power: the motor torque is Cᵀ of the joint-side torque.
    y = random_state(robot, rng)
    uncoupled = control.CartesianCompliance(base, robot.arm.tool_pose(q_d), KP_ONLINE, KD, q_d=q_d)
    _, _, theta, dtheta = robot.split(y)
    joint_meas = ep.Measurement(theta=C @ theta, dtheta=C @ dtheta)
    assert np.allclose(law(0.0, robot.measure(y)), C.T @ uncoupled(0.0, joint_meas), atol=1e-10)


def test_task_pose_is_the_arms_analytic_kinematics(rng) -> None:
    """One roll-pitch-yaw analytic Jacobian: the law's task rows are the arm's."""
    dexter = ep.load_robot("dexter")
    q_d = ep.robot_spec("dexter").start_configuration
    law = control.CartesianCompliance(
        dexter, dexter.arm.tool_pose(q_d)[[0, 2, 4]], 100.0, 1.0, q_d=q_d, task=(0, 2, 4)
    )
    q = q_d + rng.uniform(-0.2, 0.2, 8)
    kin = dexter.arm.tool_kinematics(q)
    x, J = law.task_pose(q)
    assert np.array_equal(x, kin.pose[[0, 2, 4]])
    assert np.array_equal(J, kin.analytic_jacobian[[0, 2, 4]])
    # Position components only: no angles, so pitch = ±π/2 is no singularity.
    planar = ep.load_robot("two_link")
    q_up = np.array([np.pi / 2, 0.0])  # the tool points straight up: pitch = ±π/2
    law = control.CartesianCompliance(
        planar, planar.arm.tool_pose(q_up)[[0, 2]], 100.0, 1.0, q_d=q_up
    )
    x, J = law.task_pose(q_up)
    assert np.allclose(x, planar.arm.tool_pose(q_up)[[0, 2]], rtol=0, atol=1e-15)
    assert np.allclose(J, planar.arm.geometric_jacobian(q_up)[[0, 2]], rtol=0, atol=1e-15)
    with pytest.raises(ep.InvalidArgument, match="pitch"):
        planar.arm.analytic_jacobian(q_up)


def test_compliance_rejects_bad_arguments() -> None:
    robot = ep.load_robot("two_link")
    with pytest.raises(ep.InvalidArgument, match="`gravity`"):
        control.CartesianCompliance(robot, [0.5, 0.3], 100.0, 1.0, gravity="none")
    with pytest.raises(ep.InvalidArgument, match="`K_P`"):
        control.CartesianCompliance(robot, [0.5, 0.3], [100.0, -1.0], 1.0)
    with pytest.raises(ep.InvalidArgument, match="`K_D`"):
        control.CartesianCompliance(robot, [0.5, 0.3], 100.0, np.ones((2, 2)))
    with pytest.raises(ep.InvalidArgument, match="`x_d`"):
        control.CartesianCompliance(robot, [0.5, 0.3, 0.1], 100.0, 1.0)
    with pytest.raises(ep.InvalidArgument, match="`task`"):
        control.CartesianCompliance(robot, [0.5, 0.3, 0.1], 100.0, 1.0, task=(0, 1, 2))
    with pytest.raises(ep.InvalidArgument, match="`t_end`"):
        control.CartesianCompliance(robot, lambda t: [0.5, 0.3], 100.0, 1.0)
    with pytest.raises(ep.ElasticPinError, match="did not converge"):
        control.CartesianCompliance(robot, [2.5, 0.0], 100.0, 1.0)  # beyond the 1 m reach


def test_orientation_error_is_wrapped_across_pi() -> None:
    """A target yaw of π − 0.01 seen from a yaw of −π + 0.01 is 0.02 rad away, not 2π − 0.02."""
    robot = ep.load_robot("dexter")
    q = ep.robot_spec("dexter").start_configuration.copy()
    pose = robot.arm.tool_pose(q)
    near = pose.copy()
    near[5] += 0.02
    law_near = control.CartesianCompliance(robot, near, KP_ONLINE, KD, q_d=q, gravity="constant")
    # The same target written with yaw shifted by 2π must give the same torque.
    far = near.copy()
    far[5] += 2 * np.pi if far[5] < 0 else -2 * np.pi
    law_far = control.CartesianCompliance(robot, far, KP_ONLINE, KD, q_d=q, gravity="constant")
    m = robot.measure(robot.rest_state(q))
    assert np.allclose(law_far(0.0, m), law_near(0.0, m), rtol=1e-12, atol=1e-12)
    assert np.linalg.norm(law_near(0.0, m) - robot.rest_torque(q)) > 0.01


# -- force accommodation (§4.3) ----------------------------------------------------------------
def steady_contact(KP: float, stiffness: float) -> tuple[float, float, float, float]:
    """The two-link tool pushed along +x into a wall; returns (x, f, x_e, x_d) at rest."""
    base = ep.load_robot("two_link")
    robot = ep.ElasticJointRobot(base.arm, stiffness, base.motor_inertia, 0.5, 0.1)
    q_d = np.array([-0.37, 1.67])
    x_free = robot.arm.tool_pose(q_d)[[0, 2]]
    x_e = x_free[0] - 0.02  # the wall stands 2 cm before the desired position
    x_d = x_free
    Ke = 2e4
    wall = ep.ElasticWall([x_e, 0.0, 0.0], [-1.0, 0.0, 0.0], stiffness=Ke, damping=100.0)
    law = control.CartesianCompliance(robot, x_d, [KP, KP], [5.0, 5.0], q_d=q_d)
    x0 = robot.rest_state(q_d + np.array([0.1, -0.2]))
    res = ep.simulate(robot, law, x0, t_final=4.0, environment=wall)
    assert np.max(np.abs(res.dq[-50:])) < 1e-6  # at rest
    return float(res.tool_pose[-1][0]), float(-res.contact_force[-1][0]), x_e, float(x_d[0])


def test_force_accommodation_balance_and_lower_gain_lower_force() -> None:
    Ke = 2e4
    # With stiff joints θ̃ ≈ q to ~K⁻¹·|torque| ≈ 1e-4 rad, the paper's approximation
    # g(θ̃) ≈ g(q), J(θ̃) ≈ J(q), x(θ̃) ≈ x is good to ~1e-4 m, i.e. ~K_P·1e-4 N.
    forces = {}
    for KP in (1000.0, 300.0):
        x, f, x_e, x_d = steady_contact(KP, stiffness=2e5)
        assert f == pytest.approx(Ke * (x - x_e), rel=1e-6)  # the wall's own law
        balance = Ke * (x_e - x) + KP * (x_d - x)  # Zollo's K_e(x_e − x) + K_P(x_d − x) ≈ 0
        assert abs(balance) < 0.02 * KP * (x_d - x_e) + KP * 2e-4
        forces[KP] = f
    assert forces[300.0] < forces[1000.0]
    # With the shipped (soft) joints the balance still holds within the paper's approximation,
    # whose error is of the order of the joint deflection K⁻¹g ≈ 0.02 rad times |J| ≈ 0.5 m.
    x, f, x_e, x_d = steady_contact(1000.0, stiffness=np.array([500.0, 300.0]))
    assert abs(Ke * (x_e - x) + 1000.0 * (x_d - x)) < 1000.0 * 0.01
