"""The argument checks of the public ``dynamics`` on its fast path (float64 arrays used as
they are): every non-finite entry is refused with the argument's name, a finite ẋ is never
refused, other arrays go through the full conversion, and the caller's arrays stay theirs."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep


@pytest.fixture(scope="module")
def robot() -> ep.ElasticJointRobot:
    r = ep.load_robot("dexter")
    assert isinstance(r, ep.ElasticJointRobot)
    return r


def _state(robot: ep.ElasticJointRobot) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(4)
    x = robot.rest_state(ep.robot_spec("dexter").start_configuration)
    x = x + 0.05 * rng.standard_normal(robot.nx)
    return x, rng.standard_normal(robot.nu)


# An infinite entry also meets the zero coefficients of the linear part (∞·0), which NumPy
# reports as a RuntimeWarning before the refusal.
@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
@pytest.mark.parametrize("block", [0, 1, 2, 3])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_state_entry_is_refused_by_name(robot, block, bad) -> None:
    x, u = _state(robot)
    x[block * robot.n + 2] = bad
    with pytest.raises(ep.InvalidArgument, match="`x` must be finite"):
        robot.dynamics(x, u)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_non_finite_torque_is_refused_by_name(robot, bad) -> None:
    x, u = _state(robot)
    u[5] = bad
    with pytest.raises(ep.InvalidArgument, match="`u` must be finite"):
        robot.dynamics(x, u)


def test_a_finite_derivative_whose_sum_overflows_is_returned(robot) -> None:
    # Motor velocities of ±1e308 rad/s: ẋ is finite, the sum of its entries is not.
    x, u = _state(robot)
    x[3 * robot.n :] = 1e308
    dx = robot.dynamics(x, u)
    assert np.all(np.isfinite(dx))
    assert np.array_equal(dx, robot.state_derivative(x, robot.input_term(u)))


def test_strided_and_other_dtype_arrays_give_the_same_derivative(robot) -> None:
    x, u = _state(robot)
    expected = robot.dynamics(x, u)
    spaced = np.zeros(2 * robot.nx)
    spaced[::2] = x
    assert np.array_equal(robot.dynamics(spaced[::2], u), expected)
    assert np.array_equal(robot.dynamics(x.tolist(), u.tolist()), expected)
    x32 = x.astype(np.float32)
    assert np.array_equal(robot.dynamics(x32, u), robot.dynamics(x32.astype(float), u))


def test_the_caller_arrays_are_not_written_nor_returned(robot) -> None:
    x, u = _state(robot)
    x0, u0 = x.copy(), u.copy()
    dx = robot.dynamics(x, u)
    again = robot.dynamics(x, u)
    assert np.array_equal(x, x0) and np.array_equal(u, u0)
    assert not np.shares_memory(dx, x) and not np.shares_memory(dx, again)
    dx[:] = 0.0  # the result is the caller's to change
    assert np.array_equal(robot.dynamics(x, u), again)


@pytest.mark.parametrize("value", ["1.0", True, 1 + 0j])
def test_the_numeric_rule_holds_for_the_state_entries(robot, value) -> None:
    x, _ = _state(robot)
    listed: list[object] = x.tolist()
    listed[0] = value
    with pytest.raises(ep.InvalidArgument, match="`x`"):
        robot.dynamics(listed)
    with pytest.raises(ep.InvalidArgument, match="`x`"):
        robot.dynamics(np.array(listed, dtype=object))


def _vsa() -> ep.AntagonisticRobot:
    spring = ep.ExponentialSpring(4000.0, 10.0)
    arm = ep.load_arm("two_link")
    return ep.AntagonisticRobot(
        arm, spring=spring, motor_radius=0.02, joint_radius=0.04, motor_inertia=0.026
    )


@pytest.mark.parametrize("kind", ["elastic", "coupled", "antagonistic"])
def test_unchecked_dynamics_is_the_inner_call_with_the_input_term(robot, kind) -> None:
    rng = np.random.default_rng(9)
    if kind == "antagonistic":
        model: ep.ActuatedRobot = _vsa()
    elif kind == "coupled":
        C = np.eye(robot.n) + 0.1 * np.tri(robot.n, k=-1)
        model = ep.ElasticJointRobot(robot.arm, 300.0, 0.05, 0.1, 0.2, coupling=C)
    else:
        model = robot
    q = np.full(model.n, 0.2)
    if isinstance(model, ep.AntagonisticRobot):
        x = model.rest_state(q, stiffness=np.full(model.n, 30.0))
    else:
        x = model.rest_state(q)
    x = x + 0.05 * rng.standard_normal(model.nx)
    u, tau = rng.standard_normal(model.nu), rng.standard_normal(model.n)
    w = model.input_term(u)
    assert np.array_equal(model.unchecked_dynamics(x, u), model.state_derivative(x, w))
    assert np.array_equal(model.unchecked_dynamics(x, u, tau), model.state_derivative(x, w, tau))
    assert np.array_equal(model.dynamics(x, u), model.unchecked_dynamics(x, u))
