"""How a run ends, in words: the texts that single runs and batches share.

Every message that says how a run (or a batch member) stopped is written here once, so that a
run of :func:`~elastic_pin.simulation.simulate` and the same member of
:func:`~elastic_pin.simulation.simulate_batch` say the same words: the run that reached its end
(:func:`finished_message`), the errors found at a sample (:func:`range_error`,
:func:`controller_error`, :func:`bad_command`, :func:`wrong_shape`,
:func:`non_finite_torques`, the divergence of
:class:`~elastic_pin.simulation.divergence.DivergenceTest`), and the record's message of a run
stopped by one of them or by Ctrl-C (:func:`stopped_message`), with the samples it kept.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import short_repr
from ..errors import ControllerError, SimulationDiverged, WorkingRangeError

__all__ = [
    "bad_command",
    "controller_error",
    "diverged_error",
    "finished_message",
    "kept_message",
    "non_finite_torques",
    "range_error",
    "stopped_message",
    "wrong_shape",
]


def finished_message(t_final: float, n_samples: int) -> str:
    """The message of a run that reached ``t_final`` [s] after ``n_samples`` periods."""
    return f"reached t_final = {t_final:g} s ({n_samples} samples)"


def kept_message(done: int, times: Sequence[float] | np.ndarray) -> str:
    """What a stopped run kept: its first ``done`` samples, at ``times``."""
    if done:
        return f"{done} samples kept, up to t = {float(times[done - 1]):.6g} s"
    return "no sample completed"


def stopped_message(
    exc: BaseException, t: float, done: int, times: Sequence[float] | np.ndarray
) -> str:
    """The record's message of a run that ``exc`` stopped in the sample at ``t`` [s], having
    completed ``done`` samples at ``times`` (a ``KeyboardInterrupt`` is an interruption)."""
    kept = kept_message(done, times)
    if isinstance(exc, KeyboardInterrupt):
        return f"interrupted (KeyboardInterrupt) at t = {t:.6g} s ({kept})"
    return f"stopped at t = {t:.6g} s by {type(exc).__name__}: {exc} ({kept})"


def range_error(t: float, violation: str) -> WorkingRangeError:
    """The error of a transmission out of its working range at ``t`` [s] (``violation``: the
    robot's description of it)."""
    return WorkingRangeError(f"at t = {t:.6g} s: {violation}")


def controller_error(what: str, exc: BaseException, t: float) -> ControllerError:
    """The error of ``what`` (``"the controller"``, ``"the sensor model"``, ``"the batched
    controller"``) raising ``exc`` at ``t`` [s] (raise it ``from exc``)."""
    return ControllerError(f"{what} raised {type(exc).__name__} at t = {t:.6g} s: {exc}")


def non_finite_torques(u: np.ndarray, t: float) -> ControllerError:
    """The error of a controller that returned the non-finite torques ``u`` at ``t`` [s]."""
    return ControllerError(f"controller returned non-finite torques {u} at t = {t:.6g} s")


def bad_command(who: str, raw: object, t: float) -> ControllerError:
    """The error of ``who`` (``"controller"``, ``"the batched controller"``) returning ``raw``,
    not an array of real numbers, at ``t`` [s]."""
    complex_ = np.iscomplexobj(raw)  # type: ignore[arg-type]
    what = "complex torques" if complex_ else "a non-numeric command"
    return ControllerError(f"{who} returned {what} {short_repr(raw)} at t = {t:.6g} s")


def wrong_shape(
    who: str, shape: tuple[int, ...], expected: tuple[int, ...], t: float
) -> ControllerError:
    """The error of ``who`` returning torques of ``shape`` instead of ``expected`` at ``t``."""
    return ControllerError(f"{who} returned shape {shape} at t = {t:.6g} s, expected {expected}")


def diverged_error(t: float, x: np.ndarray, limit: float) -> SimulationDiverged:
    """The error of a state ``x`` at ``t`` [s] beyond the divergence ``limit`` (or not finite)."""
    return SimulationDiverged(
        f"simulation diverged at t = {t:.6g} s: state {np.array2string(x, precision=4)} "
        f"(limit {limit:g}); check gains, torque limits or the step",
        time=t,
        state=x,
    )
