"""The equilibrium equations of the joint-space regulation law in the link positions alone,
F(q) = 0, with their Jacobian, at points (floats) and over boxes (interval enclosures).

For the law u = Cᵀ(K_P(q_d − θ̃) − K_D θ̇_j + g_c) (Zollo et al. 2005, eqs. 6 and 26 with J = I;
``JointPD``) at rest (q̇ = θ̇ = 0), the link equation gives the motor positions in joint
coordinates θ_j = Cθ = q + K⁻¹g(q) (eq. 8), so θ̃ = θ_j − K⁻¹g(q_d) = q + K⁻¹(g(q) − g(q_d)),
and the motor equation u = Cᵀ K(θ_j − q) = Cᵀg(q) (eq. 9) becomes, C being invertible,

    F(q) = K_P(q_d − θ̃(q)) + g_c − g(q) = 0,

with g_c = g(q_d) (``gravity="constant"``) or g(θ̃(q)) (``"online"``). Writing G = ∂g/∂q and
D(q) = I + K⁻¹G(q) = ∂θ̃/∂q, the Jacobian is

    ∂F/∂q = −K_P D(q) − G(q)                       (constant),
    ∂F/∂q = (G(θ̃(q)) − K_P) D(q) − G(q)            (on-line).

The ``"static"`` mode (g at the static link estimate q̄(θ)) is not covered: its compensation is
defined through a fixed point whose uniqueness is itself in question. The model is the smooth
one: no friction, no joint stops. Over a box Q the enclosures come from
:class:`~.gravity_enclosure.GravityEnclosure` (for the on-line law, g and G are also enclosed over
the enclosure of θ̃(Q)).
"""

from __future__ import annotations

import numpy as np

from .._validation import FloatArray
from ..errors import InvalidArgument
from ..models.elastic_joint import ElasticJointRobot
from .gravity_enclosure import GravityEnclosure
from .intervals import Interval, matmul, matvec
from .laws import RegulationLaw

__all__ = ["JointLawResidual"]


class JointLawResidual:
    """F(q) and ∂F/∂q of the joint-space regulation law (module docstring), pointwise and over
    boxes.

    Args:
        robot: The elastic-joint robot.
        law: A joint-space :class:`~elastic_pin.analysis.RegulationLaw` (task error
            e = q_d − q, task Jacobian I), with ``gravity`` ``"constant"`` or ``"online"``.

    Attributes:
        n: Number of joints.
        mode: The gravity mode.

    Raises:
        InvalidArgument: The law is not joint-space, or its gravity mode is ``"static"``.
    """

    def __init__(self, robot: ElasticJointRobot, law: RegulationLaw) -> None:
        n = robot.n
        self.n = n
        t = float(law.t_end)
        q_d = np.asarray(law.q_d, dtype=float)
        e, J = law.task_error(t, q_d)
        probe = q_d + 0.1 * np.arange(1, n + 1)
        e_probe, _ = law.task_error(t, probe)
        if (
            np.shape(J) != (n, n)
            or not np.array_equal(J, np.eye(n))
            or not np.allclose(e_probe, q_d - probe, rtol=0.0, atol=1e-12)
        ):
            raise InvalidArgument(
                "`controller` must be a joint-space law (task error q_d − q, Jacobian I) for "
                f"certify_equilibria, got a task Jacobian of shape {np.shape(J)}"
            )
        if law.gravity not in ("constant", "online"):
            raise InvalidArgument(
                "`controller` must use gravity 'constant' or 'online' for certify_equilibria, "
                f"got {law.gravity!r}"
            )
        del e
        self.mode = law.gravity
        self._arm = robot.arm
        self._q_d = q_d
        self._K_P = np.asarray(law.K_P, dtype=float)
        self._kinv = 1.0 / np.asarray(robot.joint_stiffness, dtype=float)
        self._g_d = np.asarray(law.g_d, dtype=float)
        self._enclosure = GravityEnclosure(robot.arm.model)

    # --- points ------------------------------------------------------------------------------
    def theta_tilde(self, q: FloatArray) -> FloatArray:
        """θ̃(q) = q + K⁻¹(g(q) − g(q_d)) in [rad] (float)."""
        return np.asarray(q + self._kinv * (self._arm.gravity(q) - self._g_d), dtype=float)

    def value(self, q: FloatArray) -> FloatArray:
        """F(q) in [N·m] (float), shape ``(n,)``."""
        g = self._arm.gravity(q)
        tt = q + self._kinv * (g - self._g_d)
        gc = self._g_d if self.mode == "constant" else self._arm.gravity(tt)
        return np.asarray(self._K_P @ (self._q_d - tt) + gc - g, dtype=float)

    def jacobian(self, q: FloatArray) -> FloatArray:
        """∂F/∂q in [N·m/rad] (float), shape ``(n, n)``."""
        G = self._arm.gravity_jacobian(q)
        D = np.eye(self.n) + self._kinv[:, None] * G
        if self.mode == "constant":
            return np.asarray(-self._K_P @ D - G, dtype=float)
        Gt = self._arm.gravity_jacobian(self.theta_tilde(q))
        return np.asarray((Gt - self._K_P) @ D - G, dtype=float)

    # --- boxes -------------------------------------------------------------------------------
    def enclose(self, box: Interval, *, jacobian: bool = True) -> tuple[Interval, Interval | None]:
        """Enclosures of F ``(B, n)`` and (if ``jacobian``) ∂F/∂q ``(B, n, n)`` over boxes.

        Args:
            box: Boxes of link positions in [rad], shape ``(B, n)``; point intervals give
                rigorous enclosures of F at points.
            jacobian: Whether to enclose ∂F/∂q too.
        """
        g, G = self._enclosure(box)
        kinv = Interval.point(self._kinv)
        tt = box + kinv * (g - self._g_d)
        KP = Interval.point(self._K_P)
        err = Interval.point(self._q_d) - tt
        if self.mode == "constant":
            F = matvec(KP, err) + (Interval.point(self._g_d) - g)
            Gt = None
        else:
            gt, Gt = self._enclosure(tt)
            F = matvec(KP, err) + (gt - g)
        if not jacobian:
            return F, None
        kcol = Interval.point(self._kinv[:, None])
        D = Interval.point(np.eye(self.n)) + kcol * G
        dF = -matmul(KP, D) - G if Gt is None else matmul(Gt - KP, D) - G
        return F, dF
