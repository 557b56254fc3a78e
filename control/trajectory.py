"""Cartesian reference paths: a straight line with a quintic time law (Zollo §5).

The pose ``x = [p, rpy]`` moves from ``x_start`` to ``x_goal`` along the straight segment
``x(t) = x_start + s(τ)(x_goal − x_start)``, τ = (t − t_start)/T, with the quintic law
s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, which has zero velocity and acceleration at both ends. Position and
roll-pitch-yaw angles are interpolated linearly, as the paper does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from elastic_pin._validation import FloatArray, as_vector, positive_scalar

__all__ = ["QuinticLine", "quintic_time_law"]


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


@dataclass(frozen=True)
class QuinticLine:
    """Straight-line pose path with a quintic time law.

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

    def __init__(
        self, x_start: ArrayLike, x_goal: ArrayLike, duration: float, t_start: float = 0.0
    ) -> None:
        a = np.array(x_start, dtype=float)
        object.__setattr__(self, "x_start", as_vector("x_start", a, a.size))
        object.__setattr__(self, "x_goal", as_vector("x_goal", x_goal, a.size))
        object.__setattr__(self, "duration", positive_scalar("duration", duration))
        object.__setattr__(self, "t_start", float(t_start))

    def __call__(self, t: float) -> FloatArray:
        """Pose at time t, shape ``(m,)``."""
        s, _, _ = quintic_time_law((t - self.t_start) / self.duration)
        return self.x_start + s * (self.x_goal - self.x_start)

    def velocity(self, t: float) -> FloatArray:
        """Pose rate at time t, shape ``(m,)``."""
        _, ds, _ = quintic_time_law((t - self.t_start) / self.duration)
        return ds / self.duration * (self.x_goal - self.x_start)

    def acceleration(self, t: float) -> FloatArray:
        """Second derivative of the pose at time t, shape ``(m,)``."""
        _, _, dds = quintic_time_law((t - self.t_start) / self.duration)
        return dds / self.duration**2 * (self.x_goal - self.x_start)
