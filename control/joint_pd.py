"""Joint-space PD regulation of elastic-joint arms with gravity compensation.

``u = K_P(q_d − θ̃) − K_D θ̇ + g_c`` with θ̃ = θ − K⁻¹g(q_d), i.e. a motor-side PD around
θ_d = q_d + K⁻¹g(q_d). With ``gravity="constant"`` (g_c = g(q_d)) this is Tomei's 1991 law;
with ``gravity="online"`` (g_c = g(θ̃)) it is the on-line compensation of De Luca, Siciliano and
Zollo 2005 (the paper's ref. [21]); ``gravity="static"`` uses g(q̄(θ)) at the static link
estimate (Ott, Albu-Schäffer et al.). The gravity terms are those of
:class:`~elastic_pin.control.gravity.GravityCompensation`, shared with the Cartesian law. The
closed-loop equilibrium (q_d, θ_d) is unique when λ_min([[K, −K], [−K, K + K_P]]) > α (Zollo
eq. 16 with J = I).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from elastic_pin._validation import FloatArray, as_vector
from elastic_pin.errors import InvalidArgument
from elastic_pin.models.base import Measurement
from elastic_pin.models.elastic_joint import ElasticJointRobot

from ._common import check_robot, gain_matrix
from .batching import Gain, check_batched, is_batch, matvec
from .gravity import GravityCompensatedLaw

__all__ = ["JointPD"]


class JointPD(GravityCompensatedLaw):
    """Motor-side PD with constant, on-line or static-estimate gravity compensation.

    One law serves one measurement (arrays ``(n,)``, torques ``(n,)``) or a batch of B
    (``(B, n)`` arrays, torques ``(B, n)``: every row with this law's gains and target); a law
    of B members with their own gains and targets is :meth:`stack` (what
    :class:`~elastic_pin.control.ControllerBatch` builds), the same equations over ``(B, n)``
    and ``(B, n, n)`` arrays.

    Args:
        robot: The elastic-joint robot.
        q_d: Desired link configuration in [rad], shape ``(n,)``.
        K_P: Proportional gain, ``(n,)`` or ``(n, n)`` SPD, in [N·m/rad].
        K_D: Derivative gain, ``(n,)`` or ``(n, n)`` SPD, in [N·m·s/rad].
        gravity: ``"constant"``, ``"online"`` or ``"static"``.

    Attributes:
        robot: The robot.
        gravity: The gravity compensation mode.
        compensation: The :class:`~elastic_pin.control.gravity.GravityCompensation` in use.
        task: ``None``: the law acts on all joints, not on pose components.
        t_end: 0.0: the target is constant from the start [s].
        size: ``None`` (any number of rows), or B for a :meth:`stack` of B laws.
    """

    task = None
    t_end = 0.0
    size: int | None = None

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
        target = as_vector("q_d", q_d, n)
        KP, KD = gain_matrix("K_P", K_P, n), gain_matrix("K_D", K_D, n)
        GravityCompensatedLaw.__init__(self, robot, target, gravity, KP, KD)
        self._prepare(robot.coupling)
        self._eye = np.eye(n)

    @classmethod
    def stack(cls, members: Sequence[JointPD], threads: int | None = None) -> JointPD | None:
        """The law of B members as one: row i of its torques is member i's answer to row i.

        Args:
            members: The laws (any mix of gravity modes).
            threads: Threads of the batched on-line gravity (``None``: ``ELASTIC_PIN_THREADS``
                or ``os.cpu_count()``).

        Returns:
            The stacked law (gains ``(B, n, n)``, targets ``(B, n)``, :attr:`size` B), or
            ``None`` when the members' robots differ in n or some are coupled and some not.
        """
        if not cls.stackable(members):
            return None
        couplings = [law.robot.coupling for law in members]
        law = cls.stacked(members, threads)
        assert isinstance(law, cls)
        law._prepare(None if couplings[0] is None else np.array(couplings))
        law.size = len(members)
        law._eye = members[0]._eye
        return law

    def _prepare(self, C: FloatArray | None) -> None:
        """The law's products from its gains and coupling (one law's, or stacked)."""
        self._torque_g = self.compensation.torque
        self._bias = self.compensation.bias
        self._C = C
        self._CT = None if C is None else np.swapaxes(C, -1, -2)  # a view, as C.T
        self._kp = Gain(self._K_P)
        self._kd = Gain(self._K_D)
        self._n = self.robot.n

    @property
    def x_d(self) -> FloatArray:
        """q_d in [rad], the target of the task map x(q) = q, shape ``(n,)``, read-only."""
        return self.q_d

    def target_pose(self, t: float) -> FloatArray:
        """Tool pose at q_d, shape ``(6,)`` (for viewers)."""
        del t
        return self.robot.arm.tool_pose(self.q_d)

    def task_error(self, t: float, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """e = q_d − q in [rad] and its task Jacobian, the identity: ``(n,)`` and ``(n, n)``.

        The joint-space counterpart of
        :meth:`~elastic_pin.control.CartesianCompliance.task_error`: the law is
        ``u = K_P e(θ̃) − K_D θ̇ + g_c`` with the task map x(q) = q.
        """
        del t
        return self.q_d - q, self._eye.copy()

    def __call__(self, t: float, m: Measurement) -> FloatArray:
        """Motor torques u in [N·m], shape ``(n,)``; ``(B, n)`` for a batched measurement.

        A measurement whose arrays have a leading batch axis (``theta`` of shape ``(B, n)``)
        gets every row with this law's gains (a :meth:`stack`: row i with member i's).

        Raises:
            InvalidArgument: No motor velocities; a batched measurement of the wrong shape; or
                one with ``gravity="static"`` (its warm start is per run: use a
                :class:`~elastic_pin.control.ControllerBatch` of one law per run).
        """
        del t
        if is_batch(m) or self.size is not None:
            m = check_batched(m, self.size, self._n, self._n, ("dtheta",))
        elif m.dtheta is None:
            raise InvalidArgument("this law needs motor velocities: the measurement has none")
        C, dtheta = self._C, m.dtheta
        assert dtheta is not None
        theta_j = m.theta if C is None else matvec(C, m.theta)
        dtheta_j = dtheta if C is None else matvec(C, dtheta)
        theta_tilde = theta_j - self._bias
        g = self._torque_g(theta_j, theta_tilde)
        tau = self._kp(self._q_d - theta_tilde) - self._kd(dtheta_j) + g
        return tau if self._CT is None else matvec(self._CT, tau)

    def __repr__(self) -> str:
        if self.size is not None:
            return f"JointPD.stack({self.size} members)"
        return f"JointPD(gravity={self.gravity!r}, K_P={np.diag(self.K_P)})"
