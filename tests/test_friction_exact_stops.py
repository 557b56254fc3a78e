"""Exact joint stops in the stick-slip stepper (robots with dry friction): no penetration,
impacts that never add energy, rest exactly on the stop, release where the pull exceeds the
static friction, batches (elastic_pin.simulation.friction.stick_slip_stops)."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin.simulation.friction.friction_stepper import friction_stepper
from elastic_pin.simulation.hybrid.exact_stops import ExactStops
from elastic_pin.simulation.stepping.integrators import Plant

G_TORQUE = 9.81 * 0.25  # m g l_c of the one-link pendulum [N·m]
Q_LO = -0.5  # the lower limit of the limited pendulum [rad]
F_S = 0.5  # its joint's static friction [N·m]
#: The exact stops' position bound [rad].
EXACT = 1e-9


def friction_pendulum(arm: ep.Arm, stiffness: float = 1e-6) -> ep.ElasticJointRobot:
    """The limited pendulum with dry joint friction (on a spring too soft to matter by default)."""
    friction = ep.Friction(coulomb=0.3, static=F_S, stribeck_velocity=0.05)
    return ep.ElasticJointRobot(
        arm, stiffness=stiffness, motor_inertia=0.05, joint_friction=friction
    )


def beyond(robot: ep.ActuatedRobot, q: np.ndarray) -> float:
    """The largest distance of the sampled link positions past a limit [rad] (≤ 0 inside)."""
    lo, hi = robot.arm.lower_limits, robot.arm.upper_limits
    return float(np.max(np.maximum(q - hi, lo - q)))


def impacts_of(robot: ep.ActuatedRobot, x0: np.ndarray, stops: ep.JointStops, n: int) -> list:
    """The impact log of the stick-slip stepper run for ``n`` periods of 1 ms at zero torque."""
    exact = ExactStops(robot, stops.restitution, stops.rest_velocity)
    advance, _, _ = friction_stepper(ep.RK4(), Plant(robot, x0, 1e-3, None), None, exact)
    x, w = x0, robot.input_term(np.zeros(robot.nu))
    for k in range(n):
        x = advance(x, w, k * 1e-3)
        assert beyond(robot, x[None, : robot.n]) <= EXACT
    return exact.impacts


def test_a_pendulum_with_friction_falls_onto_its_stop_and_rests_on_it(limited_arm) -> None:
    """From q = 0 the link falls onto its lower stop (a plastic impact, the default) and rests
    exactly on it (the stop pushes against gravity): never beyond it, and q = −0.5, q̇ = 0,
    at_joint_limit = −1 at the last samples; before the fall nothing touches."""
    robot = friction_pendulum(limited_arm)
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    for method in ("rk4", "adaptive"):
        run = ep.simulate(robot, None, x0, 1.0, method=method)
        assert beyond(robot, run.q) <= EXACT
        assert np.all(run.q[-100:, 0] == Q_LO) and np.all(run.dq[-100:, 0] == 0.0)
        assert np.all(run.at_joint_limit[-100:, 0] == -1)
        assert not run.at_joint_limit[:100].any()


@pytest.mark.parametrize("e", [0.0, 0.5])
def test_impacts_with_friction_never_add_energy(limited_arm, e) -> None:
    """Every impact keeps at most the kinetic energy it met (plastic: 0 of the stopped part;
    e = 0.5: e² = 0.25 of it); with e = 0.5 the link bounces finitely often (the rest velocity
    ends it), then rests exactly on its stop."""
    robot = friction_pendulum(limited_arm)
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    impacts = impacts_of(robot, x0, ep.JointStops(restitution=e), 3000)
    assert impacts and all(i.energy_after <= i.energy_before for i in impacts)
    bounces = [i for i in impacts if i.restitution > 0.0]
    if e == 0.0:
        assert len(impacts) == 1 and impacts[0].energy_after == 0.0
    else:
        assert 2 <= len(bounces) < 20 and impacts[-1].restitution == 0.0
        for i in bounces:
            assert i.energy_after == pytest.approx(0.25 * i.energy_before, rel=1e-12)
    run = ep.simulate(robot, None, x0, 3.0, joint_limits=ep.JointStops(restitution=e))
    assert beyond(robot, run.q) <= EXACT
    assert run.q[-1, 0] == Q_LO and run.dq[-1, 0] == 0.0


@pytest.mark.parametrize("joint_static", [F_S, 0.0])
def test_the_stop_releases_where_the_pull_exceeds_the_static_friction(
    limited_arm, joint_static
) -> None:
    """The link rests on its lower stop, its spring (K = 50) relaxed; a constant motor torque
    u = 2 winds the spring, θ(t) − q_lo = (u'/K)(1 − cos ωt), ω = √(K/B), while the link rests
    (u' = u less the motor's Coulomb friction, 0.1, in the case of a joint without friction).
    The stop with the joint's friction holds while σλ = K(θ − q_lo) − G cos(q_lo) ≤ F_s, and
    the link leaves at t* = acos(1 − (G cos q_lo + F_s)/u')/ω: 60.2 ms with F_s = 0.5, 53.9 ms
    for a joint without dry friction (F_s = 0). The release is located inside a step, so the
    samples bracket t*: exactly on the stop at every sample before it, off it at every sample
    of the next 20 ms; t* lies 0.1-0.2 ms from the nearest sample and the RK4 error of θ moves
    the crossing by ~1e-7 s, so the 1 ms samples are the bound (at dt = 0.1 ms the first sample
    off the stop is 60.2 ms for t* = 60.18 ms)."""
    K, B, u = 50.0, 0.05, 2.0
    if joint_static > 0.0:
        robot, u_net = friction_pendulum(limited_arm, stiffness=K), u
    else:
        robot = ep.ElasticJointRobot(
            limited_arm, stiffness=K, motor_inertia=B, motor_friction=ep.Friction(coulomb=0.1)
        )
        u_net = u - 0.1
    x0 = robot.state([Q_LO], [0.0], [Q_LO], [0.0])
    run = ep.simulate(robot, lambda t, m: np.array([u]), x0, 0.1)
    omega = np.sqrt(K / B)
    t_star = np.arccos(1.0 - (G_TORQUE * np.cos(Q_LO) + joint_static) / u_net) / omega
    t = run.time
    before, after = t < t_star - 1e-6, (t > t_star + 1e-6) & (t < t_star + 0.02)
    assert before.sum() == int(np.ceil(t_star * 1e3)) and after.any()
    assert np.all(run.q[before, 0] == Q_LO) and np.all(run.dq[before, 0] == 0.0)
    assert np.all(run.at_joint_limit[before, 0] == -1)
    assert np.all(run.q[after, 0] > Q_LO)
    # The run's own spring torque: the pull stayed within F_s at every sample on the stop.
    pull = K * (run.theta[:, 0] - Q_LO) - G_TORQUE * np.cos(Q_LO)
    assert pull[before].max() <= joint_static < pull[after][0]


def test_a_joint_without_friction_rests_on_its_stop_in_the_stick_slip_stepper(limited_arm) -> None:
    """Motor friction alone (the joint untracked by the friction): the link still falls onto
    its stop and rests exactly on it, and its release needs σλ > 0 (F_s = 0)."""
    robot = ep.ElasticJointRobot(
        limited_arm, stiffness=1e-6, motor_inertia=0.05, motor_friction=ep.Friction(coulomb=0.1)
    )
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    run = ep.simulate(robot, None, x0, 1.0)
    assert beyond(robot, run.q) <= EXACT
    assert np.all(run.q[-100:, 0] == Q_LO) and np.all(run.dq[-100:, 0] == 0.0)
    assert np.all(run.at_joint_limit[-100:, 0] == -1)


@pytest.mark.parametrize("e", [0.0, 0.5])
def test_dexter_cable_under_zero_torque_stays_within_its_limits(e) -> None:
    """dexter_cable (motor friction only) falling onto its stops for 1 s: impacts (bounces
    with e = 0.5), rests and releases; no state beyond a limit at any period's end, every
    impact keeps at most its energy, and the samples on a stop are marked."""
    robot = ep.load_robot("dexter_cable")
    x0 = np.zeros(robot.nx)
    impacts = impacts_of(robot, x0, ep.JointStops(restitution=e), 1000)
    assert impacts and all(i.energy_after <= i.energy_before for i in impacts)
    if e > 0.0:
        assert any(i.restitution == e for i in impacts)
        return
    run = ep.simulate(robot, None, x0, 1.0)
    assert beyond(robot, run.q) <= EXACT
    assert run.at_joint_limit.any()


def test_batch_with_friction_and_exact_stops_equals_single_runs(limited_arm) -> None:
    """Three members of a friction robot falling onto (or resting on) their stops: each equals
    its single run (1e-12), its records too."""
    robot = friction_pendulum(limited_arm, stiffness=5.0)
    x0s = np.array([robot.state([q], [0.0], [0.0], [0.0]) for q in (0.0, 0.3, Q_LO)], dtype=float)
    batch = ep.simulate_batch(robot, None, x0s, 0.5)
    for i, x0 in enumerate(x0s):
        single = ep.simulate(robot, None, x0, 0.5)
        assert np.allclose(batch.x[i], single.x, rtol=0.0, atol=1e-12)
        assert np.array_equal(batch.at_joint_limit[i], single.at_joint_limit)
    assert batch.at_joint_limit.any()


def test_compliant_stops_with_friction_are_unchanged(limited_arm) -> None:
    """``JointStops(stiffness_ratio=25)`` keeps the compliant stops in friction runs: the link
    penetrates its stop (a spring), unlike the exact default."""
    robot = friction_pendulum(limited_arm, stiffness=5.0)
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    compliant = ep.simulate(robot, None, x0, 1.0, joint_limits=ep.JointStops(stiffness_ratio=25.0))
    exact = ep.simulate(robot, None, x0, 1.0)
    assert beyond(robot, compliant.q) > 1e-4
    assert beyond(robot, exact.q) <= EXACT
