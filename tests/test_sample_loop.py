"""One sample loop's shared pieces: ``ep.simulate`` and ``ep.simulate_batch`` take the same
keywords, refuse the same bad values with the same words, and end a run (finished, diverged,
stopped by its controller, interrupted) with the same message, a batch member's record being
the single run's. Integrator settings are fields of the method objects only: as keywords of a
run they are refused with the object to pass.
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np
import pytest

import elastic_pin as ep

TOL = 1e-12


@pytest.fixture(scope="module")
def two_link() -> ep.ElasticJointRobot:
    return ep.load_robot("two_link")


def _x0(robot: ep.ElasticJointRobot, members: int = 2) -> np.ndarray:
    return np.array([robot.rest_state([0.1, 0.2])] * members)


def _refusals(robot: ep.ElasticJointRobot, **kwargs: Any) -> tuple[BaseException, BaseException]:
    """The errors of ``simulate`` and ``simulate_batch`` for the same keywords."""
    x0 = _x0(robot)
    args: dict[str, Any] = {"t_final": 0.01, "dt_control": 1e-3}
    args.update(kwargs)
    with pytest.raises(ep.InvalidArgument) as single:
        ep.simulate(robot, None, x0[0], **args)
    with pytest.raises(ep.InvalidArgument) as batch:
        ep.simulate_batch(robot, None, x0, **args)
    return single.value, batch.value


def test_the_two_functions_take_the_same_keywords() -> None:
    """Same names, defaults and order; the batch adds ``threads`` (its parallel calls)."""

    def keywords(function: Any) -> list[tuple[str, object]]:
        return [
            (p.name, p.default)
            for p in inspect.signature(function).parameters.values()
            if p.kind is not inspect.Parameter.VAR_KEYWORD
        ]

    single, batch = keywords(ep.simulate), keywords(ep.simulate_batch)
    assert batch[-1] == ("threads", None)
    assert single == batch[:-1]


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"on_range_violation": "loud"}, "on_range_violation"),
        ({"divergence_limit": -1.0}, "divergence_limit"),
        ({"divergence_limit": float("nan")}, "divergence_limit"),
        ({"method": "euler"}, "method"),
        ({"t_final": 0.0105}, "t_final"),
        ({"t_final": 1e9}, "t_final"),  # the record would be terabytes
        ({"t0": -1.0}, "t0"),
        ({"friction": "no"}, "friction"),
        ({"reset": "no"}, "reset"),
        ({"joint_limits": "soft"}, "joint_limits"),
        ({"progress": "yes"}, "progress"),
        ({"environment": 3.0}, "environment"),
    ],
)
def test_a_bad_keyword_is_refused_alike_by_both(two_link, kwargs: dict, argument: str) -> None:
    single, batch = _refusals(two_link, **kwargs)
    assert f"`{argument}`" in str(single)
    if argument == "t_final" and kwargs["t_final"] == 1e9:  # the batch's record is B times more
        assert "of 2 members" in str(batch) and "`t_final`" in str(batch)
        return
    assert str(single) == str(batch)


@pytest.mark.parametrize(
    ("kwargs", "pointer"),
    [
        ({"step_ratio": 1.1}, "`step_ratio` is an option of ep.RK4 and ep.Exponential: "),
        ({"step_ratio": 1.1}, "pass method=ep.RK4(step_ratio=1.1)"),
        (
            {"method": "exponential", "max_step": 2e-4},
            "pass method=ep.Exponential(max_step=0.0002)",
        ),
        ({"method": ep.Exponential(), "step_ratio": 2.5}, "method=ep.Exponential(step_ratio=2.5)"),
        (
            {"rtol": 1e-8},
            "`rtol` is an option of ep.Adaptive: pass method=ep.Adaptive(rtol=1e-08)",
        ),
        ({"rtol": 1e-8, "atol": 1e-9}, "pass method=ep.Adaptive(rtol=1e-08, atol=1e-09)"),
        ({"max_step": 1e-4, "step_ratio": 0.2}, "method=ep.RK4(max_step=0.0001, step_ratio=0.2)"),
    ],
)
def test_integrator_keywords_point_to_the_method_object(two_link, kwargs, pointer) -> None:
    single, batch = _refusals(two_link, **kwargs)
    assert pointer in str(single)
    assert str(single) == str(batch)
    # Also a TypeError, as Python's own refusal of an unknown keyword is.
    assert isinstance(single, ep.UnknownOption) and isinstance(single, TypeError)


def test_an_unknown_keyword_is_named_with_the_options(two_link) -> None:
    single, batch = _refusals(two_link, stepratio=1.1)
    for error, name in ((single, "simulate"), (batch, "simulate_batch")):
        assert isinstance(error, ep.UnknownOption)
        assert f"`stepratio` is not an option of {name}; its options are method, " in str(error)
    assert "threads" in str(batch) and "threads" not in str(single)


def test_a_diverging_member_says_what_the_diverging_run_says(two_link) -> None:
    """Positive feedback makes member 1 run away: its message and its record are those of the
    single run's error (``str(error)`` inside the record's message)."""
    good = ep.control.JointPD(two_link, [0.3, 0.4], [60.0, 60.0], [5.0, 5.0])

    def wild(t: float, m: ep.Measurement) -> np.ndarray:
        return 5e3 * m.theta

    x0 = _x0(two_link)
    kwargs = {"divergence_limit": 100.0}
    batch = ep.simulate_batch(two_link, [good, wild], x0, 0.5, **kwargs)
    with pytest.raises(ep.SimulationDiverged) as info:
        ep.simulate(two_link, wild, x0[1], 0.5, **kwargs)
    ref = info.value.result  # type: ignore[attr-defined]
    assert batch.status.tolist() == ["ok", "diverged"]
    assert str(info.value).startswith("simulation diverged at t = ")
    assert f"by SimulationDiverged: {info.value} (" in ref.message
    assert batch.message[1] == batch[1].message == ref.message
    assert not batch[1].success and len(batch[1].time) == len(ref.time) == batch.samples[1]
    assert np.abs(batch[1].x - ref.x).max() <= TOL * max(1.0, np.abs(ref.x).max())
    finished = ep.simulate(two_link, good, x0[0], 0.5, **kwargs)
    assert batch.message[0] == batch[0].message == finished.message
    assert finished.message == "reached t_final = 0.5 s (500 samples)"


def test_a_failing_controller_member_says_what_the_failing_run_says(two_link) -> None:
    def broken(t: float, m: ep.Measurement) -> np.ndarray:
        if t > 0.0105:
            raise ZeroDivisionError("no")
        return np.zeros(2)

    x0 = _x0(two_link)
    batch = ep.simulate_batch(two_link, [broken, broken], x0, 0.05)
    with pytest.raises(ep.ControllerError) as info:
        ep.simulate(two_link, broken, x0[0], 0.05)
    ref = info.value.result  # type: ignore[attr-defined]
    assert ref.message.startswith("stopped at t = 0.011 s by ControllerError: the controller ")
    assert batch.message.tolist() == [ref.message] * 2
    assert batch.status.tolist() == ["error"] * 2 and len(batch[0].time) == len(ref.time) == 11


def test_an_interrupted_member_says_what_the_interrupted_run_says(two_link) -> None:
    def progress(t: float, t_final: float) -> None:
        if t >= 0.05:
            raise KeyboardInterrupt

    x0 = _x0(two_link)
    with pytest.raises(ep.SimulationInterrupted) as single:
        ep.simulate(two_link, None, x0[0], 0.2, progress=progress)
    with pytest.raises(ep.SimulationInterrupted) as batch:
        ep.simulate_batch(two_link, None, x0, 0.2, progress=progress)
    ref = single.value.result
    assert ref.message.startswith("interrupted (KeyboardInterrupt) at t = 0.049 s (50 samples")
    partial = batch.value.result
    assert partial.message.tolist() == [ref.message] * 2
    assert partial[0].message == ref.message and len(partial[0].time) == len(ref.time)


@pytest.mark.parametrize("method", ["rk4", "exponential", "adaptive"])
def test_the_loops_never_call_the_checked_dynamics(method: str) -> None:
    """The public ``robot.dynamics`` checks its arguments; the loops advance the plant through
    the unchecked inner calls (its cost budget is the public call's alone). A wall and the
    stops act, so the refined periods run too."""
    robot = ep.load_robot("two_link")
    x0 = robot.rest_state([0.1, 0.2])

    def checked(*args: object, **kwargs: object) -> np.ndarray:
        raise AssertionError("the simulator called robot.dynamics")

    robot.dynamics = checked  # type: ignore[method-assign]
    law = ep.control.JointPD(robot, [0.3, 3.5], [200.0, 200.0], [5.0, 5.0])  # into a stop
    wall = ep.ElasticWall(point=[0.0, 0.0, 0.2], normal=[0.0, 0.0, 1.0], stiffness=1e4)
    single = ep.simulate(robot, law, x0, 0.3, environment=wall, method=method)
    batch = ep.simulate_batch(robot, law, np.array([x0] * 2), 0.3, environment=wall, method=method)
    assert single.success and batch.success.all()
    assert np.abs(single.at_joint_limit).any() and single.peak_contact_force.max() > 0.0


@pytest.mark.parametrize(
    ("returned", "words"),
    [
        (lambda m: np.zeros((2, 3)), "returned shape (2, 3) at t = 0 s, expected (2, 2)"),
        (lambda m: [["1", "2"], ["3", "4"]], "returned a non-numeric command"),
        (lambda m: np.ones((2, 2)) * 1j, "returned complex torques"),
    ],
)
def test_a_batched_controller_is_held_to_the_single_run_rule(two_link, returned, words) -> None:
    """A batched controller's wrong shape, strings or complex torques stop every member with
    the ControllerError a single controller gets (were: an InvalidArgument out of the loop,
    strings converted to numbers, complex torques cut to their real part)."""

    class Batched:
        batched = True

        def __call__(self, t: float, m: ep.Measurement) -> object:
            return returned(m)

    batch = ep.simulate_batch(two_link, Batched(), _x0(two_link), 0.01)
    assert batch.status.tolist() == ["error"] * 2
    for message in batch.message:
        assert "by ControllerError: the batched controller " + words in message, message
