"""The integrators as a user sees them (``method=`` of ``ep.simulate``): what each computes on a
linear plant, how many steps it takes per control period, and what it refuses.

The plant is the one-link pendulum of ``tests/data`` without gravity: one elastic joint is then
linear time-invariant (M constant), ẋ = A x + w with w the held input term, so each method has
a closed form to meet. Already elsewhere, not repeated: RK4's order on nonlinear arms against
DOP853 and its energy drift (test_simulation), the exponential method's exactness with the
whole linear part and its order (test_exponential), the integrator settings refused as run
keywords (test_sample_loop, test_simulation), absurd frequencies refused (test_numeric_arguments).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

import elastic_pin as ep

DATA = Path(__file__).parent / "data"
X0 = np.array([0.3, 0.0, -0.2, 1.0])
U = np.array([0.7])  # a constant motor torque [N·m]


def _linear(motor_inertia: float = 0.05, damped: bool = True) -> ep.ElasticJointRobot:
    arm = ep.load_arm(DATA / "one_link.urdf")
    arm.model.gravity.linear = np.zeros(3)  # this test's own model: no gravity, so LTI
    damping = {"motor_damping": 0.2, "link_damping": 0.05} if damped else {}
    return ep.ElasticJointRobot(arm, stiffness=300.0, motor_inertia=motor_inertia, **damping)


def _exact(robot: ep.ElasticJointRobot, times: np.ndarray) -> np.ndarray:
    """x(t) of ẋ = A x + w under the constant torque U at equally spaced ``times`` from 0: the
    augmented matrix exponential of one spacing, applied sample after sample."""
    A = robot.linearization(np.zeros(4)).A
    w = robot.input_term(U)
    aug = np.zeros((5, 5))
    aug[:4, :4], aug[:4, 4] = A, w
    period = expm(aug * (times[1] - times[0]))
    z = [np.r_[X0, 1.0]]
    for _ in times[1:]:
        z.append(period @ z[-1])
    return np.array(z)[:, :4]


def _run(robot: ep.ActuatedRobot, method, t_final: float = 0.5, dt: float = 1e-3):
    return ep.simulate(robot, lambda t, m: U, X0, t_final, dt, method=method)


def test_rk4_is_the_classical_tableau_on_a_linear_plant() -> None:
    """On ẋ = A x + w one classical RK4 step of size h is the polynomial map
    x ↦ R(hA) x + h S(hA) w, R(Z) = I + Z + Z²/2 + Z³/6 + Z⁴/24 (the degree-4 Taylor
    polynomial of e^Z), S(Z) = I + Z/2 + Z²/6 + Z³/24: the run is that recursion, m = 4
    steps per 1 ms period, to rounding (1e-12 of the state's scale; measured 1.5e-14)."""
    robot = _linear()
    A = robot.linearization(np.zeros(4)).A
    w = robot.input_term(U)
    h = 2.5e-4
    Z = h * A
    eye = np.eye(4)
    R = eye + Z @ (eye + Z @ (eye / 2 + Z @ (eye / 6 + Z / 24)))
    S = eye + Z @ (eye / 2 + Z @ (eye / 6 + Z / 24))
    res = _run(robot, ep.RK4(step=h), t_final=0.2)
    assert res.step == h and res.integrator == ep.RK4(step=h)
    x = X0.copy()
    expected = [x]
    for _ in range(len(res.time) - 1):
        for _ in range(4):
            x = R @ x + h * (S @ w)
        expected.append(x)
    scale = np.abs(res.x).max()
    assert np.abs(res.x - np.array(expected)).max() <= 1e-12 * scale


def test_rk4_global_error_is_fourth_order_against_the_matrix_exponential() -> None:
    """Against the exact solution (no reference integration): halving the step divides the
    error after 0.5 s by 2⁴ within 15.5-16.5 (the next term of the error is O((ωh)²)
    smaller: ω = 98 rad/s, ωh ≤ 0.05 here; measured 15.995 and 15.999), and the error is the
    size of RK4's leading error on the fastest mode, T·ω(ωh)⁴/120 of the amplitude, within a
    factor of 3 either way (measured 0.51 of it)."""
    robot = _linear()
    A = robot.linearization(np.zeros(4)).A
    omega = float(np.abs(np.linalg.eigvals(A)).max())
    errors = []
    for h in (5e-4, 2.5e-4, 1.25e-4):
        res = _run(robot, ep.RK4(step=h))
        assert res.step == h
        exact = _exact(robot, res.time)
        errors.append(np.abs(res.x - exact).max())
        leading = 0.5 * omega * (omega * h) ** 4 / 120.0 * np.abs(exact).max()
        assert leading / 3.0 < errors[-1] < 3.0 * leading, (h, errors[-1], leading)
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 15.5) & (ratios < 16.5)), ratios


@pytest.mark.parametrize("rtol", [1e-6, 1e-9])
def test_adaptive_meets_its_tolerance(rtol: float) -> None:
    """DOP853 restarted at every sample: after 500 periods the error is still within
    rtol·|x| (an eighth-order method's error estimate is pessimistic on a smooth plant:
    measured 5e-8 of the bound at rtol 1e-6, 5e-5 at 1e-9), and a tolerance 1000 times
    tighter gives a smaller error, so the tolerance is the one used. The result says the
    step adapts (``step`` and ``min_step`` nan)."""
    robot = _linear()
    res = _run(robot, ep.Adaptive(rtol=rtol, atol=rtol * 1e-3))
    exact = _exact(robot, res.time)
    error = np.abs(res.x - exact).max()
    scale = np.abs(exact).max()
    assert error < rtol * scale
    tighter = _run(robot, ep.Adaptive(rtol=rtol * 1e-3, atol=rtol * 1e-6))
    assert np.abs(tighter.x - exact).max() < error
    assert math.isnan(res.step) and math.isnan(res.min_step)
    assert res.method == "adaptive" and res.integrator == ep.Adaptive(rtol=rtol, atol=rtol * 1e-3)


def _link_frequency(robot: ep.ElasticJointRobot) -> float:
    """ω_L = sqrt(λ_max(M⁻¹K)) at q = 0 (the exponential method's documented frequency)."""
    M = robot.arm.mass_matrix(np.zeros(1))
    K = np.diag(np.atleast_1d(robot.joint_stiffness))
    return float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(M, K)).real)))


def test_each_method_takes_the_documented_steps_per_period() -> None:
    """A light rotor (1e-3 kg·m²) makes the motor mode fast: ω_max = 551 rad/s. The fixed-step
    methods split each 10 ms period into m = ceil(dt/h_max) equal steps: RK4 with
    h_max = step_ratio/ω_max (12 steps), the exponential method with the link side's
    ω_L = sqrt(K/M) = 60 rad/s (one step, the period; default step ratios 0.5 and 0.8),
    both capped by ``max_step`` and replaced by a pinned ``step``; the result's
    ``integrator`` carries the step it ran with."""
    robot = _linear(motor_inertia=1e-3)
    dt = 1e-2
    omega = float(np.abs(np.linalg.eigvals(robot.linearization(np.zeros(4)).A)).max())
    omega_l = _link_frequency(robot)
    assert omega == pytest.approx(550.6, abs=0.1) and omega_l == pytest.approx(60.0)
    cases = [
        (ep.RK4(), dt / math.ceil(dt * omega / ep.RK4().step_ratio)),
        (ep.RK4(step_ratio=1.1), dt / math.ceil(dt * omega / 1.1)),
        (ep.RK4(max_step=4e-4), dt / 25),
        (ep.RK4(step=3e-3), dt / 4),
        (ep.Exponential(), dt / math.ceil(dt * omega_l / ep.Exponential().step_ratio)),
        (ep.Exponential(max_step=1e-3), dt / 10),
    ]
    for method, step in cases:
        res = _run(robot, method, t_final=0.02, dt=dt)
        assert res.step == pytest.approx(step, rel=1e-14) and res.min_step == res.step, method
        assert res.integrator == type(method)(
            step_ratio=method.step_ratio,
            max_step=method.max_step,
            step=res.step,
            max_substeps=method.max_substeps,
        )
    assert round(dt / _run(robot, ep.RK4(), 0.02, dt).step) == 12
    assert round(dt / _run(robot, ep.Exponential(), 0.02, dt).step) == 1


def test_max_substeps_is_a_bound_on_the_steps_per_period() -> None:
    """The plant above needs 12 RK4 steps per 10 ms period: ``max_substeps=11`` refuses it
    before the run, naming the count it needs; 12 runs at dt/12. A rotor of 1e-9 kg·m²
    (ω = 5.5e5 rad/s) needs 1096 steps per 1 ms: the default RK4 refuses it, so does the
    adaptive method (an explicit method needs about as many), while the exponential method,
    which integrates the motor side exactly, runs it at the link side's step (one per
    period)."""
    robot = _linear(motor_inertia=1e-3)
    with pytest.raises(
        ep.InvalidArgument, match=r"12 steps per control period .*`max_substeps` 11"
    ):
        _run(robot, ep.RK4(max_substeps=11), t_final=0.02, dt=1e-2)
    assert _run(robot, ep.RK4(max_substeps=12), t_final=0.02, dt=1e-2).step == pytest.approx(
        1e-2 / 12, rel=1e-14
    )
    stiff = _linear(motor_inertia=1e-9, damped=False)
    for method in ("rk4", "adaptive"):
        with pytest.raises(ep.InvalidArgument, match=r"1096 steps .*`max_substeps` 1000"):
            _run(stiff, method, t_final=0.01)
    res = _run(stiff, "exponential", t_final=0.01)
    assert res.success and res.step == 1e-3 and np.isfinite(res.x).all()


@pytest.mark.parametrize("name", ["rk4", "exponential", "adaptive"])
def test_a_method_name_is_its_default_object(name: str) -> None:
    """``method="rk4"`` (…) is the option object with its defaults: the same run bit for bit,
    the same recorded name and integrator (the fixed-step ones with their step pinned)."""
    robot = _linear(motor_inertia=1e-3)
    default = {"rk4": ep.RK4(), "exponential": ep.Exponential(), "adaptive": ep.Adaptive()}[name]
    by_name = _run(robot, name, t_final=0.05)
    by_object = _run(robot, default, t_final=0.05)
    assert np.array_equal(by_name.x, by_object.x) and np.array_equal(by_name.u, by_object.u)
    assert by_name.method == by_object.method == name
    assert by_name.integrator == by_object.integrator
    if name == "adaptive":
        assert by_name.integrator == default
    else:
        assert by_name.integrator == type(default)(step=by_name.step)
