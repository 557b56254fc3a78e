"""Cartesian compliance control of elastic-joint arms (Zollo et al. 2005, eqs. 6, 7, 26).

``u = Jᵀ(θ̃) K_P (x_d − x(θ̃)) − K_D θ̇ + g_c`` with the gravity-biased motor position
θ̃ = θ − K⁻¹g(q_d) (eq. 7), the direct kinematics x(·) and the analytic (roll-pitch-yaw)
Jacobian J(·) of the task components evaluated at θ̃ (the arm's, with the rate map
:func:`elastic_pin.arm.rpy_rate_map`), and the gravity compensation g_c of a
:class:`~elastic_pin.control.gravity.GravityCompensation`:

- ``gravity="constant"``: g(q_d), eq. 6 (constant compensation at the desired configuration);
- ``gravity="online"``: g(θ̃), eq. 26 (on-line compensation at the gravity-biased position);
- ``gravity="static"``: g(q̄(θ)) at the static link-position estimate, the solution of
  q̄ + K⁻¹g(q̄) = θ (beyond the paper, after Ott, Albu-Schäffer et al.), for comparison.

Only motor positions and velocities are used. The task may be any m ≤ 6 pose components; x_d
may be constant or a function of time (q_d is then the inverse kinematics of x_d at the end
time, as the paper takes q_d = q_d(T)). Coupled (cable-driven) robots are handled in joint
coordinates θ_j = Cθ with u = Cᵀτ_j.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from elastic_pin._validation import FloatArray, as_vector, real_number
from elastic_pin.arm import rpy_rate_map
from elastic_pin.errors import InvalidArgument
from elastic_pin.models.base import Measurement
from elastic_pin.models.elastic_joint import ElasticJointRobot

from ._common import check_robot, gain_matrix, read_only, wrap_angle
from .batch import batched_call
from .gravity import GravityCompensatedLaw, check_gravity_mode
from .ik import check_task, solve_ik

__all__ = ["CartesianCompliance", "PoseReference"]

#: A target pose x_d in [m] and [rad], shape ``(m,)``, or a function of time [s] giving it
#: (a :class:`~elastic_pin.control.QuinticLine` is one).
PoseReference = ArrayLike | Callable[[float], ArrayLike]


def _is_diagonal(A: FloatArray) -> bool:
    return bool(np.array_equal(A, np.diag(np.diag(A))))


class CartesianCompliance(GravityCompensatedLaw):
    """Zollo's Cartesian PD with gravity compensation, using motor measurements only.

    Args:
        robot: The elastic-joint robot the law is designed for.
        x_d: Desired task components of the tool pose, shape ``(m,)`` in [m] and [rad], or a
            function ``x_d(t)``.
        K_P: Task stiffness, ``(m,)`` diagonal or ``(m, m)`` SPD, in [N/m] and [N·m/rad].
        K_D: Motor damping gain, ``(n,)`` or ``(n, n)``, in [N·m·s/rad].
        q_d: The configuration with x(q_d) = x_d (at the end time for a path); default: by
            inverse kinematics from ``q_guess``.
        gravity: ``"constant"`` (eq. 6), ``"online"`` (eq. 26) or ``"static"`` (g(q̄(θ))).
        task: Pose components controlled; default all six for n ≥ 6, the moved position
            components otherwise (x and z for the planar ``two_link``).
        q_guess: Start of the inverse kinematics for q_d (default: the arm's neutral).
        t_end: For a path x_d(t), the time whose pose defines q_d (default: 0 for constant).

    Attributes:
        robot: The robot.
        task: The controlled pose components (indices into ``[x, y, z, roll, pitch, yaw]``).
        gravity: The gravity compensation mode, ``"constant"``, ``"online"`` or ``"static"``.
        t_end: Time from which x_d(t) is the constant pose x(q_d) [s] (0 for a constant x_d).
        compensation: The :class:`~elastic_pin.control.gravity.GravityCompensation` in use.
    """

    def __init__(
        self,
        robot: ElasticJointRobot,
        x_d: PoseReference,
        K_P: ArrayLike,
        K_D: ArrayLike,
        q_d: ArrayLike | None = None,
        gravity: str = "online",
        *,
        task: Sequence[int] | None = None,
        q_guess: ArrayLike | None = None,
        t_end: float | None = None,
    ) -> None:
        self.robot = check_robot(robot)
        arm = robot.arm
        n = robot.n
        self.task = check_task(task, arm)
        m = len(self.task)
        check_gravity_mode(gravity)  # before the inverse kinematics, which may be slow
        KP, KD = gain_matrix("K_P", K_P, m), gain_matrix("K_D", K_D, n)
        if callable(x_d):
            self._x_d_fun: Callable[[float], ArrayLike] | None = x_d
            if t_end is None:
                raise InvalidArgument("`t_end` is needed when `x_d` is a function of time")
            x_final = read_only(as_vector("x_d(t_end)", x_d(t_end), m))
            self._x_d_const = x_final
        else:
            self._x_d_fun = None
            self._x_d_const = read_only(as_vector("x_d", x_d, m))
            x_final = self._x_d_const
        if q_d is None:
            start = np.zeros(n) if q_guess is None else as_vector("q_guess", q_guess, n)
            q_d = solve_ik(arm, x_final, start, task=self.task).q
        self.t_end = 0.0 if t_end is None else real_number("t_end", t_end)
        GravityCompensatedLaw.__init__(self, robot, as_vector("q_d", q_d, n), gravity, KP, KD)
        self._torque_g = self.compensation.torque
        self._bias = self.compensation.bias  # K⁻¹g(q_d) of eq. 7
        self._model = arm.model
        self._data = arm.model.createData()  # the controller's own workspace
        self._frame = arm.tool_frame_id
        self._nv = arm.nv
        self._C = robot.coupling
        self._rows = list(self.task)
        self._angle_rows = [k for k, i in enumerate(self.task) if i >= 3]
        self._needs_rpy = bool(self._angle_rows)
        # The law in 6-D form: K_P embedded on the task rows (zero elsewhere), x_d likewise.
        S = np.zeros((m, 6))
        S[np.arange(m), self._rows] = 1.0
        self._KP6 = S.T @ self.K_P @ S
        self._x_d6 = S.T @ self._x_d_const
        # Diagonal gains act elementwise (cheaper than a matrix product in the hot path).
        self._kp6 = np.diag(self._KP6).copy() if _is_diagonal(self._KP6) else None
        self._kd = np.diag(self.K_D).copy() if _is_diagonal(self.K_D) else None
        self._KP3 = np.ascontiguousarray(self._KP6[:3, :3])
        self._pose = np.empty(6)  # work buffer of [p, rpy] at θ̃
        self._batches: dict[int, Any] = {}  # ControllerBatch([self] * B) by B
        # On-line compensation g(θ̃) called directly in the law's own workspace (the call of
        # GravityCompensation.torque, without its dispatch).
        self._online = self.compensation.mode == "online"
        self._g_const = self.compensation.target_gravity if gravity == "constant" else None
        if not self._needs_rpy and any(i >= 3 for i in self.task):  # pragma: no cover
            raise AssertionError("task rows and angle rows disagree")

    # -- references ----------------------------------------------------------------------------
    def target(self, t: float) -> FloatArray:
        """Desired task components at time t, shape ``(m,)``."""
        if self._x_d_fun is None:
            return self._x_d_const
        return np.asarray(self._x_d_fun(t), dtype=float)

    def target_pose(self, t: float) -> FloatArray:
        """Full desired tool pose at time t, shape ``(6,)`` (for viewers): the task components
        of x_d(t), the other components as the tool has them at q_d."""
        pose = self.robot.arm.tool_pose(self.q_d)
        pose[self._rows] = self.target(t)
        return pose

    @property
    def x_d(self) -> FloatArray:
        """The final (or constant) desired task components, shape ``(m,)``."""
        return self._x_d_const

    # -- the law ---------------------------------------------------------------------------------
    def task_pose(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Task components of x(q) and their analytic Jacobian, ``(m,)`` and ``(m, n)``.

        Raises:
            InvalidArgument: The task has angles and q puts the tool at pitch = ±π/2.
        """
        arm = self.robot.arm
        if self._needs_rpy:
            kin = arm.tool_kinematics(q)
            return kin.pose[self._rows], kin.analytic_jacobian[self._rows]
        # Position components only: no roll-pitch-yaw angles, hence no singularity.
        J = arm.geometric_jacobian(q)
        return arm.tool_placement(q).translation[self._rows], J[self._rows]

    def task_error(self, t: float, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """e = x_d(t) − x(q) with wrapped angles, and the task Jacobian at q."""
        x, J = self.task_pose(q)
        e = self.target(t) - x
        if self._angle_rows:
            e[self._angle_rows] = wrap_angle(e[self._angle_rows])
        return e, J

    def __call__(self, t: float, m: Measurement) -> FloatArray:
        """Motor torques u in [N·m], shape ``(n,)`` (eqs. 6 / 26); ``(B, n)`` when batched.

        A measurement whose arrays have a leading batch axis (``theta`` of shape ``(B, n)``)
        is served by ``ControllerBatch([self] * B)``: every row with this law's gains and
        target.

        Raises:
            InvalidArgument: No motor velocities; the tool at pitch ±π/2 with angles in the
                task; or a batched measurement with ``gravity="static"`` (its warm start is
                per run: use a :class:`~elastic_pin.control.ControllerBatch` of one law per
                run).
        """
        if getattr(m.theta, "ndim", 1) == 2:
            return batched_call(self, t, m, self._batches)
        if m.dtheta is None:
            raise InvalidArgument("this law needs motor velocities: the measurement has none")
        C = self._C
        theta_j = m.theta if C is None else C.dot(m.theta)
        dtheta_j = m.dtheta if C is None else C.dot(m.dtheta)
        theta_tilde = theta_j - self._bias
        model, data, frame = self._model, self._data, self._frame
        # One kinematics pass at θ̃: joint placements, tool placement and Jacobian. The small
        # products use ndarray.dot (the same BLAS call as ``@``, with less call overhead).
        J = pin.computeFrameJacobian(model, data, theta_tilde, frame, pin.LOCAL_WORLD_ALIGNED)
        oMf = data.oMf[frame]
        target = self._x_d6 if self._x_d_fun is None else self._target6(t)
        if self._needs_rpy:
            rpy = pin.rpy.matrixToRpy(oMf.rotation)
            pose = self._pose
            pose[:3] = oMf.translation
            pose[3:] = rpy
            e = target - pose
            er, ep, ey = e[3], e[4], e[5]
            if abs(er) > np.pi or abs(ep) > np.pi or abs(ey) > np.pi:  # rarely: wrap angles
                e[3:] = (e[3:] + np.pi) % (2.0 * np.pi) - np.pi
            f = self._kp6 * e if self._kp6 is not None else self._KP6.dot(e)
            # Jᵀ_A f with J_A = [J_v; E⁻¹J_ω]: the orientation part maps through E⁻ᵀ.
            f[3:] = rpy_rate_map(rpy).T.dot(f[3:])
        else:
            f = self._KP3.dot(target[:3] - oMf.translation)
            J = J[:3]
        tau = f.dot(J)
        tau -= self._kd * dtheta_j if self._kd is not None else self._K_D.dot(dtheta_j)
        if self._online:
            tau += pin.computeGeneralizedGravity(model, data, theta_tilde)
        elif self._g_const is not None:
            tau += self._g_const
        else:
            tau += self._torque_g(theta_j, theta_tilde)
        return tau if C is None else C.T.dot(tau)

    def _target6(self, t: float) -> FloatArray:
        if self._x_d_fun is None:
            return self._x_d6
        x6 = np.zeros(6)
        x6[self._rows] = self._x_d_fun(t)
        return x6

    def __repr__(self) -> str:
        return (
            f"CartesianCompliance(gravity={self.gravity!r}, task={self.task}, "
            f"K_P={np.diag(self.K_P)})"
        )
