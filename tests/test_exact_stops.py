"""Exact joint stops (the default): no penetration, the impact law, locks and releases, the
locked periods, batches, and the method kinds (elastic_pin.simulation.hybrid.exact_stops)."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import control
from elastic_pin.simulation.hybrid.exact_stops import ExactStops
from elastic_pin.simulation.stepping.integrators import Plant
from elastic_pin.simulation.stepping.periods import period_stepper

G_TORQUE = 9.81 * 0.25  # m g l_c of the one-link pendulum [N·m]
#: The exact stops' position bound [rad]: the event location (2⁻³⁰ of a step) and rounding.
EXACT = 1e-9
METHODS = [ep.RK4(), ep.Exponential(), ep.Adaptive()]


def pendulum(arm: ep.Arm, **kwargs: float) -> ep.ElasticJointRobot:
    return ep.ElasticJointRobot(arm, stiffness=50.0, motor_inertia=0.05, **kwargs)


def beyond(robot: ep.ActuatedRobot, q: np.ndarray) -> float:
    """The largest distance of the sampled link positions past a limit [rad] (≤ 0 inside)."""
    lo, hi = robot.arm.lower_limits, robot.arm.upper_limits
    return float(np.max(np.maximum(q - hi, lo - q)))


@pytest.mark.parametrize("method", METHODS, ids=lambda m: m.name)
def test_a_pendulum_falls_onto_its_stop_and_rests_exactly_on_it(limited_arm, method) -> None:
    """Released horizontally, the pendulum falls onto its lower stop (−0.5 rad) and rests on
    it: exactly at the limit and at rest (the lock holds q and q̇ constant), never past it,
    where the compliant stops rested 1.7 mrad past (G/k)."""
    robot = pendulum(limited_arm, motor_damping=0.5, link_damping=0.5)
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    res = ep.simulate(robot, None, x0, 2.0, method=method)
    assert beyond(robot, res.q) <= EXACT
    assert np.all(res.q[-20:, 0] == -0.5) and np.all(res.dq[-20:, 0] == 0.0)
    assert np.all(res.at_joint_limit[-20:, 0] == -1)
    last = res.joint_limit_contacts[-1]
    assert (last.joint, last.side, last.end) == ("joint1", "lower", 2.0)
    assert last.max_penetration <= EXACT


def test_a_pd_pulling_past_the_limit_holds_the_link_on_the_stop(two_link_robot) -> None:
    """two_link under a joint PD whose target is 1 rad past joint 1's upper limit: the compliant
    stops let it 0.023 rad past; the exact stop holds it on the limit."""
    robot = two_link_robot
    hi = robot.arm.upper_limits
    q0 = np.array([hi[0] - 0.3, 0.2])
    gains = np.diag([200.0, 100.0]), np.diag([20.0, 10.0])
    law = control.JointPD(robot, [hi[0] + 1.0, 0.2], *gains)
    res = ep.simulate(robot, law, robot.rest_state(q0), 1.5)
    assert beyond(robot, res.q) <= EXACT
    assert np.all(res.q[-100:, 0] == hi[0]) and np.all(res.dq[-100:, 0] == 0.0)
    soft = ep.simulate(
        robot, law, robot.rest_state(q0), 1.5, joint_limits=ep.JointStops(stiffness_ratio=25.0)
    )
    assert beyond(robot, soft.q) > 0.01  # what the compliant stops let through


def _random_impact_states(robot: ep.ActuatedRobot, stops: ExactStops, rng, count: int):
    """States of ``robot`` with one to three joints on a limit, moving into it at random
    speeds, the others anywhere within their limits and moving."""
    c = stops.sides
    for _ in range(count):
        x = np.zeros(robot.nx)
        n = robot.n
        q = robot.arm.random_configuration(rng)
        v = rng.normal(size=n)
        joints = rng.choice(n, size=rng.integers(1, 4), replace=False)
        for j in joints:
            k = int(rng.choice(np.flatnonzero(c.joints == j)))
            q[j] = c.limits[k]
            v[j] = c.sides[k] * abs(v[j]) + c.sides[k] * 0.05  # into the stop
        x[:n], x[n : 2 * n] = q, v
        yield x


@pytest.mark.parametrize("restitution", [0.0, 0.5, 1.0])
def test_an_impact_never_adds_energy(rng, restitution: float) -> None:
    """Poisson restitution on the least-kinetic-energy projection, on Dexter states with one to
    three joints hitting their limits: the kinetic energy after is at most the energy before
    (to rounding, 1e-12 relative), the plastic velocity v_p is M-orthogonal to the impulse's
    change v⁻ − v_p, and the stops allow it (σ v_p ≤ 0 at every limit it touches)."""
    robot = ep.load_robot("dexter")
    stops = ExactStops(robot, restitution, 1e-6)
    n = robot.n
    for x in _random_impact_states(robot, stops, rng, 50):
        q, v_before = x[:n].copy(), x[n : 2 * n].copy()
        record = stops.impact(x)
        assert record is not None
        assert record.energy_after <= record.energy_before * (1.0 + 1e-12)
        # The plastic velocity from v⁺ = v_p + e (v_p − v⁻).
        v_after = x[n : 2 * n]
        v_p = (v_after + restitution * v_before) / (1.0 + restitution)
        M = robot.arm.mass_matrix(q)
        scale = float(v_before @ M @ v_before)
        assert abs(v_p @ M @ (v_before - v_p)) <= 1e-12 * scale
        at = stops.touching(q)
        c = stops.sides
        assert np.all(c.sides[at] * v_p[c.joints[at]] <= 1e-12 * np.sqrt(scale))
        expected = 0.5 * (v_p @ M @ v_p) + restitution**2 * 0.5 * (
            (v_before - v_p) @ M @ (v_before - v_p)
        )
        assert record.energy_after == pytest.approx(expected, rel=1e-10)
        np.testing.assert_array_equal(x[:n], q)  # positions do not jump
        np.testing.assert_array_equal(x[2 * n :], 0.0)  # motors keep theirs (zero here)


def test_a_single_joint_impact_reverses_its_velocity_by_e(limited_arm) -> None:
    """One link: v⁺ = −e v⁻ and the kinetic energy falls by e², for e = 1 not at all."""
    robot = pendulum(limited_arm)
    for e in (0.0, 0.3, 1.0):
        stops = ExactStops(robot, e, 1e-6)
        x = robot.state([0.5], [2.0], [0.5], [0.0])
        record = stops.impact(x)
        assert record is not None
        assert x[1] == pytest.approx(-e * 2.0, rel=1e-14, abs=1e-15)
        assert record.energy_after == pytest.approx(e**2 * record.energy_before, rel=1e-14)


def test_simulated_impacts_never_add_energy() -> None:
    """Dexter falling onto its stops for 2 s (impacts, locks, releases and impacts again):
    every impact's kinetic energy after ≤ before."""
    robot = ep.load_robot("dexter")
    x0 = np.zeros(robot.nx)
    stepper = period_stepper(ep.RK4(), Plant(robot, x0, 1e-3, None), [], "stop")
    assert stepper.exact is not None
    x, w = x0, robot.input_term(np.zeros(robot.nu))
    for k in range(2000):
        x = stepper.advance(x, w, k * 1e-3)
    impacts = stepper.exact.impacts
    assert len(impacts) >= 3
    assert all(i.energy_after <= i.energy_before * (1.0 + 1e-12) for i in impacts)
    assert beyond(robot, x[None, : robot.n]) <= EXACT


def test_a_bouncing_link_comes_to_rest_after_finitely_many_impacts(limited_arm) -> None:
    """e = 0.5, a link on a spring too soft to matter (1e-6 N·m/rad) bouncing on its lower stop
    under gravity: each impact above the rest velocity keeps e² = 0.25 of its kinetic energy;
    the flights keep the speed, so the approach speeds fall as eᵏ, the impact is plastic below
    the rest velocity (0.01 rad/s) after at most log(v_r/v₀)/log(e) + 1 bounces, and the link
    rests exactly on its stop."""
    robot = ep.ElasticJointRobot(limited_arm, stiffness=1e-6, motor_inertia=0.05)
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    stepper = period_stepper(
        ep.RK4(), Plant(robot, x0, 1e-3, None), [], ep.JointStops(restitution=0.5)
    )
    assert stepper.exact is not None
    x, w = x0, robot.input_term(np.zeros(1))
    for k in range(3000):
        x = stepper.advance(x, w, k * 1e-3)
    impacts = stepper.exact.impacts
    bounces = [i for i in impacts if i.restitution > 0.0]
    assert len(bounces) >= 2 and impacts[-1].restitution == 0.0
    for i in bounces:
        assert i.energy_after == pytest.approx(0.25 * i.energy_before, rel=1e-12)
    speed0 = np.sqrt(2.0 * bounces[0].energy_before / limited_arm.mass_matrix([-0.5])[0, 0])
    assert len(bounces) <= np.log(0.01 / speed0) / np.log(0.5) + 1
    assert x[0] == -0.5 and x[1] == 0.0


def test_the_stop_releases_where_its_torque_would_pull(limited_arm) -> None:
    """The pendulum rests on its lower stop; a constant motor torque winds its spring until
    the spring lifts the link: the lock holds exactly while the stop pushes,
    λ = G cos(q_lo) − K(θ − q_lo) ≥ 0, and the link leaves it in the period where λ crosses
    zero (K(θ − q_lo) computed from the run's own motor positions)."""
    robot = pendulum(limited_arm)
    K, q_lo = 50.0, -0.5
    theta0 = q_lo - G_TORQUE * np.cos(q_lo) / K  # the spring carries gravity on the stop
    x0 = robot.state([q_lo], [0.0], [theta0], [0.0])
    law = lambda t, m: np.array([0.8])  # noqa: E731
    res = ep.simulate(robot, law, x0, 1.0)
    lam = G_TORQUE * np.cos(q_lo) - K * (res.theta[:, 0] - q_lo)
    first_free = int(np.argmax(res.q[:, 0] > q_lo))
    assert first_free > 10
    assert np.all(res.q[:first_free, 0] == q_lo) and np.all(res.dq[:first_free, 0] == 0.0)
    assert np.all(lam[: first_free - 1] > 0.0)  # pushing: held
    assert lam[first_free] < 0.0  # it would pull: released in the period before
    assert beyond(robot, res.q) <= EXACT


@pytest.mark.parametrize("method", ["rk4", "exponential"])
def test_batch_members_on_their_stops_equal_single_runs(method: str) -> None:
    """Dexter falling onto its stops from three poses (locked periods, impacts, releases):
    each member of a batch is its single run to 1e-12 of the state's scale, records too."""
    robot = ep.load_robot("dexter")
    rng = np.random.default_rng(3)
    x0 = np.zeros((3, robot.nx))
    for x in x0[1:]:
        x[: robot.n] = 0.5 * robot.arm.random_configuration(rng)
    batch = ep.simulate_batch(robot, None, x0, 0.5, method=method)
    for i, x in enumerate(x0):
        single = ep.simulate(robot, None, x, 0.5, method=method)
        scale = float(np.abs(single.x).max())
        assert np.abs(batch.x[i] - single.x).max() <= 1e-12 * scale
        np.testing.assert_array_equal(batch[i].at_joint_limit, single.at_joint_limit)
        assert beyond(robot, batch.q[i]) <= EXACT


def test_locked_periods_keep_the_methods_step() -> None:
    """Lying on its stops, Dexter's locked periods take the method's own step (RK4 here): the
    run's smallest step is its step, where the compliant stops refined it ~5 times."""
    robot = ep.load_robot("dexter")
    res = ep.simulate(robot, None, np.zeros(robot.nx), 1.0, method="rk4")
    assert np.any(res.at_joint_limit != 0)
    soft = ep.simulate(
        robot,
        None,
        np.zeros(robot.nx),
        1.0,
        method="rk4",
        joint_limits=ep.JointStops(stiffness_ratio=25.0),
    )
    assert soft.min_step < soft.step
    assert res.min_step == res.step


def test_the_locked_arm_is_the_constrained_arm(rng) -> None:
    """The locked periods' ABA (Pinocchio's reduced model with the locked joints fixed at their
    limits) gives the accelerations of the constrained dynamics M q̈ = τ − h + Sᵀλ, q̈_S = 0,
    to 1e-12, for one, two and three locked joints of Dexter."""
    import pinocchio as pin

    robot = ep.load_robot("dexter")
    stops = ExactStops(robot, 0.0, 0.01)
    n = robot.n
    c = stops.sides
    for locked in ((2,), (2, 9), (0, 5, 12)):
        model, data, free = stops.locked_arm(locked)
        assert free.size == n - len(locked)
        x = np.zeros(robot.nx)
        x[:n] = robot.arm.random_configuration(rng)
        x[n : 2 * n] = rng.normal(size=n)
        joints = c.joints[list(locked)]
        x[joints] = c.limits[list(locked)]
        x[n + joints] = 0.0
        x[2 * n : 3 * n] = x[:n] + 0.01 * rng.normal(size=n)
        w = robot.input_term(rng.normal(size=robot.nu))
        dx, lam = stops.constrained(x, w, None, locked)
        tau = (robot.linear_part() @ x + w)[n : 2 * n]  # ABA's τ (linear_part's definition)
        a = pin.aba(model, data, x[free], x[n + free], tau[free], pin.Convention.WORLD)
        assert np.abs(dx[n + free] - a).max() <= 1e-12 * max(1.0, float(np.abs(a).max()))
        np.testing.assert_array_equal(dx[n + joints], 0.0)
        assert lam.shape == (len(locked),)


def test_an_antagonistic_arm_rests_on_its_exact_stop(two_link_vsa) -> None:
    """two_link_vsa (nonlinear springs, no fused maps: the constrained right-hand side in every
    locked period), its motors held by a PD at their rest positions, joint 1 thrown into its
    upper stop: it hits it and rests on it."""
    robot = two_link_vsa
    hi = robot.arm.upper_limits
    x0 = robot.rest_state([hi[0] - 0.05, 0.0], [30.0, 15.0])
    theta0 = x0[robot.layout.motor_positions].copy()
    u0 = -robot.motor_inertia * robot.dynamics(x0)[robot.layout.motor_velocities]
    x0[robot.n] = 1.0  # joint 1 moving into its upper stop

    def hold(t: float, m) -> np.ndarray:
        return u0 - 400.0 * (m.theta - theta0) - 20.0 * m.dtheta

    res = ep.simulate(robot, hold, x0, 0.3)
    assert beyond(robot, res.q) <= EXACT
    assert np.any(res.at_joint_limit[:, 0] == 1)


def _random_contacts(rng, count: int, stops_at: int):
    """Dexter's exact stops and ``count`` random contact problems with ``stops_at`` joints at
    a limit: (stops, [(M⁻¹, constraints, rates), ...]), M⁻¹ whole from Pinocchio's triangle."""
    import pinocchio as pin

    robot = ep.load_robot("dexter")
    stops = ExactStops(robot, 0.0, 0.01)
    model, data = robot.arm.model, robot.arm.data
    problems = []
    for _ in range(count):
        q = robot.arm.random_configuration(rng)
        Minv = np.array(pin.computeMinverse(model, data, q))
        Minv = np.triu(Minv) + np.triu(Minv, 1).T
        joints = rng.choice(robot.n, size=stops_at, replace=False)
        constraints = np.array([2 * j + int(rng.integers(2)) for j in joints])
        assert np.array_equal(stops.sides.joints[constraints], joints)  # upper, lower per joint
        problems.append((Minv, constraints, rng.normal(size=robot.n)))
    return stops, problems


def test_the_contact_problem_is_solved_exactly(rng) -> None:
    """Which stops push at an impact (or hold a resting arm) is a linear complementarity
    problem: on random Dexter configurations with three joints at a limit and random rates,
    every λ ≥ 0, no constraint's rate after points into its stop, and λ·rate = 0, each to
    1e-12 of the problem's scale."""
    stops, problems = _random_contacts(rng, 40, 3)
    c = stops.sides
    for Minv, constraints, rates in problems:
        lam = stops.complementary(Minv, constraints, rates)
        J, sig = c.joints[constraints], c.sides[constraints]
        after = sig * (rates - Minv[:, J] @ (sig * lam))[J]
        scale = float(np.abs(rates).max())
        assert np.all(lam >= 0.0)
        assert np.all(after <= 1e-12 * scale)
        assert np.all(np.abs(lam * after) <= 1e-12 * scale * max(1.0, float(lam.max())))


def test_the_two_stop_contact_problem_in_closed_form_is_the_general_one(rng) -> None:
    """Two stops, the most common contact: the closed-form cases give the non-negative least
    squares solution of the general problem (to 1e-12), over random inertias and rates."""
    import scipy.linalg
    import scipy.optimize

    stops, problems = _random_contacts(rng, 200, 2)
    c = stops.sides
    for Minv, constraints, rates in problems:
        lam = stops.complementary(Minv, constraints, rates)
        J, sig = c.joints[constraints], c.sides[constraints]
        A = sig[:, None] * Minv[np.ix_(J, J)] * sig[None, :]
        L = np.linalg.cholesky(A)
        general, _ = scipy.optimize.nnls(
            L.T, scipy.linalg.solve_triangular(L, sig * rates[J], lower=True)
        )
        assert np.allclose(lam, general, rtol=1e-10, atol=1e-12 * np.abs(rates).max())
