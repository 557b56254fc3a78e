"""User-defined laws (:mod:`elastic_pin.transmissions.custom`): quadrature potential and the
check of the given derivatives against central differences."""

from __future__ import annotations

import numpy as np
import pytest
from transmission_cases import C_DUFF, D_DUFF, duffing

import elastic_pin as ep


def test_custom_potential_by_quadrature_matches_closed_form(rng) -> None:
    eps = rng.uniform(-0.1, 0.1, 5)
    exact = 0.5 * C_DUFF * eps**2 + 0.25 * D_DUFF * eps**4
    # quad with epsrel 1e-13 on a polynomial is exact to rounding.
    np.testing.assert_allclose(duffing().potential(eps), exact, rtol=1e-12)


def test_custom_check_points_catch_a_wrong_derivative() -> None:
    duffing(check_points=[-0.05, 0.0, 0.05])  # consistent: passes
    with pytest.raises(ep.InvalidArgument, match=r"`d2`.*derivative of `d1`"):
        ep.CustomSpring(
            lambda e: C_DUFF * e + D_DUFF * e**3,
            lambda e: C_DUFF + 3 * D_DUFF * e**2,
            lambda e: 3 * D_DUFF * e,  # wrong: should be 6dε
            lambda e: np.full(np.shape(e), 6 * D_DUFF),
            check_points=[0.05],
        )
    with pytest.raises(ep.InvalidArgument, match="`potential`"):
        duffing(potential=lambda e: e, check_points=[0.05])
    with pytest.raises(ep.InvalidArgument, match="`d1` must be callable"):
        ep.CustomSpring(np.sin, 1.0, np.sin, np.cos)  # type: ignore[arg-type]


def test_custom_derivatives_call_only_the_functions_needed(rng) -> None:
    calls: list[str] = []

    def logged(name: str, f):
        def wrapped(e):
            calls.append(name)
            return f(e)

        return wrapped

    el = ep.CustomSpring(
        logged("force", lambda e: C_DUFF * e + D_DUFF * e**3),
        logged("d1", lambda e: C_DUFF + 3 * D_DUFF * e**2),
        logged("d2", lambda e: 6 * D_DUFF * e),
        logged("d3", lambda e: 6 * D_DUFF),  # a scalar: broadcast to the deflections' shape
    )
    eps = rng.uniform(-0.1, 0.1, (3, 2))
    assert el.derivatives(eps, upto=1).shape == (2, 3, 2) and calls == ["force", "d1"]
    assert np.array_equal(el.derivatives(eps)[3], np.full((3, 2), 6 * D_DUFF))
    with pytest.raises(ep.InvalidArgument, match=r"`nominal_deflection`.*inside the working"):
        duffing(working_range=(-0.1, 0.0), nominal_deflection=0.05)
