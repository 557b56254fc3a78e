"""Static presets of antagonistic joints: motor positions for a position and a stiffness.

At rest the transmissions carry gravity, φ = −g(q) (Palli eq. 39), and the joint stiffness is
S = r_j²(F'(ε_α) + F'(ε_β)) (eqs. 5, 44, 51): per joint two equations in the deflections
(ε_α, ε_β), solved by the transmission element (in closed form for the quadratic law, eqs.
43-44, the exponential law, eqs. 50-51, the sinh and linear laws; by a safeguarded Newton
iteration otherwise); the motor positions follow from eqs. 37-38. :class:`AntagonisticPresets`
gives these to :class:`~elastic_pin.models.antagonistic.AntagonisticRobot`, with the reachable
stiffness interval and the rest state and torques.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_vector, per_joint
from ..arm import Arm
from ..errors import InvalidArgument, WorkingRangeError
from ..transmissions import TransmissionElement

if TYPE_CHECKING:
    from .antagonistic import MotorLoads

__all__ = ["AntagonisticPresets", "MotorPositions", "StiffnessRange"]


class MotorPositions(NamedTuple):
    """Positions of the two motor groups in [rad], each shape ``(n,)``.

    Attributes:
        alpha: Positions of the α motors.
        beta: Positions of the β motors.
    """

    alpha: FloatArray
    beta: FloatArray


class StiffnessRange(NamedTuple):
    """Open interval of joint stiffnesses reachable at rest, in [N·m/rad], each ``(n,)``.

    Attributes:
        lower: Infimum of the reachable stiffness of each joint.
        upper: Supremum of the reachable stiffness of each joint.
    """

    lower: FloatArray
    upper: FloatArray


class AntagonisticPresets:
    """The rest presets of an antagonistic robot, a base of
    :class:`~elastic_pin.models.antagonistic.AntagonisticRobot`, which supplies the attributes
    and methods declared here."""

    arm: Arm
    n: int
    spring: TransmissionElement
    joint_radius: FloatArray
    motor_radius: FloatArray

    #: The robot's ``state(q, dq, alpha, dalpha, beta, dbeta, *, stiffness)``.
    state: Callable[..., FloatArray]
    #: The robot's ``motor_loads(x)``, the transmissions' torques on the motors.
    motor_loads: Callable[[ArrayLike], MotorLoads]

    def motor_positions_for(
        self, q: ArrayLike, stiffness: ArrayLike, *, method: str = "auto"
    ) -> MotorPositions:
        """Motor positions holding the links still at q with the given joint stiffness.

        At rest the transmission carries gravity, φ = −g(q), and S = r_j²(F'(ε_α) + F'(ε_β));
        per joint this is two equations in (ε_α, ε_β), solved in closed form for the
        quadratic (eqs. 43-44), exponential (eqs. 50-51), sinh and linear laws and by a
        safeguarded Newton iteration otherwise (see
        :meth:`~elastic_pin.transmissions.TransmissionElement.antagonistic_deflections`);
        then α = (ε_α − r_j q)/r_m and β = (ε_β + r_j q)/r_m (eqs. 37-38).

        Args:
            q: Link positions in [rad], shape ``(n,)``.
            stiffness: Joint stiffness S in [N·m/rad], positive, scalar or ``(n,)``.
            method: ``"auto"`` or ``"newton"`` (force the iterative solve, for any law).

        Raises:
            WorkingRangeError: The request needs deflections outside the elements' working
                range (e.g. a stiffness above the exponential law's maximum 2kb·r_j² minus
                the gravity share), or no pair of deflections gives it at all; the message
                names the joint and, where known, the reachable interval.
            InvalidArgument: Bad shapes or non-positive stiffness.
        """
        n = self.n
        qv = as_vector("q", q, n)
        S = per_joint("stiffness", stiffness, n, positive=True)
        rj, rm = self.joint_radius, self.motor_radius
        T = -self.arm.gravity(qv) / rj
        C = S / rj**2
        sol = self.spring.antagonistic_deflections(T, C, method=method)
        if np.any(sol.failed):
            bounds = self.spring.stiffness_sum_bounds(T)
            names = self.arm.joint_names
            lines = []
            for j in np.nonzero(sol.failed)[0]:
                line = (
                    f"joint {names[j]!r} (index {j}) at q = {qv[j]:.6g} rad cannot have "
                    f"stiffness {S[j]:.6g} N·m/rad"
                )
                if bounds is not None:
                    lo = float(np.broadcast_to(bounds.lower, (n,))[j]) * rj[j] ** 2
                    hi = float(np.broadcast_to(bounds.upper, (n,))[j]) * rj[j] ** 2
                    reach = "empty" if not lo < hi else f"({lo:.6g}, {hi:.6g}) N·m/rad"
                    line += f" at rest (reachable there: {reach})"
                lines.append(f"{line}: {sol.reason[j]}")
            raise WorkingRangeError(f"{self.spring!r}: " + "; ".join(lines))
        return MotorPositions((sol.eps_alpha - rj * qv) / rm, (sol.eps_beta + rj * qv) / rm)

    def rest_stiffness_range(self, q: ArrayLike) -> StiffnessRange:
        """The open interval of joint stiffnesses that can hold the links at rest at q.

        Raises:
            InvalidArgument: The transmission law has no closed form for it (use
                :meth:`motor_positions_for` and catch its error instead).
        """
        qv = as_vector("q", q, self.n)
        rj = self.joint_radius
        bounds = self.spring.stiffness_sum_bounds(-self.arm.gravity(qv) / rj)
        if bounds is None:
            raise InvalidArgument(f"{self.spring!r} has no closed-form reachable stiffness range")
        n = self.n
        return StiffnessRange(
            np.broadcast_to(bounds.lower, (n,)) * rj**2,
            np.broadcast_to(bounds.upper, (n,)) * rj**2,
        )

    def rest_state(self, q: ArrayLike, stiffness: ArrayLike) -> FloatArray:
        """The static equilibrium with links at q, joint stiffness S, zero velocities.

        It is an equilibrium under the holding torques :meth:`rest_torque` (the motors must
        pull against their transmissions' loads), shape ``(6n,)``.
        """
        return self.state(q, stiffness=stiffness)

    def rest_torque(self, q: ArrayLike, stiffness: ArrayLike) -> FloatArray:
        """Motor torques holding :meth:`rest_state`: u = [r_m F(ε_α), r_m F(ε_β)] in [N·m]."""
        loads = self.motor_loads(self.rest_state(q, stiffness))
        return np.concatenate((loads.alpha, loads.beta))
