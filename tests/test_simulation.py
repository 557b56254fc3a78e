"""The digital-control simulator: energy, zero-order hold, sensors, contact, failures."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep


def conservative(name: str) -> ep.ElasticJointRobot:
    robot = ep.load_robot(name)
    assert isinstance(robot, ep.ElasticJointRobot)
    return ep.ElasticJointRobot(robot.arm, robot.joint_stiffness, robot.motor_inertia)


def moving_start(robot: ep.ElasticJointRobot, name: str) -> np.ndarray:
    q0 = ep.robot_spec(name).start_configuration
    x0 = robot.rest_state(q0)
    n = robot.n
    x0[n : 2 * n] = 0.5  # links and motors moving: kinetic and elastic energy change
    x0[3 * n :] = -0.5
    return x0


def oscillating_energy(res: ep.SimulationResult) -> float:
    """The scale of the energy exchanged in the run: the largest kinetic energy reached."""
    robot = res.robot
    assert isinstance(robot, ep.ElasticJointRobot)
    kinetic = [
        robot.arm.kinetic_energy(q, dq) + 0.5 * dth @ (robot.motor_inertia * dth)
        for q, dq, dth in zip(res.q, res.dq, res.dtheta, strict=True)
    ]
    return float(np.max(kinetic))


@pytest.mark.parametrize("name", ["two_link", pytest.param("dexter", marks=pytest.mark.slow)])
def test_energy_conserved_on_adaptive_path(name: str) -> None:
    robot = conservative(name)
    res = ep.simulate(
        robot,
        None,
        moving_start(robot, name),
        t_final=5.0,
        dt_control=1e-2,
        method=ep.Adaptive(rtol=1e-12, atol=1e-12),
        joint_limits="ignore",  # the free swing passes the joint limits; stops would dissipate
    )
    drift = np.max(np.abs(res.energy - res.energy[0])) / oscillating_energy(res)
    assert drift < 1e-9


@pytest.mark.parametrize(("name", "step_ratio"), [("two_link", None), ("dexter", 0.2)])
def test_energy_drift_of_fixed_step_within_rk4_bound(name: str, step_ratio) -> None:
    """Classical RK4 on an oscillator of frequency ω with step h keeps a fraction
    |R(iωh)|² = 1 − (ωh)⁶/72 + (ωh)⁸/576 of the energy per step. Over N steps the energy of
    the linearized system drifts by at most N·(ω_max h)⁶/72 of the oscillating energy.

    two_link is checked at the default step. Dexter's stiffest mode (≈2100 rad/s, joints 1-2
    with K = 1e5) makes that bound ≈ 1.9 at the default step_ratio 0.5 (true but empty), so
    it is checked at step_ratio 0.2, where the bound is ≈ 0.03.
    """
    robot = conservative(name)
    x0 = moving_start(robot, name)
    kwargs = {} if step_ratio is None else {"method": ep.RK4(step_ratio=step_ratio)}
    # The free swing passes the joint limits, where damped stops would dissipate energy.
    res = ep.simulate(robot, None, x0, t_final=5.0, joint_limits="ignore", **kwargs)
    omega = robot.highest_frequency(x0)
    steps = 5.0 / res.step
    bound = steps * (omega * res.step) ** 6 / 72.0
    drift = np.max(np.abs(res.energy - res.energy[0])) / oscillating_energy(res)
    assert bound < 0.1  # a bound that says something
    assert drift <= bound


def test_zero_order_hold_and_sensor_model() -> None:
    robot = ep.load_robot("two_link")
    q0 = ep.robot_spec("two_link").start_configuration
    x0 = robot.rest_state(q0)
    calls: list[tuple[float, ep.Measurement]] = []

    def controller(t: float, m: ep.Measurement) -> np.ndarray:
        calls.append((t, m))
        return robot.rest_torque(q0) + np.sin(50 * t)

    res = ep.simulate(robot, controller, x0, t_final=0.1, dt_control=1e-2)
    assert len(calls) == 11
    assert np.allclose([t for t, _ in calls], res.time)
    for (t, m), x, u in zip(calls, res.x, res.u, strict=True):
        assert m.q is None and m.dq is None  # only motor encoders by default
        assert np.array_equal(m.theta, x[4:6])
        assert np.array_equal(m.dtheta, x[6:8])
        assert np.allclose(u, robot.rest_torque(q0) + np.sin(50 * t))
    # The command is held between samples: integrating each interval with its constant
    # torque by hand reproduces the run.
    x = x0.copy()
    for k in range(10):
        x = ep.simulate(robot, lambda _t, _m, u=res.u[k]: u, x, t_final=1e-2, dt_control=1e-2).x[
            -1
        ]
        assert np.allclose(x, res.x[k + 1], rtol=0, atol=1e-12)

    seen = []
    ep.simulate(
        robot, lambda t, m: seen.append(m) or np.zeros(2), x0, 0.01, 1e-2, sensors=("theta", "q")
    )
    assert seen[0].q is not None and seen[0].dtheta is None and seen[0].dq is None


def test_result_fields() -> None:
    robot = ep.load_robot("dexter")
    x0 = robot.rest_state(ep.robot_spec("dexter").start_configuration)
    res = ep.simulate(robot, None, x0, t_final=0.05)
    assert res.time.shape == (51,)
    assert res.x.shape == (51, 32) and res.u.shape == (51, 8)
    assert res.q.shape == (51, 8) and res.theta.shape == (51, 8)
    assert res.tool_pose.shape == (51, 6) and res.contact_force.shape == (51, 3)
    assert np.allclose(res.tool_pose[0][:3], [0.65, 0.45, 0.0], atol=1e-3)
    assert np.array_equal(res.x[0], x0)


def test_torque_saturation() -> None:
    robot = ep.load_robot("two_link")
    x0 = robot.rest_state(np.zeros(2))
    res = ep.simulate(
        robot, lambda t, m: np.array([100.0, -100.0]), x0, 0.01, torque_limit=[5.0, 2.0]
    )
    assert np.all(res.u == [5.0, -2.0])


def test_wall_contact_force_balances_the_arm(one_link_path) -> None:
    """A pendulum pushed by its motor against a vertical wall: the recorded contact force
    is the one that balances motor and gravity torques at the steady state."""
    arm = ep.load_arm(one_link_path)
    robot = ep.ElasticJointRobot(
        arm, stiffness=300.0, motor_inertia=0.05, motor_damping=0.5, link_damping=0.05
    )
    # Hanging at −60°, the tool is at x = 0.25 m; a wall at x = 0.3 faces −x.
    q0 = np.array([-np.pi / 3])
    wall = ep.ElasticWall(
        point=[0.3, 0.0, 0.0], normal=[-1.0, 0.0, 0.0], stiffness=2e4, damping=50.0
    )
    push = 3.0  # N·m, lifting the pendulum towards +x, into the wall

    res = ep.simulate(
        robot, lambda t, m: np.array([push]), robot.rest_state(q0), 3.0, environment=wall
    )
    f = res.contact_force[-1]
    q = res.q[-1]
    assert f[0] < -1.0 and abs(f[1]) < 1e-12 and abs(f[2]) < 1e-12  # pushes back along −x
    # Statics: u − g(q) + J_vᵀ f = 0 (spring transmits u at rest).
    J = arm.geometric_jacobian(q)[:3]
    residual = push - arm.gravity(q)[0] + float(J[:, 0] @ f)
    assert abs(residual) < 1e-6 * push
    # The wall's law: f = K_e·penetration at rest.
    tip = arm.tool_pose(q)[:3]
    assert -f[0] == pytest.approx(2e4 * (tip[0] - 0.3), rel=1e-6)
    assert np.all(res.contact_force[0] == 0.0)  # no contact at the start


# -- failures are errors, at once and with the time -----------------------------------------
def test_diverging_run_stops_with_time_and_state() -> None:
    robot = ep.load_robot("two_link")
    x0 = robot.rest_state(np.zeros(2))

    def unstable(t: float, m: ep.Measurement) -> np.ndarray:
        return 1e4 * m.theta  # positive feedback

    with pytest.raises(ep.SimulationDiverged, match=r"t = [0-9.]+ s") as info:
        ep.simulate(robot, unstable, x0, t_final=10.0)
    assert 0.0 < info.value.time < 10.0
    assert info.value.state.shape == (8,)


def test_non_finite_initial_state() -> None:
    robot = ep.load_robot("two_link")
    x0 = robot.rest_state(np.zeros(2))
    x0[3] = np.inf
    with pytest.raises(ep.InvalidArgument, match="`x0`"):
        ep.simulate(robot, None, x0, 1.0)


def test_controller_returning_non_finite_or_wrong_shape() -> None:
    robot = ep.load_robot("two_link")
    x0 = robot.rest_state(np.zeros(2))
    with pytest.raises(ep.ControllerError, match="non-finite"):
        ep.simulate(robot, lambda t, m: np.array([np.nan, 0.0]), x0, 1.0)
    with pytest.raises(ep.ControllerError, match=r"shape \(3,\)"):
        ep.simulate(robot, lambda t, m: np.zeros(3), x0, 1.0)


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"t_final": -1.0}, "t_final"),
        ({"dt_control": 0.0}, "dt_control"),
        ({"t_final": 0.0105}, "t_final"),
        ({"method": "euler"}, "method"),
        ({"sensors": ("dq",)}, "sensors"),
        ({"torque_limit": [1.0, 0.0]}, "torque_limit"),
        ({"environment": "wall"}, "environment"),
    ],
)
def test_bad_simulation_arguments(kwargs, argument) -> None:
    robot = ep.load_robot("two_link")
    args = {"t_final": 0.01, "dt_control": 1e-3}
    args.update(kwargs)
    with pytest.raises(ep.InvalidArgument, match=f"`{argument}`"):
        ep.simulate(robot, None, robot.rest_state(np.zeros(2)), **args)


def test_fused_rk4_stepper_matches_the_generic_loop() -> None:
    """The fused RK4 of a plant linear but for M(q) (precomputed stage maps) is the same method."""
    robot = ep.load_robot("dexter")
    assert robot.linear_part() is not None
    rng = np.random.default_rng(4)
    x = robot.rest_state(robot.arm.random_configuration(rng))
    x[8:16] = rng.uniform(-1, 1, 8)
    w = robot.input_term(rng.normal(size=8))
    rk4 = ep.RK4(max_step=2e-4)
    fused, h = rk4.stepper(ep.simulation.Plant(robot, x, 1e-3))
    # An external torque function (here never in contact) takes the generic four-stage loop.
    generic, h_generic = rk4.stepper(ep.simulation.Plant(robot, x, 1e-3, lambda x: None))
    assert h == h_generic == pytest.approx(2e-4)
    # Same arithmetic, re-associated: the fused maps sum terms of size h·|A| ≈ 2e-4 · 1e7, so
    # rounding differences of ~1e-13 per stage are expected; 1e-10 over five steps is ample.
    x_fused = fused(x, w, 0.0)
    assert np.allclose(x_fused, generic(x, w, 0.0), rtol=0, atol=1e-10)
    assert not np.array_equal(x_fused, x)


def test_sampled_loop_matches_the_exact_zero_order_hold_solution(one_link_path) -> None:
    """Without gravity one elastic joint is linear time-invariant, ẋ = A x + B u. Under a
    sampled linear feedback u_k = −F x_k held for dt, the exact solution is the discrete
    recursion x_{k+1} = Φ x_k + Γ u_k with Φ = e^{A dt}, Γ = ∫₀^dt e^{As} ds B (python-control's
    habit: the simulator against the exact LTI response)."""
    from scipy.linalg import expm

    arm = ep.load_arm(one_link_path)
    arm.model.gravity.linear = np.zeros(3)  # this test's own model: no gravity, so LTI
    robot = ep.ElasticJointRobot(
        arm, stiffness=300.0, motor_inertia=0.05, motor_damping=0.2, link_damping=0.05
    )
    lin = robot.linearization(np.zeros(4))
    A, B = lin.A, lin.B
    F = np.array([[20.0, 0.0, 30.0, 1.5]])  # a stabilizing full-state gain [N·m per unit]
    dt = 5e-3
    aug = np.zeros((5, 5))
    aug[:4, :4], aug[:4, 4:] = A * dt, B * dt
    E = expm(aug)
    Phi, Gamma = E[:4, :4], E[:4, 4:]
    x0 = np.array([0.3, 0.0, -0.2, 1.0])
    exact = [x0]
    for _ in range(200):
        x = exact[-1]
        exact.append(Phi @ x + Gamma @ (-F @ x))
    controller = lambda t, m: -F @ np.r_[m.q, m.dq, m.theta, m.dtheta]  # noqa: E731
    sensors = ("theta", "dtheta", "q", "dq")
    exact_x = np.array(exact)
    # RK4's global error on a mode of frequency ω over time T is about T·ω·(ωh)⁴/120 of the
    # amplitude; the adaptive path is held to its own tolerances (rtol 1e-10).
    h = 2.5e-4
    omega = float(np.max(np.abs(np.linalg.eigvals(A))))
    rk4_tol = 1.0 * omega * (omega * h) ** 4 / 120 * np.abs(exact_x).max()
    assert rk4_tol < 1e-5
    for method, tol in (("adaptive", 1e-9), ("rk4", rk4_tol)):
        integrator = ep.RK4(max_step=h) if method == "rk4" else method
        res = ep.simulate(
            robot, controller, x0, t_final=1.0, dt_control=dt, method=integrator, sensors=sensors
        )
        assert np.max(np.abs(res.x - exact_x)) < tol, method


def test_rk4_converges_at_fourth_order() -> None:
    """Halving the step divides the error by about 2⁴ = 16 (generic and fused steppers)."""
    for name in ("two_link", "dexter"):
        robot = conservative(name)
        x0 = moving_start(robot, name)
        t_final = 0.05
        exact = ep.Adaptive(rtol=1e-13, atol=1e-14)
        ref = ep.simulate(robot, None, x0, t_final, dt_control=t_final, method=exact).x[-1]
        h = 1e-3 if name == "two_link" else 1e-4
        errors = [
            np.max(
                np.abs(
                    ep.simulate(
                        robot, None, x0, t_final, dt_control=t_final, method=ep.RK4(max_step=step)
                    ).x[-1]
                    - ref
                )
            )
            for step in (h, h / 2)
        ]
        assert 10.0 < errors[0] / errors[1] < 22.0, (name, errors)


# -- lifecycle, integrator options, the result's names ------------------------------------------


class _CountingLaw:
    """A law with memory: it counts its samples, and ``reset()`` forgets them."""

    def __init__(self) -> None:
        self.samples = 0
        self.resets = 0

    def __call__(self, t: float, m: ep.Measurement) -> np.ndarray:
        self.samples += 1
        return np.zeros(m.theta.shape)

    def reset(self) -> None:
        self.samples = 0
        self.resets += 1


class _CountingSensors:
    def __init__(self, robot: ep.ActuatedRobot) -> None:
        self.robot = robot
        self.resets = 0

    def __call__(self, t: float, x: np.ndarray) -> ep.Measurement:
        return self.robot.measure(x)

    def reset(self) -> None:
        self.resets += 1


def test_simulate_resets_the_controller_and_sensors_unless_continuing() -> None:
    robot = ep.load_robot("two_link")
    x0 = robot.rest_state(np.zeros(2))
    law, sensors = _CountingLaw(), _CountingSensors(robot)
    assert isinstance(law, ep.simulation.Controller)
    assert isinstance(sensors, ep.simulation.SensorModel)
    ep.simulate(robot, law, x0, 0.01, 1e-3, sensors=sensors)
    assert (law.resets, sensors.resets, law.samples) == (1, 1, 11)
    ep.simulate(robot, law, x0, 0.01, 1e-3, sensors=sensors)
    assert (law.resets, sensors.resets, law.samples) == (2, 2, 11)  # a fresh run
    ep.simulate(robot, law, x0, 0.01, 1e-3, sensors=sensors, reset=False)
    assert (law.resets, sensors.resets, law.samples) == (2, 2, 22)  # a continued run
    # A plain function has nothing to reset and works as before.
    res = ep.simulate(robot, lambda t, m: np.zeros(2), x0, 0.01, 1e-3)
    assert res.success


def test_integrator_option_objects_and_their_shorthands() -> None:
    robot = ep.load_robot("two_link")
    q0 = ep.robot_spec("two_link").start_configuration
    x0 = robot.state(q0, theta=q0)
    # The names are shorthands for the option objects with their defaults.
    short = ep.simulate(robot, None, x0, 0.05, 1e-3, method="rk4")
    full = ep.simulate(robot, None, x0, 0.05, 1e-3, method=ep.RK4())
    assert np.array_equal(short.x, full.x) and short.step == full.step
    assert full.method == "rk4"
    adaptive = ep.simulate(robot, None, x0, 0.05, 1e-3, method=ep.Adaptive())
    same = ep.simulate(robot, None, x0, 0.05, 1e-3, method="adaptive")
    assert np.array_equal(adaptive.x, same.x) and adaptive.method == "adaptive"
    assert np.isnan(adaptive.step)
    # Integrator settings are fields of the option objects only: as keywords of the run they
    # are refused, naming the object that takes them.
    for kwargs, message in (
        ({"method": ep.RK4(), "step_ratio": 1.0}, r"pass method=ep.RK4\(step_ratio=1.0\)"),
        ({"method": "rk4", "rtol": 1e-8}, r"pass method=ep.Adaptive\(rtol=1e-08\)"),
        ({"method": "adaptive", "max_step": 1e-4}, r"option of ep.RK4 and ep.Exponential"),
        ({"method": "euler"}, "`method` must be"),
    ):
        with pytest.raises(ep.InvalidArgument, match=message):
            ep.simulate(robot, None, x0, 0.01, 1e-3, **kwargs)
    for bad in (lambda: ep.RK4(step_ratio=-1.0), lambda: ep.Adaptive(atol=0.0)):
        with pytest.raises(ep.InvalidArgument, match="must be a positive number"):
            bad()


def test_result_names_its_entries_and_says_how_it_ended() -> None:
    robot = ep.load_robot("two_link_vsa")
    spec = ep.robot_spec("two_link_vsa")
    x0 = robot.rest_state(spec.start_configuration, spec.start_stiffness)
    res = ep.simulate(robot, None, x0, 0.01, 1e-3)
    assert res.success and "reached t_final" in res.message
    assert res.state_labels[:2] == ("q[joint1]", "q[joint2]")
    assert res.state_labels[4] == "alpha[joint1]" and res.state_labels[8] == "beta[joint1]"
    assert res.input_labels == (
        "u_alpha[joint1]",
        "u_alpha[joint2]",
        "u_beta[joint1]",
        "u_beta[joint2]",
    )
    assert np.array_equal(res.theta, res.x[:, [4, 5, 8, 9]])
    assert np.array_equal(res.dtheta, res.x[:, [6, 7, 10, 11]])


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"t_final": True}, "t_final"),
        ({"t_final": "1"}, "t_final"),
        ({"sensors": "theta"}, "sensors"),
        ({"divergence_limit": float("nan")}, "divergence_limit"),
        ({"divergence_limit": -1.0}, "divergence_limit"),
        ({"t_final": 1e9}, "t_final"),  # would allocate terabytes (was: a raw MemoryError)
    ],
)
def test_leftover_arguments_are_named(kwargs: dict, argument: str) -> None:
    robot = ep.load_robot("two_link")
    args = {"t_final": 0.01, "dt_control": 1e-3}
    args.update(kwargs)
    with pytest.raises(ep.InvalidArgument, match=f"`{argument}`"):
        ep.simulate(robot, None, robot.rest_state(np.zeros(2)), **args)


def test_complex_torques_are_a_controller_error() -> None:
    robot = ep.load_robot("two_link")
    with pytest.raises(ep.ControllerError, match="complex torques"):
        ep.simulate(
            robot, lambda t, m: np.array([1.0 + 1e-3j, 0.0]), robot.rest_state(np.zeros(2)), 0.01
        )


def test_progress_is_plain_lines_when_redirected(capsys: pytest.CaptureFixture[str]) -> None:
    robot = ep.load_robot("two_link")
    ep.simulate(robot, None, robot.rest_state(np.zeros(2)), 0.01, 1e-3, progress=True)
    err = capsys.readouterr().err  # captured: not a terminal
    assert "\r" not in err
    lines = err.splitlines()
    assert len(lines) == 10 and lines[-1].strip() == "simulated   0.010 / 0.010 s"
