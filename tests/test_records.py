"""Nothing lost: a run that fails after it started keeps its samples in the error's `.result`.

Each case stops a run part-way (a controller raising, divergence, Ctrl-C, a transmission leaving
its working range, a sensor model or an environment raising) and checks the partial record: its
length and last time, that it is bit for bit the first part of the same run left uninterrupted,
``success is False`` and a message saying what happened and when.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin.environment import Environment


def two_link() -> tuple[ep.ActuatedRobot, np.ndarray]:
    robot = ep.load_robot("two_link")
    return robot, robot.rest_state(ep.robot_spec("two_link").start_configuration)


class Push:
    """A time-varying torque that raises `error` from t = `at` on (None: never)."""

    def __init__(self, nu: int, at: float | None = None, error: BaseException | None = None):
        self.nu, self.at, self.error = nu, at, error

    def __call__(self, t: float, m: ep.Measurement) -> np.ndarray:
        if self.at is not None and t >= self.at - 1e-12 and self.error is not None:
            raise self.error
        return np.full(self.nu, np.sin(3.0 * t))


def assert_first_part(partial: ep.SimulationResult, whole: ep.SimulationResult) -> None:
    n = len(partial.time)
    for name in ("time", "x", "u", "contact_force"):
        assert np.array_equal(getattr(partial, name), getattr(whole, name)[:n]), name
    assert partial.success is False and whole.success is True


def test_a_controller_exception_becomes_a_controller_error_with_the_record() -> None:
    robot, x0 = two_link()
    whole = ep.simulate(robot, Push(robot.nu), x0, 1.0)
    boom = ValueError("boom")
    with pytest.raises(ep.ControllerError, match=r"raised ValueError at t = 0\.5 s: boom") as err:
        ep.simulate(robot, Push(robot.nu, 0.5, boom), x0, 1.0)
    assert err.value.__cause__ is boom  # chained to the original
    partial = err.value.result
    assert len(partial.time) == 500 and partial.time[-1] == pytest.approx(0.499, abs=1e-15)
    assert_first_part(partial, whole)
    assert partial.message.startswith("stopped at t = 0.5 s by ControllerError")
    assert "500 samples kept, up to t = 0.499 s" in partial.message
    assert partial.dt_control == 1e-3 and partial.integrator == whole.integrator


def test_divergence_keeps_the_samples_before_it() -> None:
    """Torques of 5e3 N·m from t = 0.1 s drive the velocities past the limit of 1e3 (the same
    run with a limit of 1e6 goes on: its first samples are the partial record)."""

    def kick(t: float, m: ep.Measurement) -> np.ndarray:
        return np.full(2, 5e3 if t >= 0.1 - 1e-12 else 0.0)

    robot, x0 = two_link()
    whole = ep.simulate(robot, kick, x0, 0.3, divergence_limit=1e6)
    with pytest.raises(ep.SimulationDiverged) as err:
        ep.simulate(robot, kick, x0, 0.3, divergence_limit=1e3)
    partial = err.value.result
    n = len(partial.time)
    assert 100 < n < 300  # diverged after the kick, before the end
    assert err.value.time == pytest.approx(partial.time[-1] + 1e-3, abs=1e-12)
    assert np.abs(partial.x).max() <= 1e3 < np.abs(whole.x[n]).max()
    assert_first_part(partial, whole)
    assert "by SimulationDiverged: simulation diverged at t = " in partial.message


def test_the_divergence_limit_bounds_the_largest_entry() -> None:
    """The limit is on max|x_i|. The simulator first compares the squared norm, an upper bound,
    with the limit squared: a run whose norm exceeds the limit while its largest entry stays
    below it must run to the end, one just below its largest entry must stop; and a limit whose
    square overflows still catches an infinite state."""

    def kick(t: float, m: ep.Measurement) -> np.ndarray:
        return np.full(2, 5e3 if t >= 0.1 - 1e-12 else 0.0)

    robot, x0 = two_link()
    whole = ep.simulate(robot, kick, x0, 0.3, divergence_limit=1e6)
    biggest = np.abs(whole.x).max()
    assert np.linalg.norm(whole.x, axis=1).max() > 1.05 * biggest  # the norm alone would stop it
    again = ep.simulate(robot, kick, x0, 0.3, divergence_limit=1.0001 * biggest)
    assert np.array_equal(again.x, whole.x)
    with pytest.raises(ep.SimulationDiverged):
        ep.simulate(robot, kick, x0, 0.3, divergence_limit=0.9999 * biggest)

    def blow_up(t: float, m: ep.Measurement) -> np.ndarray:
        return np.full(2, 1e300 if t >= 0.1 - 1e-12 else 0.0)

    with pytest.raises(ep.SimulationDiverged, match=r"inf|nan"):
        ep.simulate(robot, blow_up, x0, 0.3, divergence_limit=1e200)


def test_ctrl_c_raises_simulation_interrupted_which_except_exception_does_not_catch() -> None:
    robot, x0 = two_link()
    whole = ep.simulate(robot, Push(robot.nu), x0, 1.0)
    swallowed = False
    with pytest.raises(ep.SimulationInterrupted) as err:
        try:
            ep.simulate(robot, Push(robot.nu, 0.5, KeyboardInterrupt()), x0, 1.0)
        except Exception:  # the point: this must not catch Ctrl-C
            swallowed = True
    assert not swallowed
    assert isinstance(err.value, KeyboardInterrupt) and not isinstance(err.value, Exception)
    assert not isinstance(err.value, ep.ElasticPinError)
    assert isinstance(err.value.__cause__, KeyboardInterrupt)
    partial = err.value.result
    assert len(partial.time) == 500 and partial.time[-1] == pytest.approx(0.499, abs=1e-15)
    assert_first_part(partial, whole)
    assert partial.message.startswith("interrupted (KeyboardInterrupt) at t = 0.5 s")


def test_working_range_error_of_an_antagonistic_robot_carries_the_record() -> None:
    """Pushing joint 1's α motor 30 N·m beyond its holding torque slackens its cable at
    t = 0.327 s (ε_α > 0); with on_range_violation='warn' the run goes on."""
    robot = ep.load_robot("two_link_vsa")
    spec = ep.robot_spec("two_link_vsa")
    x0 = robot.rest_state(spec.start_configuration, spec.start_stiffness)
    hold = robot.rest_torque(spec.start_configuration, spec.start_stiffness)

    def push(t: float, m: ep.Measurement) -> np.ndarray:
        return hold + np.array([30.0, 0.0, 0.0, 0.0]) * (t >= 0.2 - 1e-12)

    with pytest.warns(RuntimeWarning, match="outside the working range"):
        whole = ep.simulate(robot, push, x0, 0.5, on_range_violation="warn")
    with pytest.raises(ep.WorkingRangeError, match=r"at t = 0\.327 s: joint 'joint1'") as err:
        ep.simulate(robot, push, x0, 0.5)
    partial = err.value.result
    assert len(partial.time) == 327 and partial.time[-1] == pytest.approx(0.326, abs=1e-15)
    assert_first_part(partial, whole)
    assert partial.message.startswith("stopped at t = 0.327 s by WorkingRangeError")


def test_a_sensor_model_raising_is_a_controller_error() -> None:
    robot, x0 = two_link()

    class Flaky:
        def __call__(self, t: float, x: np.ndarray) -> ep.Measurement:
            if t >= 0.25 - 1e-12:
                raise OSError("encoder unplugged")
            return ep.Measurement(theta=x[4:6], dtheta=x[6:8])

        def reset(self) -> None:
            pass

    with pytest.raises(ep.ControllerError, match=r"sensor model raised OSError at t = 0\.25 s"):
        ep.simulate(robot, Push(robot.nu), x0, 0.5, sensors=Flaky())


def test_an_error_at_the_first_sample_carries_an_empty_record() -> None:
    robot, x0 = two_link()
    with pytest.raises(ep.ControllerError) as err:
        ep.simulate(robot, Push(robot.nu, 0.0, RuntimeError("no")), x0, 0.1)
    partial = err.value.result
    assert partial.x.shape == (0, robot.nx) and partial.tool_pose.shape == (0, 6)
    assert "no sample completed" in partial.message


def test_other_exceptions_in_the_loop_carry_the_record_and_a_note() -> None:
    """A bug in user code inside the loop (here an environment) keeps its own type, and the
    record (`ElasticPinError.result` is documented; for others a note says where it is)."""

    class Broken(Environment):
        def force(self, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
            if self.in_contact(position):
                raise ZeroDivisionError("bad wall")
            return np.zeros(3)

        def in_contact(self, position: np.ndarray) -> bool:
            return bool(position[0] < 0.8)  # the tool starts at x = 0.82 m and falls

    robot, x0 = two_link()
    with pytest.raises(ZeroDivisionError) as err:
        ep.simulate(robot, None, x0, 1.0, environment=Broken())
    partial = err.value.result  # type: ignore[attr-defined]
    assert isinstance(partial, ep.SimulationResult) and 0 < len(partial.time) < 1001
    if sys.version_info >= (3, 11):  # exception notes (PEP 678) are new in Python 3.11
        assert any("`.result`" in note for note in err.value.__notes__)


def test_library_errors_have_an_optional_result_attribute() -> None:
    assert ep.ElasticPinError("x").result is None
    assert ep.InvalidArgument("x").result is None
    robot, x0 = two_link()
    with pytest.raises(ep.InvalidArgument) as err:  # before the run: nothing to keep
        ep.simulate(robot, None, x0, t_final=-1.0)
    assert err.value.result is None


def test_truncation_follows_every_per_sample_field() -> None:
    """A later field holding one entry per sample is cut with the others; one declared with
    metadata={"per_sample": False} is kept whole."""

    @dataclasses.dataclass(frozen=True)
    class Extended(ep.SimulationResult):
        peak: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
        events: np.ndarray = dataclasses.field(
            default_factory=lambda: np.zeros(0), metadata={"per_sample": False}
        )

    from elastic_pin.simulation.record.records import truncated

    robot, x0 = two_link()
    res = ep.simulate(robot, None, x0, 0.01)
    ext = Extended(**{f.name: getattr(res, f.name) for f in dataclasses.fields(res)},
                   peak=np.arange(11.0), events=np.arange(3.0))  # fmt: skip
    cut = truncated(ext, 4, "stopped")
    assert cut.peak.tolist() == [0.0, 1.0, 2.0, 3.0] and cut.events.tolist() == [0.0, 1.0, 2.0]
    assert cut.x.shape == (4, robot.nx) and cut.message == "stopped"


def test_a_record_prints_as_a_short_summary() -> None:
    """print(result) says what the record is (samples, span, outcome, robot), not its arrays."""
    robot, x0 = two_link()
    whole = ep.simulate(robot, None, x0, 9.999)
    assert len(whole.time) == 10000
    text = repr(whole)
    assert len(text) < 500 and text.count("\n") <= 3 and str(whole) == text
    for part in ("10000 samples", "t = 0 to 9.999 s", "success=True", whole.message, "two_link"):
        assert part in text, part
    with pytest.raises(ep.ControllerError) as err:
        ep.simulate(robot, Push(robot.nu, at=0.02, error=RuntimeError("x" * 2000)), x0, 0.05)
    partial = err.value.result
    text = repr(partial)
    assert len(text) < 500 and "20 samples" in text and "success=False" in text
    assert partial.message[:60] in text and "..." in text
    empty = ep.SimulationResult(
        robot,
        time=np.zeros(0),
        x=np.zeros((0, robot.nx)),
        u=np.zeros((0, robot.nu)),
        contact_force=np.zeros((0, 3)),
        method="rk4",
        step=1e-4,
        success=False,
        message="no sample completed",
    )
    assert repr(empty).startswith("SimulationResult(0 samples, no time,")
