"""Different transmission laws on different joints, as one element acting on the joint axis.

An antagonistic robot (Palli eqs. 37-39) takes one element whose constants are scalars or one
value per joint. :func:`combine_elements` turns a sequence of per-joint elements into such an
element: elements of one built-in law stack into a single vectorized element of that law (its
constants become per-joint vectors, so every evaluation stays one NumPy call);
mixed or user-defined laws become a :class:`JointwiseElement`, which evaluates element j on
ε[..., j] and solves the antagonistic preset joint by joint.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..errors import InvalidArgument
from .element import (
    ForceKernel,
    KernelFunction,
    TransmissionElement,
    WorkingRange,
    as_deflection,
)
from .laws import BUILTIN_LAWS
from .presets import PairSolution

__all__ = ["JointwiseElement", "combine_elements"]


class JointwiseElement(TransmissionElement):
    """Different laws on different joints: element j acts on ε[..., j].

    Args:
        elements: One element with scalar constants per joint.
    """

    law = "jointwise"

    def __init__(self, elements: Sequence[TransmissionElement]) -> None:
        self.elements = tuple(elements)
        ranges = [e.working_range for e in self.elements]
        lo = np.array([float(r.lower) for r in ranges])
        hi = np.array([float(r.upper) for r in ranges])
        super().__init__((lo, hi))

    def parameters(self) -> dict[str, FloatArray]:
        return {}

    def _compute_derivatives(self, eps: FloatArray, upto: int) -> FloatArray:
        n = len(self.elements)
        shape = np.broadcast_shapes(eps.shape, (n,))
        e = np.broadcast_to(eps, shape)
        out = np.empty((upto + 1, *shape))
        for j, el in enumerate(self.elements):
            out[..., j] = el.derivatives(e[..., j], upto)
        return out

    def _compute_potential(self, eps: FloatArray) -> FloatArray:
        n = len(self.elements)
        shape = np.broadcast_shapes(eps.shape, (n,))
        e = np.broadcast_to(eps, shape)
        out = np.empty(shape)
        for j, el in enumerate(self.elements):
            out[..., j] = el.potential(e[..., j])
        return out

    def force_kernel(self) -> ForceKernel:
        # h evaluates joint j through element j's own kernel: no argument checks, like every
        # kernel (the robot checks its state, then names a non-finite result itself).
        kernels: list[tuple[KernelFunction | None, FloatArray, FloatArray, FloatArray, FloatArray]]
        kernels = []
        for element in self.elements:
            k = element.force_kernel()
            scale_in, scale_out, linear, offset = (
                np.asarray(c, dtype=float) for c in (k.scale_in, k.scale_out, k.linear, k.offset)
            )
            kernels.append((k.func, scale_in, scale_out, linear, offset))

        def h(z: FloatArray, out: FloatArray) -> None:
            for j, (func, scale_in, scale_out, linear, offset) in enumerate(kernels):
                zj = z[..., j]
                force = linear * zj + offset
                if func is not None:
                    core = np.empty(zj.shape)
                    func(scale_in * zj, core)
                    force = scale_out * core + force
                out[..., j] = force

        return ForceKernel(1.0, h, 1.0, 0.0, 0.0)

    @property
    def deflection_scale(self) -> FloatArray:
        return np.array([float(e.deflection_scale) for e in self.elements])

    @property
    def nominal_deflection(self) -> FloatArray:
        return np.array([float(e.nominal_deflection) for e in self.elements])

    def stiffness_sum_bounds(self, force_difference: ArrayLike) -> WorkingRange | None:
        T = np.broadcast_to(
            as_deflection(force_difference, "force_difference"), (len(self.elements),)
        )
        bounds = [e.stiffness_sum_bounds(T[j]) for j, e in enumerate(self.elements)]
        if any(b is None for b in bounds):
            return None
        return WorkingRange(
            np.array([float(b.lower) for b in bounds if b is not None]),
            np.array([float(b.upper) for b in bounds if b is not None]),
        )

    def _closed_form_pair(
        self, force_difference: FloatArray, stiffness_sum: FloatArray
    ) -> PairSolution:
        n = len(self.elements)
        if force_difference.shape != (n,):
            raise InvalidArgument(
                f"`force_difference` must have shape ({n},) for per-joint elements, got "
                f"{force_difference.shape}"
            )
        ea, eb = np.empty(n), np.empty(n)
        failed = np.zeros(n, dtype=bool)
        reason = [""] * n
        for j, el in enumerate(self.elements):
            sol = el.antagonistic_deflections(force_difference[j], stiffness_sum[j])
            ea[j], eb[j], failed[j], reason[j] = (
                sol.eps_alpha[0],
                sol.eps_beta[0],
                sol.failed[0],
                sol.reason[0],
            )
        return PairSolution(ea, eb, failed, reason)

    def __repr__(self) -> str:
        return "[" + ", ".join(repr(e) for e in self.elements) + "]"


def combine_elements(elements: Sequence[TransmissionElement]) -> TransmissionElement:
    """One element acting jointwise on the last axis: element j on joint j.

    Elements of one built-in law are stacked into a single vectorized element (its constants
    become per-joint vectors); mixed laws or user-defined ones are evaluated joint by joint
    (:class:`JointwiseElement`).

    Raises:
        InvalidArgument: An entry is not a transmission element or has per-joint constants.
    """
    elements = list(elements)
    if not elements:
        raise InvalidArgument("`spring` must hold at least one element")
    for j, e in enumerate(elements):
        if not isinstance(e, TransmissionElement):
            raise InvalidArgument(
                f"`spring[{j}]` must be a TransmissionElement, got {type(e).__name__}"
            )
        lo, hi = e.working_range
        shapes = [p.shape for p in e.parameters().values()] + [lo.shape, hi.shape]
        if any(s != () for s in shapes):
            raise InvalidArgument(
                f"`spring[{j}]` {e!r} has per-joint constants; give scalar elements per joint "
                "or one element with per-joint constants"
            )
    # Stacking rebuilds the element from its constants: only for exactly a built-in law (a
    # subclass may carry more than its parameters()).
    kind = type(elements[0])
    if kind in BUILTIN_LAWS and all(type(e) is kind for e in elements):
        params = {
            key: np.array([float(e.parameters()[key]) for e in elements])
            for key in elements[0].parameters()
        }
        ranges = [e.working_range for e in elements]
        lo = np.array([float(r.lower) for r in ranges])
        hi = np.array([float(r.upper) for r in ranges])
        return kind(**params, working_range=(lo, hi))
    return JointwiseElement(elements)
