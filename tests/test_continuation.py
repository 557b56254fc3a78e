"""Continuing a run: 1 s and then 1 s more equals one run of 2 s, with stateful controllers,
references and filters; t0 in simulate; joining records."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import control

DT = 1e-3


class Integrating:
    """A motor PI law whose integral advances once per call: sampled twice at one instant it
    would drift from a long run."""

    def __init__(self, theta_d: np.ndarray, kp: float, ki: float, kd: float) -> None:
        self.theta_d, self.kp, self.ki, self.kd = theta_d, kp, ki, kd
        self.integral = np.zeros_like(theta_d)

    def reset(self) -> None:
        self.integral = np.zeros_like(self.theta_d)

    def __call__(self, t: float, m: ep.Measurement) -> np.ndarray:
        assert m.dtheta is not None
        error = self.theta_d - m.theta
        self.integral = self.integral + DT * error
        return self.kp * error + self.ki * self.integral - self.kd * m.dtheta


def compliance_setup() -> tuple[ep.ActuatedRobot, control.CartesianCompliance, object, np.ndarray]:
    """two_link following a quintic line (Zollo §5) under eq. 26 with the static link estimate
    (a warm-started solver), velocities from noisy state-variable filters (a random sequence)."""
    robot = ep.load_robot("two_link")
    assert isinstance(robot, ep.ElasticJointRobot)
    q0 = ep.robot_spec("two_link").start_configuration
    p0 = robot.arm.tool_pose(q0)[[0, 2]]
    path = control.QuinticLine(p0, p0 + np.array([-0.1, 0.1]), duration=1.5, t_start=0.2)
    law = control.CartesianCompliance(
        robot, path, 400.0, 4.0, gravity="static", t_end=2.0, q_guess=q0
    )
    sensors = control.FilteredSensors(robot, DT, 300.0, link=False, noise=1e-6, seed=4)
    return robot, law, sensors, robot.rest_state(q0)


def test_two_link_continued_equals_one_long_run() -> None:
    robot, law, sensors, x0 = compliance_setup()
    whole = ep.simulate(robot, law, x0, 2.0, DT, sensors=sensors)
    robot, law, sensors, x0 = compliance_setup()
    first = ep.simulate(robot, law, x0, 1.0, DT, sensors=sensors)
    joined = ep.continue_simulation(first, law, 2.0, sensors=sensors)
    assert len(joined.time) == len(whole.time) == 2001
    assert np.array_equal(joined.time, whole.time)  # the same instants, bit for bit
    assert np.abs(joined.x - whole.x).max() <= 1e-12
    assert np.abs(joined.u - whole.u).max() <= 1e-9  # torques: gains ~ 1e3 times the states
    assert np.abs(whole.x[-1] - whole.x[1000]).max() > 0.05  # the second second moves
    assert joined.success and joined.integrator == first.integrator


def test_two_link_vsa_continued_with_simulate_t0_equals_one_long_run() -> None:
    """Palli's decoupled law with filtered velocities (its filters ignore a second reading at
    one instant) continued by simulate(t0=..., reset=False, method=first.integrator). The
    step bound 0.011/ω_max gives 2 RK4 steps per period at the start (ω_max = 21.5 rad/s) and
    would give 3 at t = 1 s (22.3 rad/s): result.integrator keeps the first run's step."""
    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    qref = control.FilteredSteps([0.3, 0.5], [0.3], [[0.6, 0.3]], bandwidth=8.0, order=5)
    sref = control.Constant([20.0, 12.0]) + control.Sinusoid([6.0, 0.0], 0.5)

    def setup() -> tuple[control.FeedbackLinearization, control.FilteredSensors]:
        law = control.FeedbackLinearization(robot, qref, sref)
        return law, control.FilteredSensors(robot, DT, 300.0)

    rk4 = ep.RK4(step_ratio=0.011)
    law, sensors = setup()
    x0 = law.reference_state(0.0)
    whole = ep.simulate(robot, law, x0, 2.0, DT, sensors=sensors, method=rk4)
    law, sensors = setup()
    first = ep.simulate(robot, law, x0, 1.0, DT, sensors=sensors, method=rk4)
    assert rk4.substeps(robot, x0, DT) == 2 and rk4.substeps(robot, first.x[-1], DT) == 3
    second = ep.simulate(
        robot,
        law,
        first.x[-1],
        2.0,
        DT,
        sensors=sensors,
        t0=first.time[-1],
        reset=False,
        method=first.integrator,
    )
    assert second.time[0] == 1.0 and second.step == first.step == whole.step == DT / 2
    joined = ep.SimulationResult.concatenate([first, second])
    assert np.array_equal(joined.time, whole.time)
    assert np.abs(joined.x - whole.x).max() <= 1e-12
    assert np.abs(whole.q[-1] - whole.q[300]).max() > 0.1  # the step moved the links


def test_an_integrating_controller_is_not_sampled_twice_at_the_joint() -> None:
    robot = ep.load_robot("two_link")
    x0 = robot.rest_state(ep.robot_spec("two_link").start_configuration)
    target = x0[4:6] + np.array([0.2, -0.1])

    def law() -> Integrating:
        return Integrating(target, 200.0, 400.0, 5.0)

    whole = ep.simulate(robot, law(), x0, 2.0, DT)
    pi = law()
    joined = ep.continue_simulation(ep.simulate(robot, pi, x0, 1.0, DT), pi, 2.0)
    assert np.abs(joined.x - whole.x).max() <= 1e-12
    # Sampled again at t = 1 s by a plain continuation, the integral counts that error twice.
    pi = law()
    first = ep.simulate(robot, pi, x0, 1.0, DT)
    again = ep.simulate(robot, pi, first.x[-1], 2.0, DT, t0=1.0, reset=False)
    assert np.abs(again.x[-1] - whole.x[-1]).max() > 1e-9


def test_continuing_a_failed_run_from_its_record() -> None:
    """A controller that failed at 0.5 s, fixed, continues from the partial record to the end:
    the whole equals the run that never failed, and errors of the continuation carry the whole
    record."""
    robot = ep.load_robot("two_link")
    x0 = robot.rest_state(ep.robot_spec("two_link").start_configuration)
    pi = Integrating(x0[4:6] + 0.1, 200.0, 400.0, 5.0)
    whole = ep.simulate(robot, pi, x0, 1.0, DT)
    broken = {"on": True}

    def flaky(t: float, m: ep.Measurement) -> np.ndarray:
        if broken["on"] and t >= 0.5:
            raise RuntimeError("lost the bus")
        return pi(t, m)

    pi.reset()
    with pytest.raises(ep.ControllerError) as err:
        ep.simulate(robot, flaky, x0, 1.0, DT)
    broken["on"] = False
    joined = ep.continue_simulation(err.value.result, flaky, 1.0)
    assert np.abs(joined.x - whole.x).max() <= 1e-12 and joined.success

    def stop_late(t: float, m: ep.Measurement) -> np.ndarray:
        if t >= 1.2:
            raise KeyboardInterrupt
        return np.zeros(2)

    with pytest.raises(ep.SimulationInterrupted) as stop:
        ep.continue_simulation(joined, stop_late, 2.0)
    assert len(stop.value.result.time) == 1200 and stop.value.result.time[0] == 0.0


def test_t0_is_checked_and_names_its_arguments() -> None:
    robot = ep.load_robot("two_link")
    x0 = robot.rest_state([0.3, 0.5])
    for bad in (-1.0, float("nan"), float("inf"), "1"):
        with pytest.raises(ep.InvalidArgument, match="`t0`"):
            ep.simulate(robot, None, x0, 1.0, t0=bad)  # type: ignore[arg-type]
    with pytest.raises(ep.InvalidArgument, match=r"`t_final` 1 must be after `t0` 2"):
        ep.simulate(robot, None, x0, 1.0, t0=2.0)
    with pytest.raises(ep.InvalidArgument, match=r"`t0` 0\.5 plus a positive multiple"):
        ep.simulate(robot, None, x0, 1.0005001, t0=0.5)
    res = ep.simulate(robot, None, x0, 0.8, 0.1, t0=0.5)
    assert np.array_equal(res.time, 0.1 * np.arange(5.0, 9.0))  # a long run's instants k·dt
    odd = ep.simulate(robot, None, x0, 0.3 + 0.002, 1e-3, t0=0.3 + 1e-12)  # not on the grid
    assert odd.time[0] == 0.3 + 1e-12 and len(odd.time) == 3


def test_rk4_step_option_pins_the_step() -> None:
    robot = ep.load_robot("dexter")
    x0 = robot.rest_state(ep.robot_spec("dexter").start_configuration)
    free = ep.simulate(robot, None, x0, 0.002, method="rk4")
    assert free.integrator == ep.RK4(step=free.step)
    pinned = ep.simulate(robot, None, x0, 0.002, method=ep.RK4(step=free.step))
    assert pinned.step == free.step and np.array_equal(pinned.x, free.x)
    coarse = ep.simulate(robot, None, x0, 0.002, method=ep.RK4(step=3e-4))
    assert coarse.step == pytest.approx(1e-3 / 4, rel=1e-15)  # dt / ceil(dt / step)
    with pytest.raises(ep.InvalidArgument, match="`step`"):
        ep.RK4(step=0.0)


def test_joining_checks_that_records_follow_each_other() -> None:
    robot = ep.load_robot("two_link")
    x0 = robot.rest_state([0.3, 0.5])
    a = ep.simulate(robot, None, x0, 0.01)
    b = ep.continue_simulation(a, None, 0.02)
    assert len(b.time) == 21 and np.array_equal(b.time[:11], a.time)
    late = ep.simulate(robot, None, a.x[-1], 0.03, t0=0.02)
    with pytest.raises(ep.InvalidArgument, match=r"`results\[1\]` starts at t = 0.02 s"):
        ep.SimulationResult.concatenate([a, late])
    moved = ep.simulate(robot, None, a.x[-1] + 1e-9, 0.02, t0=0.01)
    with pytest.raises(ep.InvalidArgument, match="does not start from the last state"):
        ep.SimulationResult.concatenate([a, moved])
    coarse = ep.simulate(robot, None, a.x[-1], 0.02, 2e-3, t0=0.01)
    with pytest.raises(ep.InvalidArgument, match=r"samples every 0\.002 s"):
        ep.SimulationResult.concatenate([a, coarse])
    with pytest.raises(ep.InvalidArgument, match=r"\['reset', 't0'\] are fixed"):
        ep.continue_simulation(a, None, 0.02, t0=0.0, reset=True)


def test_the_default_stops_are_pinned_for_a_continued_run(tmp_path: Path) -> None:
    """The stiffness of compliant stops given by their ratio is 25 × the transmission's
    stiffness at the initial state,
    which moves with the state of an antagonistic joint: the result keeps the stops it used
    (stiffness pinned), continue_simulation and a saved record reuse them, so a continued run
    has the first run's stops, not those of its own start."""
    from elastic_pin.simulation.hybrid.stops import StopTorques

    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    q0 = np.array([0.3, 0.5])
    x0 = robot.rest_state(q0, [30.0, 15.0])
    compliant = ep.JointStops(stiffness_ratio=25.0)
    first = ep.simulate(robot, None, x0, 0.01, joint_limits=compliant)
    pinned = first.joint_limits
    assert isinstance(pinned, ep.JointStops) and pinned.stiffness is not None
    k0 = StopTorques(robot, x0, compliant).stiffness
    np.testing.assert_array_equal(StopTorques(robot, x0, pinned).stiffness, k0)
    softer = robot.rest_state(q0, [10.0, 8.0])  # a later state with a softer joint
    assert not np.allclose(StopTorques(robot, softer, compliant).stiffness, k0)
    np.testing.assert_array_equal(StopTorques(robot, softer, pinned).stiffness, k0)
    whole = ep.continue_simulation(first, None, 0.02)
    assert whole.joint_limits == pinned
    first.save(tmp_path / "first.npz")
    loaded = ep.load_result(tmp_path / "first.npz").joint_limits
    assert isinstance(loaded, ep.JointStops)
    np.testing.assert_array_equal(loaded.stiffness, pinned.stiffness)
    assert ep.simulate(robot, None, x0, 0.01, joint_limits="ignore").joint_limits == "ignore"
    # Exact stops (the default) have nothing to pin: the run keeps the options it was given.
    assert ep.simulate(robot, None, x0, 0.01).joint_limits == "stop"


def test_progress_of_a_continued_run_reports_tenths_of_its_own_span(
    capsys: pytest.CaptureFixture[str],
) -> None:
    robot = ep.load_robot("two_link")
    x0 = robot.rest_state([0.3, 0.5])
    ep.simulate(robot, None, x0, 10.1, t0=10.0, progress=True)
    lines = capsys.readouterr().err.splitlines()
    assert [line.split()[1] for line in lines] == [f"{10 + k / 100:.3f}" for k in range(1, 11)]
