"""Ideal sensors: which parts of the true state the controller receives.

``simulate(..., sensors=("theta", "dtheta"))`` (the default) gives the controller the motor
encoders and motor velocities, as on the papers' arms; ``"q"`` and ``"dq"`` add link sensors.
The result is a stateless :class:`~elastic_pin.simulation.protocols.SensorModel`; filters and
estimators with memory (e.g. ``elastic_pin.control.FilteredSensors``) implement the protocol
themselves.
"""

from __future__ import annotations

from collections.abc import Iterable

from .._validation import FloatArray
from ..errors import InvalidArgument
from ..models.base import ActuatedRobot, Measurement
from .protocols import SensorModel

__all__ = ["SENSOR_NAMES", "IdealSensors", "sensor_model"]

#: The signals an ideal sensor set can give.
SENSOR_NAMES = frozenset({"theta", "dtheta", "q", "dq"})


class IdealSensors:
    """Noise-free readings of the named signals (motor positions always included).

    Args:
        robot: The robot whose state is read.
        names: A subset of :data:`SENSOR_NAMES` that includes ``"theta"``.
    """

    def __init__(self, robot: ActuatedRobot, names: Iterable[str]) -> None:
        if isinstance(names, str):
            raise InvalidArgument(
                f"`sensors` must be a collection of names such as ('theta', 'dtheta'), got "
                f"the string {names!r}"
            )
        chosen = set(names)
        unknown = chosen - SENSOR_NAMES
        if unknown or "theta" not in chosen:
            raise InvalidArgument(
                f"`sensors` must name a subset of {sorted(SENSOR_NAMES)} including 'theta', "
                f"got {sorted(chosen, key=str)}"
            )
        self.robot = robot
        self.names = frozenset(chosen)
        self._velocity = "dtheta" in chosen
        self._link = "q" in chosen
        self._link_velocity = "dq" in chosen

    def __call__(self, t: float, x: FloatArray) -> Measurement:
        """The reading of state ``x`` (``t`` is unused: ideal sensors have no dynamics)."""
        del t
        m = self.robot.measure(
            x, motor_velocity=self._velocity, link=self._link or self._link_velocity
        )
        if self._link and not self._link_velocity:
            return Measurement(theta=m.theta, dtheta=m.dtheta, q=m.q, dq=None)
        if self._link_velocity and not self._link:
            return Measurement(theta=m.theta, dtheta=m.dtheta, q=None, dq=m.dq)
        return m

    def reset(self) -> None:
        """Nothing to forget."""

    def __repr__(self) -> str:
        return f"IdealSensors({sorted(self.names)})"


def sensor_model(robot: ActuatedRobot, sensors: Iterable[str] | SensorModel) -> SensorModel:
    """``sensors`` as a sensor model: names become :class:`IdealSensors`, callables are kept."""
    if callable(sensors):
        return sensors
    return IdealSensors(robot, sensors)
