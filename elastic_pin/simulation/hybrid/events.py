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
located on the step's cubic Hermite interpolant (bisection, to 1e-9 of the step), the step is
cut there and the mode switched, so every RK4 step sees a smooth force. Other environments are
evaluated at every node as they are, without events. For arms whose dynamics are linear but
for M(q) (:meth:`~elastic_pin.models.base.ActuatedRobot.linear_part`) the uniform steps use the
fused stages of :func:`~elastic_pin.simulation.stepping.integrators.fused_maps`; the cut steps use
the plain RK4 loop.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..._validation import FloatArray
from ...environment import ElasticWall, Environment
from ...models.base import ActuatedRobot
from ..stepping.fused import fused_steps
from ..stepping.integrators import fused_maps
from ..stepping.runge_kutta import rk4_steps
from .stops import StopSides, StopTorques

__all__ = ["HybridPass", "PassResult"]

#: Bisection steps that locate an event within a step (θ to 2⁻³⁰ ≈ 1e-9 of it).
BISECTIONS = 30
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
        stops: The joint stops, or ``None``.
        envs: The environments; the :class:`~elastic_pin.environment.ElasticWall` among them
            get events, the others are evaluated at every node.
    """

    def __init__(
        self, robot: ActuatedRobot, stops: StopTorques | None, envs: list[Environment]
    ) -> None:
        self.robot = robot
        self.n = robot.n
        arm = robot.arm
        self._model, self._data, self._fid = arm.model, arm.data, arm.tool_frame_id
        empty = np.zeros(0)
        sides = (
            stops.sides
            if stops is not None
            else StopSides(np.zeros(0, dtype=int), empty, empty, empty, empty)
        )
        self._sides = sides
        self.joints, self.sides, self.limits = sides.joints, sides.sides, sides.limits
        self.k, self.d = sides.stiffness, sides.damping
        self.walls = [e for e in envs if isinstance(e, ElasticWall)]
        self.loose = [e for e in envs if not isinstance(e, ElasticWall)]
        self._ns = len(self.joints)
        self.active = np.zeros(len(self.joints) + len(self.walls), dtype=bool)
        self._fused: dict[int, Callable[..., FloatArray]] = {}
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
    def _stop_values(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """δ and s = k δ + d δ̇ of every stop constraint (:meth:`StopSides.values`)."""
        return self._sides.values(q, v)

    def _tool(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        model, data, fid, n = self._model, self._data, self._fid, self.n
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        Jp = np.array(J).reshape(6, n)[:3]
        return np.array(data.oMf[fid].translation), Jp @ v, Jp

    def _wall_values(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """δ and s = K_e δ − D_e ṗ·n of every wall."""
        if not self.walls:
            return np.zeros(0), np.zeros(0)
        p, pv, _ = self._tool(q, v)
        delta = np.array([w.penetration(p) for w in self.walls])
        s = np.array(
            [
                w.stiffness * d - w.damping * float(pv @ w.normal)
                for w, d in zip(self.walls, delta, strict=True)
            ]
        )
        return delta, s

    def mode_of(self, x: FloatArray) -> None:
        """Set the modes from a state: active where min(δ, s) > 0 (the clamped force acts)."""
        n = self.n
        q, v = x[:n], x[n : 2 * n]
        ds, ss = self._stop_values(q, v)
        dw, sw = self._wall_values(q, v)
        self.active = np.concatenate((np.minimum(ds, ss), np.minimum(dw, sw))) > 0.0

    def triggers(self, x: FloatArray) -> FloatArray:
        """Per constraint, a value that turns positive at its next event."""
        n = self.n
        q, v = x[:n], x[n : 2 * n]
        ds, ss = self._stop_values(q, v)
        if self.walls:
            dw, sw = self._wall_values(q, v)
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
            on_walls = self._active[self._ns :]
            p, pv, Jp = self._tool(q, v)
            f = np.zeros(3)
            for wall, on in zip(self.walls, on_walls, strict=True):
                if on:
                    depth = wall.penetration(p)
                    f += (wall.stiffness * depth - wall.damping * float(pv @ wall.normal)) * (
                        wall.normal
                    )
            for env in self.loose:
                if env.in_contact(p):
                    f += env.force(p, pv)
            if f.any():
                magnitude = float(np.linalg.norm(f))
                contact = Jp.T @ f
                tau = contact if tau is None else tau + contact
        return tau, magnitude

    # -- the steps --------------------------------------------------------------------------
    def _rhs(self, x: FloatArray, w: FloatArray) -> FloatArray:
        n = self.n
        return self.robot.state_derivative(x, w, self.loads(x[:n], x[n : 2 * n])[0])

    def _plain(self, x: FloatArray, w: FloatArray, h: float) -> tuple[FloatArray, FloatArray]:
        """One RK4 step of size h in the current mode: end state and k1."""
        x_end, k1 = rk4_steps(self._rhs, x, w, h)
        return x_end, k1

    def _fused_step(self, h: float) -> Callable[..., FloatArray]:
        """One fused RK4 step of size h with the loads added to each stage's torque."""
        robot, L = self.robot, self._L
        assert L is not None
        n = robot.n
        stage_maps, end = fused_maps(robot, L, h)
        loads = self.loads

        def stage_torque(g: FloatArray) -> FloatArray | None:
            return loads(g[:n], g[n : 2 * n])[0]

        return fused_steps(robot, stage_maps, end, 1, stage_torque)[0]

    def _uniform(self, x: FloatArray, w: FloatArray, h: float, m: int) -> FloatArray:
        if self._L is None:
            return self._plain(x, w, h)[0]
        step = self._fused.get(m)
        if step is None:
            step = self._fused[m] = self._fused_step(h)
        return step(x, w)

    def _hermite(
        self, x0: FloatArray, f0: FloatArray, x1: FloatArray, f1: FloatArray, h: float, th: float
    ) -> FloatArray:
        t2, t3 = th * th, th * th * th
        return (
            (2 * t3 - 3 * t2 + 1) * x0
            + (t3 - 2 * t2 + th) * h * f0
            + (3 * t2 - 2 * t3) * x1
            + (t3 - t2) * h * f1
        )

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
        left = h
        done = np.zeros(self.active.shape, dtype=bool)  # one switch per constraint and step
        for _ in range(MAX_EVENTS):
            start = self.triggers(x)
            cand = (trig > 0.0) & (start <= 0.0) & ~done
            if not cand.any():
                break
            f0 = self._rhs(x, w)
            f1 = self._rhs(x_end, w)
            lo, hi = 0.0, 1.0
            for _ in range(BISECTIONS):
                mid = 0.5 * (lo + hi)
                value = self.triggers(self._hermite(x, f0, x_end, f1, left, mid))
                if (value[cand] > 0.0).any():
                    hi = mid
                else:
                    lo = mid
            firing = cand & (self.triggers(self._hermite(x, f0, x_end, f1, left, hi)) > 0.0)
            if not firing.any():
                firing = cand
            x, _ = self._plain(x, w, hi * left)
            left -= hi * left
            self.active = self.active ^ firing
            done |= firing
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
        if fresh:
            self.mode_of(x)
        n, h = self.n, dt / m
        times: list[float] = []
        forces: list[float] = []
        depth = np.zeros(n)
        touched = np.zeros(n, dtype=bool)
        seen = False

        def keep(y: FloatArray) -> None:
            nonlocal seen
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
