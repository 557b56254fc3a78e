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

:class:`BatchGravity` gives g_c of B compensations at once (for
:class:`~elastic_pin.control.ControllerBatch`): the on-line g(θ̃) of all rows by one
``pin.rneaInParallel`` per robot model.

:class:`GravityCompensatedLaw` is the base of both laws: it holds their compensation and the
quantities of eqs. 7 and 11 derived from it.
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
from .batch import member_error

__all__ = [
    "GRAVITY_MODES",
    "HAS_PARALLEL_RNEA",
    "BatchGravity",
    "GravityCompensatedLaw",
    "GravityCompensation",
    "StaticLinkEstimate",
    "check_gravity_mode",
]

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
    start of the link estimate): ``torque(θ_j, θ̃)`` is g(q_d), g(θ̃) or g(q̄(θ_j)).

    Args:
        robot: The elastic-joint robot.
        q_d: Desired link configuration in [rad], shape ``(n,)``.
        mode: ``"constant"`` (eq. 6), ``"online"`` (eq. 26) or ``"static"`` (g(q̄(θ))).

    Attributes:
        mode: The mode.
        q_d: The desired configuration, shape ``(n,)`` (a read-only copy).
        target_gravity: g(q_d) in [N·m], shape ``(n,)``, read-only.
        bias: K⁻¹g(q_d) in [rad], shape ``(n,)``, read-only: θ̃ = θ_j − bias (eq. 7).
        theta_d: θ_d = q_d + K⁻¹g(q_d) in [rad], the rest motor position in joint
            coordinates (eqs. 11, 30), shape ``(n,)``, read-only.
    """

    def __init__(self, robot: ElasticJointRobot, q_d: ArrayLike, mode: str = "online") -> None:
        self.mode = check_gravity_mode(mode)
        self.q_d = read_only(as_vector("q_d", q_d, robot.n))
        self._model = robot.arm.model
        self._data = robot.arm.model.createData()  # this object's own workspace
        self.target_gravity: FloatArray = read_only(self._gravity(self.q_d))
        self.bias: FloatArray = read_only(self.target_gravity / robot.joint_stiffness)
        self.theta_d: FloatArray = read_only(self.q_d + self.bias)
        self._static = StaticLinkEstimate(robot) if self.mode == "static" else None

    def gravity_biased_motor_position(self, theta_joint: FloatArray) -> FloatArray:
        """θ̃ = θ_j − K⁻¹g(q_d) of eq. 7 in [rad], shape ``(n,)``."""
        return theta_joint - self.bias

    def torque(self, theta_joint: FloatArray, theta_tilde: FloatArray) -> FloatArray:
        """g_c in [N·m], shape ``(n,)``, from θ_j and θ̃ = θ_j − K⁻¹g(q_d).

        In ``"constant"`` mode this is :attr:`target_gravity` itself (not a copy).
        """
        if self.mode == "constant":
            return self.target_gravity
        if self.mode == "online":
            return pin.computeGeneralizedGravity(self._model, self._data, theta_tilde)
        assert self._static is not None
        q_bar = self._static(theta_joint, self._gravity)
        return pin.computeGeneralizedGravity(self._model, self._data, q_bar)

    def reset(self) -> None:
        """Forget the warm start of the static link estimate (before a new run)."""
        if self._static is not None:
            self._static.reset()

    def _gravity(self, q: FloatArray) -> FloatArray:
        return np.array(pin.computeGeneralizedGravity(self._model, self._data, q))

    def __repr__(self) -> str:
        return f"GravityCompensation(mode={self.mode!r}, q_d={self.q_d})"


class GravityCompensatedLaw:
    """Base of the regulation laws that act at θ̃ with a :class:`GravityCompensation`.

    A subclass calls ``GravityCompensatedLaw.__init__(self, robot, q_d, gravity, K_P, K_D)``
    once it knows q_d and has checked its gains, and gets the gravity mode, g(q_d), θ_d, θ̃ of
    eq. 7, g_c and ``reset()``. The gains and q_d are read-only from then on (properties of
    read-only arrays): the law and every :class:`~elastic_pin.control.ControllerBatch` built
    from it precompute from them.

    Args:
        robot: The elastic-joint robot.
        q_d: Desired link configuration in [rad], shape ``(n,)``.
        gravity: ``"constant"``, ``"online"`` or ``"static"``.
        K_P: The checked proportional gain matrix (the law's own copy; it becomes read-only).
        K_D: The checked derivative gain matrix (likewise).

    Attributes:
        compensation: The :class:`GravityCompensation` in use.
    """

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


#: Whether this Pinocchio has ``rneaInParallel`` and ``ModelPool`` (else g(θ̃) loops).
HAS_PARALLEL_RNEA = hasattr(pin, "rneaInParallel") and hasattr(pin, "ModelPool")
# A gravity pass takes about a microsecond: a thread must have this many to be worth starting.
_ROWS_PER_THREAD = 64


class BatchGravity:
    """g_c of B gravity compensations at once, shape ``(B, n)``.

    Rows in ``"constant"`` mode get g(q_d) (eq. 6); rows in ``"online"`` mode g(θ̃) (eq. 26),
    for each robot model one ``pin.rneaInParallel(threads, pool, Θ̃, 0, 0, out)`` over its rows
    (Θ̃ the ``(n, B_model)`` column batch, at most one thread per 64 rows; RNEA with zero
    velocity and acceleration is g, equal to ``pin.computeGeneralizedGravity`` to the bit on
    the bundled arms); rows in ``"static"`` mode call their own compensation (its warm start
    is per member).

    Args:
        compensations: The members' :class:`~elastic_pin.control.GravityCompensation`.
        threads: Threads of ``pin.rneaInParallel``.

    Attributes:
        bias: K⁻¹g(q_d) of every member, shape ``(B, n)`` (θ̃ = θ_j − bias).
    """

    def __init__(self, compensations: Sequence[GravityCompensation], threads: int) -> None:
        self._comps = list(compensations)
        self.bias = np.array([c.bias for c in self._comps])
        self._target = np.array([c.target_gravity for c in self._comps])
        self._static = [i for i, c in enumerate(self._comps) if c.mode == "static"]
        self._threads = threads
        groups: dict[int, list[int]] = {}
        for i, c in enumerate(self._comps):
            if c.mode == "online":
                groups.setdefault(id(c._model), []).append(i)
        self._online: list[tuple[np.ndarray, Any, Any]] = []
        for rows in groups.values():
            model = self._comps[rows[0]]._model
            use_pool = HAS_PARALLEL_RNEA and len(rows) > 1
            worker = pin.ModelPool(model, threads) if use_pool else model.createData()
            self._online.append((np.array(rows), model, worker))

    def __call__(self, theta_joint: FloatArray, theta_tilde: FloatArray) -> FloatArray:
        """g_c in [N·m], shape ``(B, n)`` (a new array), from θ_j and θ̃, both ``(B, n)``."""
        g = self._target.copy()
        for rows, model, worker in self._online:
            if isinstance(worker, pin.Data):  # one row, or no parallel binding: loop
                for i in rows:
                    g[i] = pin.computeGeneralizedGravity(model, worker, theta_tilde[i])
                continue
            Q = np.asfortranarray(theta_tilde[rows].T)  # (n, B_model) columns
            zero = np.zeros_like(Q)
            out = np.zeros_like(Q)
            threads = max(1, min(self._threads, len(rows) // _ROWS_PER_THREAD))
            pin.rneaInParallel(threads, worker, Q, zero, zero, out)
            g[rows] = out.T
        for i in self._static:
            try:
                g[i] = self._comps[i].torque(theta_joint[i], theta_tilde[i])
            except Exception as exc:
                raise member_error(i, exc) from exc
        return g
