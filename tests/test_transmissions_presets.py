"""The antagonistic preset (:mod:`elastic_pin.transmissions.presets`): closed forms and the
safeguarded Newton solve agree, reachable stiffness bounds are sharp, failures are explained."""

from __future__ import annotations

import numpy as np
import pytest
from transmission_cases import ELEMENTS, sample_in_range

import elastic_pin as ep
from elastic_pin.transmissions.presets import PairSolution, flag_outside_range, newton_pair


@pytest.mark.parametrize(
    "name", ["quadratic_stiffening", "quadratic_softening", "exponential", "sinh", "custom"]
)
def test_preset_closed_form_and_newton_agree_and_solve(name, rng) -> None:
    el = ELEMENTS[name]()
    # Feasible requests by construction: the torque and stiffness of random in-range pairs.
    a, b = sample_in_range(el, rng, 12), sample_in_range(el, rng, 12)
    if name in ("sinh", "custom"):
        # Mirror-symmetric laws: a pair and its mirror give the same request; the solvers
        # return the pair with ε_α + ε_β ≥ 0.
        flip = a + b < 0
        a, b = np.where(flip, -b, a), np.where(flip, -a, b)
    T = el.force(a) - el.force(b)
    C = el.d1(a) + el.d1(b)
    auto = el.antagonistic_deflections(T, C)
    newton = el.antagonistic_deflections(T, C, method="newton")
    for sol in (auto, newton):
        assert not np.any(sol.failed), sol.reason
        # The residuals are at rounding level: |F| ≲ 2e3 N, so 1e-9 relative is 1e-6 N.
        np.testing.assert_allclose(
            el.force(sol.eps_alpha) - el.force(sol.eps_beta), T, rtol=1e-9, atol=1e-9
        )
        np.testing.assert_allclose(el.d1(sol.eps_alpha) + el.d1(sol.eps_beta), C, rtol=1e-12)
        assert np.all(el.in_range(sol.eps_alpha)) and np.all(el.in_range(sol.eps_beta))
        if name != "custom":
            # Unique pair (on the ε_α + ε_β ≥ 0 branch for sinh): the input pair comes back.
            # The Duffing law is not uniquely invertible (a cubic in ε_α − ε_β on the circle
            # ε_α² + ε_β² = const), so there only the equations are checked.
            np.testing.assert_allclose(sol.eps_alpha, a, rtol=1e-8, atol=1e-11)
            np.testing.assert_allclose(sol.eps_beta, b, rtol=1e-8, atol=1e-11)


def test_exponential_reachable_stiffness_bounds_are_sharp() -> None:
    el = ep.ExponentialSpring(2000.0, 10.0)
    T = np.array([-300.0, 0.0, 150.0])
    lo, hi = el.stiffness_sum_bounds(T)
    # u, v = e^{bε} ∈ (0, 1): C ∈ (b|T|, b(2k − |T|)) (from eqs. 50-51).
    np.testing.assert_allclose(lo, 10.0 * np.abs(T), rtol=1e-15)
    np.testing.assert_allclose(hi, 10.0 * (4000.0 - np.abs(T)), rtol=1e-15)
    inside = el.antagonistic_deflections(T, np.maximum(lo, 1.0) * (1 + 1e-9) + [0, 1, 0])
    assert not np.any(inside.failed)
    assert not np.any(el.antagonistic_deflections(T, hi * (1 - 1e-9)).failed)
    above = el.antagonistic_deflections(T, hi * (1 + 1e-9))
    assert np.all(above.failed) and "outside the working range" in above.reason[0]
    below = el.antagonistic_deflections(T[[0, 2]], lo[[0, 2]] * (1 - 1e-9))
    assert np.all(below.failed) and "below b|T|" in below.reason[0]
    newton = el.antagonistic_deflections(T, hi * (1 + 1e-6), method="newton")
    assert np.all(newton.failed) and "Newton found no deflections" in newton.reason[0]
    assert np.all(np.isnan(newton.eps_alpha))


def test_sinh_least_stiffness_sum() -> None:
    el = ep.SinhSpring(200.0, 20.0)
    T = np.array([-100.0, 0.0, 250.0])
    least = 20.0 * np.sqrt(4 * 200.0**2 + T**2)  # C² − a²T² = 4k²a²cosh²(aμ) ≥ 4k²a²
    np.testing.assert_allclose(el.stiffness_sum_bounds(T).lower, least, rtol=1e-15)
    assert not np.any(el.antagonistic_deflections(T, least * (1 + 1e-9)).failed)
    assert np.all(el.antagonistic_deflections(T, least * (1 - 1e-9)).failed)


def test_linear_preset_has_one_stiffness() -> None:
    el = ep.LinearSpring(1e4)
    sol = el.antagonistic_deflections([50.0, -20.0], [2e4, 2e4])
    assert not np.any(sol.failed)
    np.testing.assert_allclose(sol.eps_alpha - sol.eps_beta, [5e-3, -2e-3], rtol=1e-14)
    wrong = el.antagonistic_deflections([50.0], [3e4])
    assert wrong.failed[0] and "fixed stiffness sum 2k = 20000" in wrong.reason[0]


def test_newton_pair_solves_with_any_derivative_function() -> None:
    """The solver needs only ``derivatives(eps, upto)`` and the range: here F = ε + ε³."""

    def cubic(eps: np.ndarray, upto: int) -> np.ndarray:
        return np.stack([eps + eps**3, 1.0 + 3.0 * eps**2, 6.0 * eps, np.full(eps.shape, 6.0)])[
            : upto + 1
        ]

    a, b = np.array([0.3, -0.2]), np.array([-0.1, -0.4])
    T = cubic(a, 0)[0] - cubic(b, 0)[0]
    C = cubic(a, 1)[1] + cubic(b, 1)[1]
    sol = newton_pair(cubic, -1.0, 1.0, 0.1, 0.0, T, C)
    assert isinstance(sol, PairSolution) and not np.any(sol.failed), sol.reason
    np.testing.assert_allclose(cubic(sol.eps_alpha, 0)[0] - cubic(sol.eps_beta, 0)[0], T)
    np.testing.assert_allclose(cubic(sol.eps_alpha, 1)[1] + cubic(sol.eps_beta, 1)[1], C)
    assert np.all(np.abs(sol.eps_alpha) < 1.0) and np.all(np.abs(sol.eps_beta) < 1.0)


def test_flag_outside_range_marks_and_explains() -> None:
    sol = PairSolution(
        np.array([-0.1, 0.2, -0.3]),
        np.array([-0.2, -0.1, -0.1]),
        np.array([False, False, True]),
        ["", "", "no root"],
    )
    out = flag_outside_range(sol, -1.0, np.array([0.0, 0.0, 0.0]))
    assert out.failed.tolist() == [False, True, True]
    assert out.reason[0] == "" and out.reason[2] == "no root"
    assert out.reason[1] == (
        "needs eps_alpha = 0.2 m, eps_beta = -0.1 m, outside the working range (-1, 0) m"
    )
    assert np.array_equal(out.eps_alpha, sol.eps_alpha)  # masking is the caller's


@pytest.mark.parametrize(
    ("name", "stiffness_sum"),
    [("exponential", 1e6), ("sinh", 1e-3)],  # above 2kb = 4e4 N/m; below 2ka = 8e3 N/m
)
def test_unreachable_entries_fail_with_nan_deflections(name, stiffness_sum) -> None:
    el = ELEMENTS[name]()
    sol = el.antagonistic_deflections([0.0, 0.0], [stiffness_sum] * 2)
    assert np.all(sol.failed) and all(sol.reason)
    assert np.all(np.isnan(sol.eps_alpha)) and np.all(np.isnan(sol.eps_beta))
