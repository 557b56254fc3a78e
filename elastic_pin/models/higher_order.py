"""Exact jerk and snap of rigid-body dynamics: τ, τ̇ and τ̈ along a trajectory (Palli eqs. 14-20).

Static feedback linearization of an elastic or antagonistic arm differentiates the link output
four times (Palli et al. 2007, eqs. 14-20), so it needs the second time derivative of the rigid
body dynamics along a trajectory. With τ(t) the torque the transmissions apply to the links,
the link equation is RNEA(q, q̇, q̈) = τ, hence ``M q⁽³⁾ + c₃(q, q̇, q̈) = τ̇`` and
``M q⁽⁴⁾ + c₄(q, q̇, q̈, q⁽³⁾) = τ̈``. :class:`HigherOrderDynamics` evaluates τ, τ̇ and τ̈ of any
arm of revolute, prismatic or helical joints exactly (no finite differences) by a Newton-Euler
pass that carries velocity, acceleration, jerk and snap of every body in world coordinates
(the method of Buondonno & De Luca, RA-L 2016, written for a vectorized evaluation over the
bodies, see the class docstring). The robot-specific outputs built on it (the antagonistic
Lie derivatives and decoupling matrix) are in :mod:`~elastic_pin.models.output_dynamics`.

Cost of one pass: one ``pin.computeRNEADerivatives`` in C++ (it gives M, τ,
c₃ = ∂τ/∂q q̇ + ∂τ/∂v q̈, the world axes s, their rates ṡ and the composite inertias, from
which the body inertias follow by one product), a read of the n composite inertias, and a fixed
sequence of about 70 NumPy calls on buffers and views made once per instance (independent of
n): each stage is one product of a row of stacked body vectors with block-diagonal (6n × 6n)
cross-product or inertia matrices, and the chain sums are products with the support matrix P.
That is O(n²) arithmetic per stage, negligible next to the per-call overhead for the arms of
this library (n ≤ 10: about 37 µs for two joints and 50 µs for eight on the benchmark machine,
``benchmarks/bench_feedback_linearization.py``); beyond a few tens of joints a body-by-body
pass would be cheaper. Results are exact up to rounding.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.lib.stride_tricks import as_strided
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_vector
from ..arm import Arm
from ..errors import InvalidArgument, URDFError

__all__ = [
    "ForwardDynamicsDerivatives",
    "HigherOrderDynamics",
    "InverseDynamicsDerivatives",
    "PreparedPass",
]

# Joints whose motion subspace S is a constant 6-vector in the joint's own frame: the world
# axis s = ⁰X_i S then moves with the body, ṡ = V_i × s, which the recursion relies on.
_SUPPORTED_JOINTS = frozenset(
    {
        "JointModelRX",
        "JointModelRY",
        "JointModelRZ",
        "JointModelRevoluteUnaligned",
        "JointModelPX",
        "JointModelPY",
        "JointModelPZ",
        "JointModelPrismaticUnaligned",
        "JointModelHX",
        "JointModelHY",
        "JointModelHZ",
        "JointModelHelicalUnaligned",
    }
)


def _skew(w: FloatArray) -> FloatArray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _row_cross_tensors() -> tuple[FloatArray, FloatArray]:
    """E_m, E_f of shape (6, 36) with ``x @ E_m`` = crm(x)ᵀ and ``x @ E_f`` = crf(x)ᵀ flattened.

    Motion vectors are ``[v; ω]`` (Pinocchio's order): crm(x) m = x × m =
    [ω × v_m + v × ω_m; ω × ω_m] and crf(x) f = x ×* f = [ω × f; ω × n + v × f] = −crm(x)ᵀ f.
    With vectors stored as rows, ``y @ crm(x)ᵀ`` is (x × y)ᵀ and ``f @ crf(x)ᵀ`` is (x ×* f)ᵀ.
    """
    em = np.zeros((6, 36))
    ef = np.zeros((6, 36))
    for k in range(6):
        x = np.zeros(6)
        x[k] = 1.0
        v, w = _skew(x[:3]), _skew(x[3:])
        crm = np.block([[w, v], [np.zeros((3, 3)), w]])
        em[k] = crm.T.ravel()
        ef[k] = (-crm).ravel()
    return em, ef


_ROW_CROSS = _row_cross_tensors()


class InverseDynamicsDerivatives(NamedTuple):
    """The inverse dynamics τ(t) = RNEA(q(t), q̇(t), q̈(t)) and its two time derivatives.

    Attributes:
        tau: τ = M q̈ + C q̇ + g in [N·m] (or [N] for prismatic joints), shape ``(n,)``.
        dtau: τ̇ = M q⁽³⁾ + c₃(q, q̇, q̈) in [N·m/s], shape ``(n,)``.
        ddtau: τ̈ = M q⁽⁴⁾ + c₄(q, q̇, q̈, q⁽³⁾) in [N·m/s²], shape ``(n,)``.
    """

    tau: FloatArray
    dtau: FloatArray
    ddtau: FloatArray


class ForwardDynamicsDerivatives(NamedTuple):
    """Link acceleration, jerk and snap implied by a torque and its two time derivatives.

    Attributes:
        ddq: q̈ = M⁻¹(τ − C q̇ − g) in [rad/s²], shape ``(n,)``.
        dddq: q⁽³⁾ = M⁻¹(τ̇ − c₃) in [rad/s³], shape ``(n,)``.
        ddddq: q⁽⁴⁾ = M⁻¹(τ̈ − c₄) in [rad/s⁴], shape ``(n,)``.
    """

    ddq: FloatArray
    dddq: FloatArray
    ddddq: FloatArray


class PreparedPass(NamedTuple):
    """The first stage of the jerk/snap pass at (q, q̇, q̈): see :meth:`HigherOrderDynamics.prepare`.

    Attributes:
        tau: τ = RNEA(q, q̇, q̈) in [N·m] (or [N] for prismatic joints), shape ``(n,)``.
        mass_matrix: M(q) in [kg·m²], shape ``(n, n)``.
        c3: c₃(q, q̇, q̈) = ∂τ/∂q q̇ + ∂τ/∂q̇ q̈ in [N·m/s], so that τ̇ = M q⁽³⁾ + c₃, ``(n,)``.
    """

    tau: FloatArray
    mass_matrix: FloatArray
    c3: FloatArray


class _PassWorkspace:
    """Constant data and work buffers of the jerk/snap pass of one Pinocchio model.

    Made once per :class:`HigherOrderDynamics`: the support matrix P (P_jk = 1 when joint j
    supports body k), the map from composite to body inertias, gravity, the block-diagonal
    cross-product and inertia matrices the pass writes, and every view of them it reads, so
    that a pass allocates only its results. Not thread-safe (one instance per evaluator).

    Args:
        model: The arm's Pinocchio model (one coordinate per joint, velocity indices 0..n-1).
    """

    def __init__(self, model: pin.Model) -> None:
        n = model.nv
        self.n = n
        # Support matrix P[j, k] = 1 when joint j is joint k or one of its ancestors; body
        # inertias from composite ones: I_k = Y_k − Σ_{c child of k} Y_c.
        P = np.zeros((n, n))
        children = np.eye(n)
        for k in range(n):
            for j in model.supports[k + 1]:
                if j > 0:
                    P[j - 1, k] = 1.0
            parent = model.parents[k + 1]
            if parent > 0:
                children[parent - 1, k] = -1.0
        self.P = P
        self.Pt = np.ascontiguousarray(P.T)
        self.children = children
        self.g = np.array(model.gravity.vector, dtype=float)
        N = 6 * n
        em, ef = _ROW_CROSS
        # Vectors of all bodies are stored "vector-major", an (n, 6) block per vector, so that a
        # row of several vectors is one contiguous (6n,) or (k·6n,) array. Per-body linear maps
        # become block-diagonal (6n, 6n) matrices and a stack of them one 2-D product:
        # K[0] = [crm(J)ᵀ, 2crm(A)ᵀ, crm(V)ᵀ] and K[1] = [crf(V)ᵀ, 2crf(A)ᵀ, crf(J)ᵀ] (blocks
        # ordered so that the products below read contiguous stacks); y @ crm(x)ᵀ = (x × y)ᵀ
        # and f @ crf(x)ᵀ = (x ×* f)ᵀ. Every view the pass reads or writes is made here once:
        # the pass itself is a fixed sequence of ``ndarray.dot`` products and ufuncs with
        # preallocated outputs (``dot`` has the least call overhead on such small operands).
        self.E2 = np.hstack((em, ef))  # x @ E2 → [crm(x)ᵀ | crf(x)ᵀ] flattened
        self.E2_twice = 2.0 * self.E2
        K = np.zeros((2, 3, N, N))
        self.K = K
        # diag[level]: one (2, n, 6, 6) view of the diagonal blocks of K[0, slot_m] and
        # K[1, slot_f], written from [crm(X)ᵀ | crf(X)ᵀ] by one assignment.
        st = K.strides
        step = st[2] * 6 + st[3] * 6
        diag = {}
        for level, (slot_m, slot_f) in {"V": (2, 0), "A": (1, 1), "J": (0, 2)}.items():
            gap = st[0] + (slot_f - slot_m) * st[1]
            diag[level] = as_strided(K[0, slot_m], (2, n, 6, 6), (gap, step, st[2], st[3]))
        self.diag_V, self.diag_A, self.diag_J = diag["V"], diag["A"], diag["J"]
        self.Km_all = K[0].reshape(3 * N, N)  # [crm(J)ᵀ; 2crm(A)ᵀ; crm(V)ᵀ]
        self.Km_AV = K[0, 1:].reshape(2 * N, N)
        self.Km_V = K[0, 2]
        self.Kf_V = K[1, 0]
        self.Kf_VA = K[1, :2].reshape(2 * N, N)
        self.Kf_all = K[1].reshape(3 * N, N)  # [crf(V)ᵀ; 2crf(A)ᵀ; crf(J)ᵀ]
        self.tmp = np.zeros((n, 72))
        self.tmp_blocks = self.tmp.reshape(n, 2, 6, 6).transpose(1, 0, 2, 3)
        # Axis rows B = [s, ṡ, s̈, s⁽³⁾] (chain sums, s⁽³⁾), H = [s/2, ṡ] (s̈ = (s/2)·2crm(A)ᵀ +
        # ṡ·crm(V)ᵀ) and Bw = [s̈, 2ṡ, s] (τ̈ = Σ Bw·[F, Ḟ, F̈]). A chain sum Pᵀ(Σ_k c_k y_k)
        # is one product of [Pᵀc_0 | Pᵀc_1 | …] (n, kn) with the stacked rows (kn, 6).
        B = self.B = np.zeros((4, n, 6))
        H = self.H = np.zeros((2, n, 6))
        # Bw and the forces are body-major, (n, 3, 6), so that F = P f is one product (n, n) ×
        # (n, 18) and τ̈ one row-wise sum.
        Bw = self.Bw = np.zeros((n, 3, 6))
        self.Bw_rows = Bw.reshape(n, 18)
        Bflat = B.reshape(4 * n, 6)
        self.B01 = Bflat[: 2 * n]  # [s; ṡ]
        self.B012 = Bflat[: 3 * n]  # [s; ṡ; s̈]
        self.B123 = Bflat[n:]  # [ṡ; s̈; s⁽³⁾]
        self.B012_row = B[:3].reshape(3 * N)
        self.sdd_row = B[2].reshape(N)
        self.s3_row = B[3].reshape(N)
        self.H_row = H.reshape(2 * N)
        # Chain-sum coefficients: [Pᵀq̈ | Pᵀq̇] (acceleration), [Pᵀq⁽³⁾ | 2Pᵀq̈ | Pᵀq̇] (jerk)
        # and [3Pᵀq⁽³⁾ | 3Pᵀq̈ | Pᵀq̇] (snap without q⁽⁴⁾, on the rows [ṡ; s̈; s⁽³⁾]); the
        # q̇, q̈ columns are filled by `prepare`, the q⁽³⁾ ones by `second_derivative`.
        self.CA = np.zeros((n, 2, n))
        self.CJ = np.zeros((n, 3, n))
        self.CS = np.zeros((n, 3, n))
        self.CA_flat = self.CA.reshape(n, 2 * n)
        self.CJ_flat = self.CJ.reshape(n, 3 * n)
        self.CS_flat = self.CS.reshape(n, 3 * n)
        self.CJ_j = self.CJ[:, 0]
        self.CS_j = self.CS[:, 0]
        # Motion rows the inertias multiply, [𝒟A', A', V, A, a_g, 𝒟A, 𝒟²A'] (a_g next to A: one
        # product gives [V × A, V × a_g]).
        Ym = self.Ym = np.zeros((7, n, 6))
        Ym[4] = self.g
        self.Ym_flat = Ym.reshape(7, N)
        self.Ym_AG = Ym[3:5].reshape(2, N)
        rows = self.VxJ_rows = np.zeros((2, n, 6))  # [J, V × A']
        self.VxJ_flat = rows.reshape(2, N)
        self.R1 = np.zeros((2, n, 6))  # [φ̇₀, φ₀/2]
        self.R1_row = self.R1.reshape(2 * N)
        self.R2 = np.zeros((3, n, 6))  # [φ̇_A + φ̈₀ + I𝒟A', φ̇₀ + φ_A/2, φ₀]
        self.R2_row = self.R2.reshape(3 * N)
        self.forces = np.zeros((n, 3, 6))  # [f, ḟ, f̈] of each body
        self.forces_rows = self.forces.reshape(n, 18)
        self.IY = np.zeros((7, n, 6))
        self.IY_flat = self.IY.reshape(7, N)
        self.IY123_flat = self.IY[1:4].reshape(3, N)  # [φ_A, φ₀, I A]
        self.BI = np.zeros((N, N))  # block-diagonal world inertias
        self.BI_diag = as_strided(
            self.BI,
            (n, 6, 6),
            (self.BI.strides[0] * 6 + self.BI.strides[1] * 6, *self.BI.strides),
        )
        # A × a_g = −a_g × A: the row A @ (−crm(a_g))ᵀ.
        self.axg = -(self.g @ em).reshape(6, 6)


class HigherOrderDynamics:
    """τ, τ̇ and τ̈ of the rigid arm along a trajectory, exactly, by a jerk/snap Newton-Euler pass.

    Method. In world coordinates (spatial vectors ``[v; ω]`` at the world origin) the velocity
    of body k is the sum of its supporting joint axes, V_k = Σ_{j ⪯ k} s_j q̇_j, and each axis
    moves with its body, ṡ_j = V_j × s_j. Differentiating three more times gives, with the
    support matrix P (P_jk = 1 when joint j supports body k), for all bodies at once:

    - A = Pᵀ(ṡ q̇ + s q̈) and s̈ = V × ṡ + A × s;
    - J = Pᵀ(s̈ q̇ + 2ṡ q̈ + s q⁽³⁾) and s⁽³⁾ = V × s̈ + 2A × ṡ + J × s;
    - Σ = Pᵀ(s⁽³⁾ q̇ + 3s̈ q̈ + 3ṡ q⁽³⁾ + s q⁽⁴⁾),

    the spatial acceleration, jerk and snap of every body (Buondonno & De Luca 2016 carry the
    same quantities body by body). A world inertia moves as İ = V×* I − I V×, so d/dt(I y) =
    V×*(I y) + I(ẏ − V × y). The net force f = d/dt(I V) − I a_g (a_g: gravity) is
    f = V×*φ₀ + φ_A with φ₀ = I V, φ_A = I A', A' = A − a_g; applying the rule twice gives
    ḟ = A×*φ₀ + V×*φ̇₀ + φ̇_A and f̈ = J×*φ₀ + 2A×*φ̇₀ + V×*φ̈₀ + φ̈_A, where φ̇₀ = V×*φ₀ + I A,
    φ̇_A = V×*φ_A + I𝒟A', φ̈₀ = A×*φ₀ + V×*φ̇₀ + V×*(I A) + I𝒟A, φ̈_A = A×*φ_A + V×*φ̇_A +
    V×*(I𝒟A') + I𝒟²A', with 𝒟A = J − V × A, 𝒟A' = 𝒟A + V × a_g and 𝒟²A' = Σ + A × a_g −
    2V × J + V × (V × A'). The joint forces are the subtree sums F = P f and the torques
    τ_j = s_jᵀF_j, τ̇_j = ṡ_jᵀF_j + s_jᵀḞ_j, τ̈_j = s̈_jᵀF_j + 2ṡ_jᵀḞ_j + s_jᵀF̈_j.

    An instance keeps work buffers and its own ``pin.Data``: it is not thread-safe, and the
    arrays it returns are fresh.

    Args:
        arm: The rigid arm; every joint must have one coordinate and a constant motion
            subspace (revolute, prismatic or helical, aligned or not).

    Raises:
        URDFError: The arm has another kind of joint.
    """

    def __init__(self, arm: Arm) -> None:
        if not isinstance(arm, Arm):
            raise InvalidArgument(f"`arm` must be an elastic_pin.Arm, got {type(arm).__name__}")
        model = arm.model
        bad = [
            f"{model.names[i]} ({model.joints[i].shortname()})"
            for i in range(1, model.njoints)
            if model.joints[i].shortname() not in _SUPPORTED_JOINTS or model.joints[i].nv != 1
        ]
        if bad:
            raise URDFError(
                f"arm {arm.name!r}: joints {bad} are not revolute, prismatic or helical; the "
                "jerk/snap recursion needs one coordinate and a constant axis per joint"
            )
        n = arm.nv
        if [model.joints[i].idx_v for i in range(1, model.njoints)] != list(range(n)):
            raise URDFError(f"arm {arm.name!r}: joint velocity indices are not 0..n-1 in order")
        self.arm = arm
        self.n = n
        self._model = model
        self._data = model.createData()  # own workspace: never disturbs arm.data
        self._composite = self._data.oYcrb
        self._w = _PassWorkspace(model)

    # -- public ------------------------------------------------------------------------------
    def inverse(
        self,
        q: ArrayLike,
        dq: ArrayLike,
        ddq: ArrayLike,
        dddq: ArrayLike,
        ddddq: ArrayLike | None = None,
    ) -> InverseDynamicsDerivatives:
        """τ, τ̇, τ̈ of the inverse dynamics along a trajectory through (q, q̇, q̈, q⁽³⁾, q⁽⁴⁾).

        With ``ddddq = None`` (zero) the result's ``ddtau`` is c₄(q, q̇, q̈, q⁽³⁾), the part of τ̈
        that does not depend on q⁽⁴⁾; with ``dddq`` zero too, ``dtau`` is c₃(q, q̇, q̈).

        Args:
            q: Link positions in [rad] ([m] for prismatic joints), shape ``(n,)``.
            dq: Velocities q̇, shape ``(n,)``.
            ddq: Accelerations q̈, shape ``(n,)``.
            dddq: Jerks q⁽³⁾, shape ``(n,)``.
            ddddq: Snaps q⁽⁴⁾, shape ``(n,)``; ``None`` for zero.
        """
        n = self.n
        qv, v, a, j = (
            as_vector(name, value, n)
            for name, value in (("q", q), ("dq", dq), ("ddq", ddq), ("dddq", dddq))
        )
        sn = None if ddddq is None else as_vector("ddddq", ddddq, n)
        tau, M, c3 = self.prepare(qv, v, a)
        ddtau = self.second_derivative(j, sn)
        return InverseDynamicsDerivatives(tau, M @ j + c3, ddtau)

    def forward(
        self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike, dtau: ArrayLike, ddtau: ArrayLike
    ) -> ForwardDynamicsDerivatives:
        """q̈, q⁽³⁾ and q⁽⁴⁾ of the arm driven by τ(t) with the given τ, τ̇, τ̈ at this instant.

        Args:
            q: Link positions, shape ``(n,)``.
            dq: Velocities q̇, shape ``(n,)``.
            tau: Joint torques τ in [N·m], shape ``(n,)``.
            dtau: τ̇ in [N·m/s], shape ``(n,)``.
            ddtau: τ̈ in [N·m/s²], shape ``(n,)``.
        """
        n = self.n
        named = (("q", q), ("dq", dq), ("tau", tau), ("dtau", dtau), ("ddtau", ddtau))
        qv, v, t0, t1, t2 = (as_vector(name, value, n) for name, value in named)
        a = self.acceleration(qv, v, t0)
        _, M, c3 = self.prepare(qv, v, a)
        j = np.asarray(np.linalg.solve(M, t1 - c3), dtype=np.float64)
        c4 = self.second_derivative(j)
        snap = np.asarray(np.linalg.solve(M, t2 - c4), dtype=np.float64)
        return ForwardDynamicsDerivatives(a, j, snap)

    # -- the two stages of the pass, for callers on a hot path ----------------------------------
    # A controller needs q⁽³⁾ = M⁻¹(τ̇ − c₃) before it can ask for c₄, so it runs the pass in two
    # stages. These methods do not check their arguments: they take float64 arrays of shape
    # (n,), as `inverse` and `forward` check them.

    def acceleration(self, q: FloatArray, dq: FloatArray, tau: FloatArray) -> FloatArray:
        """q̈ = ABA(q, q̇, τ) in [rad/s²], ``(n,)``, on this instance's own ``pin.Data``.

        ``q``, ``dq`` and the torques ``tau`` [N·m] are float64 ``(n,)`` arrays (not checked).
        """
        return np.array(pin.aba(self._model, self._data, q, dq, tau, pin.Convention.WORLD))

    def prepare(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> PreparedPass:
        """First stage at (q, q̇, q̈): kinematics, τ, M, c₃ and the body inertias (copies).

        It fixes the trajectory point for :meth:`second_derivative` (the stages share work
        buffers, so a second :meth:`prepare` replaces the point). ``q``, ``dq`` and ``ddq``
        are float64 ``(n,)`` arrays (not checked).
        """
        data, w = self._data, self._w
        v, a = dq, ddq
        pin.computeRNEADerivatives(self._model, data, q, v, a)
        B, Pt = w.B, w.Pt
        s, sd = B[0], B[1]
        s[...] = data.J.T  # world axes s_j
        sd[...] = data.dJ.T  # ṡ_j = V_j × s_j, the same recursion in Pinocchio
        np.multiply(s, 0.5, out=w.H[0])
        w.H[1] = sd
        Bw = w.Bw
        Bw[:, 2] = s
        np.multiply(sd, 2.0, out=Bw[:, 1])
        # Chain-sum coefficients that depend on q̇, q̈ only.
        CA, CJ, CS = w.CA, w.CJ, w.CS
        np.multiply(Pt, a, out=CA[:, 0])
        np.multiply(Pt, v, out=CA[:, 1])
        np.multiply(CA[:, 0], 2.0, out=CJ[:, 1])
        CJ[:, 2] = CA[:, 1]
        np.multiply(CA[:, 0], 3.0, out=CS[:, 1])
        CS[:, 2] = CA[:, 1]
        composite = self._composite
        Y = np.array([composite[i].matrix() for i in range(1, self.n + 1)])
        w.BI_diag[...] = w.children.dot(Y.reshape(self.n, 36)).reshape(self.n, 6, 6)
        # Velocity V = Pᵀ(s q̇) and its cross-product blocks.
        V = w.Ym[2]
        CA[:, 1].dot(s, V)
        V.dot(w.E2, w.tmp)
        w.diag_V[...] = w.tmp_blocks
        c3 = data.dtau_dq.dot(v) + data.dtau_dv.dot(a)
        return PreparedPass(np.array(data.tau), np.array(data.M), c3)

    def second_derivative(self, dddq: FloatArray, ddddq: FloatArray | None = None) -> FloatArray:
        """τ̈ in [N·m/s²], ``(n,)``, at the point of the last :meth:`prepare` with q⁽³⁾, q⁽⁴⁾.

        With ``ddddq = None`` (zero) it is c₄(q, q̇, q̈, q⁽³⁾), so that τ̈ = M q⁽⁴⁾ + c₄. The
        jerks ``dddq`` and snaps ``ddddq`` are float64 ``(n,)`` arrays (not checked).
        """
        n, w = self.n, self._w
        B, Ym, tmp, blocks = w.B, w.Ym, w.tmp, w.tmp_blocks
        s, sdd = B[0], B[2]
        Pt = w.Pt
        # Acceleration A = Pᵀ(s q̈ + ṡ q̇) and its cross-product blocks (V's: `prepare`).
        A = Ym[3]
        w.CA_flat.dot(w.B01, A)
        A.dot(w.E2_twice, tmp)
        w.diag_A[...] = blocks
        # s̈ = V × ṡ + A × s; [V × A, V × a_g]; A × a_g.
        w.H_row.dot(w.Km_AV, w.sdd_row)
        w.Bw[:, 0] = sdd
        VxA, VxG = w.Ym_AG.dot(w.Km_V).reshape(2, n, 6)
        AxG = A.dot(w.axg)
        # Jerk J = Pᵀ(s q⁽³⁾ + 2ṡ q̈ + s̈ q̇); s⁽³⁾ = J × s + 2A × ṡ + V × s̈; V × J, V × (V × A').
        rows = w.VxJ_rows
        J = rows[0]
        np.multiply(Pt, dddq, out=w.CJ_j)
        w.CJ_flat.dot(w.B012, J)
        J.dot(w.E2, tmp)
        w.diag_J[...] = blocks
        w.B012_row.dot(w.Km_all, w.s3_row)
        np.subtract(VxA, VxG, out=rows[1])
        VxJ, VxVxAp = w.VxJ_flat.dot(w.Km_V).reshape(2, n, 6)
        # Snap Σ = Pᵀ(s q⁽⁴⁾ + 3ṡ q⁽³⁾ + 3s̈ q̈ + s⁽³⁾ q̇), then 𝒟²A' = Σ + A × a_g − 2V × J +
        # V × (V × A'), 𝒟A = J − V × A, 𝒟A' = 𝒟A + V × a_g, A' = A − a_g.
        np.multiply(w.CJ_j, 3.0, out=w.CS_j)
        DDAp = Ym[6]
        w.CS_flat.dot(w.B123, DDAp)
        if ddddq is not None:
            DDAp += (Pt * ddddq).dot(s)
        DDAp += AxG
        DDAp += VxVxAp
        VxJ *= 2.0
        DDAp -= VxJ
        np.subtract(J, VxA, out=Ym[5])
        np.add(Ym[5], VxG, out=Ym[0])
        np.subtract(A, w.g, out=Ym[1])
        # [I𝒟A', φ_A, φ₀, I A, ·, I𝒟A, I𝒟²A']
        IY = w.IY
        w.Ym_flat.dot(w.BI, w.IY_flat)
        IDAp, phiA, phi0, IA, _, IDA, IDDAp = IY
        # Forces (class docstring), with G = A ×* φ₀ + V ×* φ̇₀: f = V ×* φ₀ + φ_A,
        # ḟ = G + φ̇_A, φ̈₀ = G + V ×* (I A) + I𝒟A and f̈ = V ×* (φ̇_A + φ̈₀ + I𝒟A') +
        # 2A ×* (φ̇₀ + φ_A/2) + J ×* φ₀ + I𝒟²A'. A row [x, y, z] times
        # [crf(V)ᵀ; 2crf(A)ᵀ; crf(J)ᵀ] is V ×* x + 2A ×* y + J ×* z.
        VphiA, Vphi0, VIA = w.IY123_flat.dot(w.Kf_V).reshape(3, n, 6)
        forces, R1, R2 = w.forces, w.R1, w.R2
        np.add(Vphi0, phiA, out=forces[:, 0])
        dphi0 = R1[0]
        np.add(Vphi0, IA, out=dphi0)
        np.multiply(phi0, 0.5, out=R1[1])
        G = w.R1_row.dot(w.Kf_VA).reshape(n, 6)
        x = R2[0]
        np.add(VphiA, IDAp, out=x)  # φ̇_A
        np.add(G, x, out=forces[:, 1])
        G += VIA
        G += IDA  # φ̈₀
        x += G
        x += IDAp
        np.multiply(phiA, 0.5, out=R2[1])
        R2[1] += dphi0
        R2[2] = phi0
        np.add(w.R2_row.dot(w.Kf_all).reshape(n, 6), IDDAp, out=forces[:, 2])
        # Joint forces F = P f; τ̈_j = s̈ᵀF + 2ṡᵀḞ + sᵀF̈.
        F = w.P.dot(w.forces_rows)
        F *= w.Bw_rows
        return F.sum(axis=1)
