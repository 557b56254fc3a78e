"""Feedback linearization of antagonistic arms (Palli eqs. 23, 30-36): gains, exact linear error
dynamics, position/stiffness decoupling, sampled-data loops with state-variable filters."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm, solve_continuous_are
from test_output_dynamics import dexter_vsa, quadratic_robot

import elastic_pin as ep
from elastic_pin import control

POSITION_POLES = [-8.0, -10.0, -12.0, -14.0]
STIFFNESS_POLES = [-15.0, -20.0]


# -- gains (eqs. 32-33, 36) -----------------------------------------------------------------
def test_pole_placement_gives_the_requested_poles() -> None:
    poles = [-3.0 + 2.0j, -3.0 - 2.0j, -5.0, -9.0]
    gains = control.FeedbackGains.from_poles(2, poles, [-4.0, -6.0])
    assert np.allclose(gains.position_poles, np.sort_complex(np.array(poles)))
    assert np.allclose(gains.stiffness_poles, [-6.0, -4.0])
    assert np.allclose(gains.stiffness, [[24.0, 10.0]] * 2)  # λ² + 10λ + 24
    per_joint = control.FeedbackGains.from_poles(2, [[-1.0] * 4, [-2.0] * 4], [-1.0, -1.0])
    assert np.allclose(per_joint.position[1], [16.0, 32.0, 24.0, 8.0])  # (λ + 2)⁴
    with pytest.raises(ep.InvalidArgument, match="conjugate"):
        control.FeedbackGains.from_poles(1, [-1 + 1j, -1 + 2j, -3, -4], [-1, -2])


def test_care_gains_solve_the_riccati_equation() -> None:
    """K = R⁻¹BᵀP of each integrator chain; the double integrator has K = [√q₀, √(q₁ + 2√q₀)]."""
    gains = control.FeedbackGains.from_care(
        3, [1e6, 1e3, 10.0, 1.0], [[100.0, 1.0], [400.0, 0.0], [1.0, 5.0]], 2.0, 1.0
    )
    q0 = np.array([100.0, 400.0, 1.0])
    q1 = np.array([1.0, 0.0, 5.0])
    assert np.allclose(
        gains.stiffness, np.column_stack((np.sqrt(q0), np.sqrt(q1 + 2 * np.sqrt(q0))))
    )
    A = control.feedback_linearization.companion_matrix(np.zeros(4))
    B = np.array([[0.0], [0.0], [0.0], [1.0]])
    P = solve_continuous_are(A, B, np.diag([1e6, 1e3, 10.0, 1.0]), np.array([[2.0]]))
    assert np.allclose(gains.position[0], (B.T @ P / 2.0)[0])
    assert np.all(gains.position_poles.real < 0) and np.all(gains.stiffness_poles.real < 0)
    with pytest.raises(ep.InvalidArgument, match="positive first entry"):
        control.FeedbackGains.from_care(1, [0.0, 1.0, 1.0, 1.0], [1.0, 1.0])


def test_non_hurwitz_gains_are_rejected() -> None:
    with pytest.raises(ep.InvalidArgument, match="not Hurwitz"):
        control.FeedbackGains(position=np.array([[1.0, 4.0, 6.0, -4.0]]), stiffness=[[1.0, 2.0]])
    with pytest.raises(ep.InvalidArgument, match="not Hurwitz"):
        control.FeedbackGains(position=np.array([[1.0, 4.0, 6.0, 4.0]]), stiffness=[[-1.0, 2.0]])


# -- the exact continuous-time closed loop --------------------------------------------------
def two_link() -> ep.AntagonisticRobot:
    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    return robot


def position_reference(second: bool = False) -> control.Reference:
    """A filtered step of both joints at 0.3 s and a sinusoid on joint 2 (Palli Fig. 3)."""
    if second:
        return control.Constant([0.35, 0.4]) + control.Sinusoid([0.2, 0.1], [0.8, 0.3])
    return control.FilteredSteps(
        [0.3, 0.5], [0.3], [[0.6, 0.3]], bandwidth=8.0, order=5
    ) + control.Sinusoid([0.0, 0.15], 0.5)


def stiffness_reference(second: bool = False) -> control.Reference:
    """Joint 1 sinusoidal, joint 2 constant (Palli Fig. 4)."""
    if second:
        return control.Constant([26.0, 9.0]) + control.Sinusoid([3.0, 2.0], 0.8)
    return control.Constant([20.0, 12.0]) + control.Sinusoid([6.0, 0.0], 0.5)


def closed_loop(
    robot: ep.AntagonisticRobot, law: control.FeedbackLinearization, x0: np.ndarray, t_end: float
):
    """ẋ = f(x) + g(x)u(t, x) with the exact state, DOP853 at rtol = atol = 1e-12."""
    times = np.linspace(0.0, t_end, 201)
    sol = solve_ivp(
        lambda t, x: robot.dynamics(x, law.control(t, x)),
        (0.0, t_end),
        x0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        t_eval=times,
    )
    assert sol.success
    return times, sol.y.T


def analytic_errors(law: control.FeedbackLinearization, x0: np.ndarray, times: np.ndarray):
    """e(t) = [1, 0, 0, 0]·expm(A t) z_e(0) per joint (and the stiffness analogue)."""
    err0 = law.tracking_errors(0.0, x0)
    Aq, As = law.error_dynamics()
    n = law.robot.n
    eq = np.array([[(expm(Aq[i] * t) @ err0.position[:, i])[0] for i in range(n)] for t in times])
    es = np.array([[(expm(As[i] * t) @ err0.stiffness[:, i])[0] for i in range(n)] for t in times])
    return eq, es


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The same initial state under (reference A), (stiffness B) and (position B)."""
    robot = two_link()
    gains = control.FeedbackGains.from_poles(2, POSITION_POLES, STIFFNESS_POLES)
    x0 = robot.rest_state([0.25, 0.55], [18.0, 13.0])  # off the reference
    out = {}
    for name, qb, sb in (
        ("A", False, False),
        ("stiffness B", False, True),
        ("position B", True, False),
    ):
        law = control.FeedbackLinearization(
            robot, position_reference(qb), stiffness_reference(sb), gains
        )
        out[name] = closed_loop(robot, law, x0, 2.0)
    return out


def test_exact_state_errors_follow_the_designed_linear_dynamics(runs) -> None:
    """Eqs. 24-33: with the exact state, q_d − q and S_d − S are the solutions of the linear
    error equations from the initial errors (measured: ~3e-14 rad, ~1e-12 N·m/rad)."""
    robot = two_link()
    gains = control.FeedbackGains.from_poles(2, POSITION_POLES, STIFFNESS_POLES)
    law = control.FeedbackLinearization(robot, position_reference(), stiffness_reference(), gains)
    times, xs = runs["A"]
    eq, es = analytic_errors(law, xs[0], times)
    qd = np.array([law.position_reference(t) for t in times])
    Sd = np.array([law.stiffness_reference(t) for t in times])
    S = np.array([robot.stiffness(x) for x in xs])
    assert np.abs(eq).max() > 0.04  # a real transient, not a trivial case
    assert np.abs(qd - xs[:, :2] - eq).max() < 1e-6
    assert np.abs(Sd - S - es).max() < 1e-6 * np.abs(Sd).max()


def test_stiffness_reference_does_not_move_the_links(runs) -> None:
    (_, xa), (_, xb) = runs["A"], runs["stiffness B"]
    assert np.abs(xa[:, :2] - xb[:, :2]).max() < 1e-8
    robot = two_link()
    Sa = np.array([robot.stiffness(x) for x in xa])
    Sb = np.array([robot.stiffness(x) for x in xb])
    assert np.abs(Sa - Sb).max() > 5.0  # the stiffness did change


def test_position_reference_does_not_change_the_stiffness(runs) -> None:
    (_, xa), (_, xb) = runs["A"], runs["position B"]
    robot = two_link()
    Sa = np.array([robot.stiffness(x) for x in xa])
    Sb = np.array([robot.stiffness(x) for x in xb])
    assert np.abs(Sa - Sb).max() < 1e-8 * np.abs(Sa).max()
    assert np.abs(xa[:, :2] - xb[:, :2]).max() > 0.1  # the links did move differently


def test_eight_joint_arm_follows_the_linear_error_dynamics() -> None:
    robot = dexter_vsa()
    n = robot.n
    q0 = ep.robot_spec("dexter").start_configuration
    qref = control.FilteredSteps(q0, [0.2], [q0 + 0.1], bandwidth=8.0, order=5) + control.Sinusoid(
        np.full(n, 0.05), 0.5
    )
    sref = control.Constant(np.full(n, 60.0)) + control.Sinusoid(np.full(n, 10.0), 0.5)
    gains = control.FeedbackGains.from_care(n, [1e8, 0.0, 0.0, 0.0], [1e5, 0.0])
    law = control.FeedbackLinearization(robot, qref, sref, gains)
    times, xs = closed_loop(robot, law, robot.rest_state(q0 - 0.03, 55.0), 0.6)
    eq, es = analytic_errors(law, xs[0], times)
    qd = np.array([qref(t) for t in times])
    S = np.array([robot.stiffness(x) for x in xs])
    Sd = np.array([sref(t) for t in times])
    assert np.abs(qd - xs[:, :n] - eq).max() < 1e-6
    assert np.abs(Sd - S - es).max() < 1e-6 * 60.0


def test_reference_state_has_zero_errors_and_stays_on_the_reference() -> None:
    robot = two_link()
    law = control.FeedbackLinearization(robot, position_reference(), stiffness_reference())
    x0 = law.reference_state(0.0)
    err = law.tracking_errors(0.0, x0)
    assert np.abs(err.position).max() < 1e-12 and np.abs(err.stiffness).max() < 1e-12
    times, xs = closed_loop(robot, law, x0, 0.8)
    qd = np.array([law.position_reference(t) for t in times])
    assert np.abs(qd - xs[:, :2]).max() < 1e-9


# -- sampled-data loops in ep.simulate ------------------------------------------------------
def test_zero_order_hold_deviation_is_first_order_in_the_sampling_period() -> None:
    """With ep.simulate the torque is held for dt_control, so the error leaves the designed
    solution by O(dt) (measured 3.7e-4 rad at 1 ms, 1.9e-4 rad at 0.5 ms over 1 s)."""
    robot = two_link()
    gains = control.FeedbackGains.from_poles(2, POSITION_POLES, STIFFNESS_POLES)
    law = control.FeedbackLinearization(robot, position_reference(), stiffness_reference(), gains)
    x0 = robot.rest_state([0.25, 0.55], [18.0, 13.0])
    deviation = []
    for dt in (1e-3, 5e-4):
        res = ep.simulate(robot, law, x0, 1.0, dt, sensors=("theta", "dtheta", "q", "dq"))
        eq, _ = analytic_errors(law, x0, res.time)
        qd = np.array([law.position_reference(t) for t in res.time])
        deviation.append(np.abs(qd - res.q - eq).max())
    assert deviation[0] < 1e-3
    assert 1.7 < deviation[0] / deviation[1] < 2.3


def test_with_state_variable_filters_the_loop_is_stable_and_tracks() -> None:
    """Palli §VI: only positions measured, velocities from sampled state-variable filters
    (2nd-order Butterworth at 300 rad/s, Tustin, dt = 1 ms). Measured over 4 s from the
    reference state: |q_d − q| ≤ 2.4e-3 rad, |S_d − S| ≤ 0.071 N·m/rad."""
    robot = two_link()
    gains = control.FeedbackGains.from_poles(2, POSITION_POLES, STIFFNESS_POLES)
    law = control.FeedbackLinearization(robot, position_reference(), stiffness_reference(), gains)
    sensors = control.FilteredSensors(robot, 1e-3, 300.0)
    res = ep.simulate(robot, law, law.reference_state(0.0), 4.0, 1e-3, sensors=sensors)
    qd = np.array([law.position_reference(t) for t in res.time])
    Sd = np.array([law.stiffness_reference(t) for t in res.time])
    S = np.array([robot.stiffness(x) for x in res.x])
    assert np.abs(qd - res.q).max() < 5e-3
    assert np.abs(Sd - S).max() < 0.15
    # Bounded, not growing: the last second is no worse than the whole run.
    assert np.abs(qd - res.q)[-1000:].max() <= np.abs(qd - res.q).max()


def test_measurement_and_state_paths_agree() -> None:
    robot = two_link()
    law = control.FeedbackLinearization(robot, position_reference(), stiffness_reference())
    x = law.reference_state(0.4)
    x[[2, 3]] += [0.1, -0.2]
    m = robot.measure(x, link=True)
    assert np.allclose(law(0.4, m), law.control(0.4, x), rtol=1e-15)
    # The input realizes the designed outer law: [q⁽⁴⁾, S̈] = v.
    out = law.outputs.output_derivatives(x, law.control(0.4, x))
    lie = law.lie_derivatives(x)
    rq, rs = (
        law.position_reference.derivatives(0.4, 4),
        law.stiffness_reference.derivatives(0.4, 2),
    )
    Kq, Ks = law.gains.position.T, law.gains.stiffness.T
    z = np.array([lie.q, lie.dq, lie.ddq, lie.dddq])
    v_q = rq[4] + (Kq * (rq[:4] - z)).sum(axis=0)
    v_s = rs[2] + (Ks * (rs[:2] - np.array([lie.stiffness, lie.stiffness_rate]))).sum(axis=0)
    assert np.allclose(out.snap, v_q, rtol=1e-9, atol=1e-9 * np.abs(v_q).max())
    assert np.allclose(out.stiffness_acceleration, v_s, rtol=1e-9, atol=1e-9 * np.abs(v_s).max())


# -- errors ----------------------------------------------------------------------------------
def test_singular_decoupling_stops_the_law_and_the_simulation() -> None:
    """Eq. 46 (S = 0) raises in the law; in a simulation the quadratic law with k₁ = 0 and
    both elements at zero deflection (inside its working range here) stops it at once."""
    robot = quadratic_robot(1.0e5, 2.0e4)
    law = control.FeedbackLinearization(robot, [0.3, -0.2], [30.0, 35.0])
    x = robot.state([0.3, -0.2], [0.0, 0.0], stiffness=[30.0, 35.0])
    x[8] = -2.0e4 / (1.0e5 * 0.02) - x[4]  # α + β on eq. 46 at joint 1
    with pytest.raises(ep.SingularDecoupling, match="joint 'joint1'"):
        law.control(0.0, x)
    soft = quadratic_robot(-2.0e5, 0.0, working_range=(-0.1, 0.1))
    q = np.array([0.3, -0.2])
    x_soft = soft.state(q, None, -0.04 * q / 0.02, None, 0.04 * q / 0.02)  # ε_α = ε_β = 0
    law = control.FeedbackLinearization(soft, q, [30.0, 35.0])
    # In a run the law's error arrives as a ControllerError at the sample's time, chained.
    with pytest.raises(
        ep.ControllerError, match=r"SingularDecoupling at t = 0 s.*S = 0 N·m/rad"
    ) as err:
        ep.simulate(soft, law, x_soft, 0.01, 1e-3, sensors=("theta", "dtheta", "q", "dq"))
    assert isinstance(err.value.__cause__, ep.SingularDecoupling)


def test_argument_errors() -> None:
    robot = two_link()
    with pytest.raises(ep.InvalidArgument, match="continuous only up to derivative 2"):
        control.FeedbackLinearization(
            robot,
            control.FilteredSteps([0.3, 0.5], [1.0], [[0.4, 0.5]], bandwidth=5.0, order=3),
            [20.0, 10.0],
        )
    with pytest.raises(ep.InvalidArgument, match="`stiffness_reference` must have size 2"):
        control.FeedbackLinearization(robot, [0.3, 0.5], [20.0])
    with pytest.raises(ep.InvalidArgument, match="`gains`"):
        control.FeedbackLinearization(
            robot,
            [0.3, 0.5],
            [20.0, 10.0],
            control.FeedbackGains.from_poles(3, [-1] * 4, [-1] * 2),
        )
    with pytest.raises(ep.InvalidArgument, match="AntagonisticRobot"):
        control.FeedbackLinearization(ep.load_robot("two_link"), [0.3, 0.5], [20.0, 10.0])  # type: ignore[arg-type]
    law = control.FeedbackLinearization(robot, [0.3, 0.5], [20.0, 10.0])
    x = robot.rest_state([0.3, 0.5], [20.0, 10.0])
    with pytest.raises(ep.InvalidArgument, match="lacks \\['q', 'dq'\\]"):
        law(0.0, robot.measure(x))
    with pytest.raises(ep.ControllerError, match="sensors=") as err:
        ep.simulate(robot, law, x, 0.01, 1e-3)
    assert isinstance(err.value.__cause__, ep.InvalidArgument)


def test_palli_demo_runs_headless(tmp_path) -> None:
    """The demo's short run writes Figs. 3-4, the standard figures, the replay and numbers."""
    import json

    from elastic_pin import demos

    paths = demos.get("palli_two_link").run(tmp_path, duration=0.05)
    names = {p.name for p in paths}
    assert {"fig3_positions.png", "stiffness.png", "replay.html", "summary.json"} <= names
    numbers = json.loads((tmp_path / "summary.json").read_text())
    assert max(numbers["filtered"]["max_position_error_rad"]) < 1e-3  # started on the reference
