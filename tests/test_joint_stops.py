"""Hard stops at the joint limits (issue 11, point 1): statics, unilaterality, dissipation,
the error and ignore modes, step refinement, and the zollo_dexter regression."""

from __future__ import annotations

import importlib.util
import itertools
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import elastic_pin as ep
from elastic_pin import control
from elastic_pin.simulation.hybrid import stops
from elastic_pin.simulation.hybrid.stops import StopTorques

G_TORQUE = 9.81 * 0.25  # m g l_c of the one-link pendulum [N·m]
#: The compliant stops these tests are about (the former default; the default stops are exact,
#: tests/test_exact_stops.py).
COMPLIANT = ep.JointStops(stiffness_ratio=25.0)


def pendulum(arm: ep.Arm, **kwargs: float) -> ep.ElasticJointRobot:
    return ep.ElasticJointRobot(arm, stiffness=50.0, motor_inertia=0.05, **kwargs)


def test_pendulum_rests_at_the_limit_plus_the_static_penetration(limited_arm) -> None:
    """Released horizontally, the pendulum falls onto its lower stop and rests where the stop
    carries gravity: k δ = m g l_c cos(q_lo − δ)."""
    robot = pendulum(limited_arm, motor_damping=0.5, link_damping=0.5)
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    res = ep.simulate(robot, None, x0, 4.0, joint_limits=COMPLIANT)
    stops = StopTorques(robot, x0, COMPLIANT)
    k = stops.stiffness[0]
    delta = 0.0
    for _ in range(20):  # fixed point, contracting by G_TORQUE/k ≈ 2e-4 per iteration
        delta = G_TORQUE * np.cos(-0.5 - delta) / k
    assert 1e-4 < delta < 1e-2  # a hard stop, but a visible penetration to test against
    assert np.max(np.abs(res.dq[-10:])) < 1e-7  # at rest
    assert res.q[-1, 0] == pytest.approx(-0.5 - delta, abs=1e-4 * delta)
    assert res.at_joint_limit[-1, 0] == -1
    assert res.joint_limit_penetration[-1, 0] == pytest.approx(-delta, rel=1e-4)
    last = res.joint_limit_contacts[-1]
    assert (last.joint, last.side, last.end) == ("joint1", "lower", 4.0)
    # The default stiffness is the documented one: 25 times the joint's spring (50 N·m/rad),
    # damped critically on the link's inertia (constant for one link).
    m_eff = 1.0 / np.linalg.inv(limited_arm.mass_matrix([0.0]))[0, 0]
    assert k == 25.0 * 50.0
    assert stops.damping[0] == pytest.approx(2.0 * np.sqrt(k * m_eff), rel=1e-12)


def test_stop_pushes_and_never_pulls(limited_arm) -> None:
    robot = pendulum(limited_arm)
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    stops = StopTorques(robot, x0, ep.JointStops(stiffness=1e3, damping_ratio=1.0))
    k, d = 1e3, stops.damping[0]
    assert stops.torque(robot.state([0.49], [5.0], [0.0], [0.0])) is None  # inside
    tau, pen = stops.torque(robot.state([0.51], [0.1], [0.0], [0.0]))
    assert tau[0] == pytest.approx(-(k * 0.01 + d * 0.1), rel=1e-9) and pen[0] > 0
    tau, _ = stops.torque(robot.state([-0.52], [-0.1], [0.0], [0.0]))
    assert tau[0] == pytest.approx(k * 0.02 + d * 0.1, rel=1e-9)
    # Leaving the stop fast: the damper would pull, the stop does not.
    for q, dq in ((0.5001, -10.0), (-0.5001, 10.0)):
        tau, _ = stops.torque(robot.state([q], [dq], [0.0], [0.0]))
        assert tau[0] == 0.0


def test_energy_dissipated_by_the_stop_is_non_negative(limited_arm) -> None:
    """A conservative pendulum bouncing on its stops: out of contact the energy never grows;
    with an undamped stop it is kept to integrator accuracy."""
    robot = pendulum(limited_arm)
    x0 = robot.state([0.3], [3.0], [0.3], [3.0])
    for zeta in (0.0, 0.5, 1.0):
        stops = ep.JointStops(stiffness=3e3, damping_ratio=zeta)
        res = ep.simulate(robot, None, x0, 1.0, joint_limits=stops, method=ep.RK4(step_ratio=0.2))
        assert len(res.joint_limit_contacts) >= 2
        free = np.all(res.at_joint_limit == 0, axis=1)
        E = res.energy[free]
        jumps = np.diff(E)[np.diff(np.flatnonzero(free)) > 1]  # across each contact
        assert len(jumps) >= 2
        if zeta == 0.0:
            # Kept to RK4's accuracy on the bounce at step_ratio 0.2 (measured 1.6e-5; 2.4e-3
            # before the onset and release were located within the steps).
            assert np.all(np.abs(jumps) < 5e-5 * E[0])
        else:
            assert np.all(jumps < 0.0) and E[-1] < 0.9 * E[0]
        assert np.all(np.abs(np.diff(E)[np.diff(np.flatnonzero(free)) == 1]) < 1e-8 * E[0])


def test_error_mode_names_the_joint_side_time_and_position(limited_arm) -> None:
    robot = pendulum(limited_arm)
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    with pytest.raises(ep.JointLimitError, match=r"'joint1' passed its lower limit -0.5") as info:
        ep.simulate(robot, None, x0, 2.0, joint_limits="error")
    err = info.value
    reference = ep.simulate(robot, None, x0, 2.0, joint_limits="ignore")
    k = int(np.argmax(reference.q[:, 0] < -0.5))
    assert (err.joint, err.side, err.limit) == ("joint1", "lower", -0.5)
    assert err.time == pytest.approx(reference.time[k], abs=1e-12)
    assert err.position == reference.q[k, 0]


def _today(robot: ep.ActuatedRobot, x0: np.ndarray, t_final: float, dt: float) -> np.ndarray:
    """The free-motion RK4 loop as simulate ran it before joint stops (no controller)."""
    advance, _ = ep.RK4().stepper(ep.simulation.Plant(robot, x0, dt))
    w = robot.input_term(np.zeros(robot.nu))
    xs = [x0]
    for k in range(round(t_final / dt)):
        xs.append(advance(xs[-1], w, k * dt))
    return np.array(xs)


def test_ignore_reproduces_the_free_run_bit_for_bit(limited_arm) -> None:
    robot = pendulum(limited_arm)
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    res = ep.simulate(robot, None, x0, 1.0, method="rk4", joint_limits="ignore")
    assert np.array_equal(res.x, _today(robot, x0, 1.0, 1e-3))
    assert res.q.min() < -1.0  # it does pass the limit


@pytest.mark.parametrize("kind", ["elastic", "antagonistic", "wall_far_away"])
def test_default_far_from_limits_is_bit_identical_to_ignore(kind, two_link_vsa) -> None:
    robot: ep.ActuatedRobot = ep.load_robot("two_link")
    q0 = np.array([0.3, 0.5])
    x0 = robot.state(q0, 0.3 * np.ones(2), q0 + 0.01, np.zeros(2))
    env = None
    if kind == "antagonistic":
        robot = two_link_vsa
        x0 = robot.rest_state(q0, 20.0)
    elif kind == "wall_far_away":
        env = ep.ElasticWall([0.0, 0.0, -5.0], [0.0, 0.0, 1.0], 1e6)
    t_final = 0.1 if kind == "antagonistic" else 0.3  # before the unheld cables go slack
    a = ep.simulate(robot, None, x0, t_final, environment=env)
    b = ep.simulate(robot, None, x0, t_final, environment=env, joint_limits="ignore")
    assert np.array_equal(a.x, b.x)
    assert not a.at_joint_limit.any() and a.min_step == a.step
    # Within the limits (±π) all along, but far from them is a claim about the run: check it.
    assert np.abs(a.q).max() < 3.0


@pytest.mark.parametrize("zeta", [0.0, 1.0])
def test_halving_the_step_ratio_refines_the_bounce_at_rk4_order(limited_arm, zeta) -> None:
    """The bounce on a stop converges at RK4's fourth order: each halving of step_ratio
    divides the change of the end state by about 2⁴ = 16 (measured 18-26), because the onset
    and the release are located within the steps. (Stepping across them, the damped stop's
    force jump at the onset gave ratios of 3.8 and 8.6.)"""
    robot = ep.ElasticJointRobot(limited_arm, stiffness=200.0, motor_inertia=0.05)
    x0 = robot.state([0.4], [2.0], [0.4], [2.0])
    stops = ep.JointStops(stiffness=2e3, damping_ratio=zeta)
    ends = [
        ep.simulate(robot, None, x0, 0.2, 1e-2, method=ep.RK4(step_ratio=r), joint_limits=stops)
        for r in (0.4, 0.2, 0.1, 0.05)
    ]
    assert ends[0].min_step < ends[0].step  # the bounce was refined
    assert len(ends[-1].joint_limit_contacts) == 1
    changes = [np.abs(a.x[-1] - b.x[-1]).max() for a, b in itertools.pairwise(ends)]
    assert changes[0] > 1e-4  # the bounce is resolved differently, so the test can fail
    ratios = np.array(changes[:-1]) / np.array(changes[1:])
    assert np.all(ratios > 12.0) and np.all(ratios < 32.0), ratios


def test_joints_without_limits_have_no_stops(limited_arm) -> None:
    model = pin.Model(limited_arm.model)
    model.lowerPositionLimit = np.array([-np.inf])
    model.upperPositionLimit = np.array([np.inf])
    robot = pendulum(ep.Arm(model, "tool"))
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    res = ep.simulate(robot, None, x0, 1.0, method="rk4")
    assert np.array_equal(res.x, _today(robot, x0, 1.0, 1e-3))
    assert not res.at_joint_limit.any() and res.joint_limit_contacts == []


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("bounce", "`joint_limits` must be 'stop', 'error', 'ignore' or ep.JointStops"),
        (3, "`joint_limits` must be"),
        (ep.JointStops(stiffness=[1.0, 2.0]), r"`stiffness` must have shape \(1,\)"),
    ],
)
def test_bad_joint_limits_are_named(limited_arm, value, message) -> None:
    robot = pendulum(limited_arm)
    with pytest.raises(ep.InvalidArgument, match=message):
        ep.simulate(robot, None, robot.state([0.0], [0.0], [0.0], [0.0]), 0.01, joint_limits=value)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"stiffness": -1.0}, "`stiffness` must be a positive number, got -1.0"),
        ({"damping_ratio": float("nan")}, "`damping_ratio` must be a non-negative number"),
        ({"stiffness_ratio": 0.0}, "`stiffness_ratio` must be a positive number, got 0.0"),
        ({"damping_ratio": [-1.0]}, "`damping_ratio` must be non-negative"),
        ({"restitution": 1.5}, r"`restitution` must be within \[0, 1\], got 1.5"),
        ({"restitution": -0.1}, "`restitution` must be a non-negative number"),
        ({"rest_velocity": 0.0}, "`rest_velocity` must be a positive number, got 0.0"),
    ],
)
def test_joint_stops_options_are_checked(kwargs, message) -> None:
    with pytest.raises(ep.InvalidArgument, match=message):
        ep.JointStops(**kwargs)


def _zollo_dexter_eq6():
    spec = importlib.util.spec_from_file_location(
        "zollo_dexter_demo", Path(__file__).parents[1] / "demos" / "zollo_dexter.py"
    )
    assert spec is not None and spec.loader is not None
    demo = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = demo
    spec.loader.exec_module(demo)
    robot = ep.load_robot("dexter")
    q0 = ep.robot_spec("dexter").start_configuration
    path, q_d = demo.plan(robot, q0, demo.X_D)
    law = control.CartesianCompliance(
        robot, path, demo.KP_CONSTANT, demo.KD, q_d=q_d, gravity="constant", t_end=demo.MOVE_TIME
    )
    return robot, law, robot.rest_state(q0)


def test_zollo_dexter_eq6_run_stays_within_its_limits() -> None:
    """Regression: the demo's eq. 6 upward run drove joint 2 to 3.13 rad and joint 4 to −20.9
    rad against limits of ±1 and ±2 rad. With the default (exact) stops joint 2 stops at its
    upper limit within 1e-9 rad; compliant stops hold it within 1e-4 rad and refine the step
    while engaged."""
    robot, law, x0 = _zollo_dexter_eq6()
    lo, hi = robot.arm.lower_limits, robot.arm.upper_limits
    free = ep.simulate(robot, law, x0, 2.6, joint_limits="ignore")
    assert free.q[-1, 1] > hi[1] + 0.1  # the reproduction: well past the limit
    for limits, tolerance in (("stop", 1e-9), (COMPLIANT, 1e-4)):
        res = ep.simulate(robot, law, x0, 2.6, joint_limits=limits)
        assert np.all(res.q <= hi + tolerance) and np.all(res.q >= lo - tolerance)
        first = res.joint_limit_contacts[0]
        assert (first.joint, first.side) == ("joint2", "upper")
        onset = free.time[np.argmax(free.q[:, 1] > hi[1])]
        assert first.start == pytest.approx(onset, abs=2e-3)
    assert res.min_step < res.step


def test_adaptive_method_agrees_on_the_bounce(limited_arm) -> None:
    """DOP853 with the stops in its right-hand side (redone at the stop's step where one acts)
    against RK4 at a fine step: the same bounce to 1e-6 (measured 3e-8)."""
    robot = ep.ElasticJointRobot(limited_arm, stiffness=200.0, motor_inertia=0.05)
    x0 = robot.state([0.4], [2.0], [0.4], [2.0])
    stops = ep.JointStops(stiffness=2e3, damping_ratio=1.0)
    ref = ep.simulate(robot, None, x0, 0.2, 1e-2, method="adaptive", joint_limits=stops)
    rk4 = ep.simulate(
        robot, None, x0, 0.2, 1e-2, method=ep.RK4(step_ratio=0.05), joint_limits=stops
    )
    assert np.abs(rk4.x[-1] - ref.x[-1]).max() < 1e-6
    (contact,) = ref.joint_limit_contacts
    assert contact.max_penetration == pytest.approx(
        rk4.joint_limit_contacts[0].max_penetration, rel=1e-3
    )


def test_error_mode_refuses_a_start_beyond_a_limit(limited_arm) -> None:
    robot = pendulum(limited_arm)
    with pytest.raises(ep.JointLimitError, match=r"upper limit 0.5 at t = 0 s \(position 0.6\)"):
        ep.simulate(
            robot, None, robot.state([0.6], [0.0], [0.6], [0.0]), 0.1, joint_limits="error"
        )


def test_a_run_continued_on_its_stop_repeats_the_long_run(limited_arm) -> None:
    """The stops and the refined steps are functions of the robot and of each period's start,
    so a run continued mid-contact (or before or after one) equals the long run bit for bit."""
    robot = pendulum(limited_arm, motor_damping=0.2, link_damping=0.05)
    x0 = robot.state([0.0], [0.0], [0.0], [0.0])
    full = ep.simulate(robot, None, x0, 1.0)
    for split in (0.25, 0.3, 0.6):  # before, during and after contacts with the lower stop
        first = ep.simulate(robot, None, x0, split)
        whole = ep.continue_simulation(first, None, 1.0)
        assert np.array_equal(whole.x, full.x)
        assert np.array_equal(whole.at_joint_limit, full.at_joint_limit)
    assert full.at_joint_limit[250:300].any()  # the 0.3 s split is inside a contact


def test_stops_with_friction_refine_the_step_and_converge() -> None:
    """A joint with dry friction driven into a stiff stop (1e6 N·m/rad, ω ≈ 5800 rad/s, far
    beyond the 1 ms free step): the stick-slip stepper refines its steps while the stop acts.
    The onset is not located inside a step, so near the impact the error falls at first order
    (not fourth); without the refinement the step stayed at 1 ms whatever step_ratio said."""
    arm = ep.load_arm("two_link")
    robot = ep.ElasticJointRobot(
        arm,
        stiffness=[500.0, 300.0],
        motor_inertia=[0.142, 0.034],
        joint_friction=ep.Friction(coulomb=[2.0, 1.0], static=[3.0, 1.5], stribeck_velocity=0.05),
        motor_friction=ep.Friction(coulomb=0.5),
    )
    q0 = np.array([0.3, 2.8])
    law = control.JointPD(robot, np.array([0.3, 3.6]), K_P=150.0, K_D=8.0)
    x0 = robot.rest_state(q0)
    stops = ep.JointStops(stiffness=1e6)
    reference = ep.simulate(robot, law, x0, 0.3, method="adaptive", joint_limits=stops)
    errors, final = [], []
    for ratio in (0.5, 0.125, 0.03125):
        run = ep.simulate(robot, law, x0, 0.3, method=ep.RK4(step_ratio=ratio), joint_limits=stops)
        assert run.joint_limit_contacts and run.joint_limit_contacts[0].joint == "joint2"
        errors.append(float(np.abs(run.q - reference.q).max()))
        final.append(float(np.abs(run.q[-1] - reference.q[-1]).max()))
    # Measured 1.0e-2, 2.7e-3, 7.4e-4 rad near the impact; 4.2e-4, 1.9e-4, 1.6e-5 at the end
    # (without the refinement: 1.2e-2 and 5.3e-3 at the default and at 0.125 alike).
    assert errors[0] < 2e-2 and final[0] < 1e-3
    assert errors[1] < errors[0] / 3 and errors[2] < errors[1] / 3
    assert final[2] < final[0] / 10
    # The link rests on the stop.
    assert arm.upper_limits[1] < reference.q[-1, 1] < arm.upper_limits[1] + 1e-3


def test_joint_limits_error_mode_holds_with_friction() -> None:
    """With dry friction the stick-slip stepper runs; ``joint_limits="error"`` still raises at
    the first sample past a limit, naming the joint, with the record up to it."""
    arm = ep.load_arm("two_link")
    robot = ep.ElasticJointRobot(
        arm,
        stiffness=[500.0, 300.0],
        motor_inertia=[0.142, 0.034],
        joint_friction=ep.Friction(coulomb=[2.0, 1.0]),
    )
    law = control.JointPD(robot, np.array([0.3, 3.6]), K_P=150.0, K_D=8.0)
    x0 = robot.rest_state(np.array([0.3, 2.8]))
    with pytest.raises(ep.JointLimitError, match="joint2") as info:
        ep.simulate(robot, law, x0, 0.3, joint_limits="error")
    partial = info.value.result
    assert partial is not None and not partial.success
    assert np.all(partial.q[:, 1] <= arm.upper_limits[1])
    ignored = ep.simulate(robot, law, x0, 0.3, joint_limits="ignore")
    first_beyond = int(np.argmax(ignored.q[:, 1] > arm.upper_limits[1]))
    assert len(partial.time) == first_beyond  # every sample before the first one beyond
    with pytest.raises(ep.JointLimitError, match="joint2"):  # already beyond at t = 0
        ep.simulate(robot, law, robot.rest_state(np.array([0.3, 3.2])), 0.1, joint_limits="error")


def two_link_arm(tmp_path: Path, joint2_limits: tuple[float, float] | None = None) -> ep.Arm:
    """The bundled two-link arm, with joint 2's limits replaced when given."""
    source = Path(str(ep.robot_spec("two_link").source)).with_suffix(".urdf")
    text = source.read_text()
    if joint2_limits is not None:
        old = 'lower="-3.141592653589793" upper="3.141592653589793" effort="20"'
        assert text.count(old) == 1
        lo, hi = joint2_limits
        text = text.replace(old, f'lower="{lo}" upper="{hi}" effort="20"')
    path = tmp_path / "two_link.urdf"
    path.write_text(text)
    return ep.load_arm(path)


def effective_inertias(q2: np.ndarray) -> np.ndarray:
    """1/(M⁻¹)_ii of the two-link arm in closed form (its URDF: m1 = 2, m2 = 1 kg, l = 0.5 m,
    rods): with c = cos q2, M11 = 1/2 + c/4, M12 = 1/12 + c/8, M22 = 1/12, so that
    M11 − M12²/M22 = 5/12 − 3c²/16 and M22 − M12²/M11 = 1/12 − (1/12 + c/8)²/(1/2 + c/4)."""
    c = np.cos(q2)
    m11, m12, m22 = 0.5 + c / 4, 1 / 12 + c / 8, 1 / 12
    return np.stack([m11 - m12**2 / m22, m22 - m12**2 / m11], axis=-1)


def test_stops_are_sized_from_the_smallest_effective_inertia(tmp_path: Path) -> None:
    """Both minima over q2 are at q2 = 0 (c = 1): [11/48, 11/432] kg·m², at the neutral
    configuration, which the search includes; with joint 2 limited to [1, 3] rad, joint 1's
    is at q2 = 3, which only the configurations drawn within the limits approach (joint 2's
    at q2 = 1, the neutral configuration clipped to the limits)."""
    free = stops.smallest_effective_inertia(two_link_arm(tmp_path))
    assert free == pytest.approx([11 / 48, 11 / 432], rel=1e-12)
    limited = stops.smallest_effective_inertia(two_link_arm(tmp_path, (1.0, 3.0)))
    dense = effective_inertias(np.linspace(1.0, 3.0, 20001)).min(axis=0)
    assert np.all(limited >= dense * (1 - 1e-12)) and limited == pytest.approx(dense, rel=0.03)
    neutral = effective_inertias(np.array(1.0))
    assert limited[0] < 0.7 * neutral[0] and limited[1] == pytest.approx(neutral[1], rel=1e-12)
    # The stops' default stiffness has the floor m_i·(100 rad/s)² for soft transmissions.
    soft = ep.ElasticJointRobot(two_link_arm(tmp_path), stiffness=1.0, motor_inertia=0.05)
    k = stops.default_stop_stiffness(soft, soft.rest_state([0.0, 0.0]), 25.0)
    assert k == pytest.approx(np.array([11 / 48, 11 / 432]) * stops.MIN_STOP_FREQUENCY**2)
