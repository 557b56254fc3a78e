"""What the closed-loop analysis needs of a control law: the :class:`RegulationLaw` protocol.

The analysis of Zollo et al. 2005 (§§3-4) is about set-point laws of one family: a motor-side
PD on the gravity-biased motor position θ̃ = θ_j − K⁻¹g(q_d) (eq. 7) with gravity
compensation, u = Jᵀ(θ̃)K_P e(θ̃) − K_D θ̇ + g_c (eqs. 6, 26), whose desired equilibrium is
(q_d, θ_d = q_d + K⁻¹g(q_d)) (eqs. 11, 30). Its uniqueness condition (eqs. 15-16), its
equilibria (eqs. 8-9, 27-28) and its Lyapunov function (eqs. 18, 35) read the law's gains,
target, task map and gravity mode, which this protocol names. The analysis takes laws through
it and never imports the controllers: ``elastic_pin.control.CartesianCompliance`` and
``JointPD`` satisfy it structurally, and so can a user's law.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..errors import InvalidArgument
from ..models.base import Measurement
from ..models.elastic_joint import ElasticJointRobot

__all__ = ["GRAVITY_MODES", "RegulationLaw", "as_regulation_law"]

#: The gravity compensation modes a :class:`RegulationLaw` may report.
GRAVITY_MODES = ("constant", "online", "static")


@runtime_checkable
class RegulationLaw(Protocol):
    """A regulation law u = K_P-term(θ̃) − K_D θ̇ + g_c of Zollo's family, as the analysis sees it.

    With the motor positions in joint coordinates θ_j = Cθ, θ̃ = θ_j − K⁻¹g(q_d) (eq. 7) and a
    task error e(t, q) with Jacobian J (a pose error for the Cartesian law, J the analytic
    Jacobian; e = q_d − q and J = I for the joint law), the law is

        u = Cᵀ(Jᵀ(θ̃) K_P e(t, θ̃) − K_D θ̇_j + g_c),

    g_c = g(q_d) (``gravity="constant"``, eq. 6), g(θ̃) (``"online"``, eq. 26) or g at the
    static link estimate (``"static"``, no Lyapunov function in the paper). The members are
    read-only for the analysis; plain attributes satisfy them.
    """

    @property
    def robot(self) -> ElasticJointRobot:
        """The elastic-joint robot the law is designed for."""
        ...

    @property
    def gravity(self) -> str:
        """The gravity compensation in use (``"constant"``, ``"online"`` or ``"static"``)."""
        ...

    @property
    def K_P(self) -> FloatArray:
        """Task stiffness, shape ``(m, m)``, symmetric positive definite, in the task's units."""
        ...

    @property
    def K_D(self) -> FloatArray:
        """Motor damping gain in [N·m·s/rad], shape ``(n, n)``, symmetric positive definite."""
        ...

    @property
    def q_d(self) -> FloatArray:
        """The desired link configuration in [rad], shape ``(n,)``."""
        ...

    @property
    def theta_d(self) -> FloatArray:
        """θ_d = q_d + K⁻¹g(q_d) in [rad], joint coordinates (eqs. 11, 30), shape ``(n,)``."""
        ...

    @property
    def g_d(self) -> FloatArray:
        """g(q_d) in [N·m], shape ``(n,)`` (the compensation of eq. 6)."""
        ...

    @property
    def t_end(self) -> float:
        """Time in [s] from which the target is constant; the analysis evaluates the law
        there (0 for a constant target)."""
        ...

    def gravity_biased_motor_position(self, theta_joint: FloatArray, /) -> FloatArray:
        """θ̃ = θ_j − K⁻¹g(q_d) of eq. 7 in [rad], shape ``(n,)``."""
        ...

    def task_error(self, t: float, q: FloatArray, /) -> tuple[FloatArray, FloatArray]:
        """The task error e = x_d(t) − x(q), shape ``(m,)``, and its Jacobian ∂x/∂q, ``(m, n)``."""
        ...

    def __call__(self, t: float, measurement: Measurement, /) -> ArrayLike:
        """Motor torques u in [N·m], shape ``(nu,)``, from motor positions and velocities."""
        ...


# The protocol's members in declaration order, for the error message.
_MEMBERS = (
    *(
        name
        for name, value in vars(RegulationLaw).items()
        if isinstance(value, property) or (callable(value) and not name.startswith("_"))
    ),
    "__call__",
)


def as_regulation_law(controller: object, name: str = "controller") -> RegulationLaw:
    """``controller`` if it satisfies :class:`RegulationLaw`, else
    :class:`~elastic_pin.errors.InvalidArgument`.

    Raises:
        InvalidArgument: A member of the protocol is missing (named in the message), or the
            law is for a robot that is not an elastic-joint robot.
    """
    if not isinstance(controller, RegulationLaw):
        missing = [member for member in _MEMBERS if not hasattr(controller, member)]
        raise InvalidArgument(
            f"`{name}` must be a regulation law (e.g. control.CartesianCompliance or "
            f"control.JointPD), got {type(controller).__name__} without {missing}"
        )
    if not isinstance(controller.robot, ElasticJointRobot):
        raise InvalidArgument(
            f"`{name}` must act on an ElasticJointRobot, got one for "
            f"{type(controller.robot).__name__}"
        )
    return controller
