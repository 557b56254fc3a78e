"""Cartesian reference paths: a straight line with a quintic time law (Zollo §5).

The pose ``x = [p, rpy]`` moves from ``x_start`` to ``x_goal`` along the straight segment
``x(t) = x_start + s(τ)(x_goal − x_start)``, τ = (t − t_start)/T, with the quintic law
s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, which has zero velocity and acceleration at both ends. Position and
roll-pitch-yaw angles are interpolated linearly, as the paper does. :class:`QuinticLine` is a
:class:`~elastic_pin.control.references.Reference` (continuous to the 2nd derivative), with
every time derivative in closed form.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from elastic_pin._validation import (
    FloatArray,
    as_vector,
    float_array,
    positive_scalar,
    real_number,
)

from .references import Reference

__all__ = ["QuinticLine", "quintic_time_law"]

# Row k: the coefficients of dᵏs/dτᵏ in powers τ⁰ … τ⁵, for s(τ) = 10τ³ − 15τ⁴ + 6τ⁵.
_QUINTIC = np.array(
    [
        [0.0, 0.0, 0.0, 10.0, -15.0, 6.0],
        [0.0, 0.0, 30.0, -60.0, 30.0, 0.0],
        [0.0, 60.0, -180.0, 120.0, 0.0, 0.0],
        [60.0, -360.0, 360.0, 0.0, 0.0, 0.0],
        [-360.0, 720.0, 0.0, 0.0, 0.0, 0.0],
        [720.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    ]
)
_POWERS = np.arange(6)


def quintic_time_law(tau: float) -> tuple[float, float, float]:
    """s(τ), ds/dτ, d²s/dτ² of 10τ³ − 15τ⁴ + 6τ⁵, held constant outside [0, 1]."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


@dataclass(frozen=True, eq=False)
class QuinticLine(Reference):
    """Straight-line pose path with a quintic time law, a reference continuous to order 2.

    Calling it gives the pose; :meth:`derivatives` gives the pose and its time derivatives
    of any order (the third jumps at both ends of the move, where the right-hand value is
    given).

    Args:
        x_start: Start pose, shape ``(m,)`` (e.g. ``[x, y, z, roll, pitch, yaw]`` in [m], [rad]).
        x_goal: Goal pose, same shape.
        duration: T in [s].
        t_start: Time the motion starts in [s].
    """

    x_start: FloatArray
    x_goal: FloatArray
    duration: float
    t_start: float = 0.0
    _step: FloatArray = field(init=False, repr=False)  # x_goal − x_start

    def __init__(
        self, x_start: ArrayLike, x_goal: ArrayLike, duration: float, t_start: float = 0.0
    ) -> None:
        a = float_array("x_start", x_start, "a numeric vector")
        object.__setattr__(self, "x_start", as_vector("x_start", a, a.size))
        object.__setattr__(self, "x_goal", as_vector("x_goal", x_goal, a.size))
        object.__setattr__(self, "duration", positive_scalar("duration", duration))
        object.__setattr__(self, "t_start", real_number("t_start", t_start))
        object.__setattr__(self, "size", a.size)
        object.__setattr__(self, "continuity", 2.0)
        object.__setattr__(self, "_step", self.x_goal - self.x_start)

    def __call__(self, t: float) -> FloatArray:
        """Pose at time t, shape ``(m,)``."""
        s, _, _ = quintic_time_law((t - self.t_start) / self.duration)
        return self.x_start + s * self._step

    def velocity(self, t: float) -> FloatArray:
        """Pose rate at time t, shape ``(m,)``."""
        _, ds, _ = quintic_time_law((t - self.t_start) / self.duration)
        return ds / self.duration * self._step

    def acceleration(self, t: float) -> FloatArray:
        """Second derivative of the pose at time t, shape ``(m,)``."""
        _, _, dds = quintic_time_law((t - self.t_start) / self.duration)
        return dds / self.duration**2 * self._step

    def evaluate(self, t: float, order: int) -> FloatArray:
        """[x, ẋ, …, x⁽ᵒʳᵈᵉʳ⁾] at time t [s], shape ``(order + 1, m)``, unchecked."""
        out = np.zeros((order + 1, self.size))
        tau = (t - self.t_start) / self.duration
        if tau < 0.0:
            out[0] = self.x_start
            return out
        if tau >= 1.0:
            out[0] = self.x_goal
            return out
        k = min(order, 5)
        # dᵏx/dtᵏ = (dᵏs/dτᵏ)/Tᵏ · (x_goal − x_start); derivatives above the 5th vanish.
        ds = (_QUINTIC[: k + 1] @ tau**_POWERS) / self.duration ** np.arange(k + 1)
        out[: k + 1] = ds[:, None] * self._step
        out[0] += self.x_start
        return out
