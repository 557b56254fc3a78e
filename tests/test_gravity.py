"""Gravity compensation shared by the regulation laws (Zollo eqs. 6, 7, 11, 26, 30)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_state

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


# Torques of both laws at one random state, recorded before the gravity terms moved into
# GravityCompensation (rtol 1e-12: the same operations in the same order).
BEFORE = {
    ("two_link", "constant"): (
        [-4.505711013983595, 126.77365018825355],
        [-86.91920929128985, 149.2339921101125],
    ),
    ("two_link", "online"): (
        [-3.1201080928668423, 124.09917234622914],
        [-85.53360637017309, 146.5595142680881],
    ),
    ("two_link", "static"): (
        [-3.093127354697052, 124.10981357997252],
        [-85.5066256320033, 146.5701555018315],
    ),
    ("dexter", "constant"): (
        [
            -179.1169855047205,
            -39.59901529072424,
            -302.40295713178966,
            -239.5733160579159,
            -308.1130888053693,
            -433.71311570912343,
            -274.8573325128621,
            197.80266709835252,
        ],
        [
            -182.05831489908223,
            -25.536570271762187,
            47.82565357999584,
            -59.136572287630244,
            -101.89249225954552,
            106.04221283278736,
            26.008112043888875,
            -135.85999766546726,
        ],
    ),
    ("dexter", "online"): (
        [
            -179.1169855047205,
            -39.182709543349524,
            -305.3761542950715,
            -242.59997137274266,
            -309.309922531208,
            -431.28378195470833,
            -274.4459129126704,
            197.80266709835252,
        ],
        [
            -182.05831489908223,
            -25.120264524387476,
            44.85245641671399,
            -62.16322760245699,
            -103.08932598538425,
            108.47154658720244,
            26.41953164408058,
            -135.85999766546726,
        ],
    ),
    ("dexter", "static"): (
        [
            -179.1169855047205,
            -39.17846235236409,
            -305.3747044716735,
            -242.59134846362275,
            -309.31220089637094,
            -431.28195559381044,
            -274.44503407827284,
            197.80266709835252,
        ],
        [
            -182.05831489908223,
            -25.11601733340204,
            44.85390624011199,
            -62.154604693337106,
            -103.09160435054721,
            108.47337294810035,
            26.420410478478136,
            -135.85999766546726,
        ],
    ),
}


@pytest.mark.parametrize(("name", "gravity"), list(BEFORE))
def test_shared_gravity_strategy_gives_the_torques_of_before(name: str, gravity: str) -> None:
    robot = ep.load_robot(name)
    rng = np.random.default_rng(11)
    q_d = robot.arm.random_configuration(rng) * 0.5
    x = random_state(robot, rng)
    m = robot.measure(x)
    task = list(control.default_task(robot.arm))
    cartesian = control.CartesianCompliance(
        robot,
        robot.arm.tool_pose(q_d)[task],
        np.full(len(task), 300.0),
        np.full(robot.n, 2.0),
        q_d=q_d,
        gravity=gravity,
    )
    joint = control.JointPD(
        robot, q_d, np.full(robot.n, 50.0), np.full(robot.n, 2.0), gravity=gravity
    )
    expected_cartesian, expected_joint = BEFORE[(name, gravity)]
    assert np.allclose(cartesian(0.0, m), expected_cartesian, rtol=1e-12, atol=1e-12)
    assert np.allclose(joint(0.0, m), expected_joint, rtol=1e-12, atol=1e-12)
    # Both laws hold one GravityCompensation of the same mode and the same θ_d.
    for law in (cartesian, joint):
        assert isinstance(law.compensation, control.GravityCompensation)
        assert law.compensation.mode == law.gravity == gravity
        assert np.array_equal(law.theta_d, cartesian.theta_d)
        assert np.array_equal(law.g_d, robot.arm.gravity(q_d))


def test_gravity_compensation_modes_are_eqs_6_26_and_the_static_estimate(rng) -> None:
    robot = ep.load_robot("dexter")
    q_d = ep.robot_spec("dexter").start_configuration
    K = robot.joint_stiffness
    theta = robot.split(random_state(robot, rng))[2]
    theta_t = theta - robot.arm.gravity(q_d) / K  # eq. 7
    expected = {
        "constant": robot.arm.gravity(q_d),  # eq. 6
        "online": robot.arm.gravity(theta_t),  # eq. 26
        "static": robot.arm.gravity(robot.rest_link_position(theta)),  # q̄ + K⁻¹g(q̄) = θ
    }
    for mode, g in expected.items():
        comp = control.GravityCompensation(robot, q_d, mode)
        assert np.array_equal(comp.gravity_biased_motor_position(theta), theta_t)
        assert np.allclose(comp.theta_d, q_d + robot.arm.gravity(q_d) / K, rtol=1e-15)
        assert np.allclose(comp.torque(theta, theta_t), g, rtol=1e-9, atol=1e-9), mode
    with pytest.raises(ep.InvalidArgument, match="`gravity`"):
        control.GravityCompensation(robot, q_d, "none")
    with pytest.raises(ep.InvalidArgument, match="`q_d`"):
        control.GravityCompensation(robot, q_d[:3], "online")


def test_reset_forgets_the_warm_start_of_the_static_estimate(rng) -> None:
    robot = ep.load_robot("two_link")
    comp = control.GravityCompensation(robot, [0.3, 0.6], "static")
    fresh = control.GravityCompensation(robot, [0.3, 0.6], "static")
    first = robot.split(random_state(robot, rng))[2]
    other = robot.split(random_state(robot, rng))[2]
    comp.torque(other, comp.gravity_biased_motor_position(other))
    comp.reset()
    after_reset = comp.torque(first, comp.gravity_biased_motor_position(first))
    assert np.array_equal(
        after_reset, fresh.torque(first, fresh.gravity_biased_motor_position(first))
    )
