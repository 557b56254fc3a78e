"""Joint and motor friction in the simulator: stick-slip without creep or chatter, breakaway at
F_s, Coulomb stopping by the closed form, no energy gained, parameters checked and read from
parameter files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin.simulation.friction.friction_stepper import friction_stepper, friction_steps
from elastic_pin.simulation.friction.stick_slip import has_friction
from elastic_pin.simulation.stepping.integrators import RK4, Plant

DATA = Path(__file__).parent / "data"
URDF_DIR = Path(str(ep.robot_spec("two_link").source)).parent


def one_link(tmp_path: Path, *, horizontal: bool) -> ep.Arm:
    """The one-link test arm, swinging in the vertical plane or (axis along gravity) horizontal,
    where it is a single inertia I = mL²/3 = 1/12 kg·m² with no gravity torque."""
    text = (DATA / "one_link.urdf").read_text()
    if horizontal:
        text = text.replace('<axis xyz="0 -1 0"/>', '<axis xyz="0 0 1"/>')
    path = tmp_path / ("one_link_h.urdf" if horizontal else "one_link.urdf")
    path.write_text(text)
    return ep.load_arm(path)


def run_stepper(robot: ep.ActuatedRobot, x0: np.ndarray, t_final: float, dt: float, u=None):
    """The friction stepper run directly, for its event log; returns states and events."""
    step, h, model = friction_stepper(RK4(), Plant(robot, x0, dt, None))
    xs = [x0]
    x = x0
    for k in range(round(t_final / dt)):
        w = robot.input_term(np.zeros(robot.nu) if u is None else u(k * dt))
        x = step(x, w, k * dt)
        xs.append(x)
    return np.array(xs), model.events, h


# -- holding ---------------------------------------------------------------------------------
def test_two_link_is_held_against_gravity_and_a_varying_spring_torque() -> None:
    base = ep.load_robot("two_link")
    assert isinstance(base, ep.ElasticJointRobot)
    # Breakaway torques above |g(q0)| = [11.1, 1.7] N·m plus the spring torque the motors
    # put on the links (about the motor torque, 1.5 N·m): the links must not move at all.
    robot = ep.ElasticJointRobot(
        base.arm,
        base.joint_stiffness,
        base.motor_inertia,
        base.motor_damping,
        base.link_damping,
        joint_friction=ep.Friction(coulomb=[12.0, 4.0], static=[13.5, 5.0], viscous=0.05),
    )
    q0 = ep.robot_spec("two_link").start_configuration
    x0 = robot.state(q0, theta=q0)
    assert np.all(np.abs(robot.arm.gravity(q0)) + 2.0 < robot.joint_friction.static)

    def wiggle(t: float, m: ep.Measurement) -> np.ndarray:
        return np.array([1.5, 1.0]) * np.sin(2 * np.pi * 1.5 * t)

    res = ep.simulate(robot, wiggle, x0, t_final=3.0, dt_control=1e-3)
    spring = robot.joint_stiffness * (res.theta - q0)
    assert np.ptp(spring[:, 0]) > 1.0 and np.max(np.abs(spring)) < 2.0  # it does vary
    assert np.all(res.q == q0)  # bit-constant: no creep
    assert np.all(res.x[:, 2:4] == 0.0)  # velocity exactly zero at every sample: no chatter
    free = ep.simulate(robot, wiggle, x0, t_final=0.2, friction=False)
    assert np.max(np.abs(free.q[-1] - q0)) > 0.05  # without friction the arm falls


def test_single_joint_held_while_its_motor_oscillates(tmp_path: Path) -> None:
    arm = one_link(tmp_path, horizontal=False)
    robot = ep.ElasticJointRobot(
        arm, 50.0, 0.01, joint_friction=ep.Friction(coulomb=3.0, static=4.0)
    )
    q0 = np.array([0.0])  # gravity torque m g L/2 = 2.45 N·m, spring up to 50·0.02 = 1 N·m
    x0 = robot.state(q0, [0.0], [0.02], [0.0])
    res = ep.simulate(robot, None, x0, t_final=3.0, dt_control=1e-3)
    assert np.ptp(res.theta) > 0.039  # the undamped motor swings ±0.02 rad around q0
    assert np.all(res.q == q0) and np.all(res.x[:, 1] == 0.0)


# -- breakaway and stopping --------------------------------------------------------------------
def test_torque_ramp_breaks_away_when_the_holding_torque_reaches_static(tmp_path: Path) -> None:
    arm = one_link(tmp_path, horizontal=True)
    K, Fs = 50.0, 1.0
    robot = ep.ElasticJointRobot(
        arm, K, 0.01, joint_friction=ep.Friction(0.6, Fs, stribeck_velocity=0.05)
    )
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    dt = 1e-3
    xs, events, _ = run_stepper(robot, x0, 1.0, dt, u=lambda t: np.array([2.0 * t]))
    # With the link at rest and no gravity, its holding torque is the spring's K(θ − q).
    holding = K * (xs[:, 2] - xs[:, 0])
    k_reach = int(np.argmax(np.abs(holding) >= Fs))
    assert 400 < k_reach < 600  # u = 2t N·m reaches 1 N·m near 0.5 s
    assert np.all(xs[:k_reach, 0] == 0.0) and np.all(xs[:k_reach, 1] == 0.0)
    assert xs[k_reach, 1] > 0.0  # moving at the first sample past the crossing
    (breakaway,) = [e for e in events if e.kind == "breakaway"]
    assert breakaway.coordinate == "dq[joint1]"
    # The located instant: where the sampled holding torque, interpolated, reaches F_s.
    i = k_reach - 1
    t_cross = dt * (i + (Fs - holding[i]) / (holding[i + 1] - holding[i]))
    assert abs(breakaway.time - t_cross) < 1e-3 * dt


def test_coulomb_friction_stops_a_single_inertia_as_the_closed_form(tmp_path: Path) -> None:
    """Link and motor of equal inertia I, equal Coulomb torque F_c, the same start velocity v0
    and an unloaded spring: the spring stays unloaded and each decelerates at F_c/I to rest at
    t* = I v0/F_c after the distance I v0²/(2F_c), then stays there."""
    arm = one_link(tmp_path, horizontal=True)
    inertia = float(arm.mass_matrix([0.0])[0, 0])
    assert inertia == pytest.approx(1.0 / 12.0, rel=1e-12)
    Fc, v0 = 0.5, 2.0
    friction = ep.Friction(Fc)
    robot = ep.ElasticJointRobot(
        arm, 50.0, inertia, joint_friction=friction, motor_friction=friction
    )
    x0 = robot.state([0.1], [v0], [0.1], [v0])
    xs, events, _ = run_stepper(robot, x0, 1.0, 1e-3)
    t_stop, distance = inertia * v0 / Fc, inertia * v0**2 / (2 * Fc)
    assert [e.kind for e in events] == ["stick", "stick"]
    # Constant deceleration is a quadratic motion, which RK4 and the secant get exactly.
    assert all(abs(e.time - t_stop) < 1e-12 for e in events)
    k = int(np.argmax(xs[:, 1] == 0.0))
    assert k == 334  # the first sample after t* = 1/3 s
    assert np.all(xs[k:, 0] == xs[k, 0]) and np.all(xs[k:, [1, 3]] == 0.0)
    assert xs[k, 0] - 0.1 == pytest.approx(distance, abs=1e-12)
    assert xs[k, 2] - 0.1 == pytest.approx(distance, abs=1e-12)
    res = ep.simulate(robot, None, x0, t_final=1.0)  # the same through simulate
    assert np.array_equal(res.x, xs)


def test_coulomb_friction_with_a_spring_stops_at_the_closed_form(tmp_path: Path) -> None:
    """A link on a spring to a motor held by its own friction: I q̈ = −K q ∓ F_c, half
    oscillations of π/ω about ±F_c/K with the amplitude falling by 2F_c/K each, until the
    spring force is within F_s."""
    arm = one_link(tmp_path, horizontal=True)
    inertia = 1.0 / 12.0
    K, Fc, q0 = 50.0, 0.4, 0.1
    robot = ep.ElasticJointRobot(
        arm,
        K,
        0.01,
        joint_friction=ep.Friction(Fc),
        motor_friction=ep.Friction(100.0),  # holds the motor against the spring
    )
    x0 = robot.state([q0], [0.0], [0.0], [0.0])
    xs, events, _ = run_stepper(robot, x0, 1.5, 1e-3)
    omega = np.sqrt(K / inertia)
    q, half_cycles = q0, 0
    while abs(K * q) > Fc:  # each half cycle reflects q about ±F_c/K
        q = 2 * np.sign(q) * Fc / K - q
        half_cycles += 1
    assert half_cycles == 6  # 0.1 → −0.084 → 0.068 → ... → 0.004 rad
    stops = [e for e in events if e.coordinate == "dq[joint1]"]
    assert [e.kind for e in stops] == ["reverse"] * 5 + ["stick"]
    times = np.array([e.time for e in stops])
    # RK4's phase error (ωh)⁴/120 ≈ 3e-9 per unit phase: 2.3e-9 s after the six half cycles.
    assert np.allclose(times, np.pi / omega * np.arange(1, 7), atol=5e-9, rtol=0)
    assert np.all(xs[:, 2:4] == 0.0)  # the motor never moved
    k = int(np.ceil(times[-1] / 1e-3))
    assert np.all(xs[k:, 0] == xs[k, 0]) and np.all(xs[k:, 1] == 0.0)
    assert xs[k, 0] == pytest.approx(q, abs=1e-9)


def test_the_steep_stribeck_slope_near_rest_gets_fine_steps(tmp_path: Path) -> None:
    """v_s = 1 mm/s: the slope √(2/e)(F_s − F_c)/v_s over I is 2065/s, so RK4 needs h ≤ 0.24 ms
    there but 1 ms elsewhere; the banded stepper must match fine steps throughout."""
    arm = one_link(tmp_path, horizontal=True)
    robot = ep.ElasticJointRobot(
        arm,
        50.0,
        0.01,
        joint_friction=ep.Friction(0.4, 0.6, stribeck_velocity=0.001),
        motor_friction=ep.Friction(100.0),
    )
    x0 = robot.state([0.1], [0.0], [0.0], [0.0])
    plant = Plant(robot, x0, 1e-3, None)
    banded, h, model = friction_stepper(RK4(), plant)
    steps = friction_steps(RK4(), plant, model)
    assert (steps.coarse, steps.fine) == (1, 5) and h == 1e-3
    fine, _, fine_model = friction_stepper(RK4(max_step=2e-4), plant)
    x, y = x0, x0
    w = np.zeros(4)
    for k in range(800):
        x, y = banded(x, w, k * 1e-3), fine(y, w, k * 1e-3)
    assert [e.kind for e in model.events] == ["reverse"] * 5 + ["stick"]
    times = [e.time for e in model.events]
    # Coarse steps through the band would shift the reversals by 6e-6 s.
    assert np.allclose(times, [e.time for e in fine_model.events], atol=1e-8, rtol=0)
    assert x[0] == pytest.approx(y[0], abs=1e-10)


@pytest.mark.parametrize("torque", [0.8, 1.2])
def test_external_torques_are_held_or_slide_by_the_closed_form(
    tmp_path: Path, torque: float
) -> None:
    """A constant external joint torque (the route of contacts and joint stops) on a single
    inertia with F_s = F_c = 1 N·m: held below, and above it q − q0 = (τ − F_c)t²/(2I)."""
    arm = one_link(tmp_path, horizontal=True)
    inertia = 1.0 / 12.0
    robot = ep.ElasticJointRobot(arm, 50.0, 0.01, joint_friction=ep.Friction(1.0))
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])

    def external(x: np.ndarray) -> np.ndarray:
        # Cancels the spring so that the link feels the external torque alone.
        return np.array([torque + 50.0 * (x[0] - x[2])])

    step, _, model = friction_stepper(RK4(), Plant(robot, x0, 1e-3, external))
    x, w = x0, np.zeros(4)
    for k in range(500):
        x = step(x, w, k * 1e-3)
    if torque < 1.0:
        assert x[0] == 0.0 and x[1] == 0.0 and not model.events
    else:
        # The start state does not hold: it starts slipping (a start mode, not an event).
        assert not model.events and model.direction.tolist() == [1.0]
        a = (torque - 1.0) / inertia
        assert x[0] == pytest.approx(0.5 * a * 0.5**2, rel=1e-12)
        assert x[1] == pytest.approx(a * 0.5, rel=1e-12)


# -- energy -------------------------------------------------------------------------------------
def frictional_two_link() -> ep.ElasticJointRobot:
    """two_link without viscous damping, with Stribeck friction on joints and motors."""
    base = ep.load_robot("two_link")
    assert isinstance(base, ep.ElasticJointRobot)
    return ep.ElasticJointRobot(
        base.arm,
        base.joint_stiffness,
        base.motor_inertia,
        0.0,
        0.0,
        joint_friction=ep.Friction([10.0, 3.0], [13.0, 4.0], stribeck_velocity=0.1, viscous=0.01),
        motor_friction=ep.Friction([2.0, 1.0], [3.0, 1.5], stribeck_velocity=0.2),
    )


def test_friction_never_adds_energy() -> None:
    robot = frictional_two_link()
    x0 = robot.state([0.3, 0.5], [2.0, -3.0], [0.4, 0.3], [1.0, 0.0])
    res = ep.simulate(robot, None, x0, t_final=3.0)
    energy = np.array([robot.energy(x) for x in res.x])
    # The frictionless, undamped run gives the integrator's own energy error per sample (RK4
    # damps oscillations slightly, and the swinging arm's energy wobbles by that much).
    # (Without friction the undamped arm swings past its joint limits: no stops there.)
    free = ep.simulate(robot, None, x0, t_final=3.0, friction=False, joint_limits="ignore")
    tol = 2 * np.max(np.abs(np.diff([robot.energy(x) for x in free.x])))
    assert tol < 1e-5
    assert np.all(np.diff(energy) <= tol)
    assert energy[0] - energy[-1] > 19.0  # from 13.9 J swinging to -5.97 J at rest
    # Everything stuck well before the end: links and motors exactly at rest.
    assert np.all(res.x[-1000:, 2:4] == 0.0) and np.all(res.x[-1000:, 6:8] == 0.0)
    assert np.all(res.x[-1000:] == res.x[-1])


def test_sliding_friction_torque_is_friction_sliding_torque() -> None:
    """While every link and motor slides, the friction the simulated motion shows, the mass
    times the acceleration the friction-free model lacks, M(q)(q̈ − q̈_free) for the links and
    B(θ̈ − θ̈_free) for the motors, is ``Friction.sliding_torque(v, sign v)`` of each: Coulomb,
    the Stribeck rise e^{−(v/v_s)²} and the viscous part, with their signs."""
    base = ep.load_robot("two_link")
    assert isinstance(base, ep.ElasticJointRobot)
    joint = ep.Friction(coulomb=[0.8, 0.3], static=[1.6, 0.6], stribeck_velocity=0.6, viscous=0.2)
    motor = ep.Friction(coulomb=0.2, static=0.5, stribeck_velocity=0.8, viscous=[0.05, 0.1])
    robot = ep.ElasticJointRobot(
        base.arm,
        base.joint_stiffness,
        base.motor_inertia,
        joint_friction=joint,
        motor_friction=motor,
    )
    dt = 1e-3
    # From rest on the springs, links and motors set moving together: a smooth motion (the
    # stencil's error is then far below the friction torques, 2e-5 N·m).
    q0, _, theta0, _ = robot.split(robot.rest_state([0.3, 0.5]))
    x0 = robot.state(q0, [1.5, -1.2], theta0, [1.5, -1.2])
    res = ep.simulate(robot, None, x0, t_final=0.5, dt_control=dt)
    v = np.hstack([res.x[:, 2:4], res.x[:, 6:8]])  # link and motor velocities
    # Accelerations by the five-point stencil (error O(dt⁴)) where every coordinate slides
    # the same way over the stencil.
    acc = (-v[4:] + 8 * v[3:-1] - 8 * v[1:-3] + v[:-4]) / (12 * dt)
    k = np.arange(2, len(v) - 2)
    window = np.stack([v[k + j] for j in range(-2, 3)])
    sliding = (np.abs(window).min(axis=0) > 0.05).all(axis=1)
    sliding &= (np.sign(window) == np.sign(v[k])).all(axis=(0, 2))
    assert sliding.sum() > 100
    B = np.diag(robot.motor_inertia)
    checked = 0
    for i in k[sliding][::10]:
        x = res.x[i]
        free = robot.dynamics(x, np.zeros(robot.nu))
        q, dq, _, dtheta = robot.split(x)
        a = acc[i - 2]
        link = robot.arm.mass_matrix(q) @ (a[:2] - free[2:4])
        rotor = B @ (a[2:] - free[6:8])
        assert link == pytest.approx(joint.sliding_torque(dq, np.sign(dq)), abs=1e-4)
        assert rotor == pytest.approx(motor.sliding_torque(dtheta, np.sign(dtheta)), abs=1e-4)
        checked += 1
    assert checked > 10
    # The states cover the Stribeck region: the law's exponential part matters there.
    stribeck = np.exp(-((v[k[sliding], :2] / 0.6) ** 2))
    assert stribeck.max() > 0.9 and stribeck.min() < 0.05


# -- equivalence without friction --------------------------------------------------------------
def test_zero_or_disabled_friction_is_the_frictionless_run_bit_for_bit() -> None:
    base = ep.load_robot("two_link")
    assert isinstance(base, ep.ElasticJointRobot)
    assert not has_friction(base) and base.joint_friction is not None  # the bundled zeros
    plain = ep.ElasticJointRobot(base.arm, base.joint_stiffness, base.motor_inertia)
    assert plain.joint_friction is None and plain.motor_friction is None
    x0 = plain.state([0.3, 0.5], [1.0, 0.0])
    ref = ep.simulate(plain, None, x0, t_final=0.2)
    zero = ep.ElasticJointRobot(
        base.arm,
        base.joint_stiffness,
        base.motor_inertia,
        joint_friction=ep.Friction(0.0, stribeck_velocity=0.3),
        motor_friction=ep.Friction(),
    )
    assert np.array_equal(ep.simulate(zero, None, x0, t_final=0.2).x, ref.x)
    rough = ep.ElasticJointRobot(
        base.arm, base.joint_stiffness, base.motor_inertia, joint_friction=ep.Friction(1.0)
    )
    assert np.array_equal(ep.simulate(rough, None, x0, t_final=0.2, friction=False).x, ref.x)
    assert not np.array_equal(ep.simulate(rough, None, x0, t_final=0.2).x, ref.x)
    with pytest.raises(ep.InvalidArgument, match="`friction` must be True or False, got 'no'"):
        ep.simulate(rough, None, x0, t_final=0.2, friction="no")  # type: ignore[arg-type]


# -- the antagonistic kind -------------------------------------------------------------------
def test_antagonistic_links_come_to_rest_and_stay_with_motors_held() -> None:
    base = ep.load_robot("two_link_vsa")
    assert isinstance(base, ep.AntagonisticRobot)
    robot = ep.AntagonisticRobot(
        base.arm,
        base.spring,
        base.motor_radius,
        base.joint_radius,
        base.motor_inertia,
        0.0,
        0.0,
        joint_friction=ep.Friction([1.0, 0.5], [1.2, 0.6], stribeck_velocity=0.05),
        # Breakaway above the pretension r_m F(ε) of every motor (at most 40 N·m).
        motor_friction=ep.Friction(45.0, [50.0, 50.0, 48.0, 48.0], stribeck_velocity=1.0),
    )
    assert robot.motor_friction is not None and robot.motor_friction.static.shape == (4,)
    x0 = robot.state([0.3, 0.5], [1.0, -1.0], stiffness=[20.0, 10.0])
    res = ep.simulate(robot, None, x0, t_final=3.0)
    assert np.all(res.theta == res.theta[0])  # the motors never moved
    energy = np.array([robot.energy(x) for x in res.x])
    assert np.all(np.diff(energy) <= 1e-9)
    assert np.all(res.x[-100:, 2:4] == 0.0) and np.all(res.q[-100:] == res.q[-1])
    # The links stick at 0.27 s; DOP853 segments with the same event location agree.
    adaptive = ep.simulate(robot, None, x0, t_final=0.4, method="adaptive")
    assert np.all(adaptive.x[-100:, 2:4] == 0.0)
    assert np.allclose(adaptive.q[-1], res.q[-1], atol=1e-8, rtol=0)


# -- parameters ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"coulomb": -1.0}, r"`coulomb` must be non-negative, got -1\."),
        ({"coulomb": 1.0, "static": 0.5}, r"`static` \(breakaway torque\) must be at least"),
        ({"stribeck_velocity": 0.0}, r"`stribeck_velocity` must be positive, got 0\."),
        ({"viscous": [0.1, -0.2]}, r"`viscous` must be non-negative, got \[ 0\.1 -0\.2\]"),
        ({"coulomb": [[1.0]]}, r"`coulomb` must be a number or a 1-D array, got shape \(1, 1\)"),
        ({"coulomb": "a"}, r"`coulomb` must be a number or a numeric array, got 'a'"),
        ({"static": float("nan")}, r"`static` must be finite, got nan"),
        ({"coulomb": [1.0, 2.0], "viscous": [0, 0, 0]}, r"shapes \(2,\), \(2,\), \(\), \(3,\)"),
    ],
)
def test_friction_parameters_are_checked(kwargs: dict, message: str) -> None:
    with pytest.raises(ep.InvalidArgument, match=message):
        ep.Friction(**kwargs)


def test_robots_check_the_friction_sizes() -> None:
    base = ep.load_robot("two_link_vsa")
    assert isinstance(base, ep.AntagonisticRobot)
    arm = base.arm
    with pytest.raises(ep.InvalidArgument, match=r"`joint_friction\.coulomb` must be a number"):
        ep.ElasticJointRobot(arm, 100.0, 0.1, joint_friction=ep.Friction([1.0, 2.0, 3.0]))
    with pytest.raises(ep.InvalidArgument, match=r"`motor_friction` must be an elastic_pin"):
        ep.ElasticJointRobot(arm, 100.0, 0.1, motor_friction=1.0)  # type: ignore[arg-type]
    with pytest.raises(ep.InvalidArgument, match=r"have 2 or 4 entries, got shape \(3,\)"):
        ep.AntagonisticRobot(
            arm, base.spring, 0.02, 0.04, 0.026, motor_friction=ep.Friction([1.0, 2.0, 3.0])
        )
    two = ep.Friction([1.0, 2.0])
    vsa = ep.AntagonisticRobot(arm, base.spring, 0.02, 0.04, 0.026, motor_friction=two)
    assert vsa.motor_friction is not None
    assert np.array_equal(vsa.motor_friction.coulomb, [1.0, 2.0, 1.0, 2.0])  # α, then β


FRICTION = {
    "coulomb": 0.3,
    "coulomb_reason": "test",
    "static": 0.45,
    "static_reason": "test",
    "stribeck_velocity": 0.02,
    "stribeck_velocity_reason": "test",
    "viscous": 0.01,
    "viscous_reason": "test",
}


def bundled_file(name: str, tmp_path: Path, edit) -> Path:
    data = json.loads((URDF_DIR / f"{name}.json").read_text())
    data["urdf"] = str(URDF_DIR / data["urdf"])
    edit(data)
    path = tmp_path / f"{name}_friction.json"
    path.write_text(json.dumps(data))
    return path


def test_parameter_files_round_trip_the_friction(tmp_path: Path) -> None:
    def elastic(data: dict) -> None:
        data["joints"][1]["joint_friction"] = FRICTION
        del data["joints"][0]["joint_friction"]
        data["joints"][0]["motor_friction"] = FRICTION | {"static": 0.5}

    robot = ep.load_robot(bundled_file("two_link", tmp_path, elastic))
    assert robot.joint_friction is not None and robot.motor_friction is not None
    assert np.array_equal(robot.joint_friction.coulomb, [0.0, 0.3])  # joint 1 has none: zero
    assert np.array_equal(robot.joint_friction.viscous, [0.0, 0.01])
    assert np.array_equal(robot.motor_friction.static, [0.5, 0.0])

    def antagonistic(data: dict) -> None:
        for joint in data["joints"]:
            del joint["joint_friction"]
        data["joints"][1]["motor_friction"] = FRICTION | {"static": [0.5, 0.6]}

    vsa = ep.load_robot(bundled_file("two_link_vsa", tmp_path, antagonistic))
    assert vsa.joint_friction is None and vsa.motor_friction is not None
    assert np.array_equal(vsa.motor_friction.static, [0.0, 0.5, 0.0, 0.6])  # α1 α2 β1 β2
    assert np.array_equal(vsa.motor_friction.coulomb, [0.0, 0.3, 0.0, 0.3])


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda j: j.update(joint_friction=FRICTION | {"static": 0.1}),
            r"`joints\[0\]\.joint_friction\.static` must be at least "
            r"`joints\[0\]\.joint_friction\.coulomb` 0\.3",
        ),
        (
            lambda j: j["joint_friction"].pop("viscous"),
            r"`joints\[0\]\.joint_friction\.viscous` is missing",
        ),
        (
            lambda j: j.update(joint_friction=FRICTION | {"stribeck_velocity": 0}),
            r"`joints\[0\]\.joint_friction\.stribeck_velocity` must be a positive number, got 0",
        ),
        (
            lambda j: j.update(motor_friction=FRICTION | {"static": [0.5, 0.6]}),
            r"`joints\[0\]\.motor_friction\.static` must be a non-negative number, got \[0\.5",
        ),
        (
            lambda j: j.update(joint_friction=FRICTION | {"coulmb": 0.1}),
            r"`joints\[0\]\.joint_friction\.coulmb` is not a friction constant",
        ),
        (
            lambda j: j["joint_friction"].pop("coulomb_reason"),
            r"`joints\[0\]\.joint_friction\.coulomb_reason` is missing",
        ),
    ],
)
def test_parameter_file_friction_is_checked(edit, message: str) -> None:
    data = json.loads((URDF_DIR / "two_link.json").read_text())
    edit(data["joints"][0])
    with pytest.raises(ep.ParameterFileError, match=message):
        ep.validate_robot_file(data, "f.json")


def test_saved_results_record_and_rebuild_the_friction(tmp_path: Path) -> None:
    base = ep.load_robot("two_link_vsa")
    assert isinstance(base, ep.AntagonisticRobot)
    sea = ep.ElasticJointRobot(
        ep.load_arm("two_link"),
        [500.0, 300.0],
        0.05,
        joint_friction=ep.Friction([1.0, 0.5], [1.5, 0.6], stribeck_velocity=0.02),
    )
    vsa = ep.AntagonisticRobot(
        ep.load_arm("two_link"),
        base.spring,
        0.02,
        0.04,
        0.026,
        motor_friction=ep.Friction(45.0, [50.0, 50.0, 48.0, 48.0], viscous=0.01),
    )
    runs = (
        (sea, sea.state([0.3, 0.5], [1.0, 0.0])),
        (vsa, vsa.state([0.3, 0.5], [1.0, -1.0], stiffness=[20.0, 10.0])),
    )
    for robot, x0 in runs:
        res = ep.simulate(robot, None, x0, t_final=0.05)
        back = ep.load_result(res.save(tmp_path / f"{type(robot).__name__}.npz")).robot
        for name in ("joint_friction", "motor_friction"):
            mine, theirs = getattr(robot, name), getattr(back, name)
            assert (mine is None) == (theirs is None), name
            if mine is not None:
                for field in ("coulomb", "static", "stribeck_velocity", "viscous"):
                    assert np.array_equal(getattr(mine, field), getattr(theirs, field))
        again = ep.simulate(back, None, x0, t_final=0.05)
        assert np.array_equal(again.x, res.x)
    # A robot with other friction is refused as the one the result was simulated with.
    rough = ep.ElasticJointRobot(
        sea.arm, [500.0, 300.0], 0.05, joint_friction=ep.Friction([1.0, 0.5], [1.6, 0.6])
    )
    res = ep.simulate(sea, None, runs[0][1], t_final=0.01)
    res.save(tmp_path / "sea.npz")
    with pytest.raises(ep.InvalidArgument, match="joint_friction"):
        ep.load_result(tmp_path / "sea.npz", robot=rough)


def test_a_continued_friction_run_is_the_long_run_bit_for_bit(tmp_path: Path) -> None:
    """The modes are taken again from the state at the joint, and the fine steps of the
    Stribeck band from the state at each coarse step: nothing depends on where a run began."""
    from elastic_pin.simulation.record.continuation import continue_simulation

    arm = one_link(tmp_path, horizontal=True)
    robot = ep.ElasticJointRobot(
        arm,
        50.0,
        0.01,
        joint_friction=ep.Friction(0.4, 0.6, stribeck_velocity=0.001),
        motor_friction=ep.Friction(100.0),
    )
    x0 = robot.state([0.1], [0.0], [0.0], [0.0])
    whole = ep.simulate(robot, None, x0, t_final=0.8)
    for joint in (0.2, 0.385):  # during a swing, and within a ms of a reversal
        first = ep.simulate(robot, None, x0, t_final=joint)
        assert np.array_equal(continue_simulation(first, None, 0.8).x, whole.x)
