"""Dry and viscous friction parameters of joints and motors: Coulomb, static (Stribeck), viscous.

A :class:`Friction` holds, per joint or per motor, the Coulomb torque F_c, the static
(breakaway) torque F_s ≥ F_c, the Stribeck velocity v_s and a viscous coefficient b_v. While a
coordinate slips with velocity v its friction torque is

    τ_f(v) = −[F_c + (F_s − F_c) exp(−(v/v_s)²)] sign(v) − b_v v,

and while it sticks (v = 0) the friction takes whatever value in [−F_s, F_s] holds it at rest.
b_v comes *in addition to* the models' ``link_damping`` / ``motor_damping``, which are part of
the smooth model (``dynamics``, ``linearize``); dry friction is not: only the simulator applies
it (:mod:`elastic_pin.simulation.friction.stick_slip`). Robots carry it as ``robot.joint_friction``
(on the link coordinates q) and ``robot.motor_friction`` (on the motor positions, in the order of
u), ``None`` when absent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, float_array, short_repr
from ..errors import InvalidArgument

__all__ = ["Friction", "friction_for"]

#: Slope bound of the Stribeck term, max over v of abs(d/dv exp(−(v/v_s)²)) · v_s = √(2/e).
STRIBECK_SLOPE = math.sqrt(2.0 / math.e)


def _field(name: str, value: ArrayLike, *, positive: bool = False) -> FloatArray:
    arr = float_array(name, value, "a number or a numeric array")
    if arr.ndim > 1:
        raise InvalidArgument(f"`{name}` must be a number or a 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidArgument(f"`{name}` must be finite, got {short_repr(arr)}")
    if positive and not np.all(arr > 0.0):
        raise InvalidArgument(f"`{name}` must be positive, got {short_repr(arr)}")
    if not positive and not np.all(arr >= 0.0):
        raise InvalidArgument(f"`{name}` must be non-negative, got {short_repr(arr)}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False, init=False)
class Friction:
    """Coulomb + Stribeck + viscous friction of a set of joints or motors.

    Every constant is a number (the same for all) or a 1-D array (one per joint or motor); the
    robot that carries the friction broadcasts them to its size (:func:`friction_for`).

    Args:
        coulomb: Coulomb (sliding) torque F_c ≥ 0 in [N·m].
        static: Static (breakaway) torque F_s ≥ F_c in [N·m]; ``None`` for F_s = F_c (no
            Stribeck effect).
        stribeck_velocity: Stribeck velocity v_s > 0 in [rad/s], the speed over which the
            friction falls from F_s to F_c (irrelevant where F_s = F_c).
        viscous: Viscous coefficient b_v ≥ 0 in [N·m·s/rad], added to the model's own
            ``link_damping`` or ``motor_damping``.

    Raises:
        InvalidArgument: A negative, non-finite or non-numeric constant, ``static`` below
            ``coulomb``, or shapes that do not broadcast together.
    """

    #: Coulomb torques F_c [N·m] (read-only array).
    coulomb: FloatArray
    #: Static (breakaway) torques F_s [N·m] (read-only array).
    static: FloatArray
    #: Stribeck velocities v_s [rad/s] (read-only array).
    stribeck_velocity: FloatArray
    #: Viscous coefficients b_v [N·m·s/rad] (read-only array).
    viscous: FloatArray

    def __init__(
        self,
        coulomb: ArrayLike = 0.0,
        static: ArrayLike | None = None,
        stribeck_velocity: ArrayLike = 0.01,
        viscous: ArrayLike = 0.0,
    ) -> None:
        fc = _field("coulomb", coulomb)
        fs = fc.copy() if static is None else _field("static", static)
        vs = _field("stribeck_velocity", stribeck_velocity, positive=True)
        bv = _field("viscous", viscous)
        try:
            np.broadcast_shapes(fc.shape, fs.shape, vs.shape, bv.shape)
        except ValueError as exc:
            raise InvalidArgument(
                f"`coulomb`, `static`, `stribeck_velocity` and `viscous` must be numbers or "
                f"arrays of one length, got shapes {fc.shape}, {fs.shape}, {vs.shape}, "
                f"{bv.shape}"
            ) from exc
        if not np.all(fs >= fc):
            raise InvalidArgument(
                f"`static` (breakaway torque) must be at least `coulomb`, got static "
                f"{short_repr(fs)} and coulomb {short_repr(fc)}"
            )
        fs.setflags(write=False)
        object.__setattr__(self, "coulomb", fc)
        object.__setattr__(self, "static", fs)
        object.__setattr__(self, "stribeck_velocity", vs)
        object.__setattr__(self, "viscous", bv)

    @property
    def size(self) -> int | None:
        """Number of coordinates the arrays give, or ``None`` when every constant is a scalar."""
        shape = np.broadcast_shapes(
            self.coulomb.shape, self.static.shape, self.stribeck_velocity.shape, self.viscous.shape
        )
        return shape[0] if shape else None

    @property
    def is_zero(self) -> bool:
        """Whether this friction exerts no torque at all (F_s = F_c = b_v = 0 everywhere)."""
        return not (np.any(self.static) or np.any(self.viscous))

    def sliding_torque(self, velocity: ArrayLike, direction: ArrayLike) -> FloatArray:
        """τ_f while slipping in ``direction`` (±1): −[F_c + (F_s − F_c)e^{−(v/v_s)²}]s − b_v v.

        The sign s is the slip direction, not sign(v): the simulator keeps it constant within
        an integration step and locates the instant v reaches zero. At v = 0 the law gives
        −s F_s, the breakaway torque, so a coordinate that breaks away starts continuously.

        Args:
            velocity: Velocities v in [rad/s].
            direction: Slip directions s, +1 or −1 (0 gives the viscous part alone).

        Returns:
            Friction torques in [N·m], the broadcast shape of the arguments and constants.
        """
        v = np.asarray(velocity, dtype=float)
        ratio = v / self.stribeck_velocity
        level = self.coulomb + (self.static - self.coulomb) * np.exp(-ratio * ratio)
        return np.asarray(-level * np.asarray(direction, dtype=float) - self.viscous * v)

    def torque(self, velocity: ArrayLike) -> FloatArray:
        """τ_f(v) of a slipping coordinate, the sign from v itself (0 at v = 0) [N·m]."""
        v = np.asarray(velocity, dtype=float)
        return self.sliding_torque(v, np.sign(v))

    def rate_bound(self) -> FloatArray:
        """The largest abs(∂τ_f/∂v) of the sliding law in [N·m·s/rad]: b_v + √(2/e)(F_s − F_c)/v_s.

        Divided by an inertia it is the friction's rate [1/s] that an explicit integration
        step must resolve.
        """
        stribeck = STRIBECK_SLOPE * (self.static - self.coulomb) / self.stribeck_velocity
        return np.asarray(self.viscous + stribeck)

    def __repr__(self) -> str:
        return (
            f"Friction(coulomb={short_repr(self.coulomb)}, static={short_repr(self.static)}, "
            f"stribeck_velocity={short_repr(self.stribeck_velocity)}, "
            f"viscous={short_repr(self.viscous)})"
        )


def friction_for(
    name: str, friction: Friction | None, size: int, *, pairs: int | None = None
) -> Friction | None:
    """``friction`` with every constant broadcast to shape ``(size,)``, or ``None``.

    Args:
        name: The argument's name, for the messages (``"joint_friction"``).
        friction: The parameters, or ``None`` for no friction.
        size: Number of coordinates (joints, or motors in the order of u).
        pairs: For antagonistic motors (``size = 2 * pairs``): arrays of length ``pairs`` give
            both motors of each joint the same constant (α motors, then β motors).

    Raises:
        InvalidArgument: ``friction`` is not a :class:`Friction`, or its arrays do not have
            ``size`` (or ``pairs``) entries.
    """
    if friction is None:
        return None
    if not isinstance(friction, Friction):
        raise InvalidArgument(
            f"`{name}` must be an elastic_pin.Friction or None, got {type(friction).__name__}"
        )
    allowed = {(), (size,)} | (set() if pairs is None else {(pairs,)})
    values = {}
    for field in ("coulomb", "static", "stribeck_velocity", "viscous"):
        arr = getattr(friction, field)
        if arr.shape not in allowed:
            lengths = " or ".join(str(s[0]) for s in sorted(allowed - {()}))
            raise InvalidArgument(
                f"`{name}.{field}` must be a number or have {lengths} entries, got shape "
                f"{arr.shape}"
            )
        if pairs is not None and arr.shape == (pairs,):
            arr = np.concatenate((arr, arr))
        values[field] = np.broadcast_to(arr, (size,)).copy()
    return Friction(**values)
