"""The built-in laws (:mod:`elastic_pin.transmissions.laws`): closed forms of Palli eqs. 40 and
47, the sinh law, per-joint constants, default working ranges, constructor errors."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin.transmissions import laws


def test_closed_forms_of_the_laws(rng) -> None:
    eps = rng.uniform(-0.1, 0.0, 10)
    # Palli eq. 47 and its derivatives: F = k(e^{bε} − 1), F^(k) = k bᵏ e^{bε}.
    e = ep.ExponentialSpring(k=2000.0, b=10.0)
    np.testing.assert_allclose(e.force(eps), 2000.0 * (np.exp(10.0 * eps) - 1.0), rtol=1e-14)
    for order in (1, 2, 3):
        expected = 2000.0 * 10.0**order * np.exp(10.0 * eps)
        np.testing.assert_allclose(e.force_derivative(eps, order), expected, rtol=1e-14)
    # Palli eq. 40: F = k₂ε² + k₁ε + k₀, F' = 2k₂ε + k₁, F'' = 2k₂, F''' = 0.
    q = ep.QuadraticSpring(k2=-1e5, k1=5000.0, k0=-20.0)
    np.testing.assert_allclose(q.force(eps), -1e5 * eps**2 + 5000.0 * eps - 20.0, rtol=1e-14)
    np.testing.assert_allclose(q.d1(eps), -2e5 * eps + 5000.0, rtol=1e-14)
    assert np.all(q.d2(eps) == -2e5) and np.all(q.d3(eps) == 0.0)
    s = ep.SinhSpring(k=200.0, a=20.0)
    np.testing.assert_allclose(s.force(eps), 200.0 * np.sinh(20.0 * eps), rtol=1e-14)
    np.testing.assert_allclose(s.d3(eps), 200.0 * 20.0**3 * np.cosh(20.0 * eps), rtol=1e-14)
    lin = ep.LinearSpring(1e4)
    assert np.all(lin.d1(eps) == 1e4) and np.all(lin.d2(eps) == 0.0)


def test_per_joint_constants_broadcast_over_the_last_axis(rng) -> None:
    vec = ep.ExponentialSpring(k=[1000.0, 3000.0], b=[5.0, 20.0])
    one, two = ep.ExponentialSpring(1000.0, 5.0), ep.ExponentialSpring(3000.0, 20.0)
    eps = rng.uniform(-0.1, 0.0, (4, 2))
    for order in range(4):
        out = vec.force_derivative(eps, order)
        assert out.shape == (4, 2)
        assert np.array_equal(out[:, 0], one.force_derivative(eps[:, 0], order))
        assert np.array_equal(out[:, 1], two.force_derivative(eps[:, 1], order))


def test_default_working_ranges_are_explicit() -> None:
    def bounds(el: ep.TransmissionElement) -> tuple[float, float]:
        return tuple(float(v) for v in el.working_range)  # type: ignore[return-value]

    # Palli §V: the cable-driven elements need ε < 0 (no slack).
    assert bounds(ep.ExponentialSpring(2000.0, 10.0)) == (-np.inf, 0.0)
    # ... and the quadratic law also needs F' = 2k₂ε + k₁ > 0: ε > −k₁/(2k₂) when k₂ > 0.
    assert bounds(ep.QuadraticSpring(1e5, 2e4)) == (-0.1, 0.0)
    assert bounds(ep.QuadraticSpring(-1e5, 5000.0)) == (-np.inf, 0.0)
    assert bounds(ep.QuadraticSpring(-1e5, -5000.0)) == (-np.inf, -0.025)
    assert bounds(ep.LinearSpring(1e4)) == (-np.inf, np.inf)
    assert bounds(ep.SinhSpring(200.0, 20.0)) == (-np.inf, np.inf)
    assert bounds(ep.ExponentialSpring(2000.0, 10.0, working_range=(0.0, np.inf))) == (
        0.0,
        np.inf,
    )


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: ep.LinearSpring(0.0), "`k` must be positive, got 0"),
        (lambda: ep.ExponentialSpring(-1.0, 10.0), "`k` must be positive"),
        (lambda: ep.ExponentialSpring(2000.0, 0.0), "`b` must be positive"),
        (lambda: ep.SinhSpring(200.0, -20.0), "`a` must be positive"),
        (lambda: ep.SinhSpring([200.0, -1.0], 20.0), "`k` must be positive"),
        (lambda: ep.QuadraticSpring(0.0, 5000.0), "`k2` must be non-zero"),
        (lambda: ep.QuadraticSpring(1e5, -5000.0), "default working range.*is empty"),
        (lambda: ep.ExponentialSpring(np.nan, 1.0), "`k` must be finite"),
        (lambda: ep.ExponentialSpring([[1.0]], 1.0), "`k` must be a scalar or a vector"),
        (lambda: ep.ExponentialSpring(1.0, 1.0, working_range=(0.0, -1.0)), "lower < upper"),
        (lambda: ep.LinearSpring(1.0, working_range=(0.0,)), "must be a pair"),
        (lambda: ep.LinearSpring(1.0, working_range=([0.0, 1.0], [1.0, 2.0, 3.0])), "shapes"),
    ],
)
def test_bad_constants_raise_clear_errors(make, match) -> None:
    with pytest.raises(ep.InvalidArgument, match=match):
        make()


def test_builtin_laws_are_the_four_laws_and_their_names() -> None:
    assert [cls.law for cls in laws.BUILTIN_LAWS] == ["linear", "quadratic", "exponential", "sinh"]
    assert (
        ep.LinearSpring,
        ep.QuadraticSpring,
        ep.ExponentialSpring,
        ep.SinhSpring,
    ) == laws.BUILTIN_LAWS


def test_exponential_derivatives_share_one_exponential_and_keep_expm1_for_the_force(rng) -> None:
    """F^(k) = k bᵏ e^{bε} for k ≥ 1 (eq. 47) and F = k·expm1(bε), exact to rounding also far
    into ε < 0 (where e^{bε} is tiny) and right at ε → 0 (where e^{bε} − 1 cancels)."""
    el = ep.ExponentialSpring(k=[2000.0, 4000.0], b=[10.0, 25.0])
    eps = np.concatenate((rng.uniform(-3.0, -1.0, (3, 2)), np.full((1, 2), -1e-12)))
    out = el.derivatives(eps)
    k, b = np.array([2000.0, 4000.0]), np.array([10.0, 25.0])
    np.testing.assert_allclose(out[0], k * np.expm1(b * eps), rtol=1e-15, atol=0.0)
    for order in (1, 2, 3):
        np.testing.assert_allclose(out[order], k * b**order * np.exp(b * eps), rtol=1e-15)
    assert np.all(out[0, -1] < 0.0) and np.all(out[0, -1] > -1e-7)


def test_exponential_evaluations_of_any_shape_and_order_agree(rng) -> None:
    """The one-exponential path lays its constants out per shape of ε: calls of mixed shapes
    and orders on one element give what separate scalar elements give."""
    vec = ep.ExponentialSpring(k=[1000.0, 3000.0], b=[5.0, 20.0])
    one, two = ep.ExponentialSpring(1000.0, 5.0), ep.ExponentialSpring(3000.0, 20.0)
    for shape in [(2,), (4, 2), (3, 1, 2), (2,), (4, 2), ()]:
        eps = rng.uniform(-0.1, 0.0, shape)
        for upto in (3, 0, 2, 1):
            out = vec.derivatives(eps, upto)
            assert out.shape == (upto + 1, *np.broadcast_shapes(shape, (2,)))
            e = np.broadcast_to(eps, out.shape[1:])
            assert np.array_equal(out[..., 0], one.derivatives(e[..., 0], upto))
            assert np.array_equal(out[..., 1], two.derivatives(e[..., 1], upto))
