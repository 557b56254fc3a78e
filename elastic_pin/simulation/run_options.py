"""The keywords that ``simulate`` and ``simulate_batch`` share, checked once for both.

:func:`~elastic_pin.simulation.simulate` and :func:`~elastic_pin.simulation.simulate_batch`
take the same keywords (names, meanings, defaults, order; the batch adds ``threads``), and both
hand them to :func:`run_options`, which checks them with the same messages and returns them as
a :class:`RunOptions`: the sampling instants, the integrator option object, the divergence
test, the progress callback. Integrator settings live in the option objects only
(:class:`~elastic_pin.simulation.stepping.integrators.RK4`,
:class:`~elastic_pin.simulation.stepping.exponential.Exponential`,
:class:`~elastic_pin.simulation.stepping.integrators.Adaptive`; the names ``"rk4"``,
``"exponential"`` and ``"adaptive"`` stand for their defaults): the keywords ``step_ratio``,
``max_step``, ``rtol`` and ``atol``, once accepted beside ``method``, are refused with the option
object to pass instead (:func:`refuse_keywords`).
"""

from __future__ import annotations

import inspect
import sys
from collections.abc import Callable, Iterable, Mapping
from typing import NamedTuple

from .._validation import FloatArray, nonnegative_scalar, positive_scalar, short_repr
from ..environment import Environment, as_environments
from ..errors import InvalidArgument, UnknownOption
from ..models.base import ActuatedRobot
from .divergence import DivergenceTest
from .friction.stick_slip import has_friction
from .hybrid.stops import JointStops, joint_limit_options
from .record.records import sample_times
from .stepping.integrators import Integrator, integrator_for

__all__ = [
    "INTEGRATOR_KEYWORDS",
    "MAX_RECORD_BYTES",
    "RunOptions",
    "progress_reporter",
    "refuse_keywords",
    "run_options",
]

#: Largest record a run (or a batch) may allocate in [bytes], for the times, states, inputs and
#: contact forces.
MAX_RECORD_BYTES = 4 * 2**30

#: The integrator settings that are options of a method object, not keywords of a run; each
#: name maps to the option objects that take it.
INTEGRATOR_KEYWORDS: dict[str, tuple[str, ...]] = {
    "step_ratio": ("RK4", "Exponential"),
    "max_step": ("RK4", "Exponential"),
    "rtol": ("Adaptive",),
    "atol": ("Adaptive",),
}


class RunOptions(NamedTuple):
    """The checked keywords of a run or a batch.

    Attributes:
        t_final: End time [s].
        dt: Sampling period of the controller [s].
        t0: Start time [s].
        n_samples: Control periods from ``t0`` to ``t_final``.
        times: The sampling instants, shape ``(n_samples + 1,)``
            (:func:`~elastic_pin.simulation.record.records.sample_times`).
        integrator: The integrator option object.
        on_range_violation: ``"error"`` or ``"warn"``.
        divergence: The divergence test of ``divergence_limit``.
        friction: Whether dry friction acts.
        reset: Whether the controllers and sensor models are reset before the first sample.
        joint_limits: The ``joint_limits`` argument (checked).
        envs: The environments, as a list.
        report: The progress callback, or ``None`` (:func:`progress_reporter`).
    """

    t_final: float
    dt: float
    t0: float
    n_samples: int
    times: FloatArray
    integrator: Integrator
    on_range_violation: str
    divergence: DivergenceTest
    friction: bool
    reset: bool
    joint_limits: str | JointStops
    envs: list[Environment]
    report: Callable[[float, float], None] | None


def refuse_keywords(
    function: Callable[..., object], given: Mapping[str, object], method: object
) -> None:
    """Refuse the keywords ``given`` that ``function`` (``simulate``, ``simulate_batch``)
    collected in its ``**unknown``.

    An integrator setting (:data:`INTEGRATOR_KEYWORDS`) is refused with the option object to
    pass instead, for the ``method`` given; any other name with the list of the keywords
    ``function`` takes.

    Raises:
        UnknownOption: ``given`` is not empty (an ``InvalidArgument`` and a ``TypeError``).
    """
    if not given:
        return
    settings = {k: v for k, v in given.items() if k in INTEGRATOR_KEYWORDS}
    if settings:
        first = next(iter(settings))
        owners = INTEGRATOR_KEYWORDS[first]
        name = method if isinstance(method, str) else type(method).__name__
        owner = next((o for o in owners if o.lower() == str(name).lower()), owners[0])
        fields = ", ".join(
            f"{k}={v!r}" for k, v in settings.items() if owner in INTEGRATOR_KEYWORDS[k]
        )
        takers = " and ".join(f"ep.{o}" for o in owners)
        raise UnknownOption(
            f"`{first}` is an option of {takers}: pass method=ep.{owner}({fields})"
        )
    names = ", ".join(f"`{k}`" for k in given)
    accepted = [
        p.name
        for p in inspect.signature(function).parameters.values()
        if p.kind is inspect.Parameter.KEYWORD_ONLY
    ]
    raise UnknownOption(
        f"{names} {'is not an option' if len(given) == 1 else 'are not options'} of "
        f"{function.__name__}; its options are {', '.join(accepted)}"
    )


def run_options(
    *,
    t_final: float,
    dt_control: float,
    environment: Environment | Iterable[Environment] | None,
    method: object,
    divergence_limit: float,
    on_range_violation: str,
    progress: bool | Callable[[float, float], None],
    reset: bool,
    t0: float,
    friction: bool,
    joint_limits: str | JointStops,
    robot: ActuatedRobot,
    members: int = 1,
) -> RunOptions:
    """Check the keywords of a run (or of a batch of ``members`` runs).

    Args:
        t_final: As for :func:`~elastic_pin.simulation.simulate`, and so are
            ``dt_control``, ``environment``, ``method``, ``divergence_limit``,
            ``on_range_violation``, ``progress``, ``reset``, ``t0``, ``friction`` and
            ``joint_limits``.
        robot: The (first member's) robot, whose sizes set the floats a run records per
            sample (the record-size bound).
        members: Members of the batch (1 for a run).

    Raises:
        InvalidArgument: A keyword's value is refused; the message names the keyword.
    """
    t_final = positive_scalar("t_final", t_final)
    dt = positive_scalar("dt_control", dt_control)
    t0 = nonnegative_scalar("t0", t0)
    if not t_final > t0:
        raise InvalidArgument(f"`t_final` {t_final:g} must be after `t0` {t0:g}")
    frictional = friction is True and has_friction(robot)
    integrator = integrator_for(method, robot, frictional)  # type: ignore[arg-type]
    if on_range_violation not in ("error", "warn"):
        raise InvalidArgument(
            f"`on_range_violation` must be 'error' or 'warn', got {on_range_violation!r}"
        )
    divergence = DivergenceTest(divergence_limit)
    n_samples = round((t_final - t0) / dt)
    if n_samples < 1 or abs(t0 + n_samples * dt - t_final) > 1e-9 * max(1.0, t_final):
        what = "a positive multiple of" if t0 == 0.0 else f"`t0` {t0} plus a positive multiple of"
        raise InvalidArgument(f"`t_final` {t_final} must be {what} `dt_control` {dt}")
    row_floats = robot.nx + robot.nu + 4 + 2 * robot.n
    record = members * (n_samples + 1) * row_floats * 8
    if record > MAX_RECORD_BYTES:
        of = f" of {members} members" if members > 1 else ""
        raise InvalidArgument(
            f"`t_final` {t_final:g} s at `dt_control` {dt:g} s records {n_samples + 1} "
            f"samples{of}, {record / 2**30:.1f} GiB (limit {MAX_RECORD_BYTES / 2**30:.0f} GiB): "
            "simulate shorter pieces, sample the controller less often"
            + (", or run fewer members" if members > 1 else "")
        )
    for name, flag in (("friction", friction), ("reset", reset)):
        if not isinstance(flag, bool):
            raise InvalidArgument(f"`{name}` must be True or False, got {flag!r}")
    joint_limit_options(joint_limits)
    if not (progress is None or isinstance(progress, bool) or callable(progress)):
        raise InvalidArgument(
            f"`progress` must be True, False or a function f(t, t_final), got {progress!r}"
        )
    try:
        envs = as_environments(environment)
    except TypeError:  # not iterable: one value that is no environment
        raise InvalidArgument(
            "`environment` must be an Environment or a list of them, got "
            f"{short_repr(environment)}"
        ) from None
    return RunOptions(
        t_final=t_final,
        dt=dt,
        t0=t0,
        n_samples=n_samples,
        times=sample_times(t0, dt, n_samples),
        integrator=integrator,
        on_range_violation=on_range_violation,
        divergence=divergence,
        friction=friction,
        reset=reset,
        joint_limits=joint_limits,
        envs=envs,
        report=progress_reporter(progress, t0),
    )


def progress_reporter(
    progress: bool | Callable[[float, float], None], t0: float = 0.0
) -> Callable[[float, float], None] | None:
    """The progress callback of a run's ``progress=`` option (shared by single runs and batches).

    Args:
        progress: ``True`` for lines on stderr at every tenth of the run, ``False`` for none, or
            the user's own callback ``f(t, t_final)``, returned as it is.
        t0: Start time of the run [s] (a continued run reports tenths of its own span).

    Returns:
        The callback ``report(t, t_final)``, or ``None`` when nothing is to be reported.
    """
    if callable(progress):
        return progress
    if not progress:
        return None
    state = {"next": 0.1}
    # On a terminal one line is rewritten in place; redirected, every report is a line of its
    # own (carriage returns would run the reports together in a log file). A continued run
    # (t0 > 0) reports tenths of its own span.
    terminal = sys.stderr.isatty()

    def report(t: float, t_final: float) -> None:
        if t - t0 >= state["next"] * (t_final - t0) - 1e-12:
            line = f"  simulated {t:7.3f} / {t_final:.3f} s"
            if terminal:
                end = "\n" if t >= t_final - 1e-12 else ""
                print("\r" + line, end=end, file=sys.stderr, flush=True)
            else:
                print(line, file=sys.stderr, flush=True)
            while state["next"] * (t_final - t0) <= t - t0 + 1e-12:
                state["next"] += 0.1

    return report
