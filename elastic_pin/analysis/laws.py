"""What the closed-loop analysis needs of a control law: the :class:`RegulationLaw` protocol.

The analysis of Zollo et al. 2005 (§§3-4) is about set-point laws of one family: a motor-side
PD on the gravity-biased motor position θ̃ = θ_j − K⁻¹g(q_d) (eq. 7) with gravity
compensation, u = Jᵀ(θ̃)K_P e(θ̃) − K_D θ̇ + g_c (eqs. 6, 26), whose desired equilibrium is
(q_d, θ_d = q_d + K⁻¹g(q_d)) (eqs. 11, 30). Its uniqueness condition (eqs. 15-16), its
equilibria (eqs. 8-9, 27-28) and its Lyapunov function (eqs. 18, 35) read the law's gains,
target, task map and gravity mode, which this protocol names. The analysis takes laws through
it and never imports the controllers: ``elastic_pin.control.CartesianCompliance`` and
``JointPD`` satisfy it structurally, and so can a user's law. :func:`as_regulation_law` checks
that an object is one such law (not a batch of laws, nor a law with batched gains or targets).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..errors import InvalidArgument
from ..models.base import Measurement
from ..models.elastic_joint import ElasticJointRobot

__all__ = [
    "GRAVITY_MODES",
    "DeclaredTaskLaw",
    "RegulationLaw",
    "as_declared_task_law",
    "as_regulation_law",
]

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


@runtime_checkable
class DeclaredTaskLaw(RegulationLaw, Protocol):
    """A :class:`RegulationLaw` that also declares its task map and target, as
    :func:`~elastic_pin.analysis.certify_equilibria` needs them (it builds the equilibrium
    equations from them and checks them against the law's output).
    ``control.CartesianCompliance`` and ``control.JointPD`` satisfy it.
    """

    @property
    def task(self) -> tuple[int, ...] | None:
        """The controlled pose components, indices into ``[x, y, z, roll, pitch, yaw]``
        (``(m,)``), or ``None`` for a joint-space law (task map x(q) = q)."""
        ...

    @property
    def x_d(self) -> FloatArray:
        """The desired task components at ``t_end`` in [m] and [rad], shape ``(m,)`` (q_d for
        a joint-space law)."""
        ...


def _members(protocol: type) -> tuple[str, ...]:
    """The protocol's members in declaration order (base first), for the error message."""
    names: list[str] = []
    for cls in reversed(protocol.__mro__):
        for name, value in vars(cls).items():
            public = isinstance(value, property) or (callable(value) and not name.startswith("_"))
            if public and name not in names:
                names.append(name)
    return (*names, "__call__")


_MEMBERS = _members(RegulationLaw)
_DECLARED_MEMBERS = _members(DeclaredTaskLaw)


def as_regulation_law(controller: object, name: str = "controller") -> RegulationLaw:
    """``controller`` if it satisfies :class:`RegulationLaw`, else
    :class:`~elastic_pin.errors.InvalidArgument`.

    Raises:
        InvalidArgument: A batched law (``control.ControllerBatch``, or gains and targets with
            a batch axis: the analysis takes one law), a member of the protocol missing (named
            in the message), or a law for a robot that is not an elastic-joint robot.
    """
    if getattr(controller, "batched", False) is True:
        raise InvalidArgument(
            f"`{name}` must be one law: the analysis takes a single regulation law, got a "
            f"batched law ({type(controller).__name__}); analyse its members one by one"
        )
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
    _check_single(controller, name)
    return controller


def as_declared_task_law(controller: object, name: str = "controller") -> DeclaredTaskLaw:
    """``controller`` if it satisfies :class:`DeclaredTaskLaw`, else
    :class:`~elastic_pin.errors.InvalidArgument` (as :func:`as_regulation_law`, and naming a
    missing ``task`` or ``x_d``)."""
    law = as_regulation_law(controller, name)
    if not isinstance(law, DeclaredTaskLaw):
        missing = [member for member in _DECLARED_MEMBERS if not hasattr(law, member)]
        raise InvalidArgument(
            f"`{name}` must declare its task map and target (`task`, `x_d`) for this analysis, "
            f"got {type(controller).__name__} without {missing}"
        )
    return law


def _check_single(law: RegulationLaw, name: str) -> None:
    """Refuse gains and targets of the wrong shape (a batch axis among them)."""
    n = law.robot.n
    shapes = {"q_d": (n,), "theta_d": (n,), "g_d": (n,), "K_D": (n, n)}
    K_P = np.shape(law.K_P)
    m = K_P[-1] if K_P else 1  # a law that does not declare its task: K_P square, (m, m)
    if hasattr(law, "task"):
        task = law.task
        try:
            m = n if task is None else len(tuple(task))
        except TypeError:
            raise InvalidArgument(
                f"`{name}`.task must be None or a sequence of pose indices, got {task!r}"
            ) from None
    shapes["K_P"] = (m, m)
    if hasattr(law, "x_d"):
        shapes["x_d"] = (m,)
    for member, shape in shapes.items():
        got = np.shape(getattr(law, member))
        if got != shape:
            batched = len(got) > len(shape)
            why = ": a law with batched gains or targets is refused, the analysis takes one law"
            raise InvalidArgument(
                f"`{name}`.{member} must have shape {shape}, got {got}" + (why if batched else "")
            )
