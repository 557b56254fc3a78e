"""The public contract of every actuated robot model, and what can be written once for all.

An actuated robot is a rigid :class:`~elastic_pin.arm.Arm` plus motors and transmissions. Its
state is one flat vector: the first ``2n`` entries are the link positions and velocities
``[q, q̇]``, the rest are motor states; a :class:`StateLayout` says where everything sits and
names it. :class:`ActuatedRobot` fixes what the simulator, the controllers, the analysis and the
viewer may use: the state layout, ``dynamics(x, u, wrench)``, the same without checks
``unchecked_dynamics(x, u, tau_ext)``, and the simulator's inner call
``state_derivative(x, w, tau_ext)`` with ``w = input_term(u)`` (the dynamics are affine in u),
``linearize``, ``energy``, ``joint_torque(x)``, ``stiffness(x)``, ``commanded_link_position(x)``,
``elastic_potential(x)``, rest states and torques, the sensor reading handed to controllers
(:class:`Measurement`), and what its kind declares for records, parameter studies and batches of
runs (:class:`~elastic_pin.models.kinds.ModelKind`). The base implements the state checks, the
tool pose, the input term u ↦ B⁻¹u on the motor accelerations, the external tool wrench term
J(q)ᵀh of Zollo eq. 40, the energy ½q̇ᵀMq̇ + ½θ̇ᵀBθ̇ + U_g(q) + U_e(x), the arm's ABA
derivatives, and the highest natural frequency used to choose integration steps.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_vector, per_joint
from ..arm import Arm
from ..errors import InvalidArgument
from .friction import Friction, friction_for
from .kinds import ModelKind

if TYPE_CHECKING:
    from ..robots import RobotSpec

__all__ = ["AbaDerivatives", "ActuatedRobot", "Linearization", "Measurement", "StateLayout"]


_FLOAT64 = np.dtype(np.float64)


def _is_plain(value: object, size: int) -> bool:
    """Whether ``value`` is a C-contiguous float64 ndarray of shape ``(size,)``, in O(1)."""
    return (
        type(value) is np.ndarray
        and value.dtype == _FLOAT64
        and value.shape == (size,)
        and value.flags.c_contiguous
    )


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


class AbaDerivatives(NamedTuple):
    """Derivatives of the arm's forward dynamics q̈ = ABA(q, q̇, τ) (Pinocchio's, copied out).

    Attributes:
        ddq_dq: ∂q̈/∂q, shape ``(n, n)``.
        ddq_dv: ∂q̈/∂q̇, shape ``(n, n)``.
        Minv: ∂q̈/∂τ = M(q)⁻¹, shape ``(n, n)``, symmetric.
    """

    ddq_dq: FloatArray
    ddq_dv: FloatArray
    Minv: FloatArray


@dataclass(frozen=True, eq=False)
class StateLayout:
    """Where each quantity sits in a robot's flat state vector, and its name.

    Attributes:
        n: Number of joints; the state starts with ``q = x[:n]`` and ``q̇ = x[n:2n]``.
        nx: Size of the state.
        nu: Number of motors (the size of the input u).
        motor_positions: Indices of the motor positions in x, shape ``(nu,)``, in the order of
            u (``x[layout.motor_positions]`` is what motor encoders read).
        motor_velocities: Indices of the motor velocities in x, shape ``(nu,)``.
        state_labels: One name per state entry, e.g. ``"q[joint1]"``, ``"theta[joint1]"``.
        input_labels: One name per input entry, e.g. ``"u[joint1]"``.
    """

    n: int
    nx: int
    nu: int
    motor_positions: np.ndarray
    motor_velocities: np.ndarray
    state_labels: tuple[str, ...]
    input_labels: tuple[str, ...]

    @property
    def q(self) -> slice:
        """Slice of the link positions, ``x[layout.q]``."""
        return slice(0, self.n)

    @property
    def dq(self) -> slice:
        """Slice of the link velocities, ``x[layout.dq]``."""
        return slice(self.n, 2 * self.n)

    @classmethod
    def from_blocks(
        cls, joint_names: list[str], blocks: tuple[str, ...], motors: tuple[str, ...]
    ) -> StateLayout:
        """A layout made of ``len(blocks)`` blocks of n entries each.

        Args:
            joint_names: The n joint names.
            blocks: The name of each block in state order, starting with ``"q"``, ``"dq"``.
            motors: The motor-position blocks in input order; each one's velocity block is
                ``"d" + name`` (e.g. ``("theta",)`` or ``("alpha", "beta")``).
        """
        n = len(joint_names)
        where = {name: i * n for i, name in enumerate(blocks)}
        positions = np.concatenate([where[m] + np.arange(n) for m in motors])
        velocities = np.concatenate([where["d" + m] + np.arange(n) for m in motors])
        positions.setflags(write=False)
        velocities.setflags(write=False)
        return cls(
            n=n,
            nx=len(blocks) * n,
            nu=len(motors) * n,
            motor_positions=positions,
            motor_velocities=velocities,
            state_labels=tuple(f"{b}[{j}]" for b in blocks for j in joint_names),
            input_labels=tuple(
                f"u[{j}]" if len(motors) == 1 else f"u_{m}[{j}]"
                for m in motors
                for j in joint_names
            ),
        )


class ActuatedRobot(ModelKind, ABC):
    """Base class of the robot models: an arm, motors, and a flat state vector.

    Subclasses call :meth:`attach` (``arm``, ``name``, ``layout``) and
    :meth:`attach_friction`, set ``motor_inertia`` (shape ``(nu,)``, in the order of u) and
    implement the abstract methods. Everything the rest of the library uses of a robot is in
    this class and its base :class:`~elastic_pin.models.kinds.ModelKind`: a new actuator design
    implements it and works with the simulator, batches of runs, saved results, the
    controllers' measurements, the analysis and the viewer.
    """

    arm: Arm
    name: str
    layout: StateLayout
    #: Size of the state (``layout.nx``).
    nx: int
    #: Number of motors, the size of the input u (``layout.nu``).
    nu: int
    motor_inertia: FloatArray
    #: Dry friction of the joint bearings on q, shape ``(n,)`` constants, or ``None``.
    joint_friction: Friction | None = None
    #: Dry friction of the motors, ``(nu,)`` constants in the order of u, or ``None``.
    motor_friction: Friction | None = None
    #: Whether :meth:`stiffness` depends on the state (antagonistic joints) or is constant.
    variable_stiffness: ClassVar[bool] = False
    #: The parameter file the robot was built from, as read (set by ``load_robot``), or
    #: ``None`` for a robot built in code; a saved simulation result rebuilds the robot from it.
    spec: RobotSpec | None = None

    def attach(
        self, arm: Arm, name: str | None, blocks: tuple[str, ...], motors: tuple[str, ...]
    ) -> None:
        """Set ``arm``, ``name`` and a ``layout`` of n-entry blocks (for subclass constructors).

        Args:
            arm: The rigid arm.
            name: Label of the robot; ``None`` for the arm's name.
            blocks: The state's blocks in order (:meth:`StateLayout.from_blocks`).
            motors: The motor-position blocks in input order.
        """
        if not isinstance(arm, Arm):
            raise InvalidArgument(f"`arm` must be an elastic_pin.Arm, got {type(arm).__name__}")
        self.arm = arm
        self.name = name if name is not None else arm.name
        self.layout = StateLayout.from_blocks(arm.joint_names, blocks, motors)
        # The sizes as plain attributes: `dynamics` reads them on every call.
        self.nx = self.layout.nx
        self.nu = self.layout.nu

    def attach_friction(
        self,
        joint_friction: Friction | None,
        motor_friction: Friction | None,
        *,
        motor_pairs: int | None = None,
    ) -> None:
        """Set ``joint_friction`` and ``motor_friction``, broadcast to the joints and motors.

        Friction is not part of :meth:`dynamics` or :meth:`linearize` (the smooth model): the
        simulator applies it (:mod:`elastic_pin.simulation.friction.stick_slip`).
        """
        self.joint_friction = friction_for("joint_friction", joint_friction, self.arm.nv)
        self.motor_friction = friction_for(
            "motor_friction", motor_friction, self.nu, pairs=motor_pairs
        )

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.arm.nv

    # -- motor limits (applied by simulate(..., torque_limit="robot")) -------------------
    #: Peak torque of each motor in [N·m], shape ``(nu,)`` in the order of u, or ``None``.
    motor_torque_limit: FloatArray | None = None
    #: Speed limit of each motor in [rad/s], shape ``(nu,)`` in the order of u, or ``None``.
    motor_speed_limit: FloatArray | None = None

    def set_motor_limits(
        self, torque_limit: ArrayLike | None = None, speed_limit: ArrayLike | None = None
    ) -> None:
        """Set the motors' torque and speed limits (``None`` clears one).

        :func:`~elastic_pin.robots.load_robot` sets them from the parameter file's
        ``motor_torque_limit`` and ``motor_speed_limit``; ``simulate(..., torque_limit="robot")``
        applies them (:mod:`~elastic_pin.simulation.saturation`).

        Args:
            torque_limit: Peak motor torques in [N·m], a positive scalar or shape ``(nu,)``.
            speed_limit: Motor speed limits in [rad/s], a positive scalar or shape ``(nu,)``.
        """
        self.motor_torque_limit = (
            None
            if torque_limit is None
            else per_joint("torque_limit", torque_limit, self.nu, positive=True)
        )
        self.motor_speed_limit = (
            None
            if speed_limit is None
            else per_joint("speed_limit", speed_limit, self.nu, positive=True)
        )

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

    def motor_state(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Motor positions and velocities of a state (copies), each shape ``(nu,)``."""
        return x[self.layout.motor_positions], x[self.layout.motor_velocities]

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

    # -- what the transmissions do ------------------------------------------------------
    @abstractmethod
    def joint_torque(self, x: ArrayLike) -> FloatArray:
        """The transmissions' term τ_e of the link equation in [N·m], shape ``(n,)``.

        ``M q̈ + S q̇ + g(q) + τ_e = J(q)ᵀh`` (Zollo eq. 1, Palli eq. 1): the transmissions push
        the links with −τ_e, so τ_e = −g(q) at rest and τ_e = ∂U_e/∂q.
        """

    @abstractmethod
    def stiffness(self, x: ArrayLike) -> FloatArray:
        """Joint stiffness ∂τ_e/∂q in [N·m/rad], shape ``(n,)`` (diagonal: joint i's own q_i)."""

    @abstractmethod
    def commanded_link_position(self, x: ArrayLike) -> FloatArray:
        """Link position the motors command, where the joint torque vanishes, [rad], ``(n,)``.

        The equilibrium the motors set without gravity or load (what the viewer's ghost shows).
        """

    @abstractmethod
    def elastic_potential(self, x: ArrayLike) -> float:
        """Potential energy stored in the transmissions in [J]."""

    # -- dynamics -----------------------------------------------------------------------
    def input_term(self, u: FloatArray) -> FloatArray:
        """The input's contribution w to ẋ, shape ``(nx,)``: u/B on the motor accelerations.

        The dynamics are affine in u, ẋ = f(x) + w; the simulator computes w once per sample
        and hands it to :meth:`state_derivative`.
        """
        w = np.zeros(self.nx)
        w[self.layout.motor_velocities] = u / self.motor_inertia
        return w

    @abstractmethod
    def state_derivative(
        self, x: FloatArray, w: FloatArray, tau_ext: FloatArray | None = None
    ) -> FloatArray:
        """ẋ for a checked state; ``w = input_term(u)``; ``tau_ext`` external joint torques.

        This is the simulator's inner call: no argument checks, no copies of ``x``; the result
        is a fresh array. Use :meth:`dynamics` for checked input.
        """

    def unchecked_dynamics(
        self, x: FloatArray, u: FloatArray, tau_ext: FloatArray | None = None
    ) -> FloatArray:
        """:meth:`dynamics` without its checks: ẋ for a checked state ``x`` and input ``u``.

        ``state_derivative(x, input_term(u), tau_ext)``, which a model may compute in one pass
        (the same numbers); the result is a fresh array.
        """
        return self.state_derivative(x, self.input_term(u), tau_ext)

    def linear_part(self) -> FloatArray | None:
        """The matrix L when ẋ is linear in x except for the link accelerations, else ``None``.

        For such a model ``ẋ = L x + w`` except that ``ẋ[n:2n]`` is ABA(q, q̇, τ) with
        ``τ = (L x + w)[n:2n] + tau_ext``; an integrator may use it to fuse its stages. The
        returned array is read-only.
        """
        return None

    def dynamics(
        self, x: ArrayLike, u: ArrayLike | None = None, wrench: ArrayLike | None = None
    ) -> FloatArray:
        """State derivative ẋ = f(x, u, h), shape ``(nx,)``.

        The smooth model: viscous damping is in it, dry friction (``joint_friction``,
        ``motor_friction``) only in the simulator
        (:mod:`elastic_pin.simulation.friction.stick_slip`).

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
        # dynamics are defined there). The sum of ẋ (Python's, which neither warns nor
        # raises) is finite when ẋ is, unless it overflows: then the exact test decides.
        nx = self.nx
        xv: FloatArray = x if _is_plain(x, nx) else self.check_state(x)  # type: ignore[assignment]
        if u is None:
            uv = np.zeros(self.nu)
        else:
            uv = u if _is_plain(u, self.nu) else self.check_input(u)  # type: ignore[assignment]
        tau_ext = None if wrench is None else self.external_torque(xv[: self.n], wrench)
        dx = self.unchecked_dynamics(xv, uv, tau_ext)
        if not math.isfinite(sum(dx.data)) and not np.isfinite(dx).all():
            self.check_state(x)  # name the argument that carried the non-finite value
            self.check_input(u)
            raise InvalidArgument(f"`x` {np.asarray(x)} gives a non-finite state derivative {dx}")
        return dx

    def external_torque(self, q: FloatArray, wrench: ArrayLike) -> FloatArray:
        """Joint torques J(q)ᵀh of a world-aligned tool wrench h, shape ``(n,)``."""
        return self.arm.geometric_jacobian(q).T @ as_vector("wrench", wrench, 6)

    @abstractmethod
    def linearize(self, x: ArrayLike, u: ArrayLike | None = None) -> Linearization:
        """Analytic Jacobians of :meth:`dynamics` at ``(x, u)`` (no external wrench).

        Like :meth:`dynamics` the linearization is friction-free: viscous damping
        (``link_damping``, ``motor_damping``) is in the model, dry friction
        (``joint_friction``, ``motor_friction``) only in the simulator; so are the simulator's
        joint stops and contacts.
        """

    def linearization(self, x: ArrayLike, u: ArrayLike | None = None) -> Linearization:
        """The same as :meth:`linearize` (its earlier name)."""
        return self.linearize(x, u)

    def energy(self, x: ArrayLike) -> float:
        """½q̇ᵀMq̇ + ½θ̇ᵀBθ̇ + U_g(q) + :meth:`elastic_potential` in [J] (θ: every motor)."""
        xv = self.check_state(x)
        n = self.n
        q, dq = xv[:n], xv[n : 2 * n]
        dth = xv[self.layout.motor_velocities]
        return (
            self.arm.kinetic_energy(q, dq)
            + 0.5 * float(dth @ (self.motor_inertia * dth))
            + self.arm.potential_energy(q)
            + self.elastic_potential(xv)
        )

    def highest_frequency(self, x: ArrayLike) -> float:
        """Largest eigenvalue modulus of the linearized dynamics at ``x`` in [rad/s].

        For the undamped elastic system this is the stiffest natural frequency; the fixed-step
        integrator chooses its step from it. ``inf`` when the linearization overflows (constants
        such as a stiffness of 1e300), which the integrators refuse.
        """
        A = self.linearize(x).A
        if not np.all(np.isfinite(A)):  # overflowing constants: no finite frequency
            return math.inf
        return float(np.max(np.abs(np.linalg.eigvals(A))))

    def aba_derivatives(self, q: FloatArray, dq: FloatArray, tau: FloatArray) -> AbaDerivatives:
        """∂q̈/∂q, ∂q̈/∂q̇ and M⁻¹ of the rigid arm at ``(q, q̇, τ)`` (for ``linearize``)."""
        model, data = self.arm.model, self.arm.data
        pin.computeABADerivatives(model, data, q, dq, tau)
        Minv = np.array(data.Minv)
        # Pinocchio fills only the upper triangle of Minv.
        Minv = np.triu(Minv) + np.triu(Minv, 1).T
        return AbaDerivatives(np.array(data.ddq_dq), np.array(data.ddq_dv), Minv)
