"""The refined pass across stop and wall contacts: RK4 on smooth pieces, with located events.

A hard stop or an elastic wall switches its force on at the onset of contact and off at the
release, where the force (with damping, it jumps by d·q̇ at the onset) or its derivative is
discontinuous; an RK4 step across such a point loses its order (to first order in h for the
jump). So the refined pass integrates the contacts as a hybrid system. Each constraint (one
side of a limited joint, one :class:`~elastic_pin.environment.ElasticWall`) is active or not:
an active one applies its force law without the clamp (the stop's τ = −(k δ + d δ̇) along its
side, the wall's (K_e δ − D_e ṗ·n) n through J_pᵀ), an inactive one nothing, so that within one
mode the right-hand side is smooth. After each RK4 step the event functions are checked at its
end: an inactive constraint engages where min(δ, s) turns positive (s = k δ + d δ̇, the force
it would push with), an active one releases where s falls to zero. Then the event's time is
located on the step's cubic Hermite interpolant (regula falsi, Illinois, to 1e-9 of the step),
the step is cut there and the mode switched, so every RK4 step sees a smooth force. Other
environments are evaluated at every node as they are, without events. Exact stops
(:mod:`~elastic_pin.simulation.hybrid.exact_stops`) are constraints of the same pass with other
event functions and mode switches: a free one engages where its gap σ(q − limit) turns positive,
and the cut step ends in the impact law (which locks the joint, or lets it bounce); a locked one
releases where σλ turns positive; while any is locked the steps use the constrained dynamics
(plain RK4). For arms whose dynamics are linear but
for M(q) (:meth:`~elastic_pin.models.base.ActuatedRobot.linear_part`) the uniform steps use the
fused stages of :func:`~elastic_pin.simulation.stepping.integrators.fused_maps`; the cut steps use
the plain RK4 loop.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ..._validation import FloatArray
from ...environment import Environment
from ...models.base import ActuatedRobot
from ..stepping.fused import fused_steps
from ..stepping.integrators import fused_maps
from ..stepping.locked import locked_motion
from ..stepping.runge_kutta import rk4_steps
from .exact_stops import ExactStops
from .location import BISECTIONS, RELEASE_BITS, crossing, earliest_crossing, hermite
from .stops import StopSides, StopTorques
from .walls import Walls

__all__ = ["HybridPass", "PassResult"]

#: Most events located within one step; beyond, the step is taken as it is.
MAX_EVENTS = 8


class PassResult(NamedTuple):
    """What one refined control period leaves.

    Attributes:
        x: The state at the period's end, shape ``(nx,)``.
        times: Times of the force samples from the period's start [s]: the m + 1 uniform step
            boundaries and the located onsets and releases, increasing.
        forces: Magnitude of the contact force at those times [N] (after the switch at an
            event).
        penetration: Signed largest stop penetration per joint [rad], ``(n,)``, or ``None``.
        touched: Joints whose stop was active at some time, boolean ``(n,)``.
        engaged: Whether a constraint (or another environment's contact) acts at the end.
    """

    x: FloatArray
    times: FloatArray
    forces: FloatArray
    penetration: FloatArray | None
    touched: np.ndarray
    engaged: bool


class HybridPass:
    """The refined pass of one run (module docstring): the constraints and their modes.

    Args:
        robot: The plant.
        stops: The compliant joint stops, or ``None``.
        envs: The environments; the :class:`~elastic_pin.environment.ElasticWall` among them
            get events, the others are evaluated at every node.
        exact: The exact joint stops (not with ``stops``), or ``None``.
    """

    def __init__(
        self,
        robot: ActuatedRobot,
        stops: StopTorques | None,
        envs: list[Environment],
        exact: ExactStops | None = None,
    ) -> None:
        self.robot = robot
        self.n = robot.n
        arm = robot.arm
        self._model, self._data, self._fid = arm.model, arm.data, arm.tool_frame_id
        empty = np.zeros(0)
        self.exact = exact
        self._w: FloatArray = np.zeros(robot.nx)  # the input of the running period
        self._locked: tuple[int, ...] = ()
        sides = (
            stops.sides
            if stops is not None
            else exact.sides
            if exact is not None
            else StopSides(np.zeros(0, dtype=int), empty, empty, empty, empty)
        )
        self._sides = sides
        self.joints, self.sides, self.limits = sides.joints, sides.sides, sides.limits
        self.k, self.d = sides.stiffness, sides.damping
        self._walls = Walls(robot, envs)
        self.walls, self.loose = self._walls.walls, self._walls.loose
        self._ns = len(self.joints)
        self.active = np.zeros(len(self.joints) + len(self.walls), dtype=bool)
        self._fused: dict[tuple[int, tuple[int, ...]], Callable[..., FloatArray]] = {}
        #: Per joint, the side (+1 upper, −1 lower) of an exact stop it was locked on or hit
        #: in the last :meth:`run`, else 0.
        self.sides_touched = np.zeros(self.n, dtype=np.int8)
        self._L = robot.linear_part()

    @property
    def active(self) -> np.ndarray:
        """Which constraints are active (stops first, then walls), boolean."""
        return self._active

    @active.setter
    def active(self, value: np.ndarray) -> None:
        # The active stops as plain numbers: loads() runs at every stage, mostly with one.
        self._active = np.asarray(value, dtype=bool)
        on = np.flatnonzero(self._active[: self._ns])
        if self.exact is not None:  # locked constraints: no force law, the constrained steps
            self._locked = tuple(int(c) for c in on)
            self._on_stops = []
            self._on_walls = bool(self._active[self._ns :].any())
            return
        self._on_stops = [
            (
                int(self.joints[c]),
                float(self.limits[c]),
                float(self.k[c]),
                float(self.d[c]),
                float(self.sides[c]),
            )
            for c in on
        ]
        self._on_walls = bool(self._active[self._ns :].any())

    # -- the constraints ----------------------------------------------------------------
    def mode_of(self, x: FloatArray) -> None:
        """Set the modes from a state: active where min(δ, s) > 0 (the clamped force acts); exact
        stops locked where they hold (:meth:`ExactStops.holding`), after the impact of a joint
        that starts at its limit moving into it (``x`` is changed in place)."""
        n = self.n
        q, v = x[:n], x[n : 2 * n]
        dw, sw = self._walls.values(q, v)
        walls = np.minimum(dw, sw) > 0.0
        if self.exact is None:
            ds, ss = self._sides.values(q, v)
            self.active = np.concatenate((np.minimum(ds, ss) > 0.0, walls))
            return
        self.active = np.concatenate((np.zeros(self._ns, dtype=bool), walls))
        self._settle(x)

    def _settle(self, x: FloatArray, onset: np.ndarray | None = None) -> None:
        """The exact stops' modes at ``x``: the joints of the constraints ``onset`` (located
        onsets) put on their limits, an impact where a joint at its limit moves into it, then
        locked where they hold."""
        exact = self.exact
        assert exact is not None
        n = self.n
        walls = self._active[self._ns :].copy()
        self.active = np.concatenate((np.zeros(self._ns, dtype=bool), walls))
        locked = exact.settle(x, self._w, self.loads(x[:n], x[n : 2 * n])[0], onset)
        on = np.zeros(self._ns, dtype=bool)
        on[list(locked)] = True
        self.active = np.concatenate((on, self._active[self._ns :]))

    def triggers(self, x: FloatArray, needed: np.ndarray | None = None) -> FloatArray:
        """Per constraint, a value that turns positive at its next event (with ``needed``, a
        boolean mask, the exact stops' locked values are computed only where needed)."""
        n = self.n
        q, v = x[:n], x[n : 2 * n]
        if self.exact is not None:
            stops = self.exact.gaps(q)
            if self._locked and (needed is None or needed[list(self._locked)].any()):
                tau = self.loads(q, v)[0]
                stops[list(self._locked)] = self.exact.pull(x, self._w, tau, self._locked)
            if not self.walls:
                return stops
            dw, sw = self._walls.values(q, v)
            on = self._active[self._ns :]
            return np.concatenate((stops, np.where(on, -sw, np.minimum(dw, sw))))
        ds, ss = self._sides.values(q, v)
        if self.walls:
            dw, sw = self._walls.values(q, v)
            ds, ss = np.concatenate((ds, dw)), np.concatenate((ss, sw))
        return np.where(self._active, -ss, np.minimum(ds, ss))

    def loads(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray | None, float]:
        """Joint torques of the active constraints and the other environments at (q, q̇),
        and the magnitude of the contact force [N]."""
        tau: FloatArray | None = None
        if self._on_stops:
            tau = np.zeros(self.n)
            # −side·s with s = side·(k (q − limit) + d q̇), on either side; a joint cannot be
            # past both of its limits, so there is at most one constraint per joint.
            for j, limit, k, d, _ in self._on_stops:
                tau[j] = -(k * (q[j] - limit) + d * v[j])
        magnitude = 0.0
        if self._on_walls or self.loose:
            contact, magnitude = self._walls.torque(q, v, self._active[self._ns :])
            if contact is not None:
                tau = contact if tau is None else tau + contact
        return tau, magnitude

    # -- the steps --------------------------------------------------------------------------
    def _rhs(self, x: FloatArray, w: FloatArray) -> FloatArray:
        n = self.n
        tau = self.loads(x[:n], x[n : 2 * n])[0]
        if self._locked:
            assert self.exact is not None
            return self.exact.constrained(x, w, tau, self._locked)[0]
        return self.robot.state_derivative(x, w, tau)

    def _plain(self, x: FloatArray, w: FloatArray, h: float) -> tuple[FloatArray, FloatArray]:
        """One RK4 step of size h in the current mode: end state and k1."""
        return rk4_steps(self._rhs, x, w, h)

    def _uniform(self, x: FloatArray, w: FloatArray, h: float, m: int) -> FloatArray:
        if self._L is None or (self._locked and (self.walls or self.loose)):
            return self._plain(x, w, h)[0]
        key = (m, self._locked)
        step = self._fused.get(key)
        if step is None:
            if self._locked:  # the fused RK4 step of the locked arm
                assert self.exact is not None
                step = _locked_step(self.robot, self._L, h, self.exact, self._locked)
            else:
                step = _loaded_step(self.robot, self._L, h, self.loads)
            self._fused[key] = step
        return step(x, w)

    def _step(
        self, x: FloatArray, w: FloatArray, h: float, m: int
    ) -> tuple[FloatArray, list[tuple[float, float]]]:
        """One uniform step, cut at the events inside it; and the time from the step's start
        and the contact force magnitude of each event (after its switch)."""
        x_end = self._uniform(x, w, h, m)
        trig = self.triggers(x_end)
        events: list[tuple[float, float]] = []
        if not (trig > 0.0).any():
            return x_end, events
        x_end, events = self._cut(x, w, h, x_end, trig, events)
        if self.exact is not None:
            # A joint past its limit at the end (an onset after the step's last located event):
            # it is put on the limit and the impact law applies there.
            beyond = self.exact.gaps(x_end[: self.n]) > 0.0
            beyond &= ~self._active[: self._ns]
            if beyond.any():
                x_end = x_end.copy()
                self._settle(x_end, beyond)
                self.sides_touched[self.joints[beyond]] = self.sides[beyond]
        return x_end, events

    def _cut(
        self,
        x: FloatArray,
        w: FloatArray,
        h: float,
        x_end: FloatArray,
        trig: FloatArray,
        events: list[tuple[float, float]],
    ) -> tuple[FloatArray, list[tuple[float, float]]]:
        """The step cut at its events, from the triggers ``trig`` at its uniform end."""
        left = h
        # One switch per constraint and step, but for the exact stops' onsets: a joint that
        # the stop released may hit it again within the step.
        done = np.zeros(self.active.shape, dtype=bool)
        repeat = np.zeros(self.active.shape, dtype=bool)
        if self.exact is not None:
            repeat[: self._ns] = True
        for _ in range(MAX_EVENTS):
            start = self.triggers(x)
            cand = (trig > 0.0) & (start <= 0.0) & ~done
            if not cand.any():
                break
            f0 = self._rhs(x, w)
            f1 = self._rhs(x_end, w)
            releases = self._locked and not (cand & ~self._active).any()
            hi = earliest_crossing(
                crossing(self.triggers, x, f0, x_end, f1, left, cand),
                float(start[cand].max()),
                float(trig[cand].max()),
                RELEASE_BITS if releases and not cand[self._ns :].any() else BISECTIONS,
            )
            firing = cand & (self.triggers(hermite(x, f0, x_end, f1, left, hi)) > 0.0)
            if not firing.any():
                firing = cand
            x, _ = self._plain(x, w, hi * left)
            left -= hi * left
            if self.exact is not None and firing[: self._ns].any():
                # The impact of an onset and the modes after it, or a release.
                onset = firing[: self._ns] & ~self.active[: self._ns]
                self.active = self.active ^ firing
                self._settle(x, onset)
                self.sides_touched[self.joints[onset]] = self.sides[onset]
            else:
                self.active = self.active ^ firing
            done |= firing & ~repeat
            events.append((h - left, self.loads(x[: self.n], x[self.n : 2 * self.n])[1]))
            if left <= 1e-12 * h:
                return x, events
            x_end, _ = self._plain(x, w, left)
            trig = self.triggers(x_end)
            if not (trig > 0.0).any():
                break
        return x_end, events

    def run(self, x: FloatArray, w: FloatArray, dt: float, m: int, fresh: bool) -> PassResult:
        """m uniform steps over the period ``dt`` [s] from ``x`` (modes from ``x`` when
        ``fresh``, else as the last period left them)."""
        self._w = w
        self.sides_touched[:] = 0
        if fresh:
            if self.exact is not None:
                x = x.copy()
            self.mode_of(x)
        n, h = self.n, dt / m
        times: list[float] = []
        forces: list[float] = []
        depth = np.zeros(n)
        touched = np.zeros(n, dtype=bool)
        seen = False

        exact = self.exact

        def keep(y: FloatArray) -> None:
            nonlocal seen
            if exact is not None:
                locked = list(self._locked)
                if locked:
                    seen = True
                    self.sides_touched[self.joints[locked]] = self.sides[locked]
                    touched[self.joints[locked]] = True
                return
            for j, limit, _, _, side in self._on_stops:
                seen = True
                touched[j] = True
                dl = side * (float(y[j]) - limit)
                if dl > abs(depth[j]):
                    depth[j] = side * dl

        measure = bool(self.walls or self.loose)
        for s in range(m):
            if measure:
                times.append(s * h)
                forces.append(self.loads(x[:n], x[n : 2 * n])[1])
            keep(x)
            x, events = self._step(x, w, h, m)
            if measure:
                times.extend(s * h + e for e, _ in events)
                forces.extend(f for _, f in events)
        last = self.loads(x[:n], x[n : 2 * n])[1] if measure else 0.0
        times.append(dt)
        forces.append(last)
        keep(x)
        engaged = bool(self.active.any()) or last > 0.0
        return PassResult(
            x, np.array(times), np.array(forces), depth if seen else None, touched, engaged
        )


def _loaded_step(
    robot: ActuatedRobot,
    L: FloatArray,
    h: float,
    loads: Callable[[FloatArray, FloatArray], tuple[FloatArray | None, float]],
) -> Callable[[FloatArray, FloatArray], FloatArray]:
    """One fused RK4 step of size h [s] with the ``loads`` (joint torques of (q, q̇)) added to
    each stage's torque."""
    n = robot.n
    stage_maps, end = fused_maps(robot, L, h)

    def stage_torque(g: FloatArray) -> FloatArray | None:
        return loads(g[:n], g[n : 2 * n])[0]

    return fused_steps(robot, stage_maps, end, 1, stage_torque)[0]


def _locked_step(
    robot: ActuatedRobot, L: FloatArray, h: float, exact: ExactStops, locked: tuple[int, ...]
) -> Callable[[FloatArray, FloatArray], FloatArray]:
    """One fused RK4 step of size h [s] of the arm with the exact stops ``locked`` holding
    (:func:`~elastic_pin.simulation.stepping.locked.locked_motion`), the locked joints put
    exactly on their limits at rest at its end."""
    motion = locked_motion(robot, fused_maps(robot, L, h), 1, exact, locked)

    def step(x: FloatArray, w: FloatArray) -> FloatArray:
        x_end = motion.advance(x, w)
        x_end[motion.joints] = motion.limits
        x_end[motion.velocities] = 0.0
        return x_end

    return step
