"""What every actuated robot model offers the simulator and the controllers.

An actuated robot is a rigid :class:`~elastic_pin.arm.Arm` plus motors and transmissions. Its
state is one flat vector whose first ``2n`` entries are the link positions and velocities
``[q, q̇]``; the rest are motor states laid out by the subclass. This module fixes the interface
(:class:`ActuatedRobot`) and the sensor reading handed to controllers (:class:`Measurement`),
and implements what is common: state checks, tool pose, the external tool wrench term J(q)ᵀh of
Zollo eq. 40, and the highest natural frequency used to choose integration steps.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_vector
from ..arm import Arm
from ..errors import InvalidArgument

__all__ = ["ActuatedRobot", "Linearization", "Measurement"]


def _is_plain(value: object, size: int) -> bool:
    return type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (size,)


@dataclass(frozen=True)
class Measurement:
    """What a controller receives at a sampling instant.

    Attributes:
        theta: Motor positions in [rad], shape ``(n_motors,)`` (for antagonistic robots the
            stacked ``[α, β]``).
        dtheta: Motor velocities in [rad/s] (measured or estimated), or ``None``.
        q: Link positions in [rad], or ``None`` when no link sensor is fitted.
        dq: Link velocities in [rad/s], or ``None``.
    """

    theta: FloatArray
    dtheta: FloatArray | None = None
    q: FloatArray | None = None
    dq: FloatArray | None = None


@dataclass(frozen=True)
class Linearization:
    """First-order model ``δẋ = A δx + B δu`` of ``dynamics`` at one state and input.

    Attributes:
        A: ∂ẋ/∂x, shape ``(nx, nx)``.
        B: ∂ẋ/∂u, shape ``(nx, nu)``.
    """

    A: FloatArray
    B: FloatArray


class ActuatedRobot(ABC):
    """Base class of the robot models: an arm, motors, and a flat state vector.

    Subclasses set ``arm``, ``nx`` (state size), ``nu`` (number of motors) and implement the
    continuous dynamics. The first ``2n`` state entries are always ``[q, q̇]``.
    """

    arm: Arm
    nx: int
    nu: int

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.arm.nv

    # -- state --------------------------------------------------------------------------
    def check_state(self, x: ArrayLike, name: str = "x") -> FloatArray:
        """Return ``x`` as a finite ``(nx,)`` float array (a copy) or raise."""
        return as_vector(name, x, self.nx)

    def check_input(self, u: ArrayLike | None, name: str = "u") -> FloatArray:
        """Return ``u`` (``None`` means zero) as a finite ``(nu,)`` array."""
        if u is None:
            return np.zeros(self.nu)
        return as_vector(name, u, self.nu)

    def link_position(self, x: ArrayLike) -> FloatArray:
        """Link positions q of a state, shape ``(n,)``."""
        return np.array(self.check_state(x)[: self.n])

    def tool_pose(self, x: ArrayLike) -> FloatArray:
        """Tool pose ``[p, rpy]`` of the link configuration of ``x``, shape ``(6,)``."""
        return self.arm.tool_pose(self.link_position(x))

    # Indices of the motor positions and velocities in the state vector; set by subclasses.
    _motor_position_index: np.ndarray
    _motor_velocity_index: np.ndarray

    def motor_state(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Motor positions and velocities of a state (copies), each shape ``(nu,)``."""
        return x[self._motor_position_index], x[self._motor_velocity_index]

    def working_range_violation(self, x: FloatArray) -> str | None:
        """A description of how ``x`` leaves the transmissions' working range, or ``None``."""
        del x
        return None

    def measure(
        self, x: FloatArray, *, motor_velocity: bool = True, link: bool = False
    ) -> Measurement:
        """The ideal sensor reading of state ``x`` (encoders on motors, optionally on links)."""
        theta, dtheta = self.motor_state(x)
        n = self.n
        return Measurement(
            theta=theta,
            dtheta=dtheta if motor_velocity else None,
            q=np.array(x[:n]) if link else None,
            dq=np.array(x[n : 2 * n]) if link else None,
        )

    # -- dynamics -----------------------------------------------------------------------
    @abstractmethod
    def _input_term(self, u: FloatArray) -> FloatArray:
        """The input's contribution to ẋ (the dynamics are affine in u), shape ``(nx,)``."""

    @abstractmethod
    def _rhs(self, x: FloatArray, w: FloatArray, tau_ext: FloatArray | None) -> FloatArray:
        """ẋ for a checked state; ``w = _input_term(u)``; ``tau_ext`` external joint torques.

        This is the simulator's inner call: no argument checks, no copies of ``x``.
        """

    def _rk4_stepper(
        self, h: float, substeps: int
    ) -> Callable[[FloatArray, FloatArray], FloatArray] | None:
        """Optional fused ``substeps`` RK4 steps of size h (no external torque), or ``None``.

        A model may return ``step(x, w) -> x_next`` equal to ``substeps`` classical RK4 steps
        of :meth:`_rhs` up to rounding; the simulator then uses it instead of its own loop.
        """
        del h, substeps
        return None

    def dynamics(
        self, x: ArrayLike, u: ArrayLike | None = None, wrench: ArrayLike | None = None
    ) -> FloatArray:
        """State derivative ẋ = f(x, u, h), shape ``(nx,)``.

        Args:
            x: State, shape ``(nx,)``.
            u: Motor torques in [N·m], shape ``(nu,)``; ``None`` for zero.
            wrench: External wrench h = ``[f, τ]`` in [N] and [N·m] applied to the tool frame
                origin, expressed in world-aligned axes, shape ``(6,)`` (Zollo eq. 40, with
                the geometric Jacobian since h is a physical wrench).

        Raises:
            InvalidArgument: A wrong shape, or a non-finite entry in ``x``, ``u`` or ``wrench``.
        """
        # Float64 arrays of the right shape are used as they are (nothing writes to them).
        # Their finiteness is checked on the result: every entry of x and u reaches ẋ with a
        # non-zero coefficient, so ẋ is finite exactly when the inputs are (and the arm's
        # dynamics are defined there).
        xv: FloatArray = x if _is_plain(x, self.nx) else self.check_state(x)  # type: ignore[assignment]
        if u is None:
            uv = np.zeros(self.nu)
        else:
            uv = u if _is_plain(u, self.nu) else self.check_input(u)  # type: ignore[assignment]
        w = self._input_term(uv)
        tau_ext = None if wrench is None else self.external_torque(xv[: self.n], wrench)
        dx = self._rhs(xv, w, tau_ext)
        if not math.isfinite(dx.sum()):
            self.check_state(x)  # name the argument that carried the non-finite value
            self.check_input(u)
            raise InvalidArgument(f"`x` {np.asarray(x)} gives a non-finite state derivative {dx}")
        return dx

    def external_torque(self, q: FloatArray, wrench: ArrayLike) -> FloatArray:
        """Joint torques J(q)ᵀh of a world-aligned tool wrench h, shape ``(n,)``."""
        return self.arm.geometric_jacobian(q).T @ as_vector("wrench", wrench, 6)

    @abstractmethod
    def linearization(self, x: ArrayLike, u: ArrayLike | None = None) -> Linearization:
        """Analytic Jacobians of :meth:`dynamics` at ``(x, u)`` (no external wrench)."""

    @abstractmethod
    def energy(self, x: ArrayLike) -> float:
        """Kinetic + gravity + elastic potential energy in [J]."""

    def highest_frequency(self, x: ArrayLike) -> float:
        """Largest eigenvalue modulus of the linearized dynamics at ``x`` in [rad/s].

        For the undamped elastic system this is the stiffest natural frequency; the fixed-step
        integrator chooses its step from it.
        """
        A = self.linearization(x).A
        return float(np.max(np.abs(np.linalg.eigvals(A))))

    def _aba_derivatives(
        self, q: FloatArray, dq: FloatArray, tau: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """∂q̈/∂q, ∂q̈/∂q̇ and M⁻¹ of the rigid arm, copied out of ``pin.Data``."""
        model, data = self.arm.model, self.arm.data
        pin.computeABADerivatives(model, data, q, dq, tau)
        Minv = np.array(data.Minv)
        # Pinocchio fills only the upper triangle of Minv.
        Minv = np.triu(Minv) + np.triu(Minv, 1).T
        return np.array(data.ddq_dq), np.array(data.ddq_dv), Minv
