"""The equilibrium equations of the regulation laws in the link positions alone, F(q) = 0, with
their Jacobian, at points (floats) and over boxes (interval enclosures), built from what the law
declares and checked against what it outputs.

For the law u = Cᵀ(Jᵀ(θ̃)K_P e(θ̃) − K_D θ̇_j + g_c) (Zollo et al. 2005, eqs. 6 and 26) at rest
(q̇ = θ̇ = 0), the link equation gives the motor positions in joint coordinates
θ_j = Cθ = q + K⁻¹g(q) (eq. 8), so θ̃ = θ_j − K⁻¹g(q_d) = q + K⁻¹(g(q) − g(q_d)), and the motor
equation u = Cᵀ K(θ_j − q) = Cᵀg(q) (eq. 9) becomes, C being invertible,

    F(q) = Jᵀ(θ̃(q)) K_P e(θ̃(q)) + g_c − g(q) = 0,

with g_c = g(q_d) (``gravity="constant"``) or g(θ̃(q)) (``"online"``). For the joint-space law
(``JointPD``, task map x(q) = q) e = q_d − θ̃ and J = I; writing G = ∂g/∂q and
D(q) = I + K⁻¹G(q) = ∂θ̃/∂q, the Jacobian is

    ∂F/∂q = −K_P D(q) − G(q)                       (constant),
    ∂F/∂q = (G(θ̃(q)) − K_P) D(q) − G(q)            (on-line);

the Cartesian law's is in :class:`CartesianLawResidual`. The residual is built from the law's
declared data (:class:`~.laws.DeclaredTaskLaw`: its ``task``, ``K_P``, ``x_d``, ``q_d``, ``g_d``,
``gravity``), never reconstructed from its Jacobian, and :func:`law_residual` compares it, at a
few points of the box, with F computed from the law's own torques,
C⁻ᵀ(u(t_end, θ(q), 0) − Cᵀg(q)): a disagreement means the declared data do not describe the
law, and the law is refused rather than another one certified. The check is made at points; a
law that departs from its declaration only between them is not detected. K⁻¹ enters the
enclosures as the interval enclosing the exact reciprocal of each stiffness. The ``"static"``
mode (g at the static link estimate q̄(θ)) is not covered: its compensation is defined through
a fixed point whose uniqueness is itself in question. The model is the smooth one: no friction,
no joint stops.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..errors import ElasticPinError, InvalidArgument
from ..models.base import Measurement
from ..models.elastic_joint import ElasticJointRobot
from .gravity_enclosure import GravityEnclosure
from .intervals import Interval, matmul, matvec, reciprocal
from .laws import DeclaredTaskLaw
from .pose_residual import PoseRows
from .tool_enclosure import ToolEnclosure

__all__ = [
    "CartesianLawResidual",
    "JointLawResidual",
    "check_law_output",
    "law_residual",
]

# Points of the box at which the residual is compared with the law's output (besides the
# centre and q_d), and the relative tolerance of that comparison (the law's float rounding is
# ~1e-15 of its torques and gains; a law that differs from its declaration differs by far more).
_CHECK_POINTS = 8
_CHECK_RTOL = 1e-9


def _mode(law: DeclaredTaskLaw) -> str:
    if law.gravity not in ("constant", "online"):
        raise InvalidArgument(
            "`controller` must use gravity 'constant' or 'online' for certify_equilibria, "
            f"got {law.gravity!r}"
        )
    return str(law.gravity)


def _stiffness(robot: ElasticJointRobot) -> tuple[FloatArray, Interval]:
    """1/K as floats (for Newton steps) and as the enclosure of the exact reciprocals."""
    k = np.asarray(robot.joint_stiffness, dtype=float)
    return 1.0 / k, reciprocal(Interval.point(k))


def _column(x: Interval) -> Interval:
    return Interval(x.lo[:, None], x.hi[:, None])


class JointLawResidual:
    """F(q) and ∂F/∂q of the joint-space regulation law (module docstring), pointwise and over
    boxes.

    Args:
        robot: The elastic-joint robot.
        law: A joint-space :class:`~elastic_pin.analysis.DeclaredTaskLaw` (``task`` ``None``:
            e = q_d − q, task Jacobian I), with ``gravity`` ``"constant"`` or ``"online"``.

    Attributes:
        n: Number of joints.
        mode: The gravity mode.

    Raises:
        InvalidArgument: The law is not joint-space, its target ``x_d`` is not ``q_d``, or its
            gravity mode is ``"static"``.
    """

    def __init__(self, robot: ElasticJointRobot, law: DeclaredTaskLaw) -> None:
        n = robot.n
        self.n = n
        if law.task is not None:
            raise InvalidArgument(
                f"`controller` must be a joint-space law (task None), got task {law.task!r}"
            )
        q_d = np.array(law.q_d, dtype=float)
        if not np.array_equal(np.asarray(law.x_d, dtype=float), q_d):
            raise InvalidArgument(
                f"`controller`.x_d {law.x_d} must equal q_d {q_d} for a joint-space law"
            )
        self.mode = _mode(law)
        self._arm = robot.arm
        self._q_d = q_d
        self._K_P = np.array(law.K_P, dtype=float)
        self._kinv, self._kinv_iv = _stiffness(robot)
        self._g_d = np.array(law.g_d, dtype=float)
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
        tt = box + self._kinv_iv * (g - self._g_d)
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
        D = Interval.point(np.eye(self.n)) + _column(self._kinv_iv) * G
        dF = -matmul(KP, D) - G if Gt is None else matmul(Gt - KP, D) - G
        return F, dF


def law_residual(
    robot: ElasticJointRobot,
    law: DeclaredTaskLaw,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
) -> JointLawResidual | CartesianLawResidual:
    """The residual F(q) of ``law`` from its declared data, checked against its output.

    :class:`JointLawResidual` for a joint-space law (``task`` ``None``),
    :class:`CartesianLawResidual` for a Cartesian law on tool position and roll-pitch-yaw
    components; then :func:`check_law_output` at points of the box ``[lower, upper]``
    (default: q_d ± 1 rad).

    Raises:
        InvalidArgument: A law of neither kind, a gravity mode other than constant and on-line,
            or declared data that disagree with the law's output (:func:`check_law_output`).
    """
    joint = law.task is None
    res = JointLawResidual(robot, law) if joint else CartesianLawResidual(robot, law)
    q_d = np.asarray(law.q_d, dtype=float)
    lo = q_d - 1.0 if lower is None else np.asarray(lower, dtype=float)
    hi = q_d + 1.0 if upper is None else np.asarray(upper, dtype=float)
    check_law_output(res, robot, law, lo, hi)
    return res


def check_law_output(
    residual: JointLawResidual | CartesianLawResidual,
    robot: ElasticJointRobot,
    law: DeclaredTaskLaw,
    lower: FloatArray,
    upper: FloatArray,
) -> None:
    """Compare the residual with the law's own torques at points of ``[lower, upper]``.

    At the box's centre, at q_d when it lies in the box, and at a few fixed pseudo-random
    points q, the law's F_law(q) = C⁻ᵀ(u(t_end, θ(q), 0) − Cᵀg(q)) (θ(q) the rest motor position,
    u the law's output) must lie in the residual's enclosure at q and agree with its float
    value, to 10⁻⁹ of the torques and gains involved. Points where the law raises a library
    error or the residual is not enclosed (the RPY singularity) are skipped; at least one point
    must be checked.

    Args:
        residual: The residual built from the law's declared data.
        robot: The elastic-joint robot.
        law: The law.
        lower: Box lower corner in [rad], ``(n,)``.
        upper: Box upper corner in [rad], ``(n,)``.

    Raises:
        InvalidArgument: Naming ``controller``, with the point and both values, when they
            disagree; or when no point of the box could be checked.
    """
    n = robot.n
    t = float(law.t_end)
    q_d = np.asarray(law.q_d, dtype=float)
    rng = np.random.default_rng(0)
    points = [0.5 * (lower + upper)]
    if np.all((lower <= q_d) & (q_d <= upper)):
        points.append(q_d)
    points.extend(rng.uniform(lower, upper, (_CHECK_POINTS, n)))
    Q = np.array(points)
    C = robot.coupling
    scale_gain = float(np.max(np.abs(law.K_P)))
    with np.errstate(all="ignore"):
        F, _ = residual.enclose(Interval.point(Q), jacobian=False)
    checked = 0
    zero = np.zeros(robot.nu)
    for i, q in enumerate(Q):
        if not (np.all(np.isfinite(F.lo[i])) and np.all(np.isfinite(F.hi[i]))):
            continue
        try:
            theta = robot.rest_motor_position(q)
            u = np.asarray(law(t, Measurement(theta=theta, dtheta=zero)), dtype=float)
            value = residual.value(q)
        except ElasticPinError:
            continue
        rest = robot.rest_torque(q)
        if u.shape != rest.shape:
            raise InvalidArgument(
                f"`controller` returned torques of shape {u.shape}, expected {rest.shape}"
            )
        r = u - rest
        F_law = r if C is None else np.linalg.solve(np.asarray(C, dtype=float).T, r)
        tol = _CHECK_RTOL * (1.0 + float(np.max(np.abs(u))) + float(np.max(np.abs(rest))))
        tol += _CHECK_RTOL * scale_gain
        inside = np.all((F.lo[i] - tol <= F_law) & (F_law <= F.hi[i] + tol))
        if not inside or not np.allclose(value, F_law, rtol=0.0, atol=tol):
            raise InvalidArgument(
                "`controller` does not output the law it declares (task, gains, targets, "
                f"gravity mode): at q = {q} its torques give F = {F_law}, its declared data "
                f"F = {value} [N·m]; refusing to certify another law"
            )
        checked += 1
    if not checked:
        raise InvalidArgument(
            "`controller` could not be checked against its output at any point of the box "
            f"[{lower}, {upper}] (the law raised or the residual is not enclosed there)"
        )


class CartesianLawResidual(PoseRows):
    """F(q) and ∂F/∂q of the Cartesian law on tool position (and angle) components, over boxes.

    For u = Cᵀ(Jᵀ(θ̃)K_P(x_d − x(θ̃)) − K_D θ̇_j + g_c) (Zollo eqs. 6, 26; x the task's
    pose components of the tool, J their rows of the world-aligned position Jacobian, or of the
    analytic Jacobian for angle rows) at rest,

        F(q) = J(θ̃)ᵀK_P(x_d − x(θ̃)) + g_c − g(q),    θ̃ = q + K⁻¹(g(q) − g(q_d)),
        ∂F/∂q = (H_f(θ̃) − J(θ̃)ᵀK_P J(θ̃) [+ G(θ̃) on-line]) D(q) − G(q),

    with H_f = Σ_i f_i ∂²x_i/∂q² for f = K_P(x_d − x) (:mod:`.tool_enclosure`) and D = I + K⁻¹G.
    The task components, K_P and x_d are the law's declared ``task``, ``K_P`` and ``x_d``.
    Orientation components (roll-pitch-yaw angles) are covered by :mod:`.pose_residual` (the
    task Jacobian's angle rows E⁻¹J_ω); boxes near the RPY singularity or the ±π wrap are not
    enclosed (left undecided).

    Args:
        robot: The elastic-joint robot.
        law: A Cartesian :class:`~elastic_pin.analysis.DeclaredTaskLaw` (constant or on-line).

    Attributes:
        n: Number of joints.
        mode: The gravity mode.

    Raises:
        InvalidArgument: A declared task that is not distinct pose indices in 0..5, or the
            ``"static"`` mode.
    """

    def __init__(self, robot: ElasticJointRobot, law: DeclaredTaskLaw) -> None:
        n = robot.n
        self.n = n
        task = law.task
        try:
            rows = [int(i) for i in task]  # type: ignore[union-attr]
        except (TypeError, ValueError):
            rows = []
        if not rows or len(set(rows)) != len(rows) or any(i < 0 or i > 5 for i in rows):
            raise InvalidArgument(
                "`controller` must be a joint-space law or a Cartesian law on tool position "
                "components or roll-pitch-yaw angles (task: distinct indices in 0..5) for "
                f"certify_equilibria, got task {task!r}"
            )
        self.mode = _mode(law)
        self._arm = robot.arm
        self._rows = rows
        self._angles = any(i >= 3 for i in rows)
        self._angle_rows = [k for k, i in enumerate(rows) if i >= 3]
        S = np.zeros((len(rows), 6 if self._angles else 3))
        S[np.arange(len(rows)), rows] = 1.0
        self._S = S
        self._x_d = np.array(law.x_d, dtype=float)
        self._K_P = np.array(law.K_P, dtype=float)
        self._kinv, self._kinv_iv = _stiffness(robot)
        self._g_d = np.array(law.g_d, dtype=float)
        self._enclosure = ToolEnclosure(robot.arm.model, robot.arm.tool_frame_id)

    def value(self, q: FloatArray) -> FloatArray:
        """F(q) in [N·m] (float) from the declared task, gains and target.

        Raises:
            InvalidArgument: An angle task with θ̃(q) at pitch = ±π/2.
        """
        arm = self._arm
        g = arm.gravity(q)
        tt = q + self._kinv * (g - self._g_d)
        if self._angles:
            kin = arm.tool_kinematics(tt)
            x, J = kin.pose[self._rows], kin.analytic_jacobian[self._rows]
        else:
            x = arm.tool_placement(tt).translation[self._rows]
            J = arm.geometric_jacobian(tt)[self._rows]
        e = self._x_d - x
        if self._angle_rows:
            k = self._angle_rows
            e[k] = (e[k] + np.pi) % (2.0 * np.pi) - np.pi
        gc = self._g_d if self.mode == "constant" else arm.gravity(tt)
        return np.asarray(J.T @ (self._K_P @ e) + gc - g, dtype=float)

    def jacobian(self, q: FloatArray) -> FloatArray:
        """∂F/∂q by central differences (h = 1e-7; for Newton steps only, not for proofs)."""
        h = 1e-7
        cols = [(self.value(q + h * e) - self.value(q - h * e)) / (2 * h) for e in np.eye(self.n)]
        return np.column_stack(cols)

    def enclose(self, box: Interval, *, jacobian: bool = True) -> tuple[Interval, Interval | None]:
        """Enclosures of F ``(B, n)`` and (if ``jacobian``) ∂F/∂q ``(B, n, n)`` over boxes."""
        enc = self._enclosure
        g, G = enc(box)
        tt = box + self._kinv_iv * (g - self._g_d)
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
        D = Interval.point(np.eye(self.n)) + _column(self._kinv_iv) * G
        return F, matmul(inner, D) - G
