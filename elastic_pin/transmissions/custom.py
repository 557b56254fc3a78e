"""A user-defined transmission law given by its force function and three derivatives.

:class:`CustomSpring` wraps elementwise (NumPy-style) functions F, F', F'', F''' and optionally
the potential P = ∫₀^ε F (otherwise computed by adaptive quadrature) into a
:class:`~elastic_pin.transmissions.element.TransmissionElement`, so a law measured on a real
actuator (a fitted polynomial, a lookup with smooth interpolation) runs in the antagonistic
model of Palli eqs. 37-39 and in feedback linearization (eq. 23, which needs F''') like the
built-in laws. :meth:`CustomSpring.verify_derivatives` checks the given functions against
central differences of one another, since a wrong derivative would otherwise only show as a
controller that does not linearize.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, short_repr
from ..errors import InvalidArgument
from .element import TransmissionElement, as_constant, as_deflection, format_value

__all__ = ["CustomSpring"]


class CustomSpring(TransmissionElement):
    """A user-defined law from its force function and three derivatives.

    The functions must accept float arrays of any shape and work elementwise (numpy style).

    Args:
        force: F(ε) in [N].
        d1: F'(ε) in [N/m].
        d2: F''(ε) in [N/m²].
        d3: F'''(ε) in [N/m³].
        potential: P(ε) = ∫₀^ε F in [J]; default: adaptive quadrature of ``force`` (slow,
            fine for energy checks, not for hot loops).
        working_range: Valid deflections in [m]; default unbounded.
        name: Label in messages.
        deflection_scale: Length over which the law changes appreciably in [m]; scales the
            preset solver.
        nominal_deflection: A deflection inside the working range in [m] where the preset
            solver starts; default from the range and ``deflection_scale``.
        check_points: Deflections in [m] where the derivatives (and ``potential``) are
            checked against central differences of the next lower function; a mismatch
            raises :class:`~elastic_pin.errors.InvalidArgument`. ``None`` skips the check.
    """

    law = "custom"

    def __init__(
        self,
        force: Callable[[FloatArray], ArrayLike],
        d1: Callable[[FloatArray], ArrayLike],
        d2: Callable[[FloatArray], ArrayLike],
        d3: Callable[[FloatArray], ArrayLike],
        potential: Callable[[FloatArray], ArrayLike] | None = None,
        working_range: tuple[ArrayLike, ArrayLike] | None = None,
        *,
        name: str = "custom",
        deflection_scale: float = 1e-2,
        nominal_deflection: float | None = None,
        check_points: ArrayLike | None = None,
    ) -> None:
        funcs = {"force": force, "d1": d1, "d2": d2, "d3": d3}
        if potential is not None:
            funcs["potential"] = potential
        for label, f in funcs.items():
            if not callable(f):
                raise InvalidArgument(f"`{label}` must be callable, got {type(f).__name__}")
        self._funcs = (force, d1, d2, d3)
        self._potential_func = potential
        self.name = str(name)
        scale = as_constant("deflection_scale", deflection_scale, positive=True)
        if scale.ndim != 0:
            raise InvalidArgument(f"`deflection_scale` must be a scalar, got {short_repr(scale)}")
        self._scale = scale
        super().__init__(working_range)
        self._nominal: FloatArray | None = None
        if nominal_deflection is not None:
            nom = as_constant("nominal_deflection", nominal_deflection)
            if not np.all(self.in_range(nom)):
                lo, hi = self.working_range
                raise InvalidArgument(
                    f"`nominal_deflection` {format_value(nom)} m must lie inside the working "
                    f"range ({format_value(lo)}, {format_value(hi)}) m"
                )
            self._nominal = nom
        if check_points is not None:
            self.verify_derivatives(check_points)

    def parameters(self) -> dict[str, FloatArray]:
        return {}

    def _compute_derivatives(self, eps: FloatArray, upto: int) -> FloatArray:
        out = np.empty((upto + 1, *eps.shape))
        for order in range(upto + 1):
            out[order] = np.asarray(self._funcs[order](eps), dtype=float)
        return out

    def _compute_potential(self, eps: FloatArray) -> FloatArray:
        if self._potential_func is not None:
            out = np.asarray(self._potential_func(eps), dtype=float)
            return np.broadcast_to(out, eps.shape).copy()
        from scipy.integrate import quad  # only needed without a closed-form potential

        force = self._funcs[0]

        def integrand(s: float) -> float:
            return float(np.asarray(force(np.array(s)), dtype=float))

        flat = np.array(
            [quad(integrand, 0.0, e, epsabs=0.0, epsrel=1e-13, limit=200)[0] for e in eps.ravel()]
        )
        return flat.reshape(eps.shape)

    @property
    def deflection_scale(self) -> FloatArray:
        return self._scale

    @property
    def nominal_deflection(self) -> FloatArray:
        return super().nominal_deflection if self._nominal is None else self._nominal

    def verify_derivatives(self, points: ArrayLike, rtol: float = 1e-5) -> None:
        """Check d1..d3 (and the potential) against central differences at ``points``.

        Raises:
            InvalidArgument: A function disagrees with the derivative of the one below it.
        """
        pts = np.atleast_1d(as_deflection(points, "check_points")).ravel()
        h = 1e-5 * self.deflection_scale
        names = ("force", "d1", "d2", "d3")

        def lower_function(order: int) -> Callable[[FloatArray], FloatArray]:
            if order < 0:
                return self._compute_potential
            return lambda e: self._compute_derivatives(e, order)[order]

        pairs = [(names[i + 1], names[i], lower_function(i)) for i in range(3)]
        if self._potential_func is not None:
            pairs.insert(0, ("force", "potential", lower_function(-1)))
        analytic_all = self._compute_derivatives(pts, 3)
        for upper, lower, f in pairs:
            analytic = analytic_all[names.index(upper)]
            numeric = (f(pts + h) - f(pts - h)) / (2.0 * h)
            err = np.abs(analytic - numeric)
            tol = rtol * (np.abs(analytic) + np.abs(numeric)) + 1e-9 * np.max(np.abs(numeric))
            bad = np.nonzero(err > tol)[0]
            if bad.size:
                i = int(bad[0])
                raise InvalidArgument(
                    f"`{upper}` of {self!r} does not match the derivative of `{lower}` at eps = "
                    f"{pts[i]:.6g} m: {analytic[i]:.6g} vs central difference {numeric[i]:.6g}"
                )

    def __repr__(self) -> str:
        return f"CustomSpring({self.name!r})"
