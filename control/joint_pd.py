"""Joint-space PD regulation of elastic-joint arms with gravity compensation.

``u = K_P(q_d − θ̃) − K_D θ̇ + g_c`` with θ̃ = θ − K⁻¹g(q_d), i.e. a motor-side PD around
θ_d = q_d + K⁻¹g(q_d). With ``gravity="constant"`` (g_c = g(q_d)) this is Tomei's 1991 law;
with ``gravity="online"`` (g_c = g(θ̃)) it is the on-line compensation of De Luca, Siciliano and
Zollo 2005 (the paper's ref. [21]); ``gravity="static"`` uses g(q̄(θ)) at the static link
estimate (Ott, Albu-Schäffer et al.). The closed-loop equilibrium (q_d, θ_d) is unique when
λ_min([[K, −K], [−K, K + K_P]]) > α (Zollo eq. 16 with J = I).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from elastic_pin._validation import FloatArray, as_vector
from elastic_pin.errors import InvalidArgument
from elastic_pin.models.base import Measurement
from elastic_pin.models.elastic_joint import ElasticJointRobot

from ._common import StaticLinkEstimate, check_gravity_mode, check_robot, gain_matrix

__all__ = ["JointPD"]


class JointPD:
    """Motor-side PD with constant, on-line or static-estimate gravity compensation.

    Args:
        robot: The elastic-joint robot.
        q_d: Desired link configuration in [rad], shape ``(n,)``.
        K_P: Proportional gain, ``(n,)`` or ``(n, n)`` SPD, in [N·m/rad].
        K_D: Derivative gain, ``(n,)`` or ``(n, n)`` SPD, in [N·m·s/rad].
        gravity: ``"constant"``, ``"online"`` or ``"static"``.
    """

    task = None

    def __init__(
        self,
        robot: ElasticJointRobot,
        q_d: ArrayLike,
        K_P: ArrayLike,
        K_D: ArrayLike,
        gravity: str = "constant",
    ) -> None:
        self.robot = check_robot(robot)
        n = robot.n
        self.q_d = as_vector("q_d", q_d, n)
        self.K_P = gain_matrix("K_P", K_P, n)
        self.K_D = gain_matrix("K_D", K_D, n)
        self.gravity = check_gravity_mode(gravity)
        self._model = robot.arm.model
        self._data = robot.arm.model.createData()
        self.g_d = np.array(pin.computeGeneralizedGravity(self._model, self._data, self.q_d))
        self._bias = self.g_d / robot.joint_stiffness
        self.theta_d = self.q_d + self._bias
        self._C = robot.coupling
        self._static = StaticLinkEstimate(robot) if self.gravity == "static" else None

    def target_pose(self, t: float) -> FloatArray:
        """Tool pose at q_d, shape ``(6,)`` (for viewers)."""
        del t
        return self.robot.arm.tool_pose(self.q_d)

    def gravity_biased_motor_position(self, theta_joint: FloatArray) -> FloatArray:
        """θ̃ = θ_j − K⁻¹g(q_d), shape ``(n,)``."""
        return theta_joint - self._bias

    def _gravity(self, q: FloatArray) -> FloatArray:
        return np.array(pin.computeGeneralizedGravity(self._model, self._data, q))

    def __call__(self, t: float, m: Measurement) -> FloatArray:
        """Motor torques u in [N·m], shape ``(n,)``."""
        if m.dtheta is None:
            raise InvalidArgument("this law needs motor velocities: the measurement has none")
        theta_j = m.theta if self._C is None else self._C @ m.theta
        dtheta_j = m.dtheta if self._C is None else self._C @ m.dtheta
        theta_tilde = theta_j - self._bias
        if self.gravity == "constant":
            g = self.g_d
        elif self.gravity == "online":
            g = pin.computeGeneralizedGravity(self._model, self._data, theta_tilde)
        else:
            assert self._static is not None
            g = self._gravity(self._static(theta_j, self._gravity))
        tau = self.K_P @ (self.q_d - theta_tilde) - self.K_D @ dtheta_j + g
        return tau if self._C is None else self._C.T @ tau

    def reset(self) -> None:
        """Forget the warm start of the static link estimate."""
        if self._static is not None:
            self._static.reset()
