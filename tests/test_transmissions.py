"""Transmission elements (Palli §V): derivatives, potentials, working ranges, presets, errors."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin.transmissions import combine_elements, element_from_spec

C_DUFF, D_DUFF = 5000.0, 1e7  # [N/m], [N/m³]


def duffing(**kwargs) -> ep.CustomSpring:
    """A user-defined stiffening law F = cε + dε³ (F' > 0 everywhere, F'' changes sign)."""
    return ep.CustomSpring(
        lambda e: C_DUFF * e + D_DUFF * e**3,
        lambda e: C_DUFF + 3 * D_DUFF * e**2,
        lambda e: 6 * D_DUFF * e,
        lambda e: np.full(np.shape(e), 6 * D_DUFF),
        name="duffing",
        deflection_scale=0.02,
        **kwargs,
    )


ELEMENTS = {
    "linear": lambda: ep.LinearSpring(1e4),
    "quadratic_stiffening": lambda: ep.QuadraticSpring(k2=-1e5, k1=5000.0, k0=-20.0),
    "quadratic_softening": lambda: ep.QuadraticSpring(k2=1e5, k1=2e4),
    "exponential": lambda: ep.ExponentialSpring(k=2000.0, b=10.0),
    "sinh": lambda: ep.SinhSpring(k=200.0, a=20.0),
    "custom": lambda: duffing(potential=lambda e: 0.5 * C_DUFF * e**2 + 0.25 * D_DUFF * e**4),
}


def sample_in_range(el: ep.TransmissionElement, rng: np.random.Generator, size: int) -> np.ndarray:
    lo, hi = (float(v) for v in el.working_range)
    lo, hi = max(lo, -0.15), min(hi, 0.15)
    return rng.uniform(lo + 0.02 * (hi - lo), hi - 0.02 * (hi - lo), size)


@pytest.fixture(params=sorted(ELEMENTS))
def element(request: pytest.FixtureRequest) -> ep.TransmissionElement:
    return ELEMENTS[request.param]()


# -- derivatives and potential --------------------------------------------------------------
def test_derivatives_match_central_differences(element, rng) -> None:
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


def test_potential_integrates_the_force(element, rng) -> None:
    eps = sample_in_range(element, rng, 20)
    h = 1e-6
    numeric = (element.potential(eps + h) - element.potential(eps - h)) / (2 * h)
    force = element.force(eps)
    assert np.max(np.abs(numeric - force)) <= 1e-7 * (np.max(np.abs(force)) + 1.0)
    assert float(element.potential(0.0)) == 0.0  # P(ε) = ∫₀^ε F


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


def test_per_joint_constants_broadcast_over_the_last_axis(rng) -> None:
    vec = ep.ExponentialSpring(k=[1000.0, 3000.0], b=[5.0, 20.0])
    one, two = ep.ExponentialSpring(1000.0, 5.0), ep.ExponentialSpring(3000.0, 20.0)
    eps = rng.uniform(-0.1, 0.0, (4, 2))
    for order in range(4):
        out = vec.force_derivative(eps, order)
        assert out.shape == (4, 2)
        assert np.array_equal(out[:, 0], one.force_derivative(eps[:, 0], order))
        assert np.array_equal(out[:, 1], two.force_derivative(eps[:, 1], order))


def test_combine_elements_stacks_one_law_and_mixes_others(rng) -> None:
    a, b = ep.ExponentialSpring(1000.0, 5.0), ep.ExponentialSpring(3000.0, 20.0)
    stacked = combine_elements([a, b])
    assert isinstance(stacked, ep.ExponentialSpring)
    assert stacked.k.tolist() == [1000.0, 3000.0]
    s = ep.SinhSpring(200.0, 20.0)
    mixed = combine_elements([a, s])
    eps = rng.uniform(-0.1, -0.01, (3, 2))
    for order in range(4):
        out = mixed.force_derivative(eps, order)
        assert np.array_equal(out[:, 0], a.force_derivative(eps[:, 0], order))
        assert np.array_equal(out[:, 1], s.force_derivative(eps[:, 1], order))
    lo, hi = mixed.working_range
    assert lo.tolist() == [-np.inf, -np.inf] and hi.tolist() == [0.0, np.inf]
    with pytest.raises(ep.InvalidArgument, match="per-joint constants"):
        combine_elements([ep.ExponentialSpring([1.0, 2.0], 1.0), a])
    with pytest.raises(ep.InvalidArgument, match=r"`spring\[1\]`"):
        combine_elements([a, "spring"])  # type: ignore[list-item]


# -- working range ---------------------------------------------------------------------------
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


# -- antagonistic presets --------------------------------------------------------------------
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


# -- argument errors -------------------------------------------------------------------------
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


def test_bad_evaluation_arguments() -> None:
    el = ep.ExponentialSpring(2000.0, 10.0)
    with pytest.raises(ep.InvalidArgument, match="`order` must be 0, 1, 2 or 3"):
        el.force_derivative(0.0, 4)
    with pytest.raises(ep.InvalidArgument, match="`eps` must be finite"):
        el.force([np.nan])
    with pytest.raises(ep.InvalidArgument, match="`stiffness_sum` must be positive"):
        el.antagonistic_deflections([0.0], [-1.0])
    with pytest.raises(ep.InvalidArgument, match="same shape"):
        el.antagonistic_deflections([0.0, 1.0], [1.0])
    with pytest.raises(ep.InvalidArgument, match="`method`"):
        el.antagonistic_deflections([0.0], [1.0], method="bisection")


def test_element_from_parameter_file_entry() -> None:
    el = element_from_spec(
        {
            "law": "exponential",
            "k": 2000.0,
            "k_reason": "why",
            "b": 10.0,
            "working_range": [-1, None],
        }
    )
    assert isinstance(el, ep.ExponentialSpring)
    assert tuple(float(v) for v in el.working_range) == (-1.0, np.inf)
    with pytest.raises(ep.InvalidArgument, match=r"law.*must be one of"):
        element_from_spec({"law": "cubic", "k": 1.0})
    with pytest.raises(ep.InvalidArgument, match="wrong constants for law 'sinh'"):
        element_from_spec({"law": "sinh", "k": 1.0, "b": 1.0})
