"""The element contract (:mod:`elastic_pin.transmissions.element`): derivatives, potential,
working range, force kernel, the aliases kept for one release, argument errors."""

from __future__ import annotations

import numpy as np
import pytest
from transmission_cases import ALL_ELEMENTS, ELEMENTS, sample_in_range, sample_rows_in_range

import elastic_pin as ep
from elastic_pin.transmissions import ForceKernel, JointwiseElement


@pytest.fixture(params=sorted(ELEMENTS))
def element(request: pytest.FixtureRequest) -> ep.TransmissionElement:
    return ELEMENTS[request.param]()


@pytest.fixture(params=sorted(ALL_ELEMENTS))
def any_element(request: pytest.FixtureRequest) -> ep.TransmissionElement:
    return ALL_ELEMENTS[request.param]()


def sample(el: ep.TransmissionElement, rng: np.random.Generator) -> np.ndarray:
    """In-range deflections: shape (20,) for scalar constants, (10, 2) on a joint axis."""
    shapes = [np.shape(p) for p in el.parameters().values()]
    if isinstance(el, JointwiseElement) or any(s != () for s in shapes):
        return sample_rows_in_range(el, rng, 10)
    return sample_in_range(el, rng, 20)


# -- derivatives and potential --------------------------------------------------------------
def test_derivatives_match_central_differences(any_element, rng) -> None:
    """Entry k of ``derivatives`` is the central difference of entry k − 1, for every law."""
    eps = sample(any_element, rng)
    h = 1e-6  # [m]; deflection scales are ≥ 0.05 m, so truncation ≈ h²·F'''/6 ≈ 1e-12 relative
    stacked = any_element.derivatives(eps)
    assert stacked.shape == (4, *eps.shape)
    plus, minus = any_element.derivatives(eps + h), any_element.derivatives(eps - h)
    for order in range(1, 4):
        numeric = (plus[order - 1] - minus[order - 1]) / (2 * h)
        scale = np.max(np.abs(stacked[order])) + np.max(np.abs(stacked[order - 1])) / 0.05
        # Rounding of the difference quotient: 1e-16·|F^(k-1)|/h ≈ 1e-10 relative to scale.
        assert np.max(np.abs(numeric - stacked[order])) <= 1e-7 * scale, order
    assert np.array_equal(stacked[0], any_element.force(eps))


def test_deprecated_aliases_match_central_differences(element, rng) -> None:
    eps = sample_in_range(element, rng, 20)
    h = 1e-6  # [m]; deflection scales are ≥ 0.05 m, so truncation ≈ h²·F'''/6 ≈ 1e-12 relative
    funcs = [element.force, element.d1, element.d2, element.d3]
    for order in range(1, 4):
        numeric = (funcs[order - 1](eps + h) - funcs[order - 1](eps - h)) / (2 * h)
        analytic = element.force_derivative(eps, order)
        scale = np.max(np.abs(analytic)) + np.max(np.abs(funcs[order - 1](eps))) / 0.05
        # Rounding of the difference quotient: 1e-16·|F^(k-1)|/h ≈ 1e-10 relative to scale.
        assert np.max(np.abs(numeric - analytic)) <= 1e-7 * scale, order
    assert np.array_equal(element.force_derivative(eps, 0), element.force(eps))


def test_aliases_equal_derivatives(any_element, rng) -> None:
    eps = sample(any_element, rng)
    stacked = any_element.derivatives(eps)
    aliases = [any_element.force, any_element.d1, any_element.d2, any_element.d3]
    for order, alias in enumerate(aliases):
        assert np.array_equal(alias(eps), stacked[order]), order
        assert np.array_equal(any_element.force_derivative(eps, order), stacked[order]), order
        # A lower `upto` gives the same leading entries.
        assert np.array_equal(any_element.derivatives(eps, order), stacked[: order + 1]), order
    # Unchecked (for callers that checked the state the deflections come from): the same.
    assert np.array_equal(any_element.derivatives(eps, check=False), stacked)


def test_potential_integrates_the_force(element, rng) -> None:
    eps = sample_in_range(element, rng, 20)
    h = 1e-6
    numeric = (element.potential(eps + h) - element.potential(eps - h)) / (2 * h)
    force = element.force(eps)
    assert np.max(np.abs(numeric - force)) <= 1e-7 * (np.max(np.abs(force)) + 1.0)
    assert float(element.potential(0.0)) == 0.0  # P(ε) = ∫₀^ε F


def test_potential_derivative_is_the_force_on_a_joint_axis(any_element, rng) -> None:
    eps = sample(any_element, rng)
    h = 1e-6
    numeric = (any_element.potential(eps + h) - any_element.potential(eps - h)) / (2 * h)
    force = any_element.force(eps)
    assert np.max(np.abs(numeric - force)) <= 1e-7 * (np.max(np.abs(force)) + 1.0)
    assert np.array_equal(any_element.potential(np.zeros(eps.shape)), np.zeros(eps.shape))


def test_derivatives_shapes_broadcast_against_per_joint_constants(rng) -> None:
    vec = ep.ExponentialSpring(k=[1000.0, 3000.0], b=[5.0, 20.0])
    assert vec.derivatives(-0.01).shape == (4, 2)  # a scalar deflection meets both joints
    assert vec.derivatives(rng.uniform(-0.1, 0.0, (3, 2)), upto=1).shape == (2, 3, 2)
    assert ep.LinearSpring(1e4).derivatives(0.01, upto=0).shape == (1,)
    eps = rng.uniform(-0.1, 0.0, (3, 2))
    out = vec.derivatives(eps)
    out[...] = 0.0  # the result is fresh: neither the constants nor later calls change
    assert vec.k.tolist() == [1000.0, 3000.0]
    assert np.all(vec.derivatives(eps)[1] > 0.0)


# -- force kernel -----------------------------------------------------------------------------
def kernel_force(kernel: ForceKernel, eps: np.ndarray) -> np.ndarray:
    """F = scale_out·h(scale_in·ε) + linear·ε + offset, as a robot's fused right-hand side."""
    core = np.zeros(eps.shape)
    if kernel.func is not None:
        kernel.func(np.asarray(kernel.scale_in) * eps, core)
    return (
        np.asarray(kernel.scale_out) * core
        + np.asarray(kernel.linear) * eps
        + np.asarray(kernel.offset)
    )


def test_force_kernel_reproduces_the_force(any_element, rng) -> None:
    kernel = any_element.force_kernel()
    assert isinstance(kernel, ForceKernel)
    eps = sample_rows_in_range(any_element, rng, 2)  # the (2, n) layout: rows α, β
    np.testing.assert_allclose(
        kernel_force(kernel, eps), any_element.force(eps), rtol=1e-13, atol=1e-12
    )


# -- working range ---------------------------------------------------------------------------
def test_working_range_is_public_and_returns_copies() -> None:
    el = ep.QuadraticSpring(1e5, 2e4)
    lo, hi = el.working_range
    assert (float(lo), float(hi)) == (-0.1, 0.0)
    lo[...] = -5.0  # a copy: the element keeps its range
    assert float(el.working_range.lower) == -0.1
    assert el.in_range([-0.05, -0.15, 0.0]).tolist() == [True, False, False]
    assert el.bound_meaning == ("element stiffness F' <= 0", "cable slack, eps >= 0")
    assert ep.LinearSpring(1.0).bound_meaning == ("below the lower bound", "above the upper bound")


def test_range_checks_name_entry_and_value() -> None:
    el = ep.ExponentialSpring(2000.0, 10.0)
    assert el.in_range([-0.1, 0.0, 0.01]).tolist() == [True, False, False]  # open at 0
    el.check_range([-0.2, -1e-9])
    with pytest.raises(ep.WorkingRangeError, match=r"eps\[1\] = 0.003 m .*cable slack"):
        el.check_range([-0.1, 0.003])
    soft = ep.QuadraticSpring(1e5, 2e4)
    with pytest.raises(ep.WorkingRangeError, match=r"-0.15 m outside \(-0.1, 0\).*stiffness"):
        soft.check_range(-0.15)
    assert ep.LinearSpring(1.0).range_violation([1e9, -1e9]) is None


def test_constants_are_read_only() -> None:
    el = ep.ExponentialSpring(k=[1000.0, 3000.0], b=10.0)
    with pytest.raises(ValueError, match="read-only"):
        el.k[0] = 5.0
    with pytest.raises(AttributeError):
        el.b = np.array(1.0)  # type: ignore[misc]
    assert el.parameters()["k"].tolist() == [1000.0, 3000.0]


# -- argument errors -------------------------------------------------------------------------
def test_bad_evaluation_arguments() -> None:
    el = ep.ExponentialSpring(2000.0, 10.0)
    with pytest.raises(ep.InvalidArgument, match="`order` must be 0, 1, 2 or 3"):
        el.force_derivative(0.0, 4)
    with pytest.raises(ep.InvalidArgument, match="`upto` must be 0, 1, 2 or 3, got 4"):
        el.derivatives(0.0, 4)
    with pytest.raises(ep.InvalidArgument, match="`upto` must be 0, 1, 2 or 3, got -1"):
        el.derivatives(0.0, -1)
    with pytest.raises(ep.InvalidArgument, match="`eps` must be finite"):
        el.force([np.nan])
    with pytest.raises(ep.InvalidArgument, match="`eps` must be finite"):
        el.derivatives([0.0, np.inf])
    with pytest.raises(ep.InvalidArgument, match="`eps` must be a numeric array"):
        el.potential("soft")
    with pytest.raises(ep.InvalidArgument, match="`stiffness_sum` must be positive"):
        el.antagonistic_deflections([0.0], [-1.0])
    with pytest.raises(ep.InvalidArgument, match="same shape"):
        el.antagonistic_deflections([0.0, 1.0], [1.0])
    with pytest.raises(ep.InvalidArgument, match="`method`"):
        el.antagonistic_deflections([0.0], [1.0], method="bisection")
