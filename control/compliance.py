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
coordinates θ_j = Cθ with u = Cᵀτ_j. One law serves one measurement or a batch of B (every row
with its gains and target); :meth:`CartesianCompliance.stack` makes the law of B members with
their own, the same equations over a member axis.
"""

from __future__ import annotations

import math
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
from .batching import Gain, check_batched, matvec, member_error, vecmat
from .gravity import GravityCompensatedLaw, check_gravity_mode
from .ik import check_task, solve_ik

__all__ = ["CartesianCompliance", "PoseReference"]

#: A target pose x_d in [m] and [rad], shape ``(m,)``, or a function of time [s] giving it
#: (a :class:`~elastic_pin.control.QuinticLine` is one).
PoseReference = ArrayLike | Callable[[float], ArrayLike]

# Looked up once (the single law's step is a few microseconds).
_LOCAL_WORLD_ALIGNED = pin.LOCAL_WORLD_ALIGNED
_PI = math.pi
_frame_jacobian = pin.computeFrameJacobian
_matrix_to_rpy = pin.rpy.matrixToRpy
_subtract = np.subtract
_gravity = pin.computeGeneralizedGravity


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
        self._rows = list(self.task)
        self._angle_rows = [k for k, i in enumerate(self.task) if i >= 3]
        # The law in 6-D form: K_P embedded on the task rows (zero elsewhere), x_d likewise.
        S = np.zeros((m, 6))
        S[np.arange(m), self._rows] = 1.0
        self._prepare(robot.coupling, S.T @ self.K_P @ S, S.T @ self._x_d_const)
        self._model = arm.model
        self._data = arm.model.createData()  # the controller's own workspace
        self._frame = arm.tool_frame_id
        # The tool placement in that workspace: Pinocchio's frame placements are updated in
        # place by each kinematics pass, so the element is looked up once.
        self._tool = self._data.oMf[self._frame]
        # On-line compensation g(θ̃) called directly in the law's own workspace (the call of
        # GravityCompensation.torque, without its dispatch).
        self._online = self.compensation.mode == "online"
        self._g_const = self.compensation.target_gravity if gravity == "constant" else None
        # x_d in 6-D when it is constant (for every row), else None: x_d(t) each sample.
        self._fixed_target: FloatArray | None = self._x_d6 if self._x_d_fun is None else None

    size: int | None = None
    _moving: tuple[tuple[int, CartesianCompliance], ...] = ()
    # A stack's per-member kinematics (each member's model, workspace and tool frame).
    _models: list[pin.Model]
    _datas: list[pin.Data]
    _frames: list[int]
    _tool: pin.SE3

    @classmethod
    def stack(
        cls, members: Sequence[CartesianCompliance], threads: int | None = None
    ) -> CartesianCompliance | None:
        """The law of B members as one: row i of its torques is member i's answer to row i.

        Per member (a loop, Pinocchio has no batched form): ``pin.computeFrameJacobian`` at θ̃
        (it runs the forward kinematics), for a task with angles ``pin.rpy.matrixToRpy`` and
        the rate map, and x_d(t) of the members whose target moves. Over the batch: errors,
        angle wrapping, K_P e, E⁻ᵀ, Jᵀf, damping, gravity and coupling.

        Args:
            members: The laws (any mix of gravity modes and targets).
            threads: Threads of the batched on-line gravity.

        Returns:
            The stacked law (of B members), or ``None`` when the members differ in n or
            task components, or some are coupled and some not.
        """
        first = members[0]
        if not cls.stackable(members) or any(
            tuple(law.task) != tuple(first.task) for law in members
        ):
            return None
        couplings = [law.robot.coupling for law in members]
        law = cls.stacked(members, threads)
        assert isinstance(law, cls)
        law.task, law.t_end = first.task, first.t_end
        law._rows, law._angle_rows = first._rows, first._angle_rows
        law._x_d_fun = None
        law._x_d_const = read_only(np.array([c.x_d for c in members]))
        law._prepare(
            None if couplings[0] is None else np.array(couplings),
            np.array([c._KP6 for c in members]),
            np.array([c._x_d6 for c in members]),
        )
        law._moving = tuple((i, c) for i, c in enumerate(members) if c._x_d_fun is not None)
        law._models = [c._model for c in members]
        workspaces: dict[int, Any] = {}  # one pin.Data per distinct model (called in turn)
        law._datas = [workspaces.setdefault(id(md), md.createData()) for md in law._models]
        law._frames = [c._frame for c in members]
        law._model, law._data, law._frame = first._model, law._datas[0], first._frame
        law._tool = law._data.oMf[law._frame]
        law._online, law._g_const = False, None
        law._fixed_target = None if law._moving else law._x_d6
        law.size = len(members)
        return law

    def _prepare(self, C: FloatArray | None, KP6: FloatArray, x_d6: FloatArray) -> None:
        """The law's products from its gains, 6-D target and coupling (one law's, stacked)."""
        self._torque_g = self.compensation.torque
        self._bias = self.compensation.bias  # K⁻¹g(q_d) of eq. 7
        self._n = self.robot.n
        self._C = C
        self._CT: Any = None if C is None else np.swapaxes(C, -1, -2)  # a view, as C.T
        self._needs_rpy = bool(self._angle_rows)
        self._KP6, self._x_d6 = KP6, x_d6
        self._x_d6_parts = (x_d6[..., :3], x_d6[..., 3:])  # views: position, angles
        gain = Gain(KP6)
        self._kp6 = gain.diagonal  # diagonal gains act elementwise (cheaper than a product)
        self._KP3 = np.ascontiguousarray(KP6[..., :3, :3])
        self._kd_diagonal = Gain(self._K_D).diagonal  # None: K_D is not diagonal
        # Work buffer of the single law's error e = x_d − [p, rpy] at θ̃, and its two parts.
        error = np.empty(KP6.shape[:-1])
        self._error = (error, error[..., :3], error[..., 3:])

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
        gets every row with this law's gains and target (a :meth:`stack`: row i with member
        i's).

        Raises:
            InvalidArgument: No motor velocities; the tool at pitch ±π/2 with angles in the
                task; a batched measurement of the wrong shape, or one with
                ``gravity="static"`` (its warm start is per run: use a
                :class:`~elastic_pin.control.ControllerBatch` of one law per run).
        """
        theta = m.theta
        single = self.size is None and getattr(theta, "ndim", 1) == 1
        if not single:
            m = check_batched(m, self.size, self._n, self._n, ("dtheta",))
            theta = m.theta
        elif m.dtheta is None:
            raise InvalidArgument("this law needs motor velocities: the measurement has none")
        C = self._C
        dtheta: FloatArray = m.dtheta  # type: ignore[assignment]  # checked above
        theta_j = theta if C is None else matvec(C, theta)
        dtheta_j = dtheta if C is None else matvec(C, dtheta)
        theta_tilde = theta_j - self._bias
        needs_rpy = self._needs_rpy
        # One kinematics pass at θ̃ per row: joint placements, tool placement and Jacobian;
        # with angles in the task, E⁻ᵀ of the roll-pitch-yaw rates.
        if single:
            J = _frame_jacobian(
                self._model, self._data, theta_tilde, self._frame, _LOCAL_WORLD_ALIGNED
            )
            tool = self._tool
            position = tool.translation
            if needs_rpy:
                rpy = _matrix_to_rpy(tool.rotation)
                EinvT = rpy_rate_map(rpy).T
        else:
            J, pose, Einv = _kinematics(self, theta_tilde)
            EinvT = Einv.transpose(0, 2, 1)  # a view, as E⁻¹.T of each row
        target = self._fixed_target
        if target is None:
            target = _target6(self, t)
            target_p, target_a = target[..., :3], target[..., 3:]
        else:
            target_p, target_a = self._x_d6_parts
        if needs_rpy:
            if single:
                # e = x_d − [p, rpy], written by parts into the law's work buffer (the numbers
                # of `target - pose`; the returned torques never alias it).
                e, e_p, e_a = self._error
                _subtract(target_p, position, out=e_p)
                _subtract(target_a, rpy, out=e_a)
                er, ep, ey = e_a.tolist()
                if abs(er) > _PI or abs(ep) > _PI or abs(ey) > _PI:  # rarely: wrap
                    e_a[...] = (e_a + np.pi) % (2.0 * np.pi) - np.pi
            else:
                e = target - pose
            if not single and np.abs(e[:, 3:]).max() > np.pi:  # rarely: wrap those rows
                wrap = (np.abs(e[:, 3:]) > np.pi).any(axis=1)
                e[wrap, 3:] = (e[wrap, 3:] + np.pi) % (2.0 * np.pi) - np.pi
            if self._kp6 is not None:  # diagonal K_P, in place in the error array
                e *= self._kp6
                f = e
            else:
                f = matvec(self._KP6, e)
            # Jᵀ_A f with J_A = [J_v; E⁻¹J_ω]: the orientation part maps through E⁻ᵀ.
            if single:
                f_a = e_a if f is e else f[3:]
                f_a[...] = EinvT.dot(f_a)
            else:
                f[:, 3:] = matvec(EinvT, f[:, 3:])
        else:
            f = matvec(self._KP3, target_p - (position if single else pose[..., :3]))
            J = J[..., :3, :]
        kd = self._kd_diagonal
        if single:
            tau = f.dot(J)
            tau -= kd * dtheta_j if kd is not None else self._K_D.dot(dtheta_j)
            g_const = self._g_const
            if self._online:
                tau += _gravity(self._model, self._data, theta_tilde)
            elif g_const is not None:
                tau += g_const
            else:
                tau += self._torque_g(theta_j, theta_tilde)
        else:
            tau = vecmat(f, J)
            tau -= kd * dtheta_j if kd is not None else matvec(self._K_D, dtheta_j)
            tau += self._torque_g(theta_j, theta_tilde)
        return tau if C is None else matvec(self._CT, tau)

    def __repr__(self) -> str:
        if self.size is not None:
            return f"CartesianCompliance.stack({self.size} members, task={self.task})"
        return (
            f"CartesianCompliance(gravity={self.gravity!r}, task={self.task}, "
            f"K_P={np.diag(self.K_P)})"
        )


def _kinematics(
    law: CartesianCompliance, theta_tilde: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """J ``(B, 6, n)``, poses ``(B, 6)`` and E⁻¹ ``(B, 3, 3)`` of ``law`` at the rows of θ̃
    (each member's arm for a stack)."""
    B = theta_tilde.shape[0]
    J, pose, Einv = np.empty((B, 6, law._n)), np.empty((B, 6)), np.empty((B, 3, 3))
    stacked = law.size is not None
    model, data, frame = law._model, law._data, law._frame
    lwa, needs_rpy = pin.LOCAL_WORLD_ALIGNED, law._needs_rpy
    for i in range(B):
        if stacked:
            model, data, frame = law._models[i], law._datas[i], law._frames[i]
        J[i] = pin.computeFrameJacobian(model, data, theta_tilde[i], frame, lwa)
        oMf = data.oMf[frame]
        pose[i, :3] = oMf.translation
        if needs_rpy:
            rpy = pin.rpy.matrixToRpy(oMf.rotation)
            pose[i, 3:] = rpy
            try:
                Einv[i] = rpy_rate_map(rpy)
            except Exception as exc:
                raise member_error(i, exc) from exc
    return J, pose, Einv


def _target6(law: CartesianCompliance, t: float) -> FloatArray:
    """x_d(t) of ``law`` on the 6-D pose rows, ``(6,)`` (``(B, 6)`` for a stack)."""
    if law._x_d_fun is not None:
        x6 = np.zeros(6)
        x6[law._rows] = law._x_d_fun(t)
        return x6
    if not law._moving:
        return law._x_d6
    x6 = law._x_d6.copy()
    for i, member in law._moving:
        try:
            x6[i] = _target6(member, t)
        except Exception as exc:
            raise member_error(i, exc) from exc
    return x6
