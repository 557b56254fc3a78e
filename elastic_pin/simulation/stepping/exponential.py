"""Exponential Runge-Kutta integration of elastic-joint robots: the springs' linear part exact.

The elastic-joint plant (:mod:`~elastic_pin.models.elastic_joint`) is ẋ = L x + w with the
link accelerations q̈ = a(x) = ABA(q, q̇, τ(x)) and τ = (L x + w)[q̇ rows]. Split it as
ẋ = A x + g(x), A = L with its q̈ rows zeroed (the kinematics q̇, θ̇ and the motor equation
B θ̈ = Cᵀ K (q − Cθ) − D_θ θ̇: linear with constant coefficients) and g(x) = w_A + E a(x) (w_A
the input without its q̈ rows, E placing a(x) in the q̈ rows). Over a step of size h the
variation-of-constants formula x(t_k + h) = e^{hA} x_k + h ∫₀¹ e^{(1−s)hA} g(x(t_k + sh)) ds
is discretized by Hochbruck and Ostermann's five-stage exponential Runge-Kutta method of stiff
order 4 (Hochbruck, Ostermann, Acta Numerica 19 (2010), eq. 5.8; SIAM J. Numer. Anal. 43
(2005)): with φ₀(Z) = e^Z, φ_k(Z) = ∫₀¹ e^{(1−s)Z} s^{k−1}/(k−1)! ds (φ_{k+1}(Z) Z = φ_k(Z) −
I/k!), φ_{k,i} = φ_k(c_i hA), φ_k = φ_k(hA), the stages
X_i = e^{c_i hA} x_k + h Σ_{j<i} a_ij G_j, G_j = g(X_j), and
x_{k+1} = e^{hA} x_k + h Σ_i b_i G_i, where c = (0, ½, ½, 1, ½) and

- a₂₁ = ½φ_{1,2}; a₃₁ = ½φ_{1,3} − φ_{2,3}, a₃₂ = φ_{2,3};
  a₄₁ = φ_{1,4} − 2φ_{2,4}, a₄₂ = a₄₃ = φ_{2,4};
- a₅₂ = a₅₃ = ½φ_{2,5} − φ_{3,4} + ¼φ_{2,4} − ½φ_{3,5}, a₅₄ = ¼φ_{2,5} − a₅₂,
  a₅₁ = ½φ_{1,5} − 2a₅₂ − a₅₄;
- b₁ = φ₁ − 3φ₂ + 4φ₃, b₂ = b₃ = 0, b₄ = −φ₂ + 4φ₃, b₅ = 4φ₂ − 8φ₃.

Krogstad's four-stage scheme (J. Comput. Phys. 203 (2005); ``scheme="krogstad"``) shares
c₁..c₄, a₂₁, a₃₁, a₃₂ and a₄₁, with a₄₂ = 0, a₄₃ = 2φ_{2,4}, b₁ as above, b₂ = b₃ = 2φ₂ − 4φ₃
and b₄ = −φ₂ + 4φ₃.

The φ-functions of ½hA are computed once per run by scaling and squaring
(:func:`~elastic_pin.simulation.stepping.exponential_maps.phi_functions`; the first block row of
e^W for W = [[Z, I, 0, 0], [0, 0, I, 0], [0, 0, 0, I], [0, 0, 0, 0]] is [φ₀, φ₁, φ₂, φ₃](Z), the
tests check the two agree), those of hA by doubling. Everything but a(X_i) is linear, so, as
for the fused RK4 of :func:`~elastic_pin.simulation.stepping.integrators.fused_maps`, each stage's
ABA arguments [q_i, q̇_i, τ_i] and the end state are fixed linear maps of z = [x, w, a₁, .., a_s]
(:func:`~elastic_pin.simulation.stepping.exponential_maps.exponential_maps`, s stages): one ABA
call and one matrix-vector product per stage.
The motor modes (the stiff ones when the rotor inertia is small) are integrated exactly; what
the step must resolve is the link side, ω_L = sqrt(λ_max(M(q₀)⁻¹K)), the coupling of a(x) to
the springs: h ≤ ``step_ratio``/ω_L. Measured alternatives (``benchmarks/``): moving the
springs' pull on the links at the start inertia, M(q₀)⁻¹L[q̈ rows], into A halves the error
on the two-link SEA but is 2 to 36 times less accurate on Dexter at two and one steps per
millisecond (and makes the maps depend on q₀); Cox and Matthews' ETDRK4 is 6 times less
accurate than Hochbruck-Ostermann's on the two-link SEA and unstable on Dexter at one step per
millisecond.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..._validation import FloatArray
from ...errors import InvalidArgument
from ...models.base import ActuatedRobot
from .exponential_maps import (
    SCHEMES,
    exponential_maps,
    exponential_maps_many,
    phi_functions,
    scheme_stages,
    state_maps,
)
from .fixed_step import FixedStep
from .fused import fused_steps

if TYPE_CHECKING:
    from .integrators import RK4, Advance, Plant

__all__ = [
    "SCHEMES",
    "Exponential",
    "FusedExponential",
    "exponential_maps",
    "exponential_maps_many",
    "fused_exponential",
    "link_frequencies",
    "link_frequency",
    "phi_functions",
]


@dataclass(frozen=True)
class Exponential(FixedStep):
    """Fixed-step exponential Runge-Kutta (Hochbruck-Ostermann, stiff order 4, five stages).

    For elastic-joint robots only (:class:`~elastic_pin.models.elastic_joint.ElasticJointRobot`,
    whose ẋ is linear but for ABA's q̈): the motor side is integrated exactly, the step resolves
    the link side (:mod:`~elastic_pin.simulation.stepping.exponential`). Antagonistic robots, whose
    springs are nonlinear, raise :class:`~elastic_pin.errors.InvalidArgument` (use
    :class:`~elastic_pin.simulation.stepping.integrators.RK4`), and so does dry friction
    (stick-slip). The periods in which a joint stop or a contact acts are redone with RK4 at the
    contact step, as for RK4 (:mod:`~elastic_pin.simulation.stepping.periods`).

    Measured (``benchmarks/bench_integrators.py``, largest link error over 2 s / 1 s against
    DOP853 at rtol 1e-13): on Dexter (ω_L = 2057 rad/s) the default takes 3 steps per 1 ms
    period, 15 ABA calls against RK4's 20, at 1.2e-6 against 2.3e-6 rad and a quarter of RK4's
    energy error; on the undamped two-link SEA the step is the control period (ω_L = 133
    rad/s), 5 ABA calls per period against RK4's 4, at 5.7e-6 against 2.8e-4 rad and a
    thousandth of its energy error. ``scheme="krogstad"``: 12 calls at 1.0e-6 rad on Dexter, 4
    at 4.5e-5 rad on the two-link SEA.

    Attributes:
        step_ratio: Step bound h ≤ step_ratio/ω_L, ω_L the link-side frequency at the initial
            state, sqrt(λ_max(M(q₀)⁻¹K)) without link damping (:func:`link_frequency`). The
            default 0.8 gives Dexter the position error of the default RK4 or less (errors grow
            as h⁴; at 2.5, one step per millisecond on Dexter, ω_L h = 2.06, it is still stable
            and 30 times less accurate).
        max_step: Optional further upper bound on the step in [s].
        step: A fixed step bound in [s] that replaces the one from ``step_ratio``; the step used
            is dt/ceil(dt/step). A result's ``integrator`` carries the step it ran with here,
            so that ``method=result.integrator`` continues a run with the very same step.
        max_substeps: Most steps per control period: of this method for the link frequency
            (more are refused before the run), and of RK4 in a period refined for a stiff
            contact or an engaged joint stop.
        scheme: ``"hochbruck-ostermann"`` (five stages, stiff order 4) or ``"krogstad"``
            (Krogstad's four stages, classical order 4, stiff order 3 with the fourth-order
            conditions in a weakened form): one ABA call less per step, as accurate per call at
            small steps but much less at ω_L h ≈ 2 (``benchmarks/bench_integrators.py``).
    """

    step_ratio: float = 0.8
    scheme: str = "hochbruck-ostermann"

    name = "exponential"

    def __post_init__(self) -> None:
        scheme_stages(self.scheme)
        super().__post_init__()

    def frequency(self, robot: ActuatedRobot, x0: FloatArray) -> float:
        """ω_L: the link-side frequency at ``x0`` [rad/s] (:func:`link_frequency`)."""
        return link_frequency(robot, x0)

    def linear_part(self, robot: ActuatedRobot) -> FloatArray:
        """``robot.linear_part()``, or :class:`~elastic_pin.errors.InvalidArgument` when the
        robot has none (the method needs ẋ linear but for ABA's q̈)."""
        L = robot.linear_part()
        if L is None:
            raise InvalidArgument(
                f"`method` 'exponential' is for elastic-joint robots (ẋ linear but for the "
                f"link accelerations); {type(robot).__name__} {robot.name!r} has nonlinear "
                "transmissions: use method='rk4'"
            )
        return L

    def refined(self) -> RK4:
        """The RK4 of the periods in which a stop or a contact acts: the default step ratio,
        this ``max_step`` and ``max_substeps``."""
        from .integrators import RK4

        return RK4(max_step=self.max_step, max_substeps=self.max_substeps)

    def stepper(self, plant: Plant) -> tuple[Advance, float]:
        """The stepper over one period ``plant.dt`` and its step size h [s]."""
        robot, x0, dt, external = plant
        L = self.linear_part(robot)
        substeps = self.substeps(robot, x0, dt)
        h = dt / substeps
        advance = fused_exponential(robot, L, h, substeps, external, self.scheme).advance
        return (lambda x, w, t: advance(x, w)), h


def link_frequency(robot: ActuatedRobot, x0: FloatArray) -> float:
    """The link-side frequency ω_L in [rad/s] at state ``x0``: sqrt(λ_max(M(q₀)⁻¹K)) undamped.

    The largest eigenvalue modulus of the links on the springs with the motors held,
    [[0, I], [−M(q₀)⁻¹K, −M(q₀)⁻¹D_q]], K and D_q read from ``robot.linear_part()`` (the q̈ rows'
    −∂τ/∂q and −∂τ/∂q̇; K for an elastic-joint robot, coupled or not): what the exponential
    method does not integrate exactly. A modulus counts an underdamped mode at its natural
    frequency and a strongly damped one at its fast rate.

    Raises:
        InvalidArgument: The robot has no linear part (not an elastic-joint robot).
    """
    return float(link_frequencies(robot, np.asarray(x0)[None])[0])


def link_frequencies(robot: ActuatedRobot, X0: FloatArray) -> FloatArray:
    """:func:`link_frequency` at each row of ``X0`` ``(B, nx)``, shape ``(B,)``: one stacked
    solve and eigenvalue call (LAPACK per matrix, so the same numbers as one state at a time).

    Raises:
        InvalidArgument: The robot has no linear part (not an elastic-joint robot).
    """
    L = Exponential().linear_part(robot)
    n, size = robot.n, len(X0)
    M = np.array([robot.arm.mass_matrix(x[:n]) for x in X0])
    links = np.zeros((size, 2 * n, 2 * n))
    links[:, :n, n:] = np.eye(n)
    links[:, n:] = np.linalg.solve(M, np.broadcast_to(L[n : 2 * n, : 2 * n], (size, n, 2 * n)))
    return np.max(np.abs(np.linalg.eigvals(links)), axis=1)


class FusedExponential(NamedTuple):
    """The fused exponential stepper of one run and where it leaves its stage nodes.

    Attributes:
        advance: ``x_next = advance(x, w)`` over one control period.
        link_nodes: The link positions q at every stage of the last ``advance`` call, shape
            ``(substeps, s, n)`` for s stages (a view, overwritten by the next call): the
            joint stops check them, as the fused RK4's
            (:mod:`~elastic_pin.simulation.stepping.periods`).
    """

    advance: Callable[[FloatArray, FloatArray], FloatArray]
    link_nodes: FloatArray


def fused_exponential(
    robot: ActuatedRobot,
    L: FloatArray,
    h: float,
    substeps: int,
    external: Callable[[FloatArray], FloatArray | None] | None = None,
    scheme: str = "hochbruck-ostermann",
) -> FusedExponential:
    """``substeps`` exponential steps of size h of ẋ = L x + w (q̈ from ABA), as one call.

    Each stage is one matrix-vector product and one ABA call. With ``external`` (joint torques
    of a state, ``None`` out of contact) each stage's whole state is formed and its external
    torque added to τ_i (the torque enters only through ABA, so the maps stay as they are).
    """
    n, nx = robot.n, robot.nx
    s = scheme_stages(scheme)
    dz = 2 * nx + s * n
    if external is None:
        stage_maps, end = exponential_maps(robot, L, h, None, scheme)
    else:
        states, end = state_maps(robot, L, h, None, scheme)
        w_v = np.zeros((n, dz))
        w_v[:, nx + n : nx + 2 * n] = np.eye(n)
        v = slice(n, 2 * n)
        stage_maps = [np.ascontiguousarray(np.vstack((X, L[v] @ X + w_v))) for X in states]
    stage_torque = None
    if external is not None:
        contact = external

        def stage_torque(g: FloatArray) -> FloatArray | None:
            return contact(g[:nx])

    advance, nodes = fused_steps(robot, stage_maps, end, substeps, stage_torque)
    return FusedExponential(advance, nodes[:, :, :n])
