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
from ..models.base import Measurement
from ..models.elastic_joint import ElasticJointRobot
from .gravity_enclosure import GravityEnclosure
from .intervals import Interval, matmul, matvec
from .laws import RegulationLaw
from .pose_residual import PoseRows
from .tool_enclosure import ToolEnclosure

__all__ = ["CartesianLawResidual", "JointLawResidual", "law_residual"]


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


def _is_joint_law(robot: ElasticJointRobot, law: RegulationLaw) -> bool:
    n = robot.n
    t = float(law.t_end)
    q_d = np.asarray(law.q_d, dtype=float)
    _, J = law.task_error(t, q_d)
    if np.shape(J) != (n, n) or not np.array_equal(J, np.eye(n)):
        return False
    probe = q_d + 0.1 * np.arange(1, n + 1)
    e_probe, _ = law.task_error(t, probe)
    return bool(np.allclose(e_probe, q_d - probe, rtol=0.0, atol=1e-12))


def law_residual(
    robot: ElasticJointRobot, law: RegulationLaw
) -> JointLawResidual | CartesianLawResidual:
    """The residual F(q) of ``law``: :class:`JointLawResidual` for a joint-space law,
    :class:`CartesianLawResidual` for a Cartesian law on tool position and angle components.

    Raises:
        InvalidArgument: A law of neither kind, or a gravity mode other than constant and
            on-line.
    """
    if _is_joint_law(robot, law):
        return JointLawResidual(robot, law)
    return CartesianLawResidual(robot, law)


class CartesianLawResidual(PoseRows):
    """F(q) and ∂F/∂q of the Cartesian law on tool position (and angle) components, over boxes.

    For u = Cᵀ(Jᵀ(θ̃)K_P(x_d − x(θ̃)) − K_D θ̇_j + g_c) (Zollo eqs. 6, 26; x the task's
    position components of the tool, J their rows of the world-aligned Jacobian) at rest,

        F(q) = J(θ̃)ᵀK_P(x_d − x(θ̃)) + g_c − g(q),    θ̃ = q + K⁻¹(g(q) − g(q_d)),
        ∂F/∂q = (H_f(θ̃) − J(θ̃)ᵀK_P J(θ̃) [+ G(θ̃) on-line]) D(q) − G(q),

    with H_f = Σ_i f_i ∂²x_i/∂q² for f = K_P(x_d − x) (:mod:`.tool_enclosure`) and D = I + K⁻¹G.
    The task rows and x_d are read through the protocol: the rows of the law's task Jacobian
    are matched to those of the tool's position Jacobian at q_d, and x_d = x(q_d) + e(q_d)
    (equal to the law's target up to one rounding). Orientation components (roll-pitch-yaw
    angles) are covered by :mod:`.pose_residual` (the task Jacobian's angle rows E⁻¹J_ω); boxes
    near the RPY singularity or the ±π wrap are not enclosed (left undecided).

    Args:
        robot: The elastic-joint robot.
        law: A Cartesian :class:`~elastic_pin.analysis.RegulationLaw` (constant or on-line).

    Attributes:
        n: Number of joints.
        mode: The gravity mode.

    Raises:
        InvalidArgument: Task rows other than tool positions, or the ``"static"`` mode.
    """

    def __init__(self, robot: ElasticJointRobot, law: RegulationLaw) -> None:
        n = robot.n
        self.n = n
        self._robot = robot
        self._law = law
        self._t = float(law.t_end)
        arm = robot.arm
        q_d = np.asarray(law.q_d, dtype=float)
        e, J = law.task_error(self._t, q_d)
        Jg = arm.geometric_jacobian(q_d)
        Ja: FloatArray | None = None
        rows: list[int] = []
        for row in np.atleast_2d(J):
            match = [i for i in range(3) if np.allclose(row, Jg[i], rtol=0.0, atol=1e-12)]
            if not match and not np.allclose(row, 0.0):
                Ja = arm.analytic_jacobian(q_d) if Ja is None else Ja
                match = [i for i in range(3, 6) if np.allclose(row, Ja[i], rtol=0.0, atol=1e-12)]
            if not match or np.allclose(row, 0.0):
                raise InvalidArgument(
                    "`controller` must be a joint-space law or a Cartesian law on tool "
                    "position components or roll-pitch-yaw angles for certify_equilibria, got "
                    f"a task Jacobian row {row}"
                )
            rows.append(match[0])
        if law.gravity not in ("constant", "online"):
            raise InvalidArgument(
                "`controller` must use gravity 'constant' or 'online' for certify_equilibria, "
                f"got {law.gravity!r}"
            )
        self.mode = law.gravity
        self._rows = rows
        self._angles = any(i >= 3 for i in rows)
        S = np.zeros((len(rows), 6 if self._angles else 3))
        S[np.arange(len(rows)), rows] = 1.0
        self._S = S
        pose = arm.tool_pose(q_d) if self._angles else arm.tool_placement(q_d).translation
        self._x_d = np.asarray(pose, dtype=float)[rows] + e
        self._K_P = np.asarray(law.K_P, dtype=float)
        self._kinv = 1.0 / np.asarray(robot.joint_stiffness, dtype=float)
        self._g_d = np.asarray(law.g_d, dtype=float)
        self._enclosure = ToolEnclosure(arm.model, arm.tool_frame_id)
        self._Cinv_T = (
            None if robot.coupling is None else np.linalg.inv(np.asarray(robot.coupling).T)
        )

    def value(self, q: FloatArray) -> FloatArray:
        """F(q) in [N·m] (float) from the law itself: C⁻ᵀ(u(θ(q)) − Cᵀg(q))."""
        zero = np.zeros(self.n)
        theta = self._robot.rest_motor_position(q)
        u = np.asarray(self._law(self._t, Measurement(theta=theta, dtheta=zero)), dtype=float)
        r = u - self._robot.rest_torque(q)
        return r if self._Cinv_T is None else np.asarray(self._Cinv_T @ r, dtype=float)

    def jacobian(self, q: FloatArray) -> FloatArray:
        """∂F/∂q by central differences (h = 1e-7; for Newton steps only, not for proofs)."""
        h = 1e-7
        cols = [(self.value(q + h * e) - self.value(q - h * e)) / (2 * h) for e in np.eye(self.n)]
        return np.column_stack(cols)

    def enclose(self, box: Interval, *, jacobian: bool = True) -> tuple[Interval, Interval | None]:
        """Enclosures of F ``(B, n)`` and (if ``jacobian``) ∂F/∂q ``(B, n, n)`` over boxes."""
        enc = self._enclosure
        g, G = enc(box)
        tt = box + Interval.point(self._kinv) * (g - self._g_d)
        if self._angles:
            return self._enclose_pose(box, g, G, tt, jacobian)
        x, J3, axes = enc.tool(tt)
        S = Interval.point(self._S)
        Jt = matmul(S, J3)  # (B, m, n)
        err = Interval.point(self._x_d) - matvec(S, x)
        f = matvec(Interval.point(self._K_P), err)  # (B, m)
        JtT = Interval(np.swapaxes(Jt.lo, -1, -2), np.swapaxes(Jt.hi, -1, -2))
        F = matvec(JtT, f) - g
        Gt = None
        if self.mode == "constant":
            F = F + self._g_d
        else:
            gt, Gt = enc(tt)
            F = F + gt
        if not jacobian:
            return F, None
        f3 = matvec(Interval(S.lo.T, S.hi.T), f)
        inner = enc.curvature(f3, J3, axes) - matmul(JtT, matmul(Interval.point(self._K_P), Jt))
        if Gt is not None:
            inner = inner + Gt
        D = Interval.point(np.eye(self.n)) + Interval.point(self._kinv[:, None]) * G
        return F, matmul(inner, D) - G
