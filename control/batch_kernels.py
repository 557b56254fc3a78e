"""Vectorized steps of a batch of regulation laws (Zollo et al. 2005, eqs. 6, 7, 26).

The kernels behind :class:`~elastic_pin.control.ControllerBatch` for B members of one type:
:class:`JointPDKernel` evaluates u = Cᵀ(K_P(q_d − θ̃) − K_D θ̇_j + g_c) and
:class:`ComplianceKernel` u = Cᵀ(Jᵀ(θ̃)K_P(x_d − x(θ̃)) − K_D θ̇_j + g_c) for all rows at once,
with θ_j = Cθ and θ̃ = θ_j − K⁻¹g(q_d) (eq. 7), from the members' own gains stacked into
``(B, n, n)`` arrays; :class:`BatchGravity` gives the g_c of every row (eq. 6: g(q_d); eq. 26:
g(θ̃) by one ``pin.rneaInParallel`` per robot model; the static estimate g(q̄(θ)) member by
member, since each keeps its own warm start). The kernel for
:class:`~elastic_pin.control.FeedbackLinearization` is in :mod:`.batch_feedback`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from elastic_pin._validation import FloatArray
from elastic_pin.arm import rpy_rate_map
from elastic_pin.models.base import Measurement

from .batch import member_error
from .compliance import CartesianCompliance
from .feedback_linearization import FeedbackLinearization
from .gravity import BatchGravity
from .joint_pd import JointPD

__all__ = [
    "ComplianceKernel",
    "JointPDKernel",
    "RegulationKernel",
    "vectorized_kernel",
]


def _coupling(members: Sequence[Any]) -> tuple[bool, FloatArray | None]:
    """(vectorizable, stacked C or None): all members coupled, or none."""
    Cs = [m.robot.coupling for m in members]
    if all(C is None for C in Cs):
        return True, None
    if any(C is None for C in Cs):
        return False, None
    return True, np.array(Cs)


def _mv(A: FloatArray, x: FloatArray) -> FloatArray:
    """Row-wise A[i] @ x[i] for ``(B, r, c)`` and ``(B, c)``: shape ``(B, r)``."""
    return np.matmul(A, x[:, :, None])[:, :, 0]


class _Gains:
    """The members' gain matrices ``(B, r, c)`` as a row-wise product ``gains(x)``; when
    every matrix is diagonal, as its diagonal times x (the same numbers as each member's
    ``K @ x``: the off-diagonal terms are exact zeros)."""

    def __init__(self, matrices: FloatArray) -> None:
        self.matrices = matrices
        rows, cols = matrices.shape[1:]
        diagonal = rows == cols and not (matrices * (1.0 - np.eye(rows))).any()
        self._diagonal = np.diagonal(matrices, axis1=1, axis2=2).copy() if diagonal else None

    def __call__(self, x: FloatArray) -> FloatArray:
        if self._diagonal is not None:
            return self._diagonal * x
        return _mv(self.matrices, x)


def _vm(x: FloatArray, A: FloatArray) -> FloatArray:
    """Row-wise x[i] @ A[i] for ``(B, r)`` and ``(B, r, c)``: shape ``(B, c)``."""
    return np.matmul(x[:, None, :], A)[:, 0, :]


class RegulationKernel:
    """What both regulation kernels share: the coupling, θ̃ of eq. 7, g_c and K_D.

    Args:
        members: The laws (:class:`~elastic_pin.control.JointPD` or
            :class:`~elastic_pin.control.CartesianCompliance`, same n).
        C: Their couplings stacked, ``(B, n, n)``, or ``None``.
        threads: Threads of the batched gravity.

    Attributes:
        members: The laws, a list.
        motors: n, the width of ``theta`` and ``dtheta``.
        joints: n.
        needs: The signals the laws need: ``("dtheta",)``.
    """

    needs = ("dtheta",)

    def __init__(self, members: Sequence[Any], C: FloatArray | None, threads: int) -> None:
        self.members = list(members)
        n = members[0].robot.n
        self.motors = self.joints = n
        self._C = C
        self._CT = None if C is None else C.transpose(0, 2, 1)  # a view, as C.T of each law
        self._gravity = BatchGravity([m.compensation for m in members], threads)
        self._bias = self._gravity.bias
        self._KD = _Gains(np.array([m.K_D for m in members]))

    def _joint_side(self, m: Measurement) -> tuple[FloatArray, FloatArray, FloatArray]:
        """θ_j, θ̇_j and θ̃, each ``(B, n)``."""
        assert m.dtheta is not None
        C = self._C
        theta_j = m.theta if C is None else _mv(C, m.theta)
        dtheta_j = m.dtheta if C is None else _mv(C, m.dtheta)
        return theta_j, dtheta_j, theta_j - self._bias

    def _motor_side(self, tau: FloatArray) -> FloatArray:
        return tau if self._CT is None else _mv(self._CT, tau)


class JointPDKernel(RegulationKernel):
    """B :class:`~elastic_pin.control.JointPD` laws: u = Cᵀ(K_P(q_d − θ̃) − K_D θ̇_j + g_c).

    Args:
        members: The laws (same n; all coupled or none).
        C: Their couplings stacked, ``(B, n, n)``, or ``None``.
        threads: Threads of the batched gravity.
    """

    kind = "JointPD"

    def __init__(self, members: Sequence[JointPD], C: FloatArray | None, threads: int) -> None:
        super().__init__(members, C, threads)
        self._KP = _Gains(np.array([m.K_P for m in members]))
        self._q_d = np.array([m.q_d for m in members])

    def __call__(self, t: float, m: Measurement) -> FloatArray:
        """Torques ``(B, n)``."""
        del t
        theta_j, dtheta_j, theta_tilde = self._joint_side(m)
        g = self._gravity(theta_j, theta_tilde)
        tau = self._KP(self._q_d - theta_tilde) - self._KD(dtheta_j) + g
        return self._motor_side(tau)


class ComplianceKernel(RegulationKernel):
    """B :class:`~elastic_pin.control.CartesianCompliance` laws with the same task components.

    Per member (a loop): ``pin.computeFrameJacobian`` at θ̃ (it runs the forward kinematics),
    and, for a task with angles, ``pin.rpy.matrixToRpy`` and the rate map
    ``pin.rpy.computeRpyJacobianInverse``; x_d(t) of the members whose target moves. Over the
    batch: errors, angle wrapping, K_P e, E⁻ᵀ, Jᵀf, damping, gravity and coupling.

    Args:
        members: The laws.
        C: Their couplings stacked, ``(B, n, n)``, or ``None``.
        threads: Threads of the batched gravity.
    """

    kind = "CartesianCompliance"

    def __init__(
        self, members: Sequence[CartesianCompliance], C: FloatArray | None, threads: int
    ) -> None:
        super().__init__(members, C, threads)
        first = members[0]
        rows = list(first.task)
        self._rows = rows
        self._needs_rpy = any(i >= 3 for i in rows)
        B, n = len(members), first.robot.n
        # K_P and x_d embedded on the task rows of the 6-D pose (zero elsewhere), as each law.
        KP6 = np.zeros((B, 6, 6))
        KP6[:, np.array(rows)[:, None], np.array(rows)[None, :]] = [law.K_P for law in members]
        diagonal = all(np.array_equal(K, np.diag(np.diag(K))) for K in KP6)
        self._kp6 = np.array([np.diag(K) for K in KP6]) if diagonal else None
        self._KP6 = KP6 if self._needs_rpy else np.ascontiguousarray(KP6[:, :3, :3])
        self._target = np.zeros((B, 6))
        self._J = np.empty((B, 6, n))
        self._pose = np.empty((B, 6))
        self._Einv = np.empty((B, 3, 3))
        self._frames = [law.robot.arm.tool_frame_id for law in members]
        self._models = [law.robot.arm.model for law in members]
        workspaces: dict[int, Any] = {}  # one pin.Data per distinct model (called in turn)
        self._datas = [workspaces.setdefault(id(md), md.createData()) for md in self._models]

    def __call__(self, t: float, m: Measurement) -> FloatArray:
        """Torques ``(B, n)``."""
        theta_j, dtheta_j, theta_tilde = self._joint_side(m)
        J, pose, Einv, target = self._J, self._pose, self._Einv, self._target
        lwa = pin.LOCAL_WORLD_ALIGNED
        needs_rpy, rows = self._needs_rpy, self._rows
        targets: dict[int, FloatArray] = {}  # a law in several rows is asked once
        for i, law in enumerate(self.members):
            model, data, frame = self._models[i], self._datas[i], self._frames[i]
            J[i] = pin.computeFrameJacobian(model, data, theta_tilde[i], frame, lwa)
            oMf = data.oMf[frame]
            pose[i, :3] = oMf.translation
            if needs_rpy:
                rpy = pin.rpy.matrixToRpy(oMf.rotation)
                pose[i, 3:] = rpy
            x_d = targets.get(id(law))
            try:
                if needs_rpy:
                    Einv[i] = rpy_rate_map(rpy)
                if x_d is None:
                    x_d = targets[id(law)] = law.target(t)
            except Exception as exc:
                raise member_error(i, exc) from exc
            target[i, rows] = x_d
        if needs_rpy:
            e = target - pose
            ang = e[:, 3:]
            if np.abs(ang).max() > np.pi:  # rarely: wrap the angles, as each member does
                wrap = (np.abs(ang) > np.pi).any(axis=1)
                ang[wrap] = (ang[wrap] + np.pi) % (2.0 * np.pi) - np.pi
            f = self._kp6 * e if self._kp6 is not None else _mv(self._KP6, e)
            f[:, 3:] = _mv(Einv.transpose(0, 2, 1), f[:, 3:])
            Jt = J
        else:
            f = _mv(self._KP6, target[:, :3] - pose[:, :3])
            Jt = J[:, :3]
        tau = _vm(f, Jt) - self._KD(dtheta_j) + self._gravity(theta_j, theta_tilde)
        return self._motor_side(tau)


def vectorized_kernel(members: Sequence[Any], threads: int) -> Any:
    """The vectorized kernel for ``members``, or ``None`` when they must loop.

    Args:
        members: The controllers.
        threads: Threads of the batched Pinocchio calls.

    Returns:
        A :class:`JointPDKernel`, :class:`ComplianceKernel`, a feedback-linearization kernel
        (:mod:`.batch_feedback`), or ``None`` (mixed or other types, different sizes).
    """
    kinds = {type(c) for c in members}
    if len(kinds) != 1:
        return None
    kind = kinds.pop()
    if kind is FeedbackLinearization:
        from .batch_feedback import FeedbackKernel

        return FeedbackKernel.build(members, threads)
    if kind not in (JointPD, CartesianCompliance):
        return None
    if len({c.robot.n for c in members}) != 1:
        return None
    ok, C = _coupling(members)
    if not ok:
        return None
    if kind is JointPD:
        return JointPDKernel(members, C, threads)
    if len({tuple(c.task) for c in members}) != 1:
        return None
    return ComplianceKernel(members, C, threads)
