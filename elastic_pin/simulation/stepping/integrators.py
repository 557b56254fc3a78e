"""How the simulator advances the plant between two control samples.

Between samples the torque is held (zero-order hold) and the continuous plant ẋ = f(x) + w is
integrated by one of two methods, chosen by an option object:

- :class:`RK4`: classical fourth-order Runge-Kutta with a fixed step h ≤ ``step_ratio``/ω_max,
  ω_max the largest eigenvalue modulus of the plant linearized at the start, so that RK4's
  per-step energy error (ω h)⁶/72 of the stiffest mode stays small. For a plant that is linear
  but for its link accelerations (``robot.linear_part()``, elastic joints) and when no
  environment pushes on it, the four stages of each step are fused: everything but ABA's q̈ is
  a fixed linear map of [x, w, a_1..a_4], precomputed once per run.
- :class:`~elastic_pin.simulation.stepping.exponential.Exponential`: a fixed-step exponential
  Runge-Kutta method for elastic-joint robots that integrates the motor side exactly and
  resolves only the link side (:mod:`~elastic_pin.simulation.stepping.exponential`).
- :class:`Adaptive`: scipy's DOP853 with relative and absolute tolerances, for reference
  accuracy.

The settings of a method are fields of its option object only (``RK4(step_ratio=1.1)``); the
names ``"rk4"``, ``"exponential"`` and ``"adaptive"`` stand for the objects with their defaults
(:func:`integrator_from`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..._validation import FloatArray, positive_scalar
from ...errors import InvalidArgument
from ...models.base import ActuatedRobot
from .exponential import Exponential
from .fixed_step import FixedStep
from .fused import fused_steps
from .runge_kutta import dop853, end_state, rk4_steps

__all__ = [
    "AUTO",
    "AUTO_STEP_RATIO",
    "RK4",
    "Adaptive",
    "Advance",
    "FusedRK4",
    "Integrator",
    "Plant",
    "fused_maps",
    "fused_rk4",
    "integrator_for",
    "integrator_from",
]

#: External joint torques of a state, or ``None`` when nothing touches the robot.
ExternalTorque = Callable[[FloatArray], "FloatArray | None"]
#: A function that advances a state over one control period under the input term w,
#: ``x_next = advance(x, w, t)`` (a :class:`~elastic_pin.simulation.stepping.stepper.Stepper`'s
#: ``advance``).
Advance = Callable[[FloatArray, FloatArray, float], FloatArray]


class Plant(NamedTuple):
    """What an integrator is built for: the robot, where it starts, the period, the contact.

    Attributes:
        robot: The plant.
        x0: Initial state, shape ``(nx,)`` (RK4 picks its step from the plant linearized here).
        dt: Control period in [s]: one stepper call advances this long.
        external: External joint torques of a state (``None`` out of contact), or ``None``
            when nothing touches the robot.
    """

    robot: ActuatedRobot
    x0: FloatArray
    dt: float
    external: ExternalTorque | None = None


@dataclass(frozen=True)
class RK4(FixedStep):
    """Fixed-step classical Runge-Kutta.

    Attributes:
        step_ratio: Step bound h ≤ step_ratio/ω_max (ω_max: the largest eigenvalue modulus of
            the plant linearized at the initial state). The default 0.5 gives at least 12.6
            steps per period of the stiffest mode; RK4 is stable up to 2.83, and 1.1 halves the
            cost on Dexter for a ~1e-5 rad deviation after 1 s (see ``benchmarks/``).
        max_step: Optional further upper bound on the step in [s].
        step: A fixed step bound in [s] that replaces the one from ``step_ratio`` (the plant
            at the initial state is then not consulted); the step used is
            dt/ceil(dt/step). A result's ``integrator`` carries the step it ran with here, so
            that ``method=result.integrator`` continues a run with the very same step.
        max_substeps: Most steps per control period: a plant whose own frequency needs more
            is refused before the run, and a stiff contact or an engaged joint stop that asks
            for more (:mod:`~elastic_pin.simulation.hybrid.contact_step`) stops it, with an error
            naming the step it needs.

    RK4 stays the default of ``simulate``. The exponential method
    (:class:`~elastic_pin.simulation.stepping.exponential.Exponential`, ``method="exponential"``)
    was measured against it (``benchmarks/bench_integrators.py``, free motion at 1 ms periods): on
    Dexter it needs 15 ABA calls per period against RK4's 20 (12 with Krogstad's scheme), at
    half the position error and less energy error; on the undamped two-link SEA its step is
    the period, 5 calls against 4 (4 with Krogstad's scheme) at a 50 (6) times smaller error.
    It takes fewer right-hand sides on Dexter only (on the two-link SEA RK4 already takes one
    step per period, the fewest either method may), so it is not the default.
    """

    step_ratio: float = 0.5

    name = "rk4"

    def frequency(self, robot: ActuatedRobot, x0: FloatArray) -> float:
        """ω_max: the largest eigenvalue modulus of the plant linearized at ``x0`` [rad/s]."""
        return robot.highest_frequency(x0)

    def stepper(self, plant: Plant) -> tuple[Advance, float]:
        """The stepper over one period ``plant.dt`` and its step size h [s]."""
        robot, x0, dt, external = plant
        substeps = self.substeps(robot, x0, dt)
        h = dt / substeps
        L = robot.linear_part()
        if L is not None and external is None:
            fused = fused_rk4(robot, L, h, substeps).advance
            return (lambda x, w, t: fused(x, w)), h
        rhs = robot.state_derivative
        return (lambda x, w, t: _rk4(rhs, external, x, w, h, substeps)), h


@dataclass(frozen=True)
class Adaptive:
    """scipy's adaptive DOP853 (order 8), restarted at every control sample.

    A plant that the default :class:`RK4` would need more than its ``max_substeps`` steps per
    control period for is refused as there: an explicit method needs about as many.

    Attributes:
        rtol: Relative tolerance.
        atol: Absolute tolerance.
    """

    rtol: float = 1e-10
    atol: float = 1e-12

    name = "adaptive"

    def __post_init__(self) -> None:
        positive_scalar("rtol", self.rtol)
        positive_scalar("atol", self.atol)

    def stepper(self, plant: Plant) -> tuple[Advance, float]:
        """The stepper over one period ``plant.dt``; the step size is ``nan`` (it adapts)."""
        robot, x0, dt, external = plant
        RK4().substeps(robot, x0, dt)  # InvalidArgument for a plant too stiff for the period
        rhs = robot.state_derivative
        rtol, atol = self.rtol, self.atol

        def step(x: FloatArray, w: FloatArray, t: float) -> FloatArray:
            def f(_t: float, y: FloatArray) -> FloatArray:
                return rhs(y, w, None if external is None else external(y))

            return end_state(dop853(f, t, dt, x, rtol, atol))

        return step, float("nan")


Integrator = RK4 | Adaptive | Exponential


#: The ``method`` that ``simulate`` and ``simulate_batch`` take by default: the exponential method
#: at :data:`AUTO_STEP_RATIO` for robots whose dynamics are linear but for the link accelerations
#: (elastic joints) and that step without dry friction, RK4 at its defaults otherwise.
AUTO = "auto"
#: The exponential method's step ratio under ``method="auto"``: two steps per millisecond on
#: Dexter (ω_L = 2057 rad/s), 1.5e-6 rad from DOP853 1 s after its start pose against RK4's
#: 6.5e-7 at five steps, at twice RK4's speed (``benchmarks/bench_dynamics.py``).
AUTO_STEP_RATIO = 1.6


def integrator_for(method: str | Integrator, robot: ActuatedRobot, frictional: bool) -> Integrator:
    """The option object of ``simulate(method=...)`` for ``robot``: ``"auto"`` resolved
    (:data:`AUTO`; ``frictional``: the run steps dry friction), else :func:`integrator_from`."""
    if isinstance(method, str) and method == AUTO:
        if robot.linear_part() is not None and not frictional:
            return Exponential(step_ratio=AUTO_STEP_RATIO)
        return RK4()
    return integrator_from(method)


def integrator_from(method: str | Integrator) -> Integrator:
    """The option object of ``simulate(method=...)``: the object itself, or the default object
    of a name (``"rk4"``, ``"exponential"``, ``"adaptive"``).

    Integrator settings (``step_ratio``, ``max_step``, ``rtol``, ``atol``, ...) are fields of
    the option objects, e.g. ``method=RK4(step_ratio=1.1)``.

    Raises:
        InvalidArgument: An unknown method.
    """
    if isinstance(method, RK4 | Adaptive | Exponential):
        return method
    if isinstance(method, str) and method in _NAMED:
        return _NAMED[method]()
    raise InvalidArgument(
        "`method` must be 'auto', 'rk4', 'exponential', 'adaptive', RK4(...), Exponential(...) "
        f"or Adaptive(...), got {method!r}"
    )


#: The option object of each method name, built with its defaults.
_NAMED: dict[str, type[RK4] | type[Adaptive] | type[Exponential]] = {
    "rk4": RK4,
    "exponential": Exponential,
    "adaptive": Adaptive,
}


def _rk4(
    rhs: Callable[[FloatArray, FloatArray, FloatArray | None], FloatArray],
    external: ExternalTorque | None,
    x: FloatArray,
    w: FloatArray,
    h: float,
    substeps: int,
) -> FloatArray:
    if external is None:
        return rk4_steps(rhs, x, w, h, substeps)[0]
    contact = external

    def touched(y: FloatArray, w: FloatArray) -> FloatArray:
        return rhs(y, w, contact(y))

    return rk4_steps(touched, x, w, h, substeps)[0]


class FusedRK4(NamedTuple):
    """The fused RK4 stepper of one run and where it leaves its integration nodes.

    Attributes:
        advance: ``x_next = advance(x, w)`` over one control period.
        link_nodes: The link positions q at every RK4 stage of the last ``advance`` call,
            shape ``(substeps, 4, n)`` (a view, overwritten by the next call): the joint stops
            check them (:mod:`~elastic_pin.simulation.hybrid.stops`).
    """

    advance: Callable[[FloatArray, FloatArray], FloatArray]
    link_nodes: FloatArray


def fused_maps(
    robot: ActuatedRobot, L: FloatArray, h: float
) -> tuple[list[FloatArray], FloatArray]:
    """The linear maps of one fused RK4 step of size h of ẋ = L x + w (q̈ from ABA).

    Everything in ẋ except ABA's q̈ is linear in (x, w), so within one RK4 step each stage's
    ABA arguments [q_i, q̇_i, τ_i] and the step's end state are fixed linear maps of
    z = [x, w, a_1, .., a_4] (a_i the q̈ of stage i).

    The maps depend on L and h only: they are kept for the last runs' plants (read-only
    arrays), so that many runs of one robot (a batch, a sweep) compute them once.

    Returns:
        The four stage maps, each shape ``(3n, 2nx + 4n)``, and the end-state map
        ``(nx, 2nx + 4n)``.
    """
    key = (L.shape, L.tobytes(), float(h))
    kept = _MAPS.get(key)
    if kept is None:
        kept = _fused_maps(robot.n, robot.nx, L, h)
        for G in (*kept[0], kept[1]):
            G.setflags(write=False)
        if len(_MAPS) >= _MAPS_KEPT:
            _MAPS.pop(next(iter(_MAPS)))
        _MAPS[key] = kept
    return kept


#: The fused maps of the last plants, by (L, h).
_MAPS: dict[tuple[object, bytes, float], tuple[list[FloatArray], FloatArray]] = {}
_MAPS_KEPT = 64


def _fused_maps(n: int, nx: int, L: FloatArray, h: float) -> tuple[list[FloatArray], FloatArray]:
    v = slice(n, 2 * n)
    dz = 2 * nx + 4 * n
    w_map = np.zeros((nx, dz))
    w_map[:, nx : 2 * nx] = np.eye(nx)
    L_k = L.copy()
    L_k[v] = 0.0  # the q̈ rows of k come from ABA, not from L
    w_k = w_map.copy()
    w_k[v] = 0.0
    X = np.zeros((nx, dz))
    X[:, :nx] = np.eye(nx)
    stage_maps: list[FloatArray] = []

    def stage(Xi: FloatArray, _w: None) -> FloatArray:
        # The RK4 tableau applied to maps: each stage's ABA arguments and its k as maps of z.
        i = len(stage_maps)
        tau = L[v] @ Xi + w_map[v]
        stage_maps.append(np.ascontiguousarray(np.vstack((Xi[:n], Xi[v], tau))))
        k = L_k @ Xi + w_k
        k[v, 2 * nx + i * n : 2 * nx + (i + 1) * n] += np.eye(n)
        return k

    end = np.ascontiguousarray(rk4_steps(stage, X, None, h)[0])
    return stage_maps, end


def fused_rk4(robot: ActuatedRobot, L: FloatArray, h: float, substeps: int) -> FusedRK4:
    """``substeps`` classical RK4 steps of size h of ẋ = L x + w (q̈ from ABA), as one call.

    With the maps of :func:`fused_maps` each stage is one small matrix-vector product and one
    ABA call. Each stage writes its ABA arguments to a slot of its own, so that the nodes of a
    whole period can be inspected afterwards.
    """
    stage_maps, end = fused_maps(robot, L, h)
    step, nodes = fused_steps(robot, stage_maps, end, substeps)
    return FusedRK4(step, nodes[:, :, : robot.n])
