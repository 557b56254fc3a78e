"""The Cartesian law's equilibrium residual with roll-pitch-yaw task rows, over boxes: the
orientation part of :class:`~.equilibrium_residual.CartesianLawResidual`.

With the pose x₆ = [p; rpy], the task rows x = S x₆, the analytic Jacobian
J_A = [J_v; E⁻¹J_ω] (:func:`elastic_pin.arm.rpy_rate_map`) and f₆ = SᵀK_P(x_d − S x₆(θ̃)) split into
a force f_p and an angle part f_o, the law at rest gives (θ̃ = q + K⁻¹(g(q) − g(q_d)))

    F(q) = J_vᵀ f_p + J_ωᵀ w + g_c − g(q),    w = E⁻ᵀ f_o,

and, differentiating at θ̃ (∂ω_a/∂q_b = ω_b × ω_a for b an ancestor of a,
∂E⁻¹/∂q_b = Σ_{k=p,y} ∂E⁻¹/∂k · (J_A)_{k,b}, ∂f₆/∂q = −SᵀK_P S J_A),

    ∂F/∂q = (H_f + C_ω(w) + J_ωᵀ [M_p M_y] [J_A,p; J_A,y] − J_tᵀK_P J_t [+ G(θ̃)]) D − G(q),

with H_f the position curvature of :mod:`.tool_enclosure` for f_p, C_ω(w)_{ab} = (ω_b × ω_a)·w,
M_k = (∂E⁻¹/∂k)ᵀ f_o, J_t = S J_A and D = I + K⁻¹G(q). The angle error is the law's wrapped
one; within (−π, π) the wrap is the identity. Boxes whose enclosure may touch the RPY
singularity (a pitch within 0.01 rad of ±π/2), the ±π wrap of roll or yaw, or an angle error
outside (−π, π) are not enclosed: their F and ∂F/∂q are (−∞, ∞), which the branch and bound
reads as undecided (:mod:`.orientation_enclosure`).
"""

from __future__ import annotations

import numpy as np

from .._validation import FloatArray
from .intervals import Interval, matmul, matvec, stack
from .orientation_enclosure import rate_map, rpy_angles
from .tool_enclosure import ToolEnclosure

__all__ = ["PoseRows"]


def _transpose(A: Interval) -> Interval:
    return Interval(np.swapaxes(A.lo, -1, -2), np.swapaxes(A.hi, -1, -2))


class PoseRows:
    """The orientation-row enclosure, mixed into the Cartesian residual (module docstring).

    Attributes:
        n: Number of joints.
        mode: The gravity mode (``"constant"`` or ``"online"``).
    """

    n: int
    mode: str
    _enclosure: ToolEnclosure
    _S: FloatArray
    _x_d: FloatArray
    _K_P: FloatArray
    _kinv_iv: Interval
    _g_d: FloatArray

    def _enclose_pose(
        self, box: Interval, g: Interval, G: Interval, tt: Interval, jacobian: bool
    ) -> tuple[Interval, Interval | None]:
        enc = self._enclosure
        n = self.n
        with np.errstate(all="ignore"):
            x, Jv, axes = enc.tool(tt)
            rpy, ok = rpy_angles(enc.rotation(tt))
            x6 = Interval(np.concatenate([x.lo, rpy.lo], -1), np.concatenate([x.hi, rpy.hi], -1))
            S = Interval.point(self._S)
            ST = _transpose(S)
            KP = Interval.point(self._K_P)
            err = Interval.point(self._x_d) - matvec(S, x6)
            angle_rows = np.flatnonzero(self._S[:, 3:].any(axis=-1))
            if len(angle_rows):
                inside = (err.lo[:, angle_rows] > -np.pi) & (err.hi[:, angle_rows] < np.pi)
                ok &= inside.all(axis=-1)
            f6 = matvec(ST, matvec(KP, err))
            f_p, f_o = f6[..., :3], f6[..., 3:]
            E_inv, dp, dy = rate_map(rpy)
            Jw = stack(axes, axis=-1)  # (B, 3, n)
            JwT = _transpose(Jw)
            w = matvec(_transpose(E_inv), f_o)
            F = matvec(_transpose(Jv), f_p) + matvec(JwT, w) - g
            Gt = None
            if self.mode == "constant":
                F = F + self._g_d
            else:
                gt, Gt = enc(tt)
                F = F + gt
            dF: Interval | None = None
            if jacobian:
                JA = Interval(
                    np.concatenate([Jv.lo, matmul(E_inv, Jw).lo], -2),
                    np.concatenate([Jv.hi, matmul(E_inv, Jw).hi], -2),
                )
                Jt = matmul(S, JA)
                M = stack([matvec(_transpose(dp), f_o), matvec(_transpose(dy), f_o)], axis=-1)
                rate_term = matmul(JwT, matmul(M, JA[..., 4:6, :]))
                inner = (
                    enc.curvature(f_p, Jv, axes)
                    + enc.angular_curvature(w, axes)
                    + rate_term
                    - matmul(_transpose(Jt), matmul(KP, Jt))
                )
                if Gt is not None:
                    inner = inner + Gt
                kinv = Interval(self._kinv_iv.lo[:, None], self._kinv_iv.hi[:, None])
                D = Interval.point(np.eye(n)) + kinv * G
                dF = matmul(inner, D) - G
        bad = ~ok
        F = Interval(np.where(bad[:, None], -np.inf, F.lo), np.where(bad[:, None], np.inf, F.hi))
        if dF is not None:
            b3 = bad[:, None, None]
            dF = Interval(np.where(b3, -np.inf, dF.lo), np.where(b3, np.inf, dF.hi))
        return F, dF
