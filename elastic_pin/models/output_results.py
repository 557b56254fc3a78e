"""The results of the output dynamics of antagonistic robots (Palli eqs. 14-22), as named tuples.

:class:`~elastic_pin.models.output_dynamics.AntagonisticOutputDynamics` returns these: the Lie
derivatives of the link and stiffness outputs (eqs. 14-20), the outputs' derivatives in
linearizing coordinates, the per-joint determinants of the decoupling matrix Q(x) (eqs. 21-22,
45-46, 52), and one evaluation that carries what a control step needs of all of them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._validation import FloatArray

__all__ = ["DecouplingDeterminants", "LieDerivatives", "OutputDerivatives", "OutputEvaluation"]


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
    """q⁽⁴⁾ and S̈ under a given input: ``drift + Q(x) u``, each shape ``(n,)``.

    Attributes:
        snap: Link snap q⁽⁴⁾ in [rad/s⁴].
        stiffness_acceleration: Second time derivative S̈ of the joint stiffness in
            [N·m/(rad·s²)].
    """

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
        scale: ``|a_α b_β| + |a_β b_α|``, the size det_i is compared with, shape ``(n,)``.
        singular: ``True`` where ``|det_i| ≤ tol·scale_i`` (or scale_i = 0).
    """

    det: FloatArray
    scale: FloatArray
    singular: np.ndarray


class OutputEvaluation(NamedTuple):
    """Everything one state gives, in the form a feedback-linearizing controller uses it.

    The result of
    :meth:`~elastic_pin.models.output_dynamics.AntagonisticOutputDynamics.evaluate`. Per joint
    i the outputs obey
    ``M q⁽⁴⁾ = ddtau_drift_minus_c4 − a_alpha τ_α + a_beta τ_β`` and ``S̈ =
    stiffness_acceleration + b_alpha τ_α + b_beta τ_β`` (eqs. 16-20, link rows with the sign
    of eq. 1).

    Attributes:
        x: The state evaluated, ``(6n,)`` (the caller's array when it was already valid).
        q: Link positions in [rad], ``(n,)`` (a view of ``x``).
        dq: Link velocities in [rad/s], ``(n,)`` (a view of ``x``).
        ddq: q̈ = L_f² h_q in [rad/s²], ``(n,)``.
        dddq: q⁽³⁾ = L_f³ h_q in [rad/s³], ``(n,)``.
        M: Mass matrix M(q) in [kg·m²], ``(n, n)``.
        ddtau_drift_minus_c4: τ̈ with u = 0 minus c₄, i.e. M L_f⁴ h_q, in [N·m/s²], ``(n,)``.
        stiffness: S in [N·m/rad], ``(n,)``.
        stiffness_rate: Ṡ = L_f h_S in [N·m/(rad·s)], ``(n,)``.
        stiffness_acceleration: L_f² h_S in [N·m/(rad·s²)], ``(n,)``.
        a_alpha: r_j r_m F'(ε_α)/J_α, how τ_α reaches M q⁽⁴⁾ (with a minus sign), ``(n,)``.
        a_beta: r_j r_m F'(ε_β)/J_β, how τ_β reaches M q⁽⁴⁾, ``(n,)``.
        b_alpha: r_j² r_m F''(ε_α)/J_α, how τ_α reaches S̈, ``(n,)``.
        b_beta: r_j² r_m F''(ε_β)/J_β, how τ_β reaches S̈, ``(n,)``.
        eps: Deflections [ε_α; ε_β] in [m], ``(2, n)``.
    """

    x: FloatArray
    q: FloatArray
    dq: FloatArray
    ddq: FloatArray
    dddq: FloatArray
    M: FloatArray
    ddtau_drift_minus_c4: FloatArray
    stiffness: FloatArray
    stiffness_rate: FloatArray
    stiffness_acceleration: FloatArray
    a_alpha: FloatArray
    a_beta: FloatArray
    b_alpha: FloatArray
    b_beta: FloatArray
    eps: FloatArray
