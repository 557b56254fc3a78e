"""Spong's elastic-joint model (Zollo eqs. 1-2, 40): equilibria, derivatives, energy, limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import numeric_jacobian, random_state
from scipy.integrate import solve_ivp

import elastic_pin as ep


def undamped(robot: ep.ElasticJointRobot, coupling=None, stiffness=None) -> ep.ElasticJointRobot:
    return ep.ElasticJointRobot(
        robot.arm,
        stiffness=robot.joint_stiffness if stiffness is None else stiffness,
        motor_inertia=robot.motor_inertia,
        coupling=coupling if coupling is not None else robot.coupling,
    )


def random_coupling(n: int, rng: np.random.Generator) -> np.ndarray:
    # A cable routing where each motor also moves the neighbouring joints a little.
    return np.eye(n) + np.tril(rng.uniform(-0.4, 0.4, (n, n)), -1)


# -- structure and state ---------------------------------------------------------------
def test_state_and_split_round_trip(robot, rng) -> None:
    n = robot.n
    parts = [rng.normal(size=n) for _ in range(4)]
    x = robot.state(*parts)
    assert x.shape == (4 * n,)
    for a, b in zip(robot.split(x), parts, strict=True):
        assert np.array_equal(a, b)
    q = robot.split(x).q
    q[0] += 1.0  # split returns copies: the state is not changed behind the caller
    assert x[0] == parts[0][0]


# -- equilibria ----------------------------------------------------------------------------
def test_rest_state_is_equilibrium(robot, rng) -> None:
    # ẋ is O(rounding): K(θ − q) is formed from θ ≈ q + O(K⁻¹g), so its error is
    # K·eps·|q| ≈ 1e5 · 2e-16 · π ≈ 1e-10 N·m for Dexter's stiff joints 1-2.
    for _ in range(5):
        q = robot.arm.random_configuration(rng)
        x = robot.rest_state(q)
        dx = robot.dynamics(x, robot.rest_torque(q))
        assert np.linalg.norm(dx) < 1e-9


def test_rest_link_position_inverts_rest_motor_position(robot, rng) -> None:
    for _ in range(5):
        q = robot.arm.random_configuration(rng)
        theta = robot.rest_motor_position(q)
        for method in ("newton", "fixed_point"):
            q_bar = robot.rest_link_position(theta, method=method)
            assert np.max(np.abs(q_bar - q)) < 1e-11


def test_rest_link_position_reports_failure() -> None:
    # A hanging pendulum with a soft spring: gravity stiffness m g l/2 ≈ 2.45 N·m/rad exceeds
    # K = 1, so the fixed-point map is not a contraction and the iteration cannot converge.
    arm = ep.load_arm(Path(__file__).parent / "data" / "one_link.urdf")
    robot = ep.ElasticJointRobot(arm, stiffness=1.0, motor_inertia=0.01)
    with pytest.raises(ep.ElasticPinError, match="did not converge"):
        robot.rest_link_position(np.array([0.3]), method="fixed_point", max_iter=50)


# -- derivatives -----------------------------------------------------------------------------
def test_linearization_against_finite_differences(robot, rng) -> None:
    for _ in range(3):
        x = random_state(robot, rng)
        u = rng.normal(size=robot.nu)
        lin = robot.linearization(x, u)
        A_fd = numeric_jacobian(lambda y, u=u: robot.dynamics(y, u), x, 1e-6)
        B_fd = numeric_jacobian(lambda v, x=x: robot.dynamics(x, v), u, 1e-3)
        # Entries reach K·M⁻¹ ~ 1e7 on Dexter; central differences at h = 1e-6 leave a
        # relative error ~ h² + eps/h ≈ 1e-10, so 1e-7 of the largest entry is safe.
        scale = np.abs(A_fd).max()
        assert np.allclose(lin.A, A_fd, rtol=1e-6, atol=1e-7 * scale)
        assert np.allclose(lin.B, B_fd, rtol=1e-9, atol=1e-9)  # exactly affine in u


def power_balance(robot: ep.ElasticJointRobot, x, u, wrench=None) -> tuple[float, float]:
    """dE/dt along ẋ (by differences of the energy) and the power the model should receive."""
    dx = robot.dynamics(x, u, wrench)
    h = 1e-7
    dE = (robot.energy(x + h * dx) - robot.energy(x - h * dx)) / (2 * h)
    q, dq, _, dtheta = robot.split(x)
    power = float(dtheta @ u)
    power -= float(dq @ (robot.link_damping * dq)) + float(dtheta @ (robot.motor_damping * dtheta))
    if wrench is not None:
        power += float(dq @ robot.external_torque(q, wrench))
    return dE, power


def test_energy_rate_equals_input_power(robot, rng) -> None:
    # E is the energy of eqs. 1-2; along the flow dE/dt = θ̇ᵀu − dissipation + q̇ᵀJᵀh.
    for _ in range(3):
        x = random_state(robot, rng)
        u = rng.normal(size=robot.nu)
        wrench = rng.normal(size=6)
        dE, power = power_balance(robot, x, u, wrench)
        assert dE == pytest.approx(power, rel=1e-6, abs=1e-6)


def test_coupling_conserves_power(robot, rng) -> None:
    C = random_coupling(robot.n, rng)
    coupled = ep.ElasticJointRobot(
        robot.arm, robot.joint_stiffness, robot.motor_inertia, 0.1, 0.05, coupling=C
    )
    for _ in range(3):
        q = robot.arm.random_configuration(rng)
        x = coupled.rest_state(q)
        assert np.linalg.norm(coupled.dynamics(x, coupled.rest_torque(q))) < 1e-9
        x = random_state(coupled, rng)
        u = rng.normal(size=robot.nu)
        dE, power = power_balance(coupled, x, u)
        assert dE == pytest.approx(power, rel=1e-6, abs=1e-6)
        # The motors feel the elastic torque through Cᵀ: power through the transmission is
        # the same on both sides.
        tau_joint = coupled.joint_torque(x)
        dtheta = coupled.split(x).dtheta
        theta = coupled.split(x).theta
        assert np.allclose(coupled.joint_to_motor(coupled.motor_to_joint(theta)), theta)
        assert np.allclose(coupled.motor_to_joint(theta), C @ theta, rtol=0, atol=1e-15)
        assert float(dtheta @ coupled.motor_torque(tau_joint)) == pytest.approx(
            float((C @ dtheta) @ tau_joint), rel=1e-12
        )


def test_identity_coupling_is_the_uncoupled_model(robot, rng) -> None:
    # Uncoupled, also for a bundled robot that has a coupling (dexter_cable).
    plain = ep.ElasticJointRobot(robot.arm, robot.joint_stiffness, robot.motor_inertia)
    identity = undamped(robot, coupling=np.eye(robot.n))
    for _ in range(3):
        x = random_state(robot, rng)
        u = rng.normal(size=robot.nu)
        assert np.allclose(identity.dynamics(x, u), plain.dynamics(x, u), rtol=1e-14, atol=0)
        assert identity.energy(x) == pytest.approx(plain.energy(x), rel=1e-14)


# -- physics checks ---------------------------------------------------------------------------
def test_single_joint_two_mass_frequencies(one_link_path: Path) -> None:
    """A hanging elastic pendulum linearized at rest has the analytic two-mass frequencies."""
    arm = ep.load_arm(one_link_path)
    K, B = 300.0, 0.05
    robot = ep.ElasticJointRobot(arm, stiffness=K, motor_inertia=B)
    q_rest = np.array([-np.pi / 2])  # hanging down
    x_rest = robot.rest_state(q_rest)
    m, length, g0 = 1.0, 0.5, 9.81
    M = m * length**2 / 3.0  # rod about its end
    kg = m * g0 * length / 2.0  # gravity stiffness ∂g/∂q at the hanging rest
    # det([K + kg − Mω², −K; −K, K − Bω²]) = 0 → M B ω⁴ − (M K + B (K + kg)) ω² + K kg = 0
    a, b, c = M * B, -(M * K + B * (K + kg)), K * kg
    w2 = np.sort(np.roots([a, b, c]).real)
    expected = np.sqrt(w2)
    eig = np.linalg.eigvals(robot.linearization(x_rest, robot.rest_torque(q_rest)).A)
    found = np.sort(np.abs(eig.imag))[::2]
    assert np.allclose(found, expected, rtol=1e-9)
    assert np.allclose(eig.real, 0.0, atol=1e-9)  # undamped: pure oscillation

    # And the nonlinear model oscillates at the fast frequency when started along its mode.
    w = expected[1]
    mode = np.array([K, K + kg - M * w**2])  # from the second row: −K q + (K − Bω²)θ = 0
    mode = mode / np.abs(mode).max()
    amplitude = 1e-6  # small: gravity's nonlinearity adds a relative error ~ amplitude
    x0 = x_rest.copy()
    x0[[0, 2]] += amplitude * mode
    period = 2 * np.pi / w
    t = np.linspace(0.0, 5 * period, 201)
    sol = solve_ivp(
        lambda _t, x: robot.dynamics(x, robot.rest_torque(q_rest)),
        (0.0, t[-1]),
        x0,
        t_eval=t,
        method="DOP853",
        rtol=1e-12,
        atol=1e-16,
    )
    expected_q = x_rest[0] + amplitude * mode[0] * np.cos(w * t)
    assert np.max(np.abs(sol.y[0] - expected_q)) < 1e-3 * amplitude


def test_stiff_limit_is_rigid_arm_with_rotor_inertia() -> None:
    """K → 1e7 N·m/rad: link motion of the free fall matches (M + B)q̈ + Sq̇ + g = 0."""
    base = ep.load_robot("two_link")
    K = 1e7
    stiff = ep.ElasticJointRobot(base.arm, stiffness=K, motor_inertia=base.motor_inertia)
    arm = base.arm
    q0 = np.array([0.3, 0.5])
    x0 = stiff.rest_state(q0)
    t_final = 0.5
    res = ep.simulate(stiff, None, x0, t_final=t_final, dt_control=1e-3)

    def rigid(_t, y):
        q, dq = y[:2], y[2:]
        Mr = stiff.stiff_limit_mass_matrix(q)
        rhs = -arm.coriolis(q, dq) - arm.gravity(q)
        return np.concatenate((dq, np.linalg.solve(Mr, rhs)))

    sol = solve_ivp(
        rigid,
        (0, t_final),
        np.concatenate((q0, np.zeros(2))),
        t_eval=res.time,
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
    )
    # The elastic arm differs from the rigid one by the spring deflection, of the order of
    # K⁻¹ times the transmitted torque (|τ| < 20 N·m here, so < 2e-6 rad), plus the fast
    # mode excited by releasing the motors, of the same order. Allow 5× that.
    deflection_scale = 20.0 / K
    assert np.max(np.abs(res.q - sol.y[:2].T)) < 5 * deflection_scale
    # ... while the arm really moves (by far more than the tolerance).
    assert np.max(np.abs(res.q - q0)) > 0.1


# -- bad input --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"stiffness": [100.0, -1.0]}, "stiffness"),
        ({"stiffness": 0.0}, "stiffness"),
        ({"motor_inertia": [0.1, 0.0]}, "motor_inertia"),
        ({"motor_inertia": [0.1, 0.1, 0.1]}, "motor_inertia"),
        ({"motor_damping": -0.1}, "motor_damping"),
        ({"link_damping": [0.0, np.nan]}, "link_damping"),
        ({"coupling": np.zeros((2, 2))}, "coupling"),
        ({"coupling": np.eye(3)}, "coupling"),
    ],
)
def test_bad_parameters(kwargs, argument) -> None:
    arm = ep.load_arm("two_link")
    params = {"stiffness": 100.0, "motor_inertia": 0.1}
    params.update(kwargs)
    with pytest.raises(ep.InvalidArgument, match=f"`{argument}`"):
        ep.ElasticJointRobot(arm, **params)


def test_bad_state_and_input(robot) -> None:
    x = robot.rest_state(np.zeros(robot.n))
    with pytest.raises(ep.InvalidArgument, match="`x`"):
        robot.dynamics(x[:-1])
    bad = x.copy()
    bad[0] = np.nan
    with pytest.raises(ep.InvalidArgument, match="finite"):
        robot.dynamics(bad)
    with pytest.raises(ep.InvalidArgument, match="`u`"):
        robot.dynamics(x, np.zeros(robot.nu + 1))
    with pytest.raises(ep.InvalidArgument, match="`wrench`"):
        robot.dynamics(x, None, np.zeros(3))
    with pytest.raises(ep.InvalidArgument, match="`q`"):
        robot.rest_state(np.zeros(robot.n + 1))
