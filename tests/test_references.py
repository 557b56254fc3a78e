"""References with exact derivatives (Palli eqs. 30-35): derivatives, continuity, closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from elastic_pin.control.references import as_reference

import elastic_pin as ep
from elastic_pin import control

FD8 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])


def references() -> dict[str, control.Reference]:
    return {
        "constant": control.Constant([0.3, -0.2]),
        "sinusoid": control.Sinusoid([0.2, 0.5], [0.5, 1.5], phase=[0.1, -1.0], offset=[1, 2]),
        "segments": control.PolynomialSegments(
            [0.5, 2.0, 3.0, 4.5], [[0.0, 0.0], [1.0, -1.0], [1.0, -1.0], [0.0, 2.0]]
        ),
        "steps": control.FilteredSteps(
            [0.0, 1.0], [1.0, 3.0, 3.2], [[1.0, 2.0], [0.5, 0.0], [0.0, 0.3]], bandwidth=5.0
        ),
        "sum": control.FilteredSteps([0.3, 0.5], [1.0], [[0.8, 0.5]], bandwidth=6.0)
        + control.Sinusoid([0.0, 0.25], 0.4)
        + control.PolynomialSegments([6.0, 7.5], [[0.0, 0.0], [-0.5, 0.4]]),
    }


@pytest.mark.parametrize("name", list(references()))
def test_each_derivative_is_the_rate_of_the_one_below(name: str) -> None:
    """r⁽ᵏ⁺¹⁾ against the 8th-order central difference of r⁽ᵏ⁾, k = 0..5, away from kinks."""
    ref = references()[name]
    h = 1e-4
    for t in (0.2, 0.7, 1.3, 2.4, 3.1, 3.7, 5.2, 6.8):
        d = ref.derivatives(t, 6)
        assert d.shape == (7, ref.size)
        for k in range(6):
            fd = sum(w * ref.derivatives(t + (i - 4) * h, 6)[k] for i, w in enumerate(FD8)) / h
            scale = max(1.0, float(np.abs(d[k + 1]).max()))
            assert np.allclose(fd, d[k + 1], rtol=0, atol=1e-8 * scale), (t, k)
        assert np.allclose(ref(t), d[0], rtol=1e-14, atol=1e-15)


def test_sinusoid_closed_form() -> None:
    ref = control.Sinusoid([0.2, 0.5], [0.5, 1.5], phase=[0.1, -1.0], offset=[1.0, 2.0])
    w = 2 * np.pi * np.array([0.5, 1.5])
    t = 0.37
    d = ref.derivatives(t, 2)
    assert np.allclose(d[0], [1.0, 2.0] + np.array([0.2, 0.5]) * np.sin(w * t + [0.1, -1.0]))
    assert np.allclose(d[2], -np.array([0.2, 0.5]) * w**2 * np.sin(w * t + [0.1, -1.0]))


@pytest.mark.parametrize("order", [1, 3, 5, 7])
def test_filtered_step_is_the_filter_response_and_smooth_to_order_minus_one(order: int) -> None:
    """g(τ) = 1 − e^{−ωτ}Σ_{i<m}(ωτ)ⁱ/i!; derivatives 0..m−1 continuous at the step, the m-th
    jumps by Δ·ωᵐ (the relative degree of ωᵐ/(s + ω)ᵐ)."""
    w, jump = 4.0, np.array([0.5, -2.0])
    ref = control.FilteredSteps([1.0, 1.0], [2.0], [[1.5, -1.0]], bandwidth=w, order=order)
    assert ref.continuity == order - 1
    for tau in (0.1, 0.5, 2.0):
        x = w * tau
        g = 1.0 - math.exp(-x) * sum(x**i / math.factorial(i) for i in range(order))
        assert np.allclose(ref(2.0 + tau), 1.0 + jump * g, rtol=1e-13)
    before, after = ref.derivatives(2.0 - 1e-12, order), ref.derivatives(2.0, order)
    assert np.allclose(before[:order], after[:order], rtol=0, atol=1e-8 * w**order)
    assert np.allclose(after[order] - before[order], jump * w**order, rtol=1e-9)
    assert np.allclose(ref(40.0), [1.5, -1.0], atol=1e-12)


def test_polynomial_segments_hit_way_points_at_rest() -> None:
    times = [0.5, 2.0, 3.0, 4.5]
    values = [[0.0, 0.0], [1.0, -1.0], [1.0, -1.0], [0.0, 2.0]]
    ref = control.PolynomialSegments(times, values, continuity=4)
    assert ref.continuity == 4
    for t, v in zip(times, values, strict=True):
        d = ref.derivatives(t, 6)
        assert np.allclose(d[0], v, atol=1e-14)
        assert np.allclose(d[1:5], 0.0, atol=1e-10)
    assert np.abs(ref.derivatives(0.5, 5)[5]).max() > 1.0  # the 5th derivative jumps
    assert np.allclose(ref.derivatives(2.5, 3), [[1, -1], [0, 0], [0, 0], [0, 0]])  # held
    assert np.allclose(ref(-1.0), values[0]) and np.allclose(ref(10.0), values[-1])


def test_continuity_two_is_zollos_quintic() -> None:
    ref = control.PolynomialSegments([1.0, 3.0], [[0.0], [2.0]], continuity=2)
    for t in (1.2, 2.0, 2.9):
        s, ds, dds = control.quintic_time_law((t - 1.0) / 2.0)
        d = ref.derivatives(t, 2)[:, 0]
        assert np.allclose(d, [2.0 * s, ds, dds / 2.0], rtol=1e-12, atol=1e-14)


def test_sum_and_conversion() -> None:
    a = control.Constant([1.0, 2.0])
    b = control.Sinusoid([1.0, 1.0], 1.0)
    c = control.FilteredSteps([0.0, 0.0], [0.0], [[1.0, 1.0]], bandwidth=2.0, order=3)
    total = sum([a, b, c])
    assert isinstance(total, control.ReferenceSum)
    assert total.continuity == 2 and len(total.terms) == 3
    assert np.allclose(
        total.derivatives(0.3), a.derivatives(0.3) + b.derivatives(0.3) + c.derivatives(0.3)
    )
    assert len((total + a).terms) == 4  # nested sums stay flat
    assert isinstance(as_reference("r", [1.0, 2.0], 2), control.Constant)
    with pytest.raises(ep.InvalidArgument, match="size 3"):
        as_reference("r", [1.0, 2.0], 3)
    with pytest.raises(ep.InvalidArgument, match="different sizes"):
        _ = a + control.Constant([1.0])


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: control.PolynomialSegments([1.0, 1.0], [[0.0], [1.0]]), "`times`"),
        (lambda: control.PolynomialSegments([0.0, 1.0], [[0.0, 1.0]]), "`values`"),
        (lambda: control.PolynomialSegments([0.0, 1.0], [0.0, 1.0], continuity=0), "continuity"),
        (lambda: control.FilteredSteps([0.0], [1.0], [1.0], bandwidth=-1.0), "`bandwidth`"),
        (lambda: control.FilteredSteps([0.0], [1.0], [1.0], bandwidth=1.0, order=0), "`order`"),
        (lambda: control.FilteredSteps([0.0], [2.0, 1.0], [1.0, 2.0], bandwidth=1.0), "`times`"),
        (lambda: control.FilteredSteps([0.0, 1.0], [1.0], [1.0], bandwidth=1.0), "`values`"),
        (lambda: control.Sinusoid([1.0], -1.0), "`frequency`"),
        (lambda: control.Sinusoid([1.0, 2.0], [1.0, 2.0, 3.0]), "`frequency`"),
        (lambda: control.Constant([np.nan]), "`value`"),
    ],
)
def test_bad_arguments(make, match: str) -> None:
    with pytest.raises(ep.InvalidArgument, match=match):
        make()


def test_bad_order() -> None:
    with pytest.raises(ep.InvalidArgument, match="`order`"):
        control.Constant([1.0]).derivatives(0.0, -1)


class Cubic(control.Reference):
    """r(t) = t³ on one channel: a user-defined reference implements only ``evaluate``."""

    size = 1
    continuity = float("inf")

    def evaluate(self, t: float, order: int) -> np.ndarray:
        rows = [t**3, 3 * t**2, 6 * t, 6.0] + [0.0] * max(0, order - 3)
        return np.array(rows[: order + 1])[:, None]


def test_a_user_reference_implements_evaluate_and_gets_the_rest() -> None:
    cubic = Cubic()
    assert np.array_equal(cubic.derivatives(2.0, 5)[:, 0], [8.0, 12.0, 12.0, 6.0, 0.0, 0.0])
    assert np.array_equal(cubic(2.0), [8.0])
    assert np.array_equal((cubic + control.Constant([1.0])).evaluate(2.0, 1), [[9.0], [12.0]])
    with pytest.raises(ep.InvalidArgument, match="`order`"):
        cubic.derivatives(0.0, 1.5)  # type: ignore[arg-type]
