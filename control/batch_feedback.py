"""Vectorized step of a batch of feedback-linearizing laws (Palli et al. 2007, eqs. 23, 30-31).

The kernel behind :class:`~elastic_pin.control.ControllerBatch` when every member is a
:class:`~elastic_pin.control.FeedbackLinearization`. Each member evaluates its own output
dynamics at its row's state (the Lie derivatives, M(q) and the factors of Q(x): Pinocchio has
no batched form of that pass, so it loops) and its own references q_d(t), S_d(t); the outer
law v_q = q_d⁽⁴⁾ + Σ_k K_k(q_d⁽ᵏ⁾ − L_fᵏh), v_S = S̈_d + Σ_k K_kˢ(S_d⁽ᵏ⁾ − L_fᵏh_S) (eqs.
30-31), the singularity test of Q and the joint-by-joint solve u = Q⁻¹(v − L_f h) (eq. 23) run
over the whole batch with the members' gains stacked.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from elastic_pin._validation import FloatArray
from elastic_pin.models.base import Measurement

from .batch import member_error
from .feedback_linearization import FeedbackLinearization

__all__ = ["FeedbackKernel"]


class FeedbackKernel:
    """B :class:`~elastic_pin.control.FeedbackLinearization` laws on robots with the same n.

    Loops over the members: ``outputs.evaluate`` (``pin.computeRNEADerivatives``, ``pin.aba``
    and the NumPy jerk/snap pass) and the reference evaluations (once per distinct reference
    object). Over the batch: the state assembly, the outer law, the test of det Q and the
    solve.

    Args:
        members: The laws.

    Attributes:
        kind: ``"FeedbackLinearization"``.
        motors: 2n, the width of ``theta`` and ``dtheta``.
        joints: n, the width of ``q`` and ``dq``.
        needs: The signals the law needs.
    """

    kind = "FeedbackLinearization"
    needs = ("dtheta", "q", "dq")

    def __init__(self, members: Sequence[FeedbackLinearization]) -> None:
        self.members = list(members)
        n = members[0].robot.n
        self.joints, self.motors = n, 2 * n
        self._n = n
        B = len(members)
        self._Kq = np.array([law.gains.position.T for law in members])  # (B, 4, n)
        self._Ks = np.array([law.gains.stiffness.T for law in members])  # (B, 2, n)
        self._tol2 = np.array([law.outputs.singularity_tol**2 for law in members])[:, None]
        self._Z = np.empty((B, 4, n))
        self._Zs = np.empty((B, 2, n))
        # Mᵀ row by row: Pinocchio's M is column-major, and its transposed stack multiplies
        # through the same BLAS path as each law's ``M @ v``.
        self._MT = np.empty((B, n, n))
        self._drift = np.empty((B, 2, n))  # [M L_f⁴h, L_f²h_S]
        self._ab = np.empty((B, 4, n))  # a_α, a_β, b_α, b_β
        self._rq = np.empty((B, 5, n))
        self._rs = np.empty((B, 3, n))

    @classmethod
    def build(
        cls, members: Sequence[FeedbackLinearization], threads: int
    ) -> FeedbackKernel | None:
        """The kernel, or ``None`` when the members' robots differ in n.

        Args:
            members: The laws.
            threads: Unused (no batched Pinocchio call applies), kept for a uniform call.
        """
        del threads
        if len({law.robot.n for law in members}) != 1:
            return None
        return cls(members)

    def __call__(self, t: float, m: Measurement) -> FloatArray:
        """Torques ``(B, 2n)``."""
        n = self._n
        assert m.q is not None and m.dq is not None and m.dtheta is not None
        th, dth = m.theta, m.dtheta
        X = np.concatenate((m.q, m.dq, th[:, :n], dth[:, :n], th[:, n:], dth[:, n:]), axis=1)
        finite = np.isfinite(X.sum(axis=1))
        Z, Zs, MT, drift, ab, RQ, RS = (
            self._Z,
            self._Zs,
            self._MT,
            self._drift,
            self._ab,
            self._rq,
            self._rs,
        )
        pos_cache: dict[int, FloatArray] = {}
        stiff_cache: dict[int, FloatArray] = {}
        for i, law in enumerate(self.members):
            try:
                if not finite[i]:
                    law.control(t, X[i])  # raises the member's own error for this state
                ev = law.outputs.evaluate(X[i], check=False)
                pref, sref = law.position_reference, law.stiffness_reference
                rq = pos_cache.get(id(pref))
                if rq is None:
                    rq = pos_cache[id(pref)] = pref.evaluate(t, 4)
                rs = stiff_cache.get(id(sref))
                if rs is None:
                    rs = stiff_cache[id(sref)] = sref.evaluate(t, 2)
            except Exception as exc:
                raise member_error(i, exc) from exc
            Z[i, 0], Z[i, 1], Z[i, 2], Z[i, 3] = ev.q, ev.dq, ev.ddq, ev.dddq
            Zs[i, 0], Zs[i, 1] = ev.stiffness, ev.stiffness_rate
            MT[i] = ev.M.T
            drift[i, 0], drift[i, 1] = ev.ddtau_drift_minus_c4, ev.stiffness_acceleration
            ab[i, 0], ab[i, 1], ab[i, 2], ab[i, 3] = ev.a_alpha, ev.a_beta, ev.b_alpha, ev.b_beta
            RQ[i], RS[i] = rq, rs
        v_q = RQ[:, 4] + (self._Kq * (RQ[:, :4] - Z)).sum(axis=1)
        v_s = RS[:, 2] + (self._Ks * (RS[:, :2] - Zs)).sum(axis=1)
        r1 = np.matmul(MT.transpose(0, 2, 1), v_q[:, :, None])[:, :, 0] - drift[:, 0]
        r2 = v_s - drift[:, 1]
        aa, ab_, ba, bb = ab[:, 0], ab[:, 1], ab[:, 2], ab[:, 3]
        p, r = aa * bb, ab_ * ba
        det = -p - r
        pmr = p - r
        regular = (det * det > self._tol2 * (pmr * pmr)).all(axis=1)
        if not regular.all():
            for i in np.nonzero(~regular)[0].tolist():
                law = self.members[i]
                try:  # evaluate again: a law in several rows reuses its work buffers
                    law.outputs.raise_if_singular(law.outputs.evaluate(X[i], check=False))
                except Exception as exc:
                    raise member_error(int(i), exc) from exc
        u = np.empty((len(self.members), 2 * n))
        u[:, :n] = (r1 * bb - ab_ * r2) / det
        u[:, n:] = (-aa * r2 - ba * r1) / det
        return u
