"""Exact higher-order dynamics for feedback linearization (Palli et al. 2007, eqs. 14-22).

Static feedback linearization of an antagonistic arm differentiates the link output four times
and the stiffness output twice (eqs. 14-20), so it needs the second time derivative of the rigid
body dynamics along a trajectory. With τ(t) the torque the transmissions apply to the links,
the link equation is RNEA(q, q̇, q̈) = τ, hence ``M q⁽³⁾ + c₃(q, q̇, q̈) = τ̇`` and
``M q⁽⁴⁾ + c₄(q, q̇, q̈, q⁽³⁾) = τ̈``. :class:`HigherOrderDynamics` evaluates τ, τ̇ and τ̈ of
any arm of revolute, prismatic or helical joints exactly (no finite differences) by a
Newton-Euler pass that carries velocity, acceleration, jerk and snap of every body in world
coordinates (the method of Buondonno & De Luca, RA-L 2016, written for a vectorized
evaluation over the bodies, see the class docstring); :class:`AntagonisticOutputDynamics`
adds the transmissions (eqs. 37-39) and returns the Lie derivatives L_f h … L_f⁴ h of the
link output, L_f h, L_f² h of the stiffness output, and the decoupling matrix Q(x) of
eqs. 21-22 with its singularities, which raise :class:`~elastic_pin.errors.SingularDecoupling`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.lib.stride_tricks import as_strided
from numpy.typing import ArrayLike

from ._validation import FloatArray, _short, as_vector
from .arm import Arm
from .errors import InvalidArgument, SingularDecoupling, URDFError, WorkingRangeError
from .models.antagonistic import AntagonisticRobot
from .transmissions import ExponentialSpring

__all__ = [
    "AntagonisticOutputDynamics",
    "DecouplingDeterminants",
    "ForwardDynamicsDerivatives",
    "HigherOrderDynamics",
    "InverseDynamicsDerivatives",
    "LieDerivatives",
    "OutputDerivatives",
    "decoupling_matrix",
    "lie_derivatives",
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

    Cost. One ``pin.computeRNEADerivatives`` in C++ (it gives M, τ, c₃ = ∂τ/∂q q̇ + ∂τ/∂v q̈,
    the world axes s and the composite inertias, from which the body inertias follow by one
    product), a read of the n composite inertias, and a fixed number of NumPy calls (about 50,
    independent of n): each stage is one product of a row of stacked body vectors with
    block-diagonal (6n × 6n) cross-product or inertia matrices, and the chain sums are products
    with P. That is O(n²) arithmetic per stage, negligible next to the per-call overhead for
    the arms of this library (n ≤ 10: about 65 µs for two joints and 80 µs for eight on the
    benchmark machine, ``benchmarks/bench_feedback_linearization.py``); beyond a few tens of
    joints a body-by-body pass would be cheaper. Results are exact up to rounding.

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
        self._P = P
        self._Pt = np.ascontiguousarray(P.T)
        self._children = children
        self._composite = self._data.oYcrb
        self._g = np.array(model.gravity.vector, dtype=float)
        self._alloc()

    def _alloc(self) -> None:
        n = self.n
        N = 6 * n
        em, ef = _ROW_CROSS
        # Vectors of all bodies are stored "vector-major", an (n, 6) block per vector, so that a
        # row of several vectors is one contiguous (6n,) or (k·6n,) array. Per-body linear maps
        # become block-diagonal (6n, 6n) matrices and a stack of them one 2-D product:
        # K[0] = [crm(J)ᵀ, 2crm(A)ᵀ, crm(V)ᵀ] and K[1] = [crf(V)ᵀ, 2crf(A)ᵀ, crf(J)ᵀ] (blocks
        # ordered so that the products below read contiguous stacks); y @ crm(x)ᵀ = (x × y)ᵀ
        # and f @ crf(x)ᵀ = (x ×* f)ᵀ.
        self._E2 = np.hstack((em, ef))  # x @ E2 → [crm(x)ᵀ | crf(x)ᵀ] flattened
        self._E2_twice = 2.0 * self._E2
        K = np.zeros((2, 3, N, N))
        self._K = K
        # diag[level]: one (2, n, 6, 6) view of the diagonal blocks of K[0, slot_m] and
        # K[1, slot_f], written from [crm(X)ᵀ | crf(X)ᵀ] by one assignment.
        st = K.strides
        step = st[2] * 6 + st[3] * 6
        self._diag = {}
        for level, (slot_m, slot_f) in {"V": (2, 0), "A": (1, 1), "J": (0, 2)}.items():
            gap = st[0] + (slot_f - slot_m) * st[1]
            self._diag[level] = as_strided(K[0, slot_m], (2, n, 6, 6), (gap, step, st[2], st[3]))
        self._Km_all = K[0].reshape(3 * N, N)  # [crm(J)ᵀ; 2crm(A)ᵀ; crm(V)ᵀ]
        self._Km_AV = K[0, 1:].reshape(2 * N, N)
        self._Km_V = K[0, 2]
        self._Kf_V = K[1, 0]
        self._Kf_VA = K[1, :2].reshape(2 * N, N)
        self._Kf_AJ = K[1, 1:].reshape(2 * N, N)
        self._Kf_A2 = K[1, 1]
        self._tmp = np.zeros((n, 72))
        self._tmp_blocks = self._tmp.reshape(n, 2, 6, 6).transpose(1, 0, 2, 3)
        # Axis rows B = [s, ṡ, s̈, s⁽³⁾] (chain sums, s⁽³⁾), H = [s/2, ṡ] (s̈ = (s/2)·2crm(A)ᵀ +
        # ṡ·crm(V)ᵀ) and Bw = [s̈, 2ṡ, s] (τ̈ = Σ Bw·[F, Ḟ, F̈]). A chain sum Pᵀ(Σ_k c_k y_k)
        # is one product of [Pᵀc_0 | Pᵀc_1 | …] (n, kn) with the stacked rows (kn, 6).
        self._B = np.zeros((4, n, 6))
        self._H = np.zeros((2, n, 6))
        self._Bw = np.zeros((3, n, 6))
        self._coef = np.zeros((4, n))
        self._Pt3 = np.ascontiguousarray(self._Pt[:, None, :])
        # Motion rows the inertias multiply, [𝒟A', A', V, A, a_g, 𝒟A, 𝒟²A'] (a_g next to A: one
        # product gives [V × A, V × a_g]).
        self._Ym = np.zeros((7, n, 6))
        self._Ym[4] = self._g
        self._VxJ_rows = np.zeros((2, n, 6))  # [J, V × A']
        self._H2 = np.zeros((2, n, 6))  # [φ_A/2, φ₀]
        self._Rf = np.zeros((2, 2, n, 6))  # [[φ̇_A, φ̇₀], [φ̇₀, 0]]
        self._forces = np.zeros((3, n, 6))
        self._BI = np.zeros((N, N))  # block-diagonal world inertias
        self._BI_diag = as_strided(
            self._BI,
            (n, 6, 6),
            (self._BI.strides[0] * 6 + self._BI.strides[1] * 6, *self._BI.strides),
        )
        # A × a_g = −a_g × A: the row A @ (−crm(a_g))ᵀ.
        self._axg = -(self._g @ em).reshape(6, 6)
        self._tau_weights = np.array([1.0, 2.0, 1.0])[:, None, None]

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
        M, c3 = self._prepare(qv, v, a)
        tau = np.array(self._data.tau)
        ddtau = self._second(j, sn)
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
        a = np.array(pin.aba(self._model, self._data, qv, v, t0))
        M, c3 = self._prepare(qv, v, a)
        j = np.asarray(np.linalg.solve(M, t1 - c3), dtype=np.float64)
        c4 = self._second(j, None)
        snap = np.asarray(np.linalg.solve(M, t2 - c4), dtype=np.float64)
        return ForwardDynamicsDerivatives(a, j, snap)

    # -- the two halves of the pass ------------------------------------------------------------
    def _prepare(
        self, q: FloatArray, v: FloatArray, a: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Kinematics, M, c₃ and the body inertias at (q, q̇, q̈); returns (M, c₃) as copies."""
        data = self._data
        pin.computeRNEADerivatives(self._model, data, q, v, a)
        B = self._B
        B[0] = data.J.T  # world axes s_j
        np.multiply(B[0], 0.5, out=self._H[0])
        self._Bw[2] = B[0]
        # Chain-sum coefficients of [s, ṡ, s̈, s⁽³⁾] that depend on q̇, q̈ only.
        self._C_A = (self._Pt3 * np.array([a, v])).reshape(self.n, 2 * self.n)
        self._Pv = self._Pt * v
        composite = self._composite
        Y = np.array([composite[i].matrix() for i in range(1, self.n + 1)])
        self._BI_diag[...] = (self._children @ Y.reshape(self.n, 36)).reshape(self.n, 6, 6)
        self._v_row = v
        self._a_row = a
        c3 = data.dtau_dq @ v + data.dtau_dv @ a
        return np.array(data.M), c3

    def _second(self, j: FloatArray, sn: FloatArray | None) -> FloatArray:
        """τ̈ along the trajectory of :meth:`_prepare`'s (q, q̇, q̈) with q⁽³⁾ = j, q⁽⁴⁾ = sn."""
        n = self.n
        N = 6 * n
        B, H, Bw, Ym, c = self._B, self._H, self._Bw, self._Ym, self._coef
        Bflat = B.reshape(4 * n, 6)
        s, sd, sdd, s3 = B[0], B[1], B[2], B[3]
        E2, diag, tmp, blocks = self._E2, self._diag, self._tmp, self._tmp_blocks
        # Velocity V = Pᵀ(s q̇), ṡ = V × s, acceleration A = Pᵀ(ṡ q̇ + s q̈).
        V, A = Ym[2], Ym[3]
        np.matmul(self._Pv, s, out=V)
        np.matmul(V, E2, out=tmp)
        diag["V"][...] = blocks
        np.matmul(s.reshape(1, N), self._Km_V, out=sd.reshape(1, N))
        H[1] = sd
        np.multiply(sd, 2.0, out=Bw[1])
        np.matmul(self._C_A, Bflat[: 2 * n], out=A)
        np.matmul(A, self._E2_twice, out=tmp)
        diag["A"][...] = blocks
        # s̈ = V × ṡ + A × s; [V × A, V × a_g]; A × a_g.
        np.matmul(H.reshape(1, 2 * N), self._Km_AV, out=sdd.reshape(1, N))
        Bw[0] = sdd
        VxA, VxG = (Ym[3:5].reshape(2, N) @ self._Km_V).reshape(2, n, 6)
        AxG = A @ self._axg
        # Jerk J = Pᵀ(s q⁽³⁾ + 2ṡ q̈ + s̈ q̇); s⁽³⁾ = J × s + 2A × ṡ + V × s̈; V × J, V × (V × A').
        rows = self._VxJ_rows
        J = rows[0]
        c[0] = j
        c[1] = 2.0 * self._a_row
        c[2] = self._v_row
        c[3] = 0.0
        np.matmul((self._Pt3 * c[:3]).reshape(n, 3 * n), Bflat[: 3 * n], out=J)
        np.matmul(J, E2, out=tmp)
        diag["J"][...] = blocks
        np.matmul(B[:3].reshape(1, 3 * N), self._Km_all, out=s3.reshape(1, N))
        np.subtract(VxA, VxG, out=rows[1])
        VxJ, VxVxAp = (rows.reshape(2, N) @ self._Km_V).reshape(2, n, 6)
        # Snap Σ = Pᵀ(s q⁽⁴⁾ + 3ṡ q⁽³⁾ + 3s̈ q̈ + s⁽³⁾ q̇), then 𝒟²A' = Σ + A × a_g − 2V × J +
        # V × (V × A'), 𝒟A = J − V × A, 𝒟A' = 𝒟A + V × a_g, A' = A − a_g.
        c[0] = 0.0 if sn is None else sn
        c[1] = 3.0 * j
        c[2] = 3.0 * self._a_row
        c[3] = self._v_row
        DDAp = Ym[6]
        np.matmul((self._Pt3 * c).reshape(n, 4 * n), Bflat, out=DDAp)
        DDAp += AxG - 2.0 * VxJ + VxVxAp
        np.subtract(J, VxA, out=Ym[5])
        np.add(Ym[5], VxG, out=Ym[0])
        np.subtract(A, self._g, out=Ym[1])
        IY = (Ym.reshape(7, N) @ self._BI).reshape(7, n, 6)  # [I𝒟A', φ_A, φ₀, I A, ·, I𝒟A, I𝒟²A']
        IDAp, phiA, phi0, IA, _, IDA, IDDAp = IY
        # Forces (class docstring).
        VIDAp, VphiA, Vphi0, VIA = (IY[:4].reshape(4, N) @ self._Kf_V).reshape(4, n, 6)
        H2 = self._H2
        np.multiply(phiA, 0.5, out=H2[0])
        H2[1] = phi0
        AphiA_Jphi0 = (H2.reshape(1, 2 * N) @ self._Kf_AJ).reshape(n, 6)
        Aphi0_2 = (phi0.reshape(1, N) @ self._Kf_A2).reshape(n, 6)  # 2A ×* φ₀
        forces, Rf = self._forces, self._Rf
        np.add(Vphi0, phiA, out=forces[0])
        dphi0 = Rf[1, 0]
        np.add(Vphi0, IA, out=dphi0)
        Rf[0, 1] = dphi0
        np.add(VphiA, IDAp, out=Rf[0, 0])
        VdphiA_2Adphi0, Vdphi0 = (Rf.reshape(2, 2 * N) @ self._Kf_VA).reshape(2, n, 6)
        Aphi0_Vdphi0 = 0.5 * Aphi0_2 + Vdphi0
        np.add(Aphi0_Vdphi0, Rf[0, 0], out=forces[1])
        ddphi0 = Aphi0_Vdphi0 + VIA + IDA
        Vddphi0 = (ddphi0.reshape(1, N) @ self._Kf_V).reshape(n, 6)
        np.add(AphiA_Jphi0 + VdphiA_2Adphi0, Vddphi0 + VIDAp + IDDAp, out=forces[2])
        # Joint forces F = P f; τ̈_j = s̈ᵀF + 2ṡᵀḞ + sᵀF̈.
        F = self._P @ forces
        return np.asarray((Bw * F).sum(axis=(0, 2)))


# -- the antagonistic robot: Lie derivatives and decoupling matrix (Palli eqs. 14-22) --------
class LieDerivatives(NamedTuple):
    """Lie derivatives of the outputs y = [q, S] along the drift f(x) (Palli eqs. 14-20).

    The link output has relative degree 4 and the stiffness output relative degree 2:
    ``q⁽⁴⁾ = snap + Q_q u`` and ``S̈ = stiffness_acceleration + Q_S u`` with the decoupling
    matrix ``Q = [Q_q; Q_S]`` (eqs. 21-22). Palli's θ is the library's q.

    Attributes:
        q: h_q = q in [rad], shape ``(n,)``.
        dq: L_f h_q = q̇ in [rad/s].
        ddq: L_f² h_q = q̈ in [rad/s²].
        dddq: L_f³ h_q = q⁽³⁾ in [rad/s³].
        snap: L_f⁴ h_q in [rad/s⁴], the part of q⁽⁴⁾ that does not depend on u.
        stiffness: h_S = S in [N·m/rad], shape ``(n,)``.
        stiffness_rate: L_f h_S = Ṡ in [N·m/(rad·s)].
        stiffness_acceleration: L_f² h_S in [N·m/(rad·s²)], the part of S̈ without u.
        decoupling: Q(x) = [L_g L_f³ h_q; L_g L_f h_S], shape ``(2n, 2n)``, columns ordered
            like u = [τ_α, τ_β].
    """

    q: FloatArray
    dq: FloatArray
    ddq: FloatArray
    dddq: FloatArray
    snap: FloatArray
    stiffness: FloatArray
    stiffness_rate: FloatArray
    stiffness_acceleration: FloatArray
    decoupling: FloatArray

    @property
    def z(self) -> FloatArray:
        """Linearizing coordinates Φ(x) = [q, q̇, q̈, q⁽³⁾, S, Ṡ] (eqs. 14, 28), shape ``(6n,)``."""
        return np.concatenate(
            (self.q, self.dq, self.ddq, self.dddq, self.stiffness, self.stiffness_rate)
        )

    @property
    def drift(self) -> FloatArray:
        """[L_f⁴ h_q; L_f² h_S], the input-free part of [q⁽⁴⁾; S̈] (eq. 23), shape ``(2n,)``."""
        return np.concatenate((self.snap, self.stiffness_acceleration))


class OutputDerivatives(NamedTuple):
    """q⁽⁴⁾ and S̈ under a given input: ``drift + Q(x) u``, each shape ``(n,)``."""

    snap: FloatArray
    stiffness_acceleration: FloatArray


class DecouplingDeterminants(NamedTuple):
    """Per-joint factors of det Q(x) = Π det_i / det M(q).

    Q(x) = diag(M⁻¹, I)·R with R made of diagonal blocks, so joint i contributes the 2×2
    determinant det_i = −a_α b_β − a_β b_α of ``[[−a_α, a_β], [b_α, b_β]]``, where a_α =
    r_j r_m F'(ε_α)/J_α and a_β = r_j r_m F'(ε_β)/J_β (how the motor torques reach the link
    snap, eqs. 16-17) and b_α = r_j² r_m F''(ε_α)/J_α, b_β = r_j² r_m F''(ε_β)/J_β (how they
    reach S̈, eqs. 19-20).

    Attributes:
        det: det_i, shape ``(n,)``.
        scale: |a_α b_β| + |a_β b_α|, the size det_i is compared with, shape ``(n,)``.
        singular: ``True`` where |det_i| ≤ tol·scale_i (or scale_i = 0).
    """

    det: FloatArray
    scale: FloatArray
    singular: np.ndarray


class _Evaluation(NamedTuple):
    """Everything one state gives, for the law and for :class:`LieDerivatives`."""

    q: FloatArray
    dq: FloatArray
    ddq: FloatArray
    dddq: FloatArray
    M: FloatArray
    ddtau_drift_minus_c4: FloatArray  # τ̈ with u = 0 minus c₄: M L_f⁴h
    stiffness: FloatArray
    stiffness_rate: FloatArray
    stiffness_acceleration: FloatArray
    a_alpha: FloatArray
    a_beta: FloatArray
    b_alpha: FloatArray
    b_beta: FloatArray
    eps: FloatArray


class AntagonisticOutputDynamics:
    """Lie derivatives, decoupling matrix and its singularities for an antagonistic robot.

    With the transmission torque φ = r_j(F(ε_α) − F(ε_β)) (eqs. 37-39), the link torque is
    τ = −φ − D q̇ and RNEA(q, q̇, q̈) = τ. Its derivatives follow from the element's F', F'',
    F''' and the motor equations J_m α̈ = τ_α − B_m α̇ − r_m F(ε_α) (eqs. 2-3): τ̇ = −φ̇ − D q̈
    with φ̇ = r_j(F'_α ε̇_α − F'_β ε̇_β), and τ̈ = −φ̈ − D q⁽³⁾ with φ̈ = r_j(F''_α ε̇_α² + F'_α ε̈_α −
    F''_β ε̇_β² − F'_β ε̈_β), where ε̈_α = r_m α̈ + r_j q̈ carries τ_α. Then q⁽³⁾ = M⁻¹(τ̇ − c₃) and
    q⁽⁴⁾ = M⁻¹(τ̈ − c₄) (:class:`HigherOrderDynamics`), S = r_j²(F'_α + F'_β), Ṡ = r_j²(F''_α ε̇_α
    + F''_β ε̇_β) and S̈ = r_j²(F'''_α ε̇_α² + F''_α ε̈_α + F'''_β ε̇_β² + F''_β ε̈_β).

    The decoupling matrix is Q = [[−M⁻¹ diag(r_j r_m F'_α/J_α), M⁻¹ diag(r_j r_m F'_β/J_β)],
    [diag(r_j² r_m F''_α/J_α), diag(r_j² r_m F''_β/J_β)]], i.e. Palli's eq. 21 with
    ∂φ/∂α = r_j r_m F'_α, ∂φ/∂β = −r_j r_m F'_β, ∂S/∂α = r_j² r_m F''_α, ∂S/∂β = r_j² r_m F''_β,
    except for the sign of the link rows: eq. 1 puts +φ on the left, so q⁽⁴⁾ contains −M⁻¹φ_α α̈
    and eqs. 16-17 have lost a minus sign (re-derived here; eqs. 45 and 52 inherit it). The
    external tool wrench is not part of these outputs.

    Args:
        robot: The antagonistic robot (revolute, prismatic or helical joints).
        singularity_tol: Relative threshold of the per-joint determinant test, see
            :class:`DecouplingDeterminants`.
    """

    def __init__(self, robot: AntagonisticRobot, *, singularity_tol: float = 1e-9) -> None:
        if not isinstance(robot, AntagonisticRobot):
            raise InvalidArgument(
                f"`robot` must be an AntagonisticRobot, got {type(robot).__name__}"
            )
        tol = float(singularity_tol)
        if not (np.isfinite(tol) and 0.0 <= tol < 1.0):
            raise InvalidArgument(f"`singularity_tol` must be in [0, 1), got {singularity_tol!r}")
        self.robot = robot
        self.singularity_tol = tol
        self.dynamics = HigherOrderDynamics(robot.arm)
        n = robot.n
        self.n = n
        self._law = robot.spring._eval  # the element's hook for checked float arrays
        self._forces_and_derivatives = self._generic_law
        spring = robot.spring
        if type(spring) is ExponentialSpring:
            # F = k(e^{bε} − 1), F⁽ᵏ⁾ = k bᵏ e^{bε}: one exponential for all four (eq. 47).
            k = np.broadcast_to(spring.k, (n,)).astype(float)
            b = np.broadcast_to(spring.b, (n,)).astype(float)
            self._exp_rate = b
            self._exp_scale = np.stack([k * b**order for order in range(4)])[:, None, :]
            self._forces_and_derivatives = self._exponential_law
        self._rj = np.array(robot.joint_radius, dtype=float)
        self._rm = np.array(robot.motor_radius, dtype=float)
        jm = np.array(robot.motor_inertia, dtype=float)
        bm = np.array(robot.motor_damping, dtype=float)
        self._inv_jm = (1.0 / jm).reshape(2, n)
        self._bm_over_jm = (bm / jm).reshape(2, n)
        self._damping = np.array(robot.link_damping, dtype=float)
        # ε = E x and ε̇ = E ẋ-part: ε_α = r_m α + r_j q, ε_β = r_m β − r_j q (eqs. 37-38).
        idx = np.arange(n)
        E = np.zeros((2 * n, 6 * n))
        E[idx, idx] = self._rj
        E[idx, 2 * n + idx] = self._rm
        E[n + idx, idx] = -self._rj
        E[n + idx, 4 * n + idx] = self._rm
        self._E = E
        self._Ed = np.roll(E, n, axis=1)  # the same on [q̇, α̇, β̇]
        self._sign = np.array([[1.0], [-1.0]])
        self._motor_velocity = np.concatenate(
            (np.arange(3 * n, 4 * n), np.arange(5 * n, 6 * n))
        ).reshape(2, n)
        # M⁻¹b by the articulated-body algorithm on a gravity-free copy with zero velocity.
        model0 = pin.Model(robot.arm.model)
        model0.gravity = pin.Motion.Zero()
        self._model0 = model0
        self._data0 = model0.createData()
        self._zero = np.zeros(n)

    # -- evaluation ------------------------------------------------------------------------------
    def _solve_M(self, q: FloatArray, b: FloatArray) -> FloatArray:
        return np.array(pin.aba(self._model0, self._data0, q, self._zero, b))

    def _generic_law(self, eps: FloatArray) -> FloatArray:
        law = self._law
        return np.array([law(eps, 0), law(eps, 1), law(eps, 2), law(eps, 3)])

    def _exponential_law(self, eps: FloatArray) -> FloatArray:
        out = self._exp_scale * np.exp(self._exp_rate * eps)
        out[0] -= self._exp_scale[0]  # k(e^{bε} − 1); ε < 0 keeps the difference well scaled
        return out

    def _evaluate(self, x: FloatArray) -> _Evaluation:
        n = self.n
        q, dq = x[:n], x[n : 2 * n]
        rj, rm, sign = self._rj, self._rm, self._sign
        eps = (self._E @ x).reshape(2, n)
        deps = (self._Ed @ x).reshape(2, n)
        F0, F1, F2, F3 = self._forces_and_derivatives(eps)
        D = self._damping
        tau = rj * (F0[1] - F0[0]) - D * dq
        ho = self.dynamics
        ddq = np.array(pin.aba(ho._model, ho._data, q, dq, tau))
        # Motor accelerations without input (eqs. 2-3) and ε̈ without input.
        ddm = -self._bm_over_jm * x[self._motor_velocity] - self._inv_jm * (rm * F0)
        dde = rm * ddm + sign * (rj * ddq)
        F1de = F1 * deps
        dtau = rj * (F1de[1] - F1de[0]) - D * ddq
        M, c3 = ho._prepare(q, dq, ddq)
        dddq = self._solve_M(q, dtau - c3)
        c4 = ho._second(dddq, None)
        F2dede = F2 * deps * deps
        ddphi = F2dede + F1 * dde
        ddtau = rj * (ddphi[1] - ddphi[0]) - D * dddq
        rj2 = rj * rj
        S = rj2 * (F1[0] + F1[1])
        F2de = F2 * deps
        dS = rj2 * (F2de[0] + F2de[1])
        ddS_terms = F3 * deps * deps + F2 * dde
        ddS = rj2 * (ddS_terms[0] + ddS_terms[1])
        inv_jm = self._inv_jm
        a = (rj * rm) * F1 * inv_jm
        b = (rj2 * rm) * F2 * inv_jm
        return _Evaluation(
            q=q,
            dq=dq,
            ddq=ddq,
            dddq=dddq,
            M=M,
            ddtau_drift_minus_c4=ddtau - c4,
            stiffness=S,
            stiffness_rate=dS,
            stiffness_acceleration=ddS,
            a_alpha=a[0],
            a_beta=a[1],
            b_alpha=b[0],
            b_beta=b[1],
            eps=eps,
        )

    # -- public -----------------------------------------------------------------------------------
    def lie_derivatives(self, x: ArrayLike, *, check: bool = False) -> LieDerivatives:
        """L_f h … L_f⁴ h of the link output, L_f h, L_f² h of the stiffness output, and Q(x).

        Args:
            x: State ``[q, q̇, α, α̇, β, β̇]``, shape ``(6n,)``.
            check: Raise :class:`~elastic_pin.errors.SingularDecoupling` where Q(x) is singular.
        """
        xv = self.robot.check_state(x)
        ev = self._evaluate(xv)
        if check:
            self._raise_if_singular(xv, ev)
        snap = self._solve_M(ev.q, ev.ddtau_drift_minus_c4)
        return LieDerivatives(
            q=ev.q.copy(),
            dq=ev.dq.copy(),
            ddq=ev.ddq,
            dddq=ev.dddq,
            snap=snap,
            stiffness=ev.stiffness,
            stiffness_rate=ev.stiffness_rate,
            stiffness_acceleration=ev.stiffness_acceleration,
            decoupling=self._decoupling(ev),
        )

    def _decoupling(self, ev: _Evaluation) -> FloatArray:
        n = self.n
        Minv = np.linalg.inv(ev.M)
        Q = np.zeros((2 * n, 2 * n))
        Q[:n, :n] = -Minv * ev.a_alpha[None, :]
        Q[:n, n:] = Minv * ev.a_beta[None, :]
        idx = np.arange(n)
        Q[n + idx, idx] = ev.b_alpha
        Q[n + idx, n + idx] = ev.b_beta
        return Q

    def decoupling_matrix(self, x: ArrayLike) -> FloatArray:
        """Q(x) (eqs. 21-22 with the sign of eq. 1, see the class docstring), ``(2n, 2n)``."""
        return self._decoupling(self._evaluate(self.robot.check_state(x)))

    def output_derivatives(self, x: ArrayLike, u: ArrayLike | None = None) -> OutputDerivatives:
        """q⁽⁴⁾ and S̈ at state x under motor torques u = [τ_α, τ_β] (``None``: zero)."""
        lie = self.lie_derivatives(x)
        uv = self.robot.check_input(u)
        out = lie.drift + lie.decoupling @ uv
        n = self.n
        return OutputDerivatives(out[:n], out[n:])

    def state_from_outputs(
        self,
        q: ArrayLike,
        dq: ArrayLike,
        ddq: ArrayLike,
        dddq: ArrayLike,
        stiffness: ArrayLike,
        stiffness_rate: ArrayLike,
    ) -> FloatArray:
        """The state x with Φ(x) = [q, q̇, q̈, q⁽³⁾, S, Ṡ]: the inverse of eq. 14.

        The link equation gives the transmission torque φ = −RNEA(q, q̇, q̈) − D q̇; with the
        stiffness S this fixes the two deflections of each joint (the element's
        ``antagonistic_deflections``), hence α and β (eqs. 37-38). Differentiating,
        φ̇ = −(M q⁽³⁾ + c₃) − D q̈ and Ṡ are linear in (ε̇_α, ε̇_β) with the 2×2 matrix
        [[r_j F'_α, −r_j F'_β], [r_j² F''_α, r_j² F''_β]], regular exactly where Q(x) is.

        Args:
            q: Link positions in [rad], shape ``(n,)``.
            dq: q̇ in [rad/s], shape ``(n,)``.
            ddq: q̈ in [rad/s²], shape ``(n,)``.
            dddq: q⁽³⁾ in [rad/s³], shape ``(n,)``.
            stiffness: S in [N·m/rad], positive, shape ``(n,)``.
            stiffness_rate: Ṡ in [N·m/(rad·s)], shape ``(n,)``.

        Raises:
            WorkingRangeError: No deflections in the working range give φ and S.
            SingularDecoupling: The velocity equations are singular there.
        """
        n = self.n
        named = (("q", q), ("dq", dq), ("ddq", ddq), ("dddq", dddq))
        qv, v, a, j = (as_vector(name, value, n) for name, value in named)
        S = as_vector("stiffness", stiffness, n)
        dS = as_vector("stiffness_rate", stiffness_rate, n)
        if np.any(S <= 0.0):
            raise InvalidArgument(f"`stiffness` must be positive, got {_short(S)}")
        rj, rm, D = self._rj, self._rm, self._damping
        ho = self.dynamics
        M, c3 = ho._prepare(qv, v, a)
        phi = -np.array(ho._data.tau) - D * v
        sol = self.robot.spring.antagonistic_deflections(phi / rj, S / rj**2)
        if np.any(sol.failed):
            bad = "; ".join(f"joint {i}: {sol.reason[i]}" for i in np.nonzero(sol.failed)[0])
            raise WorkingRangeError(
                f"no deflections of {self.robot.spring!r} give the torque {_short(phi)} N·m "
                f"and stiffness {_short(S)} N·m/rad: {bad}"
            )
        eps = np.array([sol.eps_alpha, sol.eps_beta])
        dphi = -(M @ j + c3) - D * a
        F1, F2 = self._law(eps, 1), self._law(eps, 2)
        # rj(F'_α ε̇_α − F'_β ε̇_β) = φ̇ and rj²(F''_α ε̇_α + F''_β ε̇_β) = Ṡ, joint by joint.
        a11, a12 = rj * F1[0], -rj * F1[1]
        a21, a22 = rj**2 * F2[0], rj**2 * F2[1]
        det = a11 * a22 - a12 * a21
        scale = np.abs(a11 * a22) + np.abs(a12 * a21)
        if np.any((np.abs(det) <= self.singularity_tol * scale) | (scale == 0.0)):
            raise SingularDecoupling(
                f"the stiffness and torque rates cannot be set independently at deflections "
                f"eps_alpha = {_short(eps[0])} m, eps_beta = {_short(eps[1])} m (Q(x) is "
                "singular there)"
            )
        de_alpha = (dphi * a22 - a12 * dS) / det
        de_beta = (a11 * dS - a21 * dphi) / det
        return np.concatenate(
            (
                qv,
                v,
                (eps[0] - rj * qv) / rm,
                (de_alpha - rj * v) / rm,
                (eps[1] + rj * qv) / rm,
                (de_beta + rj * v) / rm,
            )
        )

    def determinants(self, x: ArrayLike) -> DecouplingDeterminants:
        """The per-joint factors of det Q(x) and which of them vanish."""
        return self._determinants(self._evaluate(self.robot.check_state(x)))

    def _determinants(self, ev: _Evaluation) -> DecouplingDeterminants:
        p = ev.a_alpha * ev.b_beta
        r = ev.a_beta * ev.b_alpha
        det = -p - r
        scale = np.abs(p) + np.abs(r)
        singular = (np.abs(det) <= self.singularity_tol * scale) | (scale == 0.0)
        return DecouplingDeterminants(det=det, scale=scale, singular=singular)

    def check_decoupling(self, x: ArrayLike) -> DecouplingDeterminants:
        """The determinants of :meth:`determinants`; raises where Q(x) is singular.

        Raises:
            SingularDecoupling: Q(x) is singular; the message gives the state, the joint and
                the reason (eqs. 19-21, 45-46).
        """
        xv = self.robot.check_state(x)
        ev = self._evaluate(xv)
        return self._raise_if_singular(xv, ev)

    def _raise_if_singular(self, x: FloatArray, ev: _Evaluation) -> DecouplingDeterminants:
        dets = self._determinants(ev)
        if np.any(dets.singular):
            raise SingularDecoupling(self._singularity_message(x, ev, dets))
        return dets

    def _singularity_message(
        self, x: FloatArray, ev: _Evaluation, dets: DecouplingDeterminants
    ) -> str:
        names = self.robot.arm.joint_names
        F1, F2 = self._law(ev.eps, 1), self._law(ev.eps, 2)
        parts = []
        for i in np.nonzero(dets.singular)[0]:
            head = (
                f"joint {names[i]!r} (index {i}) at eps_alpha = {ev.eps[0, i]:.6g} m, "
                f"eps_beta = {ev.eps[1, i]:.6g} m, S = {ev.stiffness[i]:.6g} N·m/rad, "
                f"F' = ({F1[0, i]:.6g}, {F1[1, i]:.6g}) N/m, "
                f"F'' = ({F2[0, i]:.6g}, {F2[1, i]:.6g}) N/m^2"
            )
            if F2[0, i] == 0.0 and F2[1, i] == 0.0:
                why = (
                    "dS/dalpha = dS/dbeta = 0: the motors cannot change this joint's "
                    "stiffness (a linear element, k2 = 0 in eq. 40)"
                )
            else:
                why = (
                    "F'(eps_alpha) F''(eps_beta) + F'(eps_beta) F''(eps_alpha) = 0: the motors "
                    "cannot set link torque and stiffness independently (for the quadratic "
                    "law this is S = 0, eq. 46)"
                )
            parts.append(f"{head}: {why} (det = {dets.det[i]:.3g}, scale {dets.scale[i]:.3g})")
        return f"decoupling matrix Q(x) is singular at x = {_short(x)}: " + "; ".join(parts)


def lie_derivatives(robot: AntagonisticRobot, x: ArrayLike) -> LieDerivatives:
    """:meth:`AntagonisticOutputDynamics.lie_derivatives` of a one-off evaluator."""
    return AntagonisticOutputDynamics(robot).lie_derivatives(x)


def decoupling_matrix(robot: AntagonisticRobot, x: ArrayLike) -> FloatArray:
    """:meth:`AntagonisticOutputDynamics.decoupling_matrix` of a one-off evaluator."""
    return AntagonisticOutputDynamics(robot).decoupling_matrix(x)
