"""The bundled ``dexter_cable``: Dexter of Zollo et al. 2005 §5 with cable coupling and friction.

It shares ``dexter``'s URDF and parameters but for the coupling C = N_p⁻¹ of the elbow and wrist
cables and the gearbox friction of the trunk (the cable joints have none);
``dexter`` itself stays uncoupled and frictionless (the benchmarks use it).
"""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import analysis, control


def robots() -> tuple[ep.ElasticJointRobot, ep.ElasticJointRobot]:
    cable, plain = ep.load_robot("dexter_cable"), ep.load_robot("dexter")
    assert isinstance(cable, ep.ElasticJointRobot) and isinstance(plain, ep.ElasticJointRobot)
    return cable, plain


def test_same_arm_and_drives_as_dexter() -> None:
    cable, plain = robots()
    spec_c, spec_p = ep.robot_spec("dexter_cable"), ep.robot_spec("dexter")
    assert spec_c.urdf == spec_p.urdf
    assert np.array_equal(spec_c.start_configuration, spec_p.start_configuration)
    for key in ("joint_stiffness", "motor_inertia", "motor_damping", "link_damping"):
        assert np.array_equal(getattr(cable, key), getattr(plain, key)), key
    assert np.array_equal(cable.motor_torque_limit, plain.motor_torque_limit)
    assert np.array_equal(cable.motor_speed_limit, plain.motor_speed_limit)
    model_c, model_p = cable.arm.model, plain.arm.model
    assert np.array_equal(model_c.lowerPositionLimit, model_p.lowerPositionLimit)
    assert np.array_equal(model_c.upperPositionLimit, model_p.upperPositionLimit)
    assert np.all(model_c.upperPositionLimit - model_c.lowerPositionLimit > 1.9)
    # dexter is left as it was: no coupling, zero friction.
    assert plain.coupling is None
    for friction in (plain.joint_friction, plain.motor_friction):
        assert friction is None or not np.any(friction.static)


def test_coupling_is_the_inverse_of_the_pulley_matrix() -> None:
    cable, _ = robots()
    assert cable.coupling is not None
    N_p = np.linalg.inv(cable.coupling)
    expected = np.eye(8)
    # Idler over joint i turning joint k (1-based in the file's reason): radius ratios.
    expected[5, 3], expected[6, 3], expected[6, 5], expected[7, 6] = 0.6, 0.75, 0.75, 0.5
    # The decimals in the file are the exact inverse (products of the ratios): 1 ulp.
    assert np.allclose(N_p, expected, rtol=0.0, atol=1e-15)
    # Only the elbow and wrist joints (6, 7, 8) are coupled; the trunk and shoulder are not.
    off = cable.coupling - np.eye(8)
    assert not off[:5].any() and off[5:, [3, 5, 6]].any()


def test_rest_state_and_gravity_torques_go_through_the_coupling() -> None:
    cable, plain = robots()
    q = ep.robot_spec("dexter").start_configuration
    x_c, x_p = cable.rest_state(q), plain.rest_state(q)
    theta_c, theta_p = x_c[16:24], x_p[16:24]
    # Same joint-side motor position Cθ = q + K⁻¹g(q); the motors themselves differ.
    assert np.allclose(cable.motor_to_joint(theta_c), theta_p, rtol=0.0, atol=1e-13)
    assert np.abs(theta_c - theta_p).max() > 0.1
    # At rest the motors hold Cᵀ g(q) (power consistency): no acceleration.
    g = cable.arm.gravity(q)
    u = cable.coupling.T @ g
    assert np.abs(cable.dynamics(x_c, u)).max() < 1e-9


def test_friction_is_the_trunk_gearbox_s() -> None:
    cable, _ = robots()
    friction = cable.motor_friction
    assert friction is not None
    static = np.broadcast_to(friction.static, (8,))
    coulomb = np.broadcast_to(friction.coulomb, (8,))
    assert np.all(static >= coulomb)
    # Trunk motor and gearbox at no load: 2 N m Coulomb (6 % of the 31.5 N m continuous
    # torque), 2.8 N m breakaway; none on the cable joints (eq. 26 reaches its goal).
    assert np.array_equal(coulomb[:2], [2.0, 2.0]) and np.array_equal(static[:2], [2.8, 2.8])
    assert not static[2:].any() and not coulomb[2:].any()


def test_constant_compensation_self_motion_is_unstable_on_the_smooth_model() -> None:
    """The smooth model (no friction) keeps the eq. 6 instability: the coupling only changes the
    motor inertia seen in joint coordinates, not the equilibrium's stiffness."""
    cable, _ = robots()
    q0 = ep.robot_spec("dexter_cable").start_configuration
    x0 = cable.arm.tool_pose(q0)
    goal = x0 + 0.02 * (np.array([0.75, -0.06, 0.35, 0.0, -np.pi / 4, 0.0]) - x0)
    q_d = control.track_path(
        cable.arm, control.QuinticLine(x0, goal, 10.0), np.linspace(0, 10, 21), q0
    )[-1]
    kd = [10.0, 10.0, 9.0, 3.0, 2.5, 2.0, 0.1, 0.1]
    real = {}
    for gravity, kp in (("constant", 120.0), ("online", 330.0)):
        law = control.CartesianCompliance(
            cable, goal, [kp] * 3 + [12.0] * 3, kd, q_d=q_d, gravity=gravity
        )
        eig = analysis.closed_loop_eigenvalues(cable, law, cable.rest_state(q_d))
        real[gravity] = float(eig.real.max())
    # Measured 0.823 s⁻¹ (dexter: 0.830); on-line 6e-4 s⁻¹ (a near-neutral self-motion).
    assert real["constant"] == pytest.approx(0.823, abs=0.005)
    assert abs(real["online"]) < 2e-3
