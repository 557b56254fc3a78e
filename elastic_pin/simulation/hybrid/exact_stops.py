"""Exact joint stops: the position limits as unilateral constraints, with impacts and locks.

A joint j with an upper limit (side σ = +1) or a lower one (σ = −1) obeys σ(q_j − limit) ≤ 0.
Each such constraint is *free* or *locked*. Free, it exerts nothing, and the link moves by the
robot's own dynamics until the joint reaches its limit, an event located inside the step.
There an *impact* changes the link velocities by an impulse on the joints at their limits.
Positions do not jump, and the motors keep their velocities, since the finite springs pass no
impulse. With v⁻ the velocity before, the plastic velocity v_p is the least-kinetic-energy
velocity the stops allow, argmin ½(v − v⁻)ᵀM(v − v⁻) subject to σ_c v_{j_c} ≤ 0 for the
constraints at their limits: a linear complementarity problem in the impulses (each pushes or
is zero, each constraint's velocity after is zero or leaves the stop), solved exactly as
non-negative least squares; on the set A of the impulses that push,
v_p = v⁻ − M⁻¹_{:A}(M⁻¹_{AA})⁻¹v⁻_A. The velocity after is v⁺ = v_p + e(v_p − v⁻), with
e ∈ [0, 1] the coefficient of restitution (Poisson's hypothesis: the restitution impulse is e
times the compression impulse). v_p is the M-orthogonal projection of v⁻ onto a cone, so
v_pᵀM(v⁻ − v_p) = 0 and ½v⁺ᵀMv⁺ = ½v_pᵀMv_p + e²·½(v⁻ − v_p)ᵀM(v⁻ − v_p) ≤ ½v⁻ᵀMv⁻: an
impact never adds energy, and it removes (1 − e²) of the kinetic energy of the velocity it
stops. An impact whose approach speed σv⁻ is below ``rest_velocity`` on every hit constraint is
plastic (e = 0); the approach speeds of a bouncing joint fall as eᵏ, so the bouncing ends after
finitely many impacts (no Zeno cascade). After a plastic impact the joint is *locked*: it rests
at its limit, q_j = limit and q̇_j = 0 exactly. The constraint torque λ holds it there while the
other links F move by M_FF q̈_F = b_F, with b = τ − h(q, q̇) the torques on the links besides
inertia and q̈_S = 0 on the locked set S. These are the dynamics of the arm with the locked
joints fixed, whose ABA is the one of Pinocchio's reduced model (a cheaper call than the full
arm's). Then λ_S = (M q̈ + h − τ)_S = −(M⁻¹_SS)⁻¹ a₀_S with a₀ the unconstrained accelerations.
A locked constraint holds while σλ ≤ 0 (it pushes) and releases where σλ turns positive (it
would pull); which of several resting joints lock is the same complementarity problem in their
torques and accelerations. The default is e = 0: the stops of
geared and cable-driven arms are elastomer bumpers that take the impact without a rebound, and
a plastic stop needs no rest velocity.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import scipy.linalg
import scipy.optimize

from ..._validation import FloatArray
from ...errors import InvalidArgument
from ...models.base import ActuatedRobot
from .stops import LOCK_TOLERANCE, JointRange, JointStops

__all__ = ["ExactStops", "Impact", "exact_stops"]


class Impact:
    """One impact at the stops.

    Attributes:
        constraints: The constraints whose impulse acted (indices into the stops' sides).
        energy_before: Kinetic energy of the links before the impact [J].
        energy_after: Kinetic energy of the links after it [J].
        restitution: The coefficient of restitution used (0 for an impact below the rest
            velocity).
    """

    __slots__ = ("constraints", "energy_after", "energy_before", "restitution")

    def __init__(
        self,
        constraints: np.ndarray,
        energy_before: float,
        energy_after: float,
        restitution: float,
    ) -> None:
        self.constraints = constraints
        self.energy_before = energy_before
        self.energy_after = energy_after
        self.restitution = restitution

    def __repr__(self) -> str:
        return (
            f"Impact(constraints={self.constraints.tolist()}, energy_before="
            f"{self.energy_before:.6g}, energy_after={self.energy_after:.6g}, "
            f"restitution={self.restitution:.3g})"
        )


class ExactStops(JointRange):
    """The exact stops of one run (module docstring): constraints, impacts, locked dynamics.

    Args:
        robot: The plant.
        restitution: Coefficient of restitution e ∈ [0, 1].
        rest_velocity: Approach speed below which an impact is plastic [rad/s] (or [m/s]).

    Attributes:
        sides: The constraints, one per finite limit (:class:`~.stops.StopSides`; no
            stiffness or damping).
        restitution: e.
        rest_velocity: The rest velocity.
        impacts: Every impact so far (:class:`Impact`), in time order; the steppers that keep
            them clear it at the start of a run.
    """

    def __init__(self, robot: ActuatedRobot, restitution: float, rest_velocity: float) -> None:
        arm = robot.arm
        super().__init__(arm)
        self.robot = robot
        self._model, self._data = arm.model, arm.data
        self.restitution = float(restitution)
        self.rest_velocity = float(rest_velocity)
        self.sides = self.one_sided(np.zeros(self.n), np.zeros(self.n))
        self._tol = LOCK_TOLERANCE * np.maximum(1.0, np.abs(self.sides.limits))
        scale = self.quick_bounds[3]
        widest = float(self._tol.max()) if self._tol.size else 0.0
        self._margin = widest * (1.0 if scale is None else float(scale.max()))
        self._vel = self.n + self.sides.joints
        self._threshold = self.sides.sides * self.sides.limits - self._tol
        self._reduced: dict[tuple[int, ...], tuple[pin.Model, pin.Data, np.ndarray]] = {}
        self.impacts: list[Impact] = []

    # -- where the constraints are --------------------------------------------------------
    def gaps(self, q: FloatArray) -> FloatArray:
        """σ(q_j − limit) of every constraint: negative inside, positive beyond, ``(c,)``."""
        s = self.sides
        return np.asarray(s.sides * (q[s.joints] - s.limits))

    @property
    def tolerance(self) -> FloatArray:
        """The distance within which each constraint's joint is at its limit, ``(c,)``."""
        return self._tol

    def touching(self, q: FloatArray) -> np.ndarray:
        """Which constraints are at their limit or beyond (within
        :data:`~elastic_pin.simulation.hybrid.stops.LOCK_TOLERANCE`)."""
        return np.asarray(self.gaps(q) >= -self._tol)

    def at_a_limit(self, q: FloatArray) -> bool:
        """Whether any joint is at or beyond a limit: the quick test before a lock's check."""
        lo_max, hi_min, every, scale = self.quick_bounds
        if every:
            scaled = q if scale is None else q * scale
            margin = self.scaled_margin
            if scaled.max() < hi_min - margin and scaled.min() > lo_max + margin:
                return False
        return bool(self.touching(q).any())

    @property
    def scaled_margin(self) -> float:
        """A margin on the scaled positions of :attr:`quick_bounds` beyond which no joint is
        within :data:`~elastic_pin.simulation.hybrid.stops.LOCK_TOLERANCE` of a limit (the
        largest tolerance, scaled)."""
        return self._margin

    def snap(self, x: FloatArray, constraints: np.ndarray) -> None:
        """Put the joints of ``constraints`` exactly on their limits, in place."""
        s = self.sides
        x[s.joints[constraints]] = s.limits[constraints]

    # -- the locked dynamics --------------------------------------------------------------
    def _minv_columns(self, q: FloatArray, joints: list[int]) -> FloatArray:
        """The columns M⁻¹ e_j of ``joints`` (rows of the result, ``(k, n)``), read from the
        upper triangle Pinocchio fills."""
        upper = pin.computeMinverse(self._model, self._data, q)
        return np.array([np.concatenate((upper[: j + 1, j], upper[j, j + 1 :])) for j in joints])

    def _minv(self, q: FloatArray) -> FloatArray:
        Minv = np.array(pin.computeMinverse(self._model, self._data, q))
        return np.triu(Minv) + np.triu(Minv, 1).T  # Pinocchio fills the upper triangle

    def constrained(
        self,
        x: FloatArray,
        w: FloatArray,
        tau_ext: FloatArray | None,
        locked: tuple[int, ...],
    ) -> tuple[FloatArray, FloatArray]:
        """ẋ with the constraints ``locked`` held, and their torques λ [N·m], ``(len(locked),)``.

        Any model kind: the unconstrained ẋ from ``robot.state_derivative`` with its link
        accelerations a₀ replaced by a₀ + M⁻¹_{:S}λ, λ = −(M⁻¹_SS)⁻¹a₀_S, so that q̈_S = 0;
        q̇_S is zeroed too (a locked joint rests).
        """
        n = self.n
        dx = self.robot.state_derivative(x, w, tau_ext)
        if not locked:
            return dx, np.zeros(0)
        a0 = dx[n : 2 * n]
        J = [int(self.sides.joints[c]) for c in locked]
        columns = self._minv_columns(x[:n], J)  # M⁻¹ e_j of each locked joint, (k, n)
        if len(J) == 1:
            lam = np.array([-a0[J[0]] / columns[0, J[0]]])
            a0 += columns[0] * lam[0]
        elif len(J) == 2:  # Cramer's rule on the symmetric 2×2 block (the same solution)
            i, j = J
            a, b, d = columns[0, i], columns[0, j], columns[1, j]
            det = a * d - b * b
            lam = np.array([(b * a0[j] - d * a0[i]) / det, (b * a0[i] - a * a0[j]) / det])
            a0 += lam @ columns
        else:
            lam = -np.linalg.solve(columns[:, J], a0[J])  # M⁻¹_SS is symmetric
            a0 += lam @ columns
        a0[J] = 0.0
        dx[J] = 0.0
        return dx, lam

    def holding(
        self, x: FloatArray, w: FloatArray, tau_ext: FloatArray | None = None
    ) -> tuple[int, ...]:
        """The constraints that lock at state ``x``: of those at their limit and at rest, the
        ones whose stop pushes in the solution of the contact problem, the linear
        complementarity problem of accelerations: λ ≥ 0 into the stops, σq̈ ≤ 0, λ·σq̈ = 0
        (:meth:`complementary`, with the unconstrained accelerations of ``robot``)."""
        n = self.n
        s = self.sides
        at_rest = np.flatnonzero(self.touching(x[:n]) & (x[n + s.joints] == 0.0))
        if at_rest.size == 0:
            return ()
        a0 = self.robot.state_derivative(x, w, tau_ext)[n : 2 * n]
        lam = self.complementary(self._minv(x[:n]), at_rest, a0)
        return tuple(int(c) for c in at_rest[lam > 0.0])

    def complementary(
        self, Minv: FloatArray, constraints: np.ndarray, rates: FloatArray
    ) -> FloatArray:
        """λ ≥ 0 of the linear complementarity problem of the stops ``constraints``: the link
        velocities (or accelerations) ``rates`` changed by the impulses (or torques)
        −Σ σ_c λ_c e_{j_c} give σ_c·rate_c ≤ 0 on each, with λ_c·σ_c·rate_c = 0.

        With A = S M⁻¹ Sᵀ (S the rows σ_c e_{j_c}ᵀ, A positive definite: one constraint per
        joint at a time) and b = S·rates, the problem is the convex one min ½λᵀAλ − bᵀλ over
        λ ≥ 0, solved exactly (in finitely many steps) as non-negative least squares
        ‖Lᵀλ − L⁻¹b‖ with A = LLᵀ (``scipy.optimize.nnls``).
        """
        s = self.sides
        J, sig = s.joints[constraints], s.sides[constraints]
        A = sig[:, None] * Minv[np.ix_(J, J)] * sig[None, :]
        b = sig * rates[J]
        if J.size == 1:
            return np.array([max(0.0, float(b[0]) / float(A[0, 0]))])
        if J.size == 2:  # the problem is unique (A positive definite): the case that holds
            (a00, a01), (_, a11) = A.tolist()
            b0, b1 = b.tolist()
            det = a00 * a11 - a01 * a01
            both = ((a11 * b0 - a01 * b1) / det, (a00 * b1 - a01 * b0) / det)
            if both[0] >= 0.0 and both[1] >= 0.0:
                return np.array(both)
            if b0 > 0.0 and a01 * b0 / a00 - b1 >= 0.0:
                return np.array([b0 / a00, 0.0])
            if b1 > 0.0 and a01 * b1 / a11 - b0 >= 0.0:
                return np.array([0.0, b1 / a11])
            if b0 <= 0.0 and b1 <= 0.0:
                return np.zeros(2)
        L = np.linalg.cholesky(A)
        lam, _ = scipy.optimize.nnls(L.T, scipy.linalg.solve_triangular(L, b, lower=True))
        return np.asarray(lam)

    def pull(
        self, x: FloatArray, w: FloatArray, tau_ext: FloatArray | None, locked: tuple[int, ...]
    ) -> FloatArray:
        """σλ of the locked constraints at ``x``: positive where one would pull (a release)."""
        _, lam = self.constrained(x, w, tau_ext, locked)
        return np.asarray(self.sides.sides[list(locked)] * lam)

    def resting(self, x: FloatArray) -> tuple[int, ...]:
        """The constraints whose joint rests at its limit at ``x`` (at it and at zero velocity):
        the locks the state allows, before their torques are checked (:meth:`holding`)."""
        # σ q ≥ σ limit − tol: at the limit or beyond.
        on = self.sides.sides * x.take(self.sides.joints) >= self._threshold
        if not on.any():
            return ()
        vel = self._vel
        return tuple(c for c in on.nonzero()[0].tolist() if x[vel[c]] == 0.0)

    def locked_arm(self, locked: tuple[int, ...]) -> tuple[pin.Model, pin.Data, np.ndarray]:
        """Pinocchio's model of the arm with the joints of ``locked`` fixed at their limits,
        its data, and the free joints (their velocity indices, increasing), built once per
        locked set."""
        key = tuple(sorted(locked))
        found = self._reduced.get(key)
        if found is None:
            found = self._reduced[key] = self._build_locked_arm(key)
        return found

    def _build_locked_arm(self, locked: tuple[int, ...]) -> tuple[pin.Model, pin.Data, np.ndarray]:
        model = self._model
        s = self.sides
        J = s.joints[list(locked)]
        if len(set(J.tolist())) != len(J):
            raise InvalidArgument(f"a joint cannot be locked at both limits, got {locked!r}")
        q_ref = np.clip(pin.neutral(model), self.lower, self.upper)
        q_ref[J] = s.limits[list(locked)]
        # Arms have one-degree-of-freedom joints (nq = nv): a velocity index names a joint.
        held = set(J.tolist())
        ids = [i for i in range(1, model.njoints) if model.joints[i].idx_v in held]
        reduced = pin.buildReducedModel(model, ids, q_ref)
        return reduced, reduced.createData(), np.setdiff1d(np.arange(self.n), J)

    def settle(
        self,
        x: FloatArray,
        w: FloatArray,
        tau_ext: FloatArray | None,
        onset: np.ndarray | None = None,
    ) -> tuple[int, ...]:
        """The modes at ``x``, in place: the joints of the constraints ``onset`` (located
        onsets) put on their limits, the impact of the joints at a limit moving into it, then
        the constraints that lock (:meth:`holding`, with the input ``w`` and the external
        torques ``tau_ext``)."""
        if onset is not None:
            self.snap(x, onset)
        if not self.at_a_limit(x[: self.n]):
            return ()
        self.impact(x)
        return self.holding(x, w, tau_ext)

    # -- impacts --------------------------------------------------------------------------
    def impact(self, x: FloatArray) -> Impact | None:
        """Resolve an impact at state ``x``, in place: the joints at or beyond their limits are
        put on them and the link velocities jump by the impact law (module docstring), the
        plastic velocity from the contact problem of the velocities (:meth:`complementary`).

        Returns:
            The :class:`Impact`, or ``None`` when no joint at a limit moves into it.
        """
        n = self.n
        s = self.sides
        q, v = x[:n], x[n : 2 * n]
        at = self.touching(q)
        self.snap(x, at)
        approach = s.sides * v[s.joints]
        if not (at & (approach > 0.0)).any():
            return None
        Minv = self._minv(q)
        v_before = v.copy()
        touching = np.flatnonzero(at)
        lam = self.complementary(Minv, touching, v_before)
        pushing = lam > 0.0
        hit = touching[pushing]
        if hit.size == 0:  # rounding: no impulse needed after all
            return None
        J = s.joints[hit]
        v_p = v_before - Minv[:, J] @ (s.sides[hit] * lam[pushing])
        v_p[J] = 0.0  # exactly at rest on the stops the impulse acted on (rounding: ~1e-16)
        e = self.restitution
        if np.max(s.sides[hit] * v_before[s.joints[hit]]) < self.rest_velocity:
            e = 0.0
        v_after = v_p + e * (v_p - v_before)
        if e == 0.0:
            v_after[s.joints[hit]] = 0.0
        v[:] = v_after
        arm = self.robot.arm
        record = Impact(hit, arm.kinetic_energy(q, v_before), arm.kinetic_energy(q, v_after), e)
        self.impacts.append(record)
        return record


def exact_stops(robot: ActuatedRobot, options: JointStops) -> ExactStops:
    """The :class:`ExactStops` of a run of ``robot`` with the stop ``options``."""
    return ExactStops(robot, options.restitution, options.rest_velocity)
