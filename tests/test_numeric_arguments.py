"""One rule for every numeric argument of the public entry points: real numbers and arrays of
them (Python's and NumPy's ints and floats) are accepted; strings, bools, complex numbers,
``None`` and other objects are refused with an :class:`ep.InvalidArgument` naming the argument.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin import control

ARM = ep.load_arm("two_link")
N = ARM.nv


def elastic(**kw: Any) -> ep.ElasticJointRobot:
    args: dict[str, Any] = {"stiffness": 100.0, "motor_inertia": 0.1} | kw
    return ep.ElasticJointRobot(ARM, **args)


def antagonistic(**kw: Any) -> ep.AntagonisticRobot:
    args: dict[str, Any] = {
        "spring": ep.ExponentialSpring(4000.0, 10.0),
        "motor_radius": 0.02,
        "joint_radius": 0.04,
        "motor_inertia": 0.026,
    } | kw
    return ep.AntagonisticRobot(ARM, **args)


ROBOT = elastic()
VSA = antagonistic()
Q_D = np.array([0.2, -0.1])
X_D = ARM.tool_pose(Q_D)[[0, 2]]
POSITION_GAINS = np.array([[24.0, 50.0, 35.0, 10.0]] * N)  # (λ+1)(λ+2)(λ+3)(λ+4)
STIFFNESS_GAINS = np.array([[2.0, 3.0]] * N)  # (λ+1)(λ+2)


class Case(NamedTuple):
    """One numeric argument: its name, a call with it, a good value, and whether None is fine.

    ``shape`` is ``()`` for a number and the array's shape otherwise (a bad value is spread
    over that shape, so that it is refused for its type, not for its shape); ``per_joint``
    marks a number that may also be given per joint, as a list."""

    name: str
    call: Callable[[Any], object]
    good: Any
    shape: tuple[int, ...] = ()
    none_ok: bool = False
    per_joint: bool = False


CASES = {
    "simulate x0": Case("x0", lambda v: ep.simulate(ROBOT, None, v, 0.002), 0, (4 * N,)),
    "simulate_batch x0": Case(
        "x0", lambda v: ep.simulate_batch(ROBOT, None, v, 0.002), 0, (2, 4 * N)
    ),
    "simulate t_final": Case("t_final", lambda v: ep.simulate(ROBOT, None, [0] * 8, v, 0.5), 1),
    "simulate dt_control": Case(
        "dt_control", lambda v: ep.simulate(ROBOT, None, [0] * 8, 2, v), 1
    ),
    "ElasticJointRobot stiffness": Case(
        "stiffness", lambda v: elastic(stiffness=v), 100, per_joint=True
    ),
    "ElasticJointRobot motor_inertia": Case(
        "motor_inertia", lambda v: elastic(motor_inertia=v), 1, per_joint=True
    ),
    "ElasticJointRobot motor_damping": Case(
        "motor_damping", lambda v: elastic(motor_damping=v), 0, per_joint=True
    ),
    "ElasticJointRobot coupling": Case(
        "coupling", lambda v: elastic(coupling=v), np.eye(N), (N, N), none_ok=True
    ),
    "AntagonisticRobot motor_radius": Case(
        "motor_radius", lambda v: antagonistic(motor_radius=v), 1, per_joint=True
    ),
    "AntagonisticRobot joint_radius": Case(
        "joint_radius", lambda v: antagonistic(joint_radius=v), 1, per_joint=True
    ),
    "AntagonisticRobot motor_inertia": Case(
        "motor_inertia", lambda v: antagonistic(motor_inertia=v), 1, per_joint=True
    ),
    "ExponentialSpring k": Case(
        "k", lambda v: ep.ExponentialSpring(v, 10.0), 4000, per_joint=True
    ),
    "ExponentialSpring b": Case(
        "b", lambda v: ep.ExponentialSpring(4000.0, v), 10, per_joint=True
    ),
    "JointPD K_P": Case(
        "K_P", lambda v: control.JointPD(ROBOT, Q_D, v, 10.0), 150, per_joint=True
    ),
    "JointPD K_D": Case(
        "K_D", lambda v: control.JointPD(ROBOT, Q_D, 150.0, v), 10, per_joint=True
    ),
    "JointPD q_d": Case("q_d", lambda v: control.JointPD(ROBOT, v, 150.0, 10.0), 0, (N,)),
    "CartesianCompliance K_P": Case(
        "K_P",
        lambda v: control.CartesianCompliance(ROBOT, X_D, v, 2.0, task=[0, 2]),
        500,
        per_joint=True,
    ),
    "CartesianCompliance K_D": Case(
        "K_D",
        lambda v: control.CartesianCompliance(ROBOT, X_D, 500.0, v, task=[0, 2]),
        2,
        per_joint=True,
    ),
    "CartesianCompliance t_end": Case(
        "t_end",
        lambda v: control.CartesianCompliance(
            ROBOT, lambda t: X_D, 500.0, 2.0, Q_D, task=[0, 2], t_end=v
        ),
        1,
    ),
    "FeedbackGains position": Case(
        "position", lambda v: control.FeedbackGains(v, STIFFNESS_GAINS), POSITION_GAINS, (N, 4)
    ),
    "FeedbackGains stiffness": Case(
        "stiffness", lambda v: control.FeedbackGains(POSITION_GAINS, v), STIFFNESS_GAINS, (N, 2)
    ),
    "FeedbackLinearization position_reference": Case(
        "position_reference",
        lambda v: control.FeedbackLinearization(VSA, v, [60.0] * N),
        0,
        (N,),
    ),
    "robot.state q": Case("q", lambda v: ROBOT.state(v), 0, (N,)),
    "robot.state dq": Case("dq", lambda v: ROBOT.state(Q_D, v), 0, (N,), none_ok=True),
    "robot.state theta": Case("theta", lambda v: ROBOT.state(Q_D, None, v), 0, (N,), True),
    "robot.dynamics x": Case("x", lambda v: ROBOT.dynamics(v), 0, (4 * N,)),
    "robot.dynamics u": Case("u", lambda v: ROBOT.dynamics(np.zeros(4 * N), v), 0, (N,), True),
    "vsa.dynamics x": Case("x", lambda v: VSA.dynamics(v), 0, (6 * N,)),
    "vsa.dynamics u": Case("u", lambda v: VSA.dynamics(np.zeros(6 * N), v), 0, (2 * N,), True),
    "robot.rest_state q": Case("q", lambda v: ROBOT.rest_state(v), 0, (N,)),
    "robot.dynamics wrench": Case(
        "wrench", lambda v: ROBOT.dynamics(np.zeros(4 * N), None, v), 0, (6,), True
    ),
    "vsa.rest_state stiffness": Case(
        "stiffness", lambda v: VSA.rest_state(Q_D, v), 60, per_joint=True
    ),
    "QuinticLine x_start": Case("x_start", lambda v: control.QuinticLine(v, Q_D, 1.0), 0, (N,)),
    "QuinticLine t_start": Case("t_start", lambda v: control.QuinticLine(Q_D, Q_D, 1.0, v), 0),
    "Sinusoid amplitude": Case("amplitude", lambda v: control.Sinusoid(v, 1.0), 1, (N,)),
    "FilteredSteps bandwidth": Case(
        "bandwidth", lambda v: control.FilteredSteps(Q_D, [1.0], [Q_D], bandwidth=v), 5
    ),
    "StateVariableFilter dt": Case("dt", lambda v: control.StateVariableFilter(1, v, 1.0), 1),
    "StateVariableFilter bandwidth": Case(
        "bandwidth", lambda v: control.StateVariableFilter(1, 1e-3, v), 100
    ),
    "FilteredSensors noise": Case(
        "noise", lambda v: control.FilteredSensors(ROBOT, 1e-3, 100.0, noise=v), 0
    ),
    "ElasticWall stiffness": Case(
        "stiffness", lambda v: ep.ElasticWall([0.5, 0, 0], [-1, 0, 0], stiffness=v), 1000
    ),
    "ElasticWall point": Case(
        "point", lambda v: ep.ElasticWall(v, [-1, 0, 0], stiffness=1e3), 0, (3,)
    ),
}

BAD: dict[str, Any] = {
    "str 150": "150",
    "str 1e-3": "1e-3",
    "bool": True,
    "complex": 1 + 2j,
    "complex array": np.array([1 + 0j]),
    "object": object(),
    "None": None,
    "mixed list": [1, "2"],
}


def spread(label: str, shape: tuple[int, ...]) -> Any:
    """The bad value ``BAD[label]`` for an argument of ``shape``: each entry bad."""
    bad = BAD[label]
    if not shape:
        return bad
    size = int(np.prod(shape))
    if label == "complex array":
        return np.full(shape, 1 + 0j)
    if label == "mixed list":
        return np.array([1] * (size - 1) + ["2"], dtype=object).reshape(shape).tolist()
    return np.array([bad] * size, dtype=object).reshape(shape).tolist()


@pytest.mark.parametrize("label", list(BAD))
@pytest.mark.parametrize("case", list(CASES))
def test_non_real_values_are_refused_naming_the_argument(case: str, label: str) -> None:
    c = CASES[case]
    if label == "None" and c.none_ok:
        pytest.skip(f"None is {c.name}'s default")
    with pytest.raises(ep.InvalidArgument, match=f"`{c.name}`"):
        c.call(spread(label, c.shape))


def good_values(c: Case) -> list[Any]:
    base = np.asarray(c.good)
    if not c.shape:
        v = base.item()
        values = [int(v), np.int64(v), np.float32(v), float(v), np.array(v)]
        return [*values, [int(v)] * N] if c.per_joint else values
    full = np.broadcast_to(base, c.shape)
    return [
        full.astype(int).tolist(),
        full.astype(np.int64),
        full.astype(np.float32),
        full.astype(float),
        np.array(full.astype(int).tolist(), dtype=object),
    ]


@pytest.mark.parametrize("case", list(CASES))
def test_python_and_numpy_ints_and_floats_are_accepted(case: str) -> None:
    c = CASES[case]
    results = [c.call(v) for v in good_values(c)]
    assert all(r is not None for r in results)


def test_a_list_with_a_bool_is_refused_though_numpy_would_make_it_ints() -> None:
    assert np.array([100, True]).dtype.kind == "i"
    with pytest.raises(ep.InvalidArgument, match="`stiffness`"):
        elastic(stiffness=[100, True])


def test_dynamics_of_a_float_state_is_the_same_as_of_its_int_list() -> None:
    x = np.array([0, 1, 0, 0, 0, 0, 1, 0])
    assert np.array_equal(ROBOT.dynamics(x.tolist()), ROBOT.dynamics(x.astype(float)))


@pytest.mark.parametrize("command", [["1.0", "0.0"], [True, False], np.array([1 + 0j, 0j])])
def test_a_controller_command_follows_the_same_rule(command: Any) -> None:
    with pytest.raises(ep.ControllerError, match="controller returned"):
        ep.simulate(ROBOT, lambda t, m: command, np.zeros(4 * N), 0.002)


# -- sampled filters: the bandwidth below the Nyquist frequency of their period ---------------
@pytest.mark.parametrize(
    "build",
    [
        lambda w: control.StateVariableFilter(2, 1e-3, w),
        lambda w: control.FilteredSensors(ROBOT, 1e-3, w),
        lambda w: control.FilteredSensors(VSA, 1e-3, w, link=False),
    ],
    ids=["StateVariableFilter", "FilteredSensors", "FilteredSensors (VSA)"],
)
def test_a_filter_bandwidth_above_nyquist_is_refused(build: Callable[[float], object]) -> None:
    nyquist = np.pi / 1e-3  # 3141.59 rad/s
    build(0.99 * nyquist)
    with pytest.raises(
        ep.InvalidArgument,
        match=r"`bandwidth` 3200 rad/s is above the Nyquist frequency π/dt = 3141\.59 rad/s "
        r"of the sampling period `dt` 0\.001 s",
    ):
        build(3200.0)


# -- constants whose frequency no float run can resolve ---------------------------------------
@pytest.mark.parametrize("method", ["rk4", "exponential", "adaptive"])
@pytest.mark.parametrize(
    ("stiffness", "inertia"), [(1e300, 0.1), (1e150, 1e-150)], ids=["K=1e300", "K/B=1e300"]
)
def test_a_frequency_needing_absurd_step_counts_is_refused_before_the_run(
    stiffness: float, inertia: float, method: str
) -> None:
    robot = elastic(stiffness=stiffness, motor_inertia=inertia)
    law = control.JointPD(robot, Q_D, 100.0, 10.0)
    with pytest.raises(
        ep.InvalidArgument,
        match=r"stiffness and inertias give a plant frequency ω = .* need .* steps per control "
        r"period `dt_control` 0\.001 s, more than `max_substeps` 1000: check `stiffness` and "
        r"`motor_inertia`",
    ):
        ep.simulate(robot, law, robot.rest_state(Q_D), 0.002, method=method)


def test_a_motor_inertia_of_1e_300_is_refused_by_the_step_rule() -> None:
    robot = elastic(stiffness=1000.0, motor_inertia=1e-300)
    law, x0 = control.JointPD(robot, Q_D, 100.0, 10.0), robot.rest_state(Q_D)
    with pytest.raises(ep.InvalidArgument, match=r"ω = 3\.162e\+151 rad/s"):
        ep.simulate(robot, law, x0, 0.002, method="rk4")
    # The default's exponential method integrates the motors exactly, so no step rule refuses
    # them: the motor positions run away under u/B = 1e300·u and the divergence test stops it.
    with pytest.raises(ep.SimulationDiverged, match=r"diverged at t = 0\.001 s"):
        ep.simulate(robot, law, x0, 0.002)


def test_a_pinned_step_needing_absurd_step_counts_is_refused() -> None:
    with pytest.raises(ep.InvalidArgument, match=r"`step` 1e-300 s needs 1e\+297 steps"):
        ep.simulate(ROBOT, None, ROBOT.rest_state(Q_D), 0.002, method=ep.RK4(step=1e-300))


def test_more_steps_are_allowed_when_asked_for() -> None:
    robot = elastic(stiffness=1e9, motor_inertia=0.1)  # ω ≈ 2.3e5 rad/s: ~1800 steps in 4 ms
    x0 = robot.rest_state(Q_D)
    with pytest.raises(ep.InvalidArgument, match="`max_substeps` 1000"):
        ep.simulate(robot, None, x0, 0.004, 4e-3, method="rk4")
    assert ep.simulate(robot, None, x0, 0.004, 4e-3, method=ep.RK4(max_substeps=2000)).success


def test_stiffness_over_inertia_overflowing_a_float_is_refused_when_built() -> None:
    with pytest.raises(ep.InvalidArgument, match=r"`stiffness` \[1\.e\+300 1\.e\+300\] over "):
        elastic(stiffness=1e300, motor_inertia=1e-300)


@pytest.mark.parametrize("container", [list, dict])
def test_a_value_nested_without_bound_is_refused_unread(container: type) -> None:
    deep: object = []
    for _ in range(100_000):
        deep = [deep] if container is list else {"a": deep}
    with pytest.raises(ep.InvalidArgument, match=r"`x0` must be a numeric array, got a .* nested"):
        ep.simulate(ROBOT, None, deep, 0.002)
