"""Zollo's compliance laws, the joint-space laws, inverse kinematics and the quintic path."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_state

import elastic_pin as ep
from elastic_pin import control

XD_DEXTER = np.array([0.75, -0.06, 0.35, 0.0, -np.pi / 4, 0.0])
KP_ONLINE = [330, 330, 330, 12, 12, 12]
KD = [10, 10, 9, 3, 2.5, 2, 0.1, 0.1]


@pytest.fixture(scope="module")
def dexter() -> ep.ElasticJointRobot:
    robot = ep.load_robot("dexter")
    assert isinstance(robot, ep.ElasticJointRobot)
    return robot


@pytest.fixture(scope="module")
def dexter_q_d(dexter) -> np.ndarray:
    q0 = ep.robot_spec("dexter").start_configuration
    path = control.QuinticLine(dexter.arm.tool_pose(q0), XD_DEXTER, 10.0)
    return control.track_path(dexter.arm, path, np.linspace(0, 10, 101), q0)[-1]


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
    assert isinstance(robot, ep.ElasticJointRobot)
    rng = np.random.default_rng(5)
    q_d = robot.arm.random_configuration(rng) * 0.5
    for law in laws(robot, q_d):
        x = robot.rest_state(q_d)
        assert np.allclose(x[2 * robot.n : 3 * robot.n], law.theta_d, rtol=0, atol=1e-15)
        u = law(0.0, robot.measure(x))
        # Residual O(K·eps) on Dexter's stiff joints, see test_rest_state_is_equilibrium.
        assert np.linalg.norm(robot.dynamics(x, u)) < 1e-9, law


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
    with pytest.raises(ep.InvalidArgument, match="`robot`"):
        control.JointPD("two_link", [0.0, 0.0], 1.0, 1.0)  # type: ignore[arg-type]


# -- inverse kinematics and path ---------------------------------------------------------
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


def test_quintic_line_boundary_conditions() -> None:
    a, b = np.zeros(6), np.arange(6.0)
    path = control.QuinticLine(a, b, duration=2.0, t_start=1.0)
    for t in (0.0, 1.0):
        assert np.array_equal(path(t), a)
        assert np.array_equal(path.velocity(t), np.zeros(6))
        assert np.array_equal(path.acceleration(t), np.zeros(6))
    for t in (3.0, 5.0):
        assert np.allclose(path(t), b, atol=0)
        assert np.allclose(path.velocity(t), 0.0, atol=0)
        assert np.allclose(path.acceleration(t), 0.0, atol=1e-15)
    assert np.allclose(path(2.0), 0.5 * b)  # symmetric law: half way at half time
    h = 1e-5
    for t in (1.3, 2.0, 2.7):  # derivatives against central differences
        assert np.allclose(path.velocity(t), (path(t + h) - path(t - h)) / (2 * h), atol=1e-8)
        acc = (path.velocity(t + h) - path.velocity(t - h)) / (2 * h)
        assert np.allclose(path.acceleration(t), acc, atol=1e-7)


def test_orientation_error_is_wrapped_across_pi() -> None:
    """A target yaw of π − 0.01 seen from a yaw of −π + 0.01 is 0.02 rad away, not 2π − 0.02."""
    robot = ep.load_robot("dexter")
    assert isinstance(robot, ep.ElasticJointRobot)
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
