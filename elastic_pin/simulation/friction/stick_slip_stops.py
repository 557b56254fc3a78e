"""Exact joint stops in the stick-slip stepper: the limits as unilateral constraints beside the
friction modes of :class:`~elastic_pin.simulation.friction.stick_slip.StickSlip`.

Each finite limit is a constraint σ(q_j − limit) ≤ 0
(:mod:`~elastic_pin.simulation.hybrid.exact_stops`), *free* or *resting*. A free joint that reaches
its limit is an event located inside the step like the friction's (event function: the gap σ(limit
− q_j) [rad], or for a joint that starts the step at its limit moving away, after a bounce, the gap
over τ·abs(q̇_j(0)), which starts at 1); there
:meth:`~elastic_pin.simulation.hybrid.exact_stops.ExactStops.impact` snaps it onto the limit and
applies the impact law (restitution e, the rest velocity ending the bouncing), which never adds
kinetic energy. A joint at its limit at rest *rests on its stop*: like a stuck joint its position
and velocity are exactly constant, the other joints F move by M_FF q̈_F = b_F and it needs the
holding torque λ = M_jF q̈_F − b_j. The stop carries any push (σλ ≤ 0) and the joint's dry friction
a pull up to its static friction F_s (F_s = 0 without dry friction), so the joint rests while σλ ≤
F_s; it leaves its stop, an event located with the function (F_s − σλ)/max(F_s, abs(λ₀)) (λ₀ at the
step's start), where σλ exceeds F_s, and a joint with dry friction then slips away from the stop.
The friction and the stops share one active set: the coordinate whose holding torque most exceeds
what may hold it is released first. The friction passes no impulse, so an impact may set a stuck
joint moving. A joint released at its limit at zero velocity is not located in its first step (its
gap starts at zero); if it ends that step beyond its limit, it is put back on it by the impact law.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..._validation import FloatArray
from ...models.base import ActuatedRobot
from ..hybrid.exact_stops import ExactStops
from .stick_slip import FrictionEvent, StickSlip, held_joints

__all__ = ["StopStickSlip"]


class StopStickSlip(StickSlip):
    """:class:`StickSlip` with the exact stops of a run as unilateral constraints (module
    docstring). λ holds the tracked coordinates' torques, then one slot per constraint
    (non-zero while its joint rests on its stop).

    Args:
        robot: The plant.
        external: External joint torques of a state (``Plant.external``), or ``None``.
        stops: The run's exact stops (their impacts are logged in ``stops.impacts``).

    Attributes:
        stops: The exact stops.
        resting: Whether each constraint's joint rests on its stop, boolean ``(c,)``.
    """

    def __init__(
        self,
        robot: ActuatedRobot,
        external: Any,
        stops: ExactStops,
    ) -> None:
        self.stops = stops
        s = stops.sides
        self._c = len(s.joints)
        self.resting = np.zeros(self._c, dtype=bool)
        self._released = np.zeros(self._c, dtype=bool)
        self._held_sets: dict[tuple[bytes, bytes], Any] = {}
        super().__init__(robot, external)
        n, nt = self._n, len(self.direction)
        static = self._jf.static
        self._fs = np.asarray(static[s.joints], dtype=float)
        slot = np.full(n, -1)
        slot[self.joint_tracked] = np.arange(len(self.joint_tracked))
        self._slot = slot[s.joints]  # the tracked slot of each constraint's joint, or −1
        self._vel = n + s.joints
        self._slots = nt + self._c
        self._max_events = 4 * (nt + self._c) + 8
        self._ref: tuple[Any, ...] = ()
        stops.impacts.clear()
        self._set_directions()

    # -- modes ----------------------------------------------------------------------------
    def _set_directions(self) -> None:
        if not hasattr(self, "_slot"):  # during StickSlip's constructor
            super()._set_directions()
            return
        on = np.flatnonzero(self.resting)
        own = self._slot[on]
        self.direction[own[own >= 0]] = 0.0  # a joint on its stop has no slip direction
        super()._set_directions()
        stuck = self.direction[: self._nj] == 0.0
        key = (stuck.tobytes(), self.resting.tobytes())
        if key not in self._held_sets:  # the held set of each mode, built once
            sj = np.setdiff1d(np.flatnonzero(stuck), own)  # on its stop: the stop's slot
            slots = np.concatenate((sj, len(self.direction) + on)).astype(int)
            S = np.concatenate((self.joint_tracked[sj], self.stops.sides.joints[on])).astype(int)
            self._held_sets[key] = held_joints(self._n, slots, S)
        self._stuck_j = self._held_sets[key]
        self._any_stuck = bool(self._any_stuck or on.size)

    def settle(self, x: FloatArray, w: FloatArray, t: float, candidates: np.ndarray) -> None:
        """Make the modes consistent at ``x``: ``candidates`` (tracked coordinates at zero
        velocity) stick, joints at rest on their limits rest on their stops, and the holding
        torque that most exceeds what may hold it is released first, until every one holds.

        Records the friction events at time ``t``.
        """
        s, nt = self.stops.sides, len(self.direction)
        was = self.direction.copy()
        gaps = self.stops.gaps(x[: self._n])
        on = (np.abs(gaps) <= self.stops.tolerance) & (x[self._vel] == 0.0)
        self.resting = (self.resting | on) & ~self._released
        stick = np.array(candidates, dtype=bool)
        own = self._slot[self.resting]
        stick[own[own >= 0]] = False  # a joint on its stop is not stuck by its friction
        self.direction[stick] = 0.0
        self._set_directions()
        for _ in range(nt + self._c + 1):
            _, lam = self.evaluate(x, w)
            friction = np.where(self.direction == 0.0, np.abs(lam[:nt]) / self._static, 0.0)
            pull = np.where(self.resting, s.sides * lam[nt:], -np.inf)
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(
                    self._fs > 0.0, pull / self._fs, np.where(pull > 0.0, math.inf, 0)
                )
            both = np.concatenate((friction, ratio))
            if np.isposinf(ratio).any():  # stops without dry friction that pull: the most first
                i = nt + int(np.argmax(np.where(np.isposinf(ratio), pull, -np.inf)))
            else:
                i = int(np.argmax(both))
            if both[i] <= 1.0:
                break
            if i < nt:
                self.direction[i] = -math.copysign(1.0, lam[i])
            else:
                self._leave(i - nt)
            self._set_directions()
        self._released[:] = False
        for j in np.flatnonzero(stick | (was != self.direction)):
            k = int(j)
            if stick[k]:
                kind = "stick" if self.direction[k] == 0.0 else "reverse"
            elif was[k] == 0.0 and self.direction[k] != 0.0:
                kind = "breakaway"
            else:
                continue
            self.events.append(FrictionEvent(t, self.labels[k], kind))

    def _leave(self, c: int) -> None:
        """Constraint ``c`` releases: its joint slips away from the stop if it has friction."""
        self.resting[c] = False
        if self._slot[c] >= 0:
            self.direction[self._slot[c]] = -self.stops.sides.sides[c]

    def sync(self, x: FloatArray, w: FloatArray, t: float) -> None:
        """:meth:`StickSlip.sync`, and the resting joints checked against the state."""
        if self._started and self.resting.any():
            s = self.stops.sides
            on = (x[s.joints] == s.limits) & (x[self._vel] == 0.0)
            if np.any(self.resting & ~on):
                self.resting &= on
                self._set_directions()
        super().sync(x, w, t)

    def checkpoint(self) -> Any:
        """The modes, the length of the event log, the resting joints and the length of the
        impact log."""
        return (*super().checkpoint(), self.resting.copy(), len(self.stops.impacts))

    def restore(self, saved: Any) -> None:
        """Return to a :meth:`checkpoint`, forgetting the events and impacts since."""
        self.resting = saved[2].copy()
        super().restore(saved)
        del self.stops.impacts[saved[3] :]

    # -- events ---------------------------------------------------------------------------
    def step(self, x: FloatArray, w: FloatArray, t: float, h: float, integrate: Any) -> FloatArray:
        """:meth:`StickSlip.step`, with a start beyond a limit (or at it, moving in) first put
        on it by the impact law."""
        x = np.asarray(x, dtype=float)
        if self.stops.at_a_limit(x[: self._n]) and self._entering(x).any():
            x = x.copy()
            self._impact(x, w, t)
        return super().step(x, w, t, h, integrate)

    def _entering(self, x: FloatArray) -> np.ndarray:
        """The free constraints beyond their limit, or at it and moving into it."""
        s = self.stops.sides
        gaps = self.stops.gaps(x[: self._n])
        into = (gaps >= -self.stops.tolerance) & (s.sides * x[self._vel] > 0.0)
        return np.asarray(((gaps > 0.0) | into) & ~self.resting)

    def _impact(self, x: FloatArray, w: FloatArray, t: float) -> None:
        """The impact at ``x`` (in place), then the friction directions from the velocities
        after it and the modes made consistent."""
        self._memo = None
        self.stops.impact(x)
        nj = self._nj
        v = x[self.velocity_indices[:nj]]
        d = self.direction[:nj]
        moving = v != 0.0
        broke = (d == 0.0) & moving
        d[moving] = np.sign(v[moving])
        for i in np.flatnonzero(broke):
            self.events.append(FrictionEvent(t, self.labels[int(i)], "breakaway"))
        came_to_rest = np.zeros(len(self.direction), dtype=bool)
        came_to_rest[:nj] = (d != 0.0) & ~moving
        self._set_directions()
        self.settle(x, w, t, came_to_rest)

    def _references(self, x: FloatArray, w: FloatArray) -> FloatArray:
        v_ref = super()._references(x, w)
        s, nt = self.stops.sides, len(self.direction)
        gaps = self.stops.gaps(x[: self._n])
        at = (gaps >= -self.stops.tolerance) & ~self.resting
        approach = s.sides * x[self._vel]
        lam0 = self.evaluate(x, w)[1][nt:] if self.resting.any() else np.zeros(self._c)
        scale = np.maximum(self._fs, np.abs(lam0))
        self._ref = (at & (approach < 0.0), at & (approach == 0.0), -approach, scale)
        return v_ref

    def _events_at(self, x: FloatArray, w: FloatArray, ref: Any, tau: float) -> FloatArray:
        nt = len(self.direction)
        lam = self.evaluate(x, w)[1] if self._any_stuck else np.zeros(self._slots)
        g = self.event_values(x, lam[:nt], ref)
        leaving, released, speed, scale = self._ref
        s = self.stops.sides
        gs = s.sides * (s.limits - x[s.joints])  # free: the gap, positive inside
        if leaving.any():  # after a bounce: the mean speed away over the speed away at start
            gs[leaving] = gs[leaving] / (tau * speed[leaving]) if tau > 0.0 else 1.0
        gs[released] = math.inf
        if self.resting.any():
            with np.errstate(divide="ignore", invalid="ignore"):
                hold = (self._fs - s.sides * lam[nt:]) / np.where(scale > 0.0, scale, 1.0)
            gs = np.where(self.resting, hold, gs)
        return np.concatenate((g, gs))

    def _transition(self, x: FloatArray, w: FloatArray, t: float, hit: np.ndarray) -> None:
        nt = len(self.direction)
        stop = hit[nt:]
        if not stop.any():
            super()._transition(x, w, t, hit[:nt])
            return
        leave = stop & self.resting
        for c in np.flatnonzero(leave):
            self._leave(int(c))
            self._released[c] = True
        arrive = stop & ~leave
        if arrive.any():
            self.stops.snap(x, arrive)
            self._impact(x, w, t)  # the friction events of the step restart from here
            return
        self._set_directions()
        super()._transition(x, w, t, hit[:nt])

    def _finish(self, x0: FloatArray, x_end: FloatArray, w: FloatArray, t: float) -> FloatArray:
        """:meth:`StickSlip._finish`, with a joint that ended the step beyond its limit (one
        released at it, or a step that ran out of events) put on it by the impact law."""
        if self.stops.at_a_limit(x_end[: self._n]) and self._entering(x_end).any():
            x_end = np.array(x_end)
            self._impact(x_end, w, t)
        return super()._finish(x0, x_end, w, t)
