"""The exponential Runge-Kutta integrator (elastic_pin.simulation.stepping.exponential): exact
where the plant is linear, fourth order on two_link, with joint stops and walls, continued runs,
saved results, and the robots it refuses."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

import elastic_pin as ep
from elastic_pin.simulation.stepping.exponential import (
    exponential_maps,
    fused_exponential,
    link_frequencies,
    link_frequency,
    phi_functions,
)
from elastic_pin.simulation.stepping.integrators import integrator_from


def sea_two_link() -> tuple[ep.ElasticJointRobot, np.ndarray]:
    """benchmarks/bench_accuracy.py's undamped two-link SEA, motors 0.1 rad ahead."""
    arm = ep.load_arm("two_link")
    robot = ep.ElasticJointRobot(arm, stiffness=[800.0, 500.0], motor_inertia=[0.02, 0.015])
    q0 = ep.robot_spec("two_link").start_configuration
    return robot, robot.state(q0, theta=q0 + 0.1)


def augmented_phis(Z: np.ndarray) -> list[np.ndarray]:
    """[φ₀..φ₃](Z): the first block row of expm([[Z, I, 0, 0], [0, 0, I, 0], [0, 0, 0, I], 0])."""
    m = Z.shape[0]
    big = np.zeros((4 * m, 4 * m))
    big[:m, :m] = Z
    for k in range(3):
        big[k * m : (k + 1) * m, (k + 1) * m : (k + 2) * m] = np.eye(m)
    e = expm(big)
    return [e[:m, k * m : (k + 1) * m] for k in range(4)]


def test_phi_functions_satisfy_their_recurrence(rng) -> None:
    """φ_{k+1}(Z)·Z = φ_k(Z) − I/k!, φ₀ = e^Z, and the same as the augmented matrix's
    exponential to 2e-14 of the largest entry (measured 1.6e-14 for a random Z of norm 30,
    8e-16 for Dexter's motor block at half a third of a millisecond)."""
    dexter = ep.load_robot("dexter")
    A = dexter.linear_part().copy()
    A[8:16] = 0.0
    for Z in (rng.standard_normal((6, 6)), 10.0 * rng.standard_normal((6, 6)), A * 1e-3 / 6):
        phis = phi_functions(Z)
        scale = max(np.abs(p).max() for p in phis)
        assert np.allclose(phis[0], expm(Z), rtol=0, atol=2e-14 * scale)
        for mine, theirs in zip(phis, augmented_phis(Z), strict=True):
            assert np.abs(mine - theirs).max() <= 2e-14 * np.abs(theirs).max()
        for k in range(3):
            lhs = phis[k + 1] @ Z
            rhs = phis[k] - np.eye(len(Z)) / math.factorial(k)
            assert np.allclose(lhs, rhs, rtol=0, atol=1e-12 * scale * max(1.0, np.abs(Z).max()))
    zero = phi_functions(np.zeros((3, 3)))
    for k in range(4):
        assert np.array_equal(zero[k], np.eye(3) / math.factorial(k))


def test_exact_for_a_linear_plant(one_link_path) -> None:
    """Without gravity one elastic joint is linear time-invariant (M constant), ẋ = A x + w.
    With A (the whole linear system) as the exactly integrated part, the nonlinear term is
    zero and the scheme is e^{hA} x + h φ₁(hA) w at any step: 20 steps of 50 ms, beyond RK4's
    stability limit, agree with the matrix exponential to rounding. The
    default split (motor side exact, links through ABA) is fourth order on the same plant:
    within T·ω_L·(ω_L h)⁴/120 of the amplitude (RK4's error bound on one mode)."""
    arm = ep.load_arm(one_link_path)
    arm.model.gravity.linear = np.zeros(3)
    robot = ep.ElasticJointRobot(
        arm, stiffness=300.0, motor_inertia=0.05, motor_damping=0.2, link_damping=0.05
    )
    A = robot.linearization(np.zeros(4)).A
    x0 = np.array([0.3, 0.0, -0.2, 1.0])
    u = np.array([0.7])
    w = robot.input_term(u)
    h = 5e-2  # ω_max h = 4.9, beyond RK4's stability limit 2.83

    def exact_run(dt: float, periods: int) -> np.ndarray:
        aug = np.zeros((5, 5))
        aug[:4, :4], aug[:4, 4] = A * dt, w * dt
        step = expm(aug)
        xs = [x0]
        for _ in range(periods):
            xs.append(step[:4, :4] @ xs[-1] + step[:4, 4])
        return np.array(xs)

    assert float(np.max(np.abs(np.linalg.eigvals(A)))) * h > 2.83
    for scheme in ("hochbruck-ostermann", "krogstad"):
        stages, end = exponential_maps(robot, robot.linear_part(), h, A, scheme)
        nx = 4
        x = x0.copy()
        for _ in range(20):
            z = np.zeros(2 * nx + len(stages))
            z[:nx], z[nx : 2 * nx] = x, w
            for i, G in enumerate(stages):
                g = G @ z
                z[2 * nx + i] = arm.forward_dynamics(g[:1], g[1:2], g[2:])[0]
            x = end @ z
        assert np.abs(x - exact_run(h, 20)[-1]).max() < 1e-12, scheme
    dt = 1e-3
    exact = exact_run(dt, 500)
    exact_x = np.array(exact)
    res = ep.simulate(robot, lambda t, m: u, x0, 0.5, dt, method="exponential")
    omega = link_frequency(robot, x0)
    bound = 0.5 * omega * (omega * res.step) ** 4 / 120 * np.abs(exact_x).max()
    error = np.abs(res.x - exact_x).max()
    assert error < bound < 1e-4
    assert error > 1e-3 * bound  # not exact: the links are integrated at fourth order


def test_fourth_order_on_two_link() -> None:
    """Halving the step divides the error after 1 s by 2⁴ = 16 (measured 16.0, and for Krogstad's
    scheme too) against DOP853 at rtol 1e-13; the default step (the 1 ms period) is 50 times
    more accurate than RK4's."""
    robot, x0 = sea_two_link()
    kw = {"joint_limits": "ignore"}
    ref = ep.simulate(robot, None, x0, 1.0, method=ep.Adaptive(rtol=1e-13, atol=1e-14), **kw)
    errors = []
    for h in (1e-3, 5e-4, 2.5e-4):
        res = ep.simulate(robot, None, x0, 1.0, method=ep.Exponential(step=h), **kw)
        assert res.step == h
        errors.append(np.abs(res.q - ref.q).max())
    assert 14.0 < errors[0] / errors[1] < 18.0
    assert 14.0 < errors[1] / errors[2] < 18.0
    krogstad = [
        np.abs(
            ep.simulate(
                robot, None, x0, 1.0, method=ep.Exponential(step=h, scheme="krogstad"), **kw
            ).q
            - ref.q
        ).max()
        for h in (1e-3, 5e-4)
    ]
    assert 14.0 < krogstad[0] / krogstad[1] < 18.0
    default = ep.simulate(robot, None, x0, 1.0, method="exponential", **kw)
    rk4 = ep.simulate(robot, None, x0, 1.0, method="rk4", **kw)
    assert default.step == rk4.step == 1e-3  # ω_L = 133 rad/s: the period bounds the step
    assert np.abs(default.q - ref.q).max() < 0.05 * np.abs(rk4.q - ref.q).max()


def test_dexter_needs_fewer_aba_calls_than_rk4_at_better_accuracy() -> None:
    """Dexter falling from its rest state (no holding torque), 0.2 s: 3 exponential steps (15 ABA
    calls) per period against RK4's 5 (20 calls), with a smaller position error."""
    robot = ep.load_robot("dexter")
    x0 = robot.rest_state(ep.robot_spec("dexter").start_configuration)
    kw = {"joint_limits": "ignore"}
    ref = ep.simulate(robot, None, x0, 0.2, method=ep.Adaptive(rtol=1e-13, atol=1e-14), **kw)
    exp = ep.simulate(robot, None, x0, 0.2, method="exponential", **kw)
    rk4 = ep.simulate(robot, None, x0, 0.2, method="rk4", **kw)
    assert round(1e-3 / exp.step) == 3 and round(1e-3 / rk4.step) == 5
    assert np.abs(exp.q - ref.q).max() < 0.7 * np.abs(rk4.q - ref.q).max()


def test_link_nodes_are_the_stage_positions() -> None:
    """The fused stepper leaves the q of its five stages per step, the first the step's start."""
    robot, x0 = sea_two_link()
    fused = fused_exponential(robot, robot.linear_part(), 2.5e-4, 4)
    w = robot.input_term(np.zeros(2))
    x1 = fused.advance(x0, w)
    nodes = fused.link_nodes
    assert nodes.shape == (4, 5, 2)
    assert np.array_equal(nodes[0, 0], x0[:2])
    assert np.all(np.abs(nodes - x0[:2]) < np.abs(x1[:2] - x0[:2]).max() * 1.5 + 1e-12)


def test_joint_stops_bounce_agrees_with_the_adaptive_method(limited_arm) -> None:
    """The pendulum thrown onto its stop: the free periods are exponential, the stop's periods
    RK4 at the contact step; against DOP853 with the stop in its right-hand side, as close as
    RK4 at its default or closer (measured 6.5e-4 and 1.5e-3 rad at these 10 ms periods)."""
    robot = ep.ElasticJointRobot(limited_arm, stiffness=200.0, motor_inertia=0.05)
    x0 = robot.state([0.4], [2.0], [0.4], [2.0])
    stops = ep.JointStops(stiffness=2e3, damping_ratio=1.0)
    ref = ep.simulate(robot, None, x0, 0.3, 1e-2, method="adaptive", joint_limits=stops)
    exp = ep.simulate(robot, None, x0, 0.3, 1e-2, method="exponential", joint_limits=stops)
    rk4 = ep.simulate(robot, None, x0, 0.3, 1e-2, method="rk4", joint_limits=stops)
    assert exp.min_step < exp.step  # the contact periods were refined
    assert exp.at_joint_limit.any()
    error = np.abs(exp.x - ref.x).max()
    assert error < 1e-3 and error < 0.7 * np.abs(rk4.x - ref.x).max()
    (contact,) = ref.joint_limit_contacts
    depth = contact.max_penetration
    off = abs(exp.joint_limit_contacts[0].max_penetration - depth)
    # Both 1.0 % (the contact periods are RK4 at the same contact step in both runs).
    assert off < 0.015 * depth


def test_wall_contact_agrees_with_rk4(one_link_path) -> None:
    """The pendulum pushed into a stiff wall (test_simulation's case): the exponential run's
    contact force and state agree with a fine RK4 run (max_step 0.1 ms) as well as RK4's."""
    arm = ep.load_arm(one_link_path)
    robot = ep.ElasticJointRobot(
        arm, stiffness=300.0, motor_inertia=0.05, motor_damping=0.5, link_damping=0.05
    )
    x0 = robot.rest_state(np.array([-np.pi / 3]))
    wall = ep.ElasticWall(
        point=[0.3, 0.0, 0.0], normal=[-1.0, 0.0, 0.0], stiffness=2e4, damping=50.0
    )
    push = lambda t, m: np.array([3.0])  # noqa: E731
    exp = ep.simulate(robot, push, x0, 0.4, environment=wall, method="exponential")
    fine = ep.simulate(robot, push, x0, 0.4, environment=wall, method=ep.RK4(max_step=1e-4))
    rk4 = ep.simulate(robot, push, x0, 0.4, environment=wall, method="rk4")
    assert exp.min_step == rk4.min_step < exp.step  # the contact periods were refined alike
    # Measured 8.4e-6 and 1.0e-5 rad from the fine run.
    assert np.abs(exp.x - fine.x).max() < min(1e-5, np.abs(rk4.x - fine.x).max())
    assert (
        np.abs(exp.contact_force - fine.contact_force).max()
        < 1e-3 * np.abs(fine.contact_force).max()
    )
    assert (exp.contact_force[:, 0] < -1.0).sum() > 50  # 91 samples pressing (it bounces)


def test_continued_runs_repeat_the_long_run(limited_arm) -> None:
    """result.integrator pins the step: 0.3 s then 0.7 s more equals 1 s bit for bit, with a split
    inside a stop contact (refined periods are functions of their start) and without stops."""
    robot = ep.ElasticJointRobot(
        limited_arm, stiffness=50.0, motor_inertia=0.05, motor_damping=0.2, link_damping=0.05
    )
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    full = ep.simulate(robot, None, x0, 1.0, method="exponential")
    assert full.at_joint_limit[250:300].any()
    for split in (0.25, 0.3, 0.6):
        first = ep.simulate(robot, None, x0, split, method="exponential")
        assert first.integrator == ep.Exponential(step=first.step)
        whole = ep.continue_simulation(first, None, 1.0)
        assert np.array_equal(whole.x, full.x)
        assert whole.method == "exponential"
    # The step chosen at x0 is kept although the plant at the split would ask for another.
    two, x2 = sea_two_link()
    ex = ep.Exponential(step_ratio=0.03)
    long = ep.simulate(two, None, x2, 0.4, method=ex, joint_limits="ignore")
    first = ep.simulate(two, None, x2, 0.2, method=ex, joint_limits="ignore")
    assert ex.substeps(two, x2, 1e-3) != ex.substeps(two, first.x[-1], 1e-3)
    joined = ep.continue_simulation(first, None, 0.4)
    assert np.array_equal(joined.x, long.x)


def test_saved_results_load_with_their_integrator(tmp_path: Path) -> None:
    robot, x0 = sea_two_link()
    res = ep.simulate(robot, None, x0, 0.05, method=ep.Exponential(step_ratio=0.05))
    back = ep.load_result(res.save(tmp_path / "run"))
    assert back.integrator == res.integrator == ep.Exponential(step_ratio=0.05, step=res.step)
    assert back.method == "exponential" and np.array_equal(back.x, res.x)
    again = ep.continue_simulation(back, None, 0.1)
    assert again.step == res.step


def test_options_and_refusals(two_link_vsa) -> None:
    assert integrator_from("exponential") == ep.Exponential()
    robot, x0 = sea_two_link()
    with pytest.raises(ep.InvalidArgument, match=r"pass method=ep.Exponential\(step_ratio=0.3\)"):
        ep.simulate(robot, None, x0, 0.01, method="exponential", step_ratio=0.3)
    with pytest.raises(ep.InvalidArgument, match="step_ratio"):
        ep.Exponential(step_ratio=0.0)
    with pytest.raises(ep.InvalidArgument, match=r"`scheme` must be one of .*'rk4'"):
        ep.Exponential(scheme="rk4")
    with pytest.raises(ep.InvalidArgument, match=r"elastic-joint robots.*use method='rk4'"):
        ep.simulate(two_link_vsa, None, np.zeros(two_link_vsa.nx), 0.01, method=ep.Exponential())
    cable = ep.load_robot("dexter_cable")
    x0 = cable.rest_state(ep.robot_spec("dexter_cable").start_configuration)
    with pytest.raises(ep.InvalidArgument, match="dry friction"):
        ep.simulate(cable, None, x0, 0.01, method="exponential")
    res = ep.simulate(cable, None, x0, 0.01, method="exponential", friction=False)
    assert res.method == "exponential"
    robot, _ = sea_two_link()
    with pytest.raises(ep.InvalidArgument, match="`A` must be"):
        exponential_maps(robot, robot.linear_part(), 1e-3, np.zeros((8, 8)))


def test_link_frequencies_of_many_states_are_each_states_own() -> None:
    """The batch's stacked link frequencies give each state's own ω_L exactly (so a batch
    member takes the step its single run takes), and ω_L is the undamped value when the links
    carry no damping: sqrt(λ_max(M⁻¹K))."""
    dexter = ep.load_robot("dexter")
    assert isinstance(dexter, ep.ElasticJointRobot)
    robot = ep.ElasticJointRobot(dexter.arm, dexter.joint_stiffness, dexter.motor_inertia)
    q0 = np.asarray(ep.robot_spec("dexter").start_configuration, dtype=float)
    rng = np.random.default_rng(2)
    X0 = np.array([robot.rest_state(q0 + 0.3 * rng.standard_normal(robot.n)) for _ in range(6)])
    many = link_frequencies(robot, X0)
    assert many.shape == (6,) and len(set(many.tolist())) == 6
    assert np.array_equal(many, [link_frequency(robot, x) for x in X0])
    M = robot.arm.mass_matrix(X0[0][: robot.n])
    undamped = np.sqrt(np.linalg.eigvals(np.linalg.solve(M, np.diag(robot.joint_stiffness))).real)
    assert abs(many[0] - undamped.max()) <= 1e-9 * many[0]


def test_maps_of_many_robots_are_each_robots_own() -> None:
    """The maps of many robots with their own drive constants, computed in one stacked call
    (as a batch of parameter variants does), are each robot's own maps bit for bit, for both
    schemes; a robot met twice gets the same (kept) maps."""
    from elastic_pin.simulation.stepping import exponential_maps as em

    dexter = ep.load_robot("dexter")
    rng = np.random.default_rng(4)
    robots = ep.robot_variants(
        dexter,
        stiffness=dexter.joint_stiffness * rng.uniform(0.8, 1.2, (5, 8)),
        motor_inertia=dexter.motor_inertia * rng.uniform(0.8, 1.2, (5, 8)),
    )
    robots = [*robots, robots[1]]
    for scheme in ("hochbruck-ostermann", "krogstad"):
        em._MAPS.clear()
        em._STATES.clear()
        many = em.exponential_maps_many(robots, 1e-3, scheme)
        assert many[5] is many[1]
        em._MAPS.clear()
        em._STATES.clear()
        for robot, (stages, end) in zip(robots, many, strict=True):
            own_stages, own_end = exponential_maps(robot, robot.linear_part(), 1e-3, None, scheme)
            assert np.array_equal(end, own_end)
            assert all(np.array_equal(G, H) for G, H in zip(stages, own_stages, strict=True))
        assert not np.array_equal(many[0][1], many[2][1])  # the robots' maps differ
