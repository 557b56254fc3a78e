"""The model contract of ``models/base.py``, checked the same way on every robot kind.

Each case is a robot and a generator of generic states (moderate velocities, deflections inside
the transmissions' working range). Derivatives are checked against central differences: with a
step h the truncation error is O(h²·f''') and the rounding error O(ε·|f|/h), so h = 1e-6 on
states of order 1 gives agreement to about 1e-6 relative, the tolerance used below.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from conftest import numeric_jacobian

import elastic_pin as ep
from elastic_pin.models.base import StateLayout

Case = tuple[ep.ActuatedRobot, Callable[[np.random.Generator], np.ndarray]]


def _elastic(name: str, coupling: bool = False) -> Case:
    robot = ep.load_robot(name)
    assert isinstance(robot, ep.ElasticJointRobot)
    if coupling:
        n = robot.n
        C = np.eye(n) + 0.3 * np.eye(n, k=1)
        robot = ep.ElasticJointRobot(
            robot.arm, robot.joint_stiffness, robot.motor_inertia, 0.1, 0.05, coupling=C
        )

    def state(rng: np.random.Generator) -> np.ndarray:
        n = robot.n
        x = robot.rest_state(robot.arm.random_configuration(rng))
        x[n : 2 * n] = rng.uniform(-1.0, 1.0, n)
        x[2 * n : 3 * n] += rng.uniform(-0.01, 0.01, n)
        x[3 * n :] = rng.uniform(-1.0, 1.0, n)
        return x

    return robot, state


def _antagonistic() -> Case:
    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    spec = ep.robot_spec("two_link_vsa")

    def state(rng: np.random.Generator) -> np.ndarray:
        n = robot.n
        q = spec.start_configuration + rng.uniform(-0.3, 0.3, n)
        x = robot.rest_state(q, spec.start_stiffness)
        x[n : 2 * n] = rng.uniform(-1.0, 1.0, n)
        for block in (2, 4):  # motor positions, a little off their rest values
            x[block * n : (block + 1) * n] += rng.uniform(-0.01, 0.01, n)
        for block in (3, 5):
            x[block * n : (block + 1) * n] = rng.uniform(-1.0, 1.0, n)
        return x

    return robot, state


CASES = {
    "two_link": lambda: _elastic("two_link"),
    "dexter": lambda: _elastic("dexter"),
    "dexter_coupled": lambda: _elastic("dexter", coupling=True),
    "two_link_vsa": _antagonistic,
}


@pytest.fixture(params=list(CASES), scope="module")
def case(request: pytest.FixtureRequest) -> Case:
    return CASES[request.param]()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20260101)


def central(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    return numeric_jacobian(f, x, h)


# -- the state layout ---------------------------------------------------------------------------


def test_layout_names_and_places_every_state_entry(case: Case) -> None:
    robot, _ = case
    layout = robot.layout
    assert isinstance(layout, StateLayout)
    n = robot.n
    assert (layout.nx, layout.nu) == (robot.nx, robot.nu)
    assert len(layout.state_labels) == robot.nx == len(set(layout.state_labels))
    assert len(layout.input_labels) == robot.nu == len(set(layout.input_labels))
    assert layout.state_labels[0] == f"q[{robot.arm.joint_names[0]}]"
    # q, q̇, motor positions and velocities partition the state.
    parts = np.concatenate((np.arange(2 * n), layout.motor_positions, layout.motor_velocities))
    assert sorted(parts.tolist()) == list(range(robot.nx))
    assert not layout.motor_positions.flags.writeable
    x = np.arange(robot.nx, dtype=float)
    theta, dtheta = robot.motor_state(x)
    assert np.array_equal(theta, x[layout.motor_positions])
    assert np.array_equal(dtheta, x[layout.motor_velocities])
    assert np.array_equal(robot.measure(x).theta, theta)


# -- dynamics -----------------------------------------------------------------------------------


def test_inner_call_equals_dynamics(case: Case, rng: np.random.Generator) -> None:
    robot, state = case
    x = state(rng)
    u = rng.normal(size=robot.nu)
    w = robot.input_term(u)
    others = np.setdiff1d(np.arange(robot.nx), robot.layout.motor_velocities)
    assert np.all(w[others] == 0.0)
    np.testing.assert_allclose(w[robot.layout.motor_velocities], u / robot.motor_inertia)
    np.testing.assert_allclose(
        robot.state_derivative(x, w), robot.dynamics(x, u), rtol=1e-13, atol=1e-12
    )
    wrench = rng.normal(size=6)
    tau = robot.external_torque(x[: robot.n], wrench)
    np.testing.assert_allclose(
        robot.state_derivative(x, w, tau), robot.dynamics(x, u, wrench), rtol=1e-13, atol=1e-12
    )


def test_linearize_against_finite_differences(case: Case, rng: np.random.Generator) -> None:
    robot, state = case
    x = state(rng)
    u = rng.normal(size=robot.nu)
    lin = robot.linearize(x, u)
    A = central(lambda z: robot.dynamics(z, u), x)
    B = central(lambda v: robot.dynamics(x, v), u)
    scale = max(1.0, float(np.abs(lin.A).max()))
    np.testing.assert_allclose(lin.A, A, rtol=1e-5, atol=1e-6 * scale)
    np.testing.assert_allclose(lin.B, B, rtol=1e-6, atol=1e-9)
    assert np.array_equal(robot.linearization(x, u).A, lin.A)  # the earlier name


def test_linear_part_gives_everything_but_the_link_accelerations(
    case: Case, rng: np.random.Generator
) -> None:
    robot, state = case
    L = robot.linear_part()
    if isinstance(robot, ep.AntagonisticRobot):
        assert L is None  # the transmissions are nonlinear
        return
    assert L is not None and not L.flags.writeable
    x = state(rng)
    w = robot.input_term(rng.normal(size=robot.nu))
    n = robot.n
    dx = robot.state_derivative(x, w)
    linear = L @ x + w
    rows = np.r_[0:n, 2 * n : robot.nx]
    np.testing.assert_allclose(dx[rows], linear[rows], rtol=1e-14, atol=1e-12)
    ddq = robot.arm.forward_dynamics(x[:n], x[n : 2 * n], linear[n : 2 * n])
    np.testing.assert_allclose(dx[n : 2 * n], ddq, rtol=1e-12, atol=1e-10)


def test_energy_rate_is_input_power_minus_damping(case: Case, rng: np.random.Generator) -> None:
    robot, state = case
    n = robot.n
    for _ in range(3):
        x = state(rng)
        u = rng.normal(size=robot.nu)
        dx = robot.dynamics(x, u)
        h = 1e-7
        dE = (robot.energy(x + h * dx) - robot.energy(x - h * dx)) / (2 * h)
        dq = x[n : 2 * n]
        dtheta = x[robot.layout.motor_velocities]
        damping = robot.link_damping * dq @ dq + robot.motor_damping * dtheta @ dtheta
        power = float(u @ dtheta - damping)
        assert dE == pytest.approx(power, rel=1e-6, abs=1e-6)


# -- what the transmissions do ------------------------------------------------------------------


def test_joint_torque_is_the_gradient_of_the_elastic_potential(
    case: Case, rng: np.random.Generator
) -> None:
    """∂U_e/∂q = joint_torque: the torque enters the link equation as M q̈ + … + τ_e = Jᵀh."""
    robot, state = case
    n = robot.n
    x = state(rng)

    def potential_of_q(q: np.ndarray) -> float:
        z = x.copy()
        z[:n] = q
        return robot.elastic_potential(z)

    grad = central(lambda q: np.array([potential_of_q(q)]), x[:n])[0]
    tau = robot.joint_torque(x)
    np.testing.assert_allclose(grad, tau, rtol=1e-6, atol=1e-6 * max(1.0, np.abs(tau).max()))


def test_stiffness_is_the_derivative_of_the_joint_torque(
    case: Case, rng: np.random.Generator
) -> None:
    robot, state = case
    n = robot.n
    x = state(rng)

    def torque_of_q(q: np.ndarray) -> np.ndarray:
        z = x.copy()
        z[:n] = q
        return robot.joint_torque(z)

    dtau = central(torque_of_q, x[:n])
    S = robot.stiffness(x)
    assert S.shape == (n,) and np.all(S > 0)
    # Each joint's torque depends on its own q only: the Jacobian is diag(S).
    np.testing.assert_allclose(dtau, np.diag(S), rtol=1e-6, atol=1e-6 * S.max())
    assert robot.variable_stiffness is isinstance(robot, ep.AntagonisticRobot)


def test_commanded_link_position_unloads_the_transmissions(
    case: Case, rng: np.random.Generator
) -> None:
    robot, state = case
    n = robot.n
    x = state(rng)
    q_bar = robot.commanded_link_position(x)
    z = x.copy()
    z[:n] = q_bar
    tau_scale = np.abs(robot.joint_torque(x)).max() + 1.0
    np.testing.assert_allclose(robot.joint_torque(z), 0.0, atol=1e-12 * tau_scale)


def test_energy_composes_the_parts(case: Case, rng: np.random.Generator) -> None:
    robot, state = case
    n = robot.n
    x = state(rng)
    q, dq = x[:n], x[n : 2 * n]
    dtheta = x[robot.layout.motor_velocities]
    expected = (
        robot.arm.kinetic_energy(q, dq)
        + 0.5 * dtheta @ (robot.motor_inertia * dtheta)
        + robot.arm.potential_energy(q)
        + robot.elastic_potential(x)
    )
    assert robot.energy(x) == pytest.approx(expected, rel=1e-14)
    if isinstance(robot, ep.ElasticJointRobot):  # a quadratic form with K > 0
        assert robot.elastic_potential(x) > 0.0


# -- argument checks ----------------------------------------------------------------------------


def test_arguments_are_checked_by_name(case: Case, rng: np.random.Generator) -> None:
    robot, state = case
    x = state(rng)
    bad_x = np.zeros(robot.nx + 1)
    for call in (
        robot.dynamics,
        robot.energy,
        robot.joint_torque,
        robot.stiffness,
        robot.commanded_link_position,
        robot.elastic_potential,
        robot.linearize,
    ):
        with pytest.raises(ep.InvalidArgument, match=r"`x` must have shape"):
            call(bad_x)
    with pytest.raises(ep.InvalidArgument, match=r"`u` must have shape"):
        robot.dynamics(x, np.zeros(robot.nu + 1))
    nan = x.copy()
    nan[0] = np.nan
    with pytest.raises(ep.InvalidArgument, match="`x`"):
        robot.dynamics(nan)
    with pytest.raises(ep.InvalidArgument, match="`wrench`"):
        robot.dynamics(x, None, np.zeros(5))


# -- what the kind declares (records, parameter studies, batches) -------------------------------


def test_model_parameters_rebuild_the_same_model(case: Case, rng: np.random.Generator) -> None:
    robot, state = case
    kind = type(robot)
    assert ep.models.robot_kinds()[kind.record_kind] is kind
    assert set(kind.variant_parameters) <= set(robot.model_parameters())
    again = kind.from_model_parameters(robot.arm, robot.model_parameters(), name="again")
    assert type(again) is kind and again.name == "again"
    x, u = state(rng), rng.normal(size=robot.nu)
    assert np.array_equal(again.dynamics(x, u), robot.dynamics(x, u))


def test_the_batched_forms_are_the_single_calls(case: Case, rng: np.random.Generator) -> None:
    """Rows of batch_derivative are state_derivative's (the link rows the torques ABA turns into
    them when link_torques), batch_input_terms' rows input_term's: bit for bit."""
    robot, state = case
    n = robot.n
    xs = np.array([state(rng) for _ in range(3)])
    us = rng.normal(size=(3, robot.nu))
    ws = type(robot).batch_input_terms([robot] * 3)(us)
    for w, u in zip(ws, us, strict=True):
        assert np.array_equal(w, robot.input_term(u))
    form = robot.batch_derivative()
    out = np.empty_like(xs)
    form.evaluate(xs, ws, out)
    for x, w, dx in zip(xs, ws, out, strict=True):
        single = robot.state_derivative(x, w)
        if form.link_torques:
            dx = dx.copy()
            dx[n : 2 * n] = robot.arm.forward_dynamics(x[:n], x[n : 2 * n], dx[n : 2 * n])
        assert np.array_equal(dx, single)


def test_the_motor_to_joint_matrix_maps_motor_positions(
    case: Case, rng: np.random.Generator
) -> None:
    robot, state = case
    C = robot.motor_to_joint_matrix
    if isinstance(robot, ep.AntagonisticRobot):
        assert C is None  # two motors per joint through nonlinear elements
        return
    assert C is not None and C.shape == (robot.n, robot.nu) and not C.flags.writeable
    x = state(rng)
    np.testing.assert_allclose(robot.commanded_link_position(x), C @ robot.motor_state(x)[0])
