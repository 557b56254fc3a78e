"""The library's one error family.

Every exception raised on purpose by elastic-pin derives from :class:`ElasticPinError`. Errors
caused by a bad argument also derive from :class:`ValueError`, so ``except ValueError`` keeps
working in user code. Messages name the argument (or the state) and the offending value.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "ControllerError",
    "ElasticPinError",
    "InvalidArgument",
    "JointLimitError",
    "MeshFallbackWarning",
    "MissingDependency",
    "ParameterFileError",
    "SimulationDiverged",
    "SimulationInterrupted",
    "SingularDecoupling",
    "StepLimitError",
    "SweepInterrupted",
    "URDFError",
    "UnknownFrame",
    "UnknownOption",
    "UnknownRobot",
    "WorkingRangeError",
]


class ElasticPinError(Exception):
    """Base class of every error raised by elastic-pin.

    Attributes:
        result: For an error raised by :func:`~elastic_pin.simulation.simulate` once the run
            had started, the :class:`~elastic_pin.simulation.SimulationResult` up to the last
            completed sample (``success`` false, ``message`` saying what stopped the run and
            when); ``None`` for every other error.
    """

    result: Any = None


class InvalidArgument(ElasticPinError, ValueError):
    """An argument has the wrong shape, sign, type or value."""


class UnknownRobot(InvalidArgument):
    """A robot name is neither bundled, nor in example-robot-data, nor a URDF path."""


class UnknownFrame(InvalidArgument):
    """A frame name does not exist in the model."""


class UnknownOption(InvalidArgument, TypeError):
    """A call names an option its function does not take, or passes too many or too few
    positional arguments. The message names the option and lists the accepted ones.

    Also a :class:`TypeError`, as Python's own refusal of such a call is, so that
    ``except TypeError`` around the call keeps working.
    """


class URDFError(InvalidArgument):
    """A URDF file cannot be parsed or describes an arm the library cannot model."""


class ParameterFileError(InvalidArgument):
    """A robot parameter file (JSON) does not follow its schema (:mod:`elastic_pin.robot_schema`).

    The message names the file, the key with its path (``joints[1].stiffness``) and the bad
    value.

    Attributes:
        source: The parameter file, as named in the message.
        key: Path of the offending key, e.g. ``"joints[1].stiffness"``; ``None`` when the
            problem is the file as a whole (not JSON, not an object).
        value: The offending value as parsed from the file; ``None`` when the key is missing.
    """

    def __init__(
        self, message: str, source: str = "", key: str | None = None, value: object = None
    ) -> None:
        super().__init__(message)
        self.source = source
        self.key = key
        self.value = value


class WorkingRangeError(ElasticPinError, ValueError):
    """A state lies outside a transmission element's working range (e.g. a slack cable)."""


class SingularDecoupling(ElasticPinError, ArithmeticError):
    """The decoupling matrix of feedback linearization is singular at the given state."""


class ControllerError(ElasticPinError, RuntimeError):
    """A controller (or sensor model) raised, or returned torques of the wrong shape or
    non-finite values; the message gives the time. An exception raised inside the controller
    is chained as ``__cause__``."""


class SimulationDiverged(ElasticPinError, RuntimeError):
    """A simulation produced a non-finite or runaway state.

    Attributes:
        time: Simulation time in [s] at which the divergence was detected.
        state: The last state, shape ``(nx,)``.
    """

    def __init__(self, message: str, time: float, state: object) -> None:
        super().__init__(message)
        self.time = time
        self.state = state


class JointLimitError(ElasticPinError, RuntimeError):
    """A joint passed one of its position limits in a run with ``joint_limits="error"``.

    Attributes:
        joint: Name of the joint.
        side: ``"lower"`` or ``"upper"``.
        time: Time of the first sample beyond the limit in [s].
        position: The joint's position at that sample in [rad] (or [m]).
        limit: The limit it passed in [rad] (or [m]).
    """

    def __init__(
        self, message: str, joint: str, side: str, time: float, position: float, limit: float
    ) -> None:
        super().__init__(message)
        self.joint = joint
        self.side = side
        self.time = time
        self.position = position
        self.limit = limit


class StepLimitError(ElasticPinError, RuntimeError):
    """A contact or an engaged joint stop needs a finer step than the integrator may take.

    The message says which step is needed and what to change (the stiffness, the control
    period, or ``RK4(max_substeps=...)``).

    Attributes:
        time: Simulation time in [s] of the control period that needed it.
        step: The RK4 step it needs in [s].
    """

    def __init__(self, message: str, time: float, step: float) -> None:
        super().__init__(message)
        self.time = time
        self.step = step


class SimulationInterrupted(KeyboardInterrupt):
    """A simulation stopped by Ctrl-C (``KeyboardInterrupt``), with what it had computed.

    A subclass of :class:`KeyboardInterrupt` only, not of :class:`Exception` (nor of
    :class:`ElasticPinError`): ``except Exception`` does not swallow it, and an interrupted
    script still stops unless it asks for this error by name.

    Attributes:
        result: The :class:`~elastic_pin.simulation.SimulationResult` up to the last completed
            sample (``success`` false).
    """

    def __init__(self, message: str, result: Any = None) -> None:
        super().__init__(message)
        self.result = result


class SweepInterrupted(KeyboardInterrupt):
    """A sweep (:func:`~elastic_pin.sweeps.sweep`) stopped by Ctrl-C, with the points that had
    finished.

    A subclass of :class:`KeyboardInterrupt` only, like :class:`SimulationInterrupted`: ``except
    Exception`` does not swallow it. No point starts after the interrupt, the points that were
    running are abandoned, and the finished ones (successful or failed) are kept: written to the
    store when the sweep has one, so that the same sweep run again with that store goes on
    from there.

    Attributes:
        dataset: The sweep's :class:`xarray.Dataset` over the whole grid: the finished points
            as a completed sweep gives them, every other point with ``status`` ``"interrupted"``
            and missing outputs (NaN, ``""`` for a string).
        store: The store's folder (:class:`pathlib.Path`), or ``None`` for a sweep without one.
    """

    def __init__(self, message: str, dataset: Any = None, store: Any = None) -> None:
        super().__init__(message)
        self.dataset = dataset
        self.store = store


class MissingDependency(ElasticPinError, ImportError):
    """An optional dependency (matplotlib for plots, meshcat for the viewer) is not installed."""


class MeshFallbackWarning(UserWarning):
    """A URDF mesh was refused or not found and is drawn as a simple shape instead.

    Issued once per URDF file when it is read (:func:`elastic_pin.urdf_source.read_urdf`); the
    message lists each mesh and why.
    """
