"""Gravity compensation of the regulation laws (Zollo et al. 2005, eqs. 6, 7, 26).

Both :class:`~elastic_pin.control.CartesianCompliance` and
:class:`~elastic_pin.control.JointPD` act at the gravity-biased motor position of eq. 7,
θ̃ = θ_j − K⁻¹g(q_d) (θ_j = Cθ the motor positions in joint coordinates), whose rest value is
θ_d = q_d + K⁻¹g(q_d) (eqs. 11, 30), and add a gravity torque g_c chosen by one
:class:`GravityCompensation`:

- ``"constant"``: g(q_d), eq. 6 (Tomei's constant compensation at the desired configuration);
- ``"online"``: g(θ̃), eq. 26 (De Luca, Siciliano and Zollo's on-line compensation);
- ``"static"``: g(q̄(θ)) at the static link-position estimate, the solution of
  q̄ + K⁻¹g(q̄) = θ_j (beyond the paper, after Ott, Albu-Schäffer et al. 2004), solved by the
  warm-started fixed point of :class:`StaticLinkEstimate`.

One :class:`GravityCompensation` gives g_c for one motor reading or for a batch of B
(``(B, n)``: the on-line g(θ̃) of all rows by one ``pin.rneaInParallel`` per robot model), and
:meth:`GravityCompensation.stack` makes one of B members' compensations, each row with its own
target and mode. :class:`GravityCompensatedLaw` is the base of both laws: it holds their
compensation and the quantities of eqs. 7 and 11 derived from it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from elastic_pin._validation import FloatArray, as_vector, count, positive_scalar
from elastic_pin.errors import ElasticPinError, InvalidArgument
from elastic_pin.models.elastic_joint import ElasticJointRobot

from ._common import read_only
from .batching import batch_threads, member_error

__all__ = [
    "GRAVITY_MODES",
    "HAS_PARALLEL_RNEA",
    "GravityCompensatedLaw",
    "GravityCompensation",
    "StaticLinkEstimate",
    "check_gravity_mode",
]

#: Whether this Pinocchio has ``rneaInParallel`` and ``ModelPool`` (else g(θ̃) loops).
HAS_PARALLEL_RNEA = hasattr(pin, "rneaInParallel") and hasattr(pin, "ModelPool")
# A gravity pass takes about a microsecond: a thread must have this many to be worth starting.
_ROWS_PER_THREAD = 64

#: The gravity compensation modes of :class:`GravityCompensation`.
GRAVITY_MODES = ("constant", "online", "static")


def check_gravity_mode(gravity: str) -> str:
    """``gravity`` if it is one of :data:`GRAVITY_MODES`, else :class:`InvalidArgument`."""
    if gravity not in GRAVITY_MODES:
        raise InvalidArgument(f"`gravity` must be one of {GRAVITY_MODES}, got {gravity!r}")
    return gravity


class StaticLinkEstimate:
    """q̄(θ): the link position at rest for motor positions θ_j, by warm-started fixed point.

    The iteration q̄ ← θ_j − K⁻¹g(q̄) contracts when min K > α (Zollo eq. 3); started from the
    previous sample's solution it converges in a few steps (Ott, Albu-Schäffer et al. 2004).

    Args:
        robot: The elastic-joint robot (its arm and joint stiffness K).
        tol: Stop when an iteration moves q̄ by less than this (max-norm) in [rad].
        max_iter: Iteration limit.
    """

    def __init__(self, robot: ElasticJointRobot, tol: float = 1e-10, max_iter: int = 50) -> None:
        self._kinv = 1.0 / robot.joint_stiffness
        self._tol = positive_scalar("tol", tol)
        self._max_iter = count("max_iter", max_iter, minimum=1)
        self._last: FloatArray | None = None

    def __call__(
        self, theta_joint: FloatArray, gravity: Callable[[FloatArray], FloatArray]
    ) -> FloatArray:
        """Solve with ``gravity(q) -> g(q)`` supplied by the caller (its own pin.Data).

        Raises:
            ElasticPinError: No convergence (joint stiffness below the gravity bound α).
        """
        q = theta_joint.copy() if self._last is None else self._last
        for _ in range(self._max_iter):
            q_next = theta_joint - self._kinv * gravity(q)
            if float(np.max(np.abs(q_next - q))) < self._tol:
                self._last = q_next
                return q_next
            q = q_next
        raise ElasticPinError(
            f"static link estimate q̄(θ) did not converge for θ = {theta_joint}: the joint "
            "stiffness may be below the gravity bound α (Zollo eq. 3)"
        )

    def reset(self) -> None:
        """Forget the warm start (the next solve starts from θ_j)."""
        self._last = None


class GravityCompensation:
    """The gravity torque g_c of a regulation law and its gravity-biased motor position.

    One object per law (it holds its own ``pin.Data`` and, in ``"static"`` mode, the warm
    start of the link estimate): ``torque(θ_j, θ̃)`` is g(q_d), g(θ̃) or g(q̄(θ_j)), for one
    reading ``(n,)`` or, in the constant and on-line modes, for B at once ``(B, n)``. A stack
    of B compensations (:meth:`stack`) gives each row its own.

    Args:
        robot: The elastic-joint robot.
        q_d: Desired link configuration in [rad], shape ``(n,)``.
        mode: ``"constant"`` (eq. 6), ``"online"`` (eq. 26) or ``"static"`` (g(q̄(θ))).

    Attributes:
        mode: The mode (``"mixed"`` for a stack of several modes).
        q_d: The desired configuration, shape ``(n,)`` (a read-only copy; ``(B, n)`` for a
            stack).
        target_gravity: g(q_d) in [N·m], shape ``(n,)`` (``(B, n)``), read-only.
        bias: K⁻¹g(q_d) in [rad], shape ``(n,)`` (``(B, n)``), read-only: θ̃ = θ_j − bias
            (eq. 7).
        theta_d: θ_d = q_d + K⁻¹g(q_d) in [rad], the rest motor position in joint
            coordinates (eqs. 11, 30), shape ``(n,)`` (``(B, n)``), read-only.
        model: The arm's ``pin.Model``.
        members: The compensations of a stack, or ``None`` for one compensation.
    """

    members: tuple[GravityCompensation, ...] | None = None

    def __init__(self, robot: ElasticJointRobot, q_d: ArrayLike, mode: str = "online") -> None:
        self.mode = check_gravity_mode(mode)
        self.q_d = read_only(as_vector("q_d", q_d, robot.n))
        self.model = robot.arm.model
        self._data = robot.arm.model.createData()  # this object's own workspace
        self.target_gravity: FloatArray = read_only(self._gravity(self.q_d))
        self.bias: FloatArray = read_only(self.target_gravity / robot.joint_stiffness)
        self.theta_d: FloatArray = read_only(self.q_d + self.bias)
        self._static = StaticLinkEstimate(robot) if self.mode == "static" else None
        self._threads: int | None = None
        self._pool: Any = None  # a pin.ModelPool for batched on-line calls, made on first use
        self._groups: list[tuple[FloatArray, pin.Model, Any]] = []
        self._static_rows: list[int] = []

    @classmethod
    def stack(
        cls, compensations: Sequence[GravityCompensation], threads: int | None = None
    ) -> GravityCompensation:
        """B compensations as one whose row i is member i's: ``torque`` takes ``(B, n)``.

        Rows in ``"constant"`` mode get g(q_d) (eq. 6); rows in ``"online"`` mode g(θ̃) (eq.
        26), for each robot model one ``pin.rneaInParallel(threads, pool, Θ̃, 0, 0, out)`` over
        its rows (at most one thread per 64 rows; RNEA with zero velocity and acceleration is
        g, equal to ``pin.computeGeneralizedGravity`` to the bit on the bundled arms); rows in
        ``"static"`` mode call their member (its warm start is per member).

        Args:
            compensations: The members' compensations (robots with the same n).
            threads: Threads of ``pin.rneaInParallel``; ``None``: ``ELASTIC_PIN_THREADS`` or
                ``os.cpu_count()``.
        """
        comps = tuple(compensations)
        new = object.__new__(cls)
        modes = {c.mode for c in comps}
        new.mode = modes.pop() if len(modes) == 1 else "mixed"
        new.members = comps
        new.model = comps[0].model
        new._data = None
        for name in ("q_d", "target_gravity", "bias", "theta_d"):
            setattr(new, name, read_only(np.array([getattr(c, name) for c in comps])))
        new._static = None
        new._threads = batch_threads(threads)
        new._pool = None
        new._static_rows = [i for i, c in enumerate(comps) if c.mode == "static"]
        groups: dict[int, list[int]] = {}
        for i, c in enumerate(comps):
            if c.mode == "online":
                groups.setdefault(id(c.model), []).append(i)
        new._groups = []
        for rows in groups.values():
            model = comps[rows[0]].model
            use_pool = HAS_PARALLEL_RNEA and len(rows) > 1
            worker = pin.ModelPool(model, new._threads) if use_pool else model.createData()
            new._groups.append((np.array(rows), model, worker))
        return new

    @property
    def stateless(self) -> bool:
        """Whether g_c depends on the reading alone (no warm start kept between calls)."""
        return self.mode in ("constant", "online")

    def gravity_biased_motor_position(self, theta_joint: FloatArray) -> FloatArray:
        """θ̃ = θ_j − K⁻¹g(q_d) of eq. 7 in [rad], shape ``(n,)`` (or ``(B, n)``)."""
        return theta_joint - self.bias

    def torque(self, theta_joint: FloatArray, theta_tilde: FloatArray) -> FloatArray:
        """g_c in [N·m] from θ_j and θ̃ = θ_j − K⁻¹g(q_d), shape ``(n,)`` or ``(B, n)``.

        In ``"constant"`` mode this is :attr:`target_gravity` itself (not a copy; it
        broadcasts over the rows of a batch).

        Raises:
            InvalidArgument: A batch of readings in ``"static"`` mode (one warm start cannot
                serve several runs: stack one compensation per run).
        """
        if self.mode == "constant":
            return self.target_gravity
        if theta_tilde.ndim == 1:
            if self.mode == "online":
                return pin.computeGeneralizedGravity(self.model, self._data, theta_tilde)
            assert self._static is not None
            q_bar = self._static(theta_joint, self._gravity)
            return pin.computeGeneralizedGravity(self.model, self._data, q_bar)
        if self.members is None:
            if self.mode == "static":
                raise InvalidArgument(
                    "gravity='static' keeps a warm start per run and cannot take a batched "
                    "measurement: build control.ControllerBatch with one law per run"
                )
            every = np.arange(theta_tilde.shape[0])
            return self._online(theta_tilde, every, self.model, self._worker(every.size))
        g = np.array(self.target_gravity)
        for rows, model, worker in self._groups:
            g[rows] = self._online(theta_tilde[rows], rows, model, worker)
        for i in self._static_rows:
            try:
                g[i] = self.members[i].torque(theta_joint[i], theta_tilde[i])
            except Exception as exc:
                raise member_error(i, exc) from exc
        return g

    def _worker(self, rows: int) -> Any:
        """This compensation's pool (or its own pin.Data for one row or no parallel binding)."""
        if rows == 1 or not HAS_PARALLEL_RNEA:
            return self._data
        if self._pool is None:
            self._threads = batch_threads(None)
            self._pool = pin.ModelPool(self.model, self._threads)
        return self._pool

    def _online(self, theta_tilde: FloatArray, rows: Any, model: pin.Model, worker: Any) -> Any:
        """g(θ̃) of the rows of ``theta_tilde`` ``(R, n)``: a new ``(R, n)`` array."""
        if isinstance(worker, pin.Data):  # one row, or no parallel binding: loop
            return np.array([pin.computeGeneralizedGravity(model, worker, q) for q in theta_tilde])
        Q = np.asfortranarray(theta_tilde.T)  # (n, R) columns
        zero = np.zeros_like(Q)
        out = np.zeros_like(Q)
        threads = max(1, min(self._threads or 1, len(rows) // _ROWS_PER_THREAD))
        pin.rneaInParallel(threads, worker, Q, zero, zero, out)
        return out.T

    def reset(self) -> None:
        """Forget the warm start of the static link estimate (before a new run); a stack
        resets its members."""
        if self._static is not None:
            self._static.reset()
        for c in self.members or ():
            c.reset()

    def _gravity(self, q: FloatArray) -> FloatArray:
        return np.array(pin.computeGeneralizedGravity(self.model, self._data, q))

    def __repr__(self) -> str:
        if self.members is not None:
            return f"GravityCompensation.stack({len(self.members)} members, mode={self.mode!r})"
        return f"GravityCompensation(mode={self.mode!r}, q_d={self.q_d})"


class GravityCompensatedLaw:
    """Base of the regulation laws that act at θ̃ with a :class:`GravityCompensation`.

    A subclass calls ``GravityCompensatedLaw.__init__(self, robot, q_d, gravity, K_P, K_D)``
    once it knows q_d and has checked its gains, and gets the gravity mode, g(q_d), θ_d, θ̃ of
    eq. 7, g_c and ``reset()``. The gains and q_d are read-only from then on (properties of
    read-only arrays): the law and every :class:`~elastic_pin.control.ControllerBatch` built
    from it precompute from them. :meth:`stacked` builds the law of B members (each array
    with a leading member axis) that a subclass's ``stack`` completes.

    Args:
        robot: The elastic-joint robot.
        q_d: Desired link configuration in [rad], shape ``(n,)``.
        gravity: ``"constant"``, ``"online"`` or ``"static"``.
        K_P: The checked proportional gain matrix (the law's own copy; it becomes read-only).
        K_D: The checked derivative gain matrix (likewise).

    Attributes:
        robot: The robot.
        compensation: The :class:`GravityCompensation` in use.
    """

    robot: ElasticJointRobot

    def __init__(
        self,
        robot: ElasticJointRobot,
        q_d: ArrayLike,
        gravity: str,
        K_P: FloatArray,
        K_D: FloatArray,
    ) -> None:
        self.compensation = GravityCompensation(robot, q_d, gravity)
        self._q_d = self.compensation.q_d
        self._K_P = read_only(K_P)
        self._K_D = read_only(K_D)

    @staticmethod
    def stackable(members: Sequence[GravityCompensatedLaw]) -> bool:
        """Whether the members' robots allow one stacked law: the same n, and either all
        coupled (cable-driven) or none."""
        if len({law.robot.n for law in members}) != 1:
            return False
        coupled = [law.robot.coupling is not None for law in members]
        return all(coupled) or not any(coupled)

    @classmethod
    def stacked(
        cls, members: Sequence[GravityCompensatedLaw], threads: int | None
    ) -> GravityCompensatedLaw:
        """A new, uninitialised law of ``cls`` holding the members' robot, stacked
        compensation (:meth:`GravityCompensation.stack`) and gains ``(B, ·, ·)``.

        Args:
            members: The laws (robots with the same n).
            threads: Threads of the batched gravity.
        """
        law = object.__new__(cls)
        law.robot = members[0].robot
        law.compensation = GravityCompensation.stack([m.compensation for m in members], threads)
        law._q_d = law.compensation.q_d
        law._K_P = read_only(np.array([m.K_P for m in members]))
        law._K_D = read_only(np.array([m.K_D for m in members]))
        return law

    @property
    def stateless(self) -> bool:
        """Whether the law keeps no state between samples, so that one object serves any
        number of runs at once: every gravity mode but ``"static"`` (its warm start is per
        run; a target x_d(t) is a function of time alone). The simulator reads it through
        :func:`elastic_pin.is_batched`; a subclass that keeps state of its own sets
        ``stateless = False`` (and gets a copy per run)."""
        return self.compensation.stateless

    @property
    def q_d(self) -> FloatArray:
        """The desired link configuration q_d in [rad], shape ``(n,)``, read-only."""
        return self._q_d

    @property
    def K_P(self) -> FloatArray:
        """The proportional gain K_P (read-only), ``(n, n)`` in [N·m/rad] for
        :class:`~elastic_pin.control.JointPD` and ``(m, m)`` on the task components for
        :class:`~elastic_pin.control.CartesianCompliance`."""
        return self._K_P

    @property
    def K_D(self) -> FloatArray:
        """The derivative gain K_D on the motor velocities in [N·m·s/rad], ``(n, n)``,
        read-only."""
        return self._K_D

    @property
    def gravity(self) -> str:
        """The gravity compensation mode, ``"constant"``, ``"online"`` or ``"static"``."""
        return self.compensation.mode

    @property
    def g_d(self) -> FloatArray:
        """g(q_d) in [N·m], shape ``(n,)``: the constant compensation of Zollo eq. 6."""
        return self.compensation.target_gravity

    @property
    def theta_d(self) -> FloatArray:
        """θ_d = q_d + K⁻¹g(q_d) in [rad], joint coordinates (eqs. 11, 30), shape ``(n,)``."""
        return self.compensation.theta_d

    def gravity_biased_motor_position(self, theta_joint: FloatArray) -> FloatArray:
        """θ̃ = θ_j − K⁻¹g(q_d) of eq. 7 in [rad], shape ``(n,)``."""
        return theta_joint - self.compensation.bias

    def gravity_compensation(self, theta_joint: FloatArray, theta_tilde: FloatArray) -> FloatArray:
        """g_c of the chosen mode in [N·m], shape ``(n,)`` (:meth:`GravityCompensation.torque`)."""
        return self.compensation.torque(theta_joint, theta_tilde)

    def reset(self) -> None:
        """Forget the warm start of the static link estimate (before a new run)."""
        self.compensation.reset()


def __getattr__(name: str) -> object:
    if name == "BatchGravity":  # folded into GravityCompensation
        raise AttributeError(
            "`BatchGravity` is gone: `GravityCompensation.stack(compensations, threads)` gives "
            "g_c of B compensations, `.torque(theta_joint, theta_tilde)` with (B, n) arrays",
            name=name,
        )
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}", name=name)
