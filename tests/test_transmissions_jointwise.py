"""Per-joint elements (:mod:`elastic_pin.transmissions.jointwise`): stacking one law, mixing
laws, and the preset solved joint by joint."""

from __future__ import annotations

import numpy as np
import pytest
from transmission_cases import duffing

import elastic_pin as ep
from elastic_pin.transmissions import JointwiseElement, combine_elements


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


def test_jointwise_element_is_public_and_solves_the_preset_per_joint(rng) -> None:
    exp, custom = ep.ExponentialSpring(2000.0, 10.0), duffing()
    mixed = combine_elements([exp, custom])
    assert isinstance(mixed, JointwiseElement) and mixed.elements == (exp, custom)
    assert repr(mixed) == "[ExponentialSpring(k=2000, b=10), CustomSpring('duffing')]"
    a = np.array([-0.05, 0.03])
    b = np.array([-0.02, 0.01])
    T = mixed.force(a) - mixed.force(b)
    C = mixed.d1(a) + mixed.d1(b)
    sol = mixed.antagonistic_deflections(T, C)
    assert not np.any(sol.failed), sol.reason
    np.testing.assert_allclose(mixed.force(sol.eps_alpha) - mixed.force(sol.eps_beta), T)
    np.testing.assert_allclose(mixed.d1(sol.eps_alpha) + mixed.d1(sol.eps_beta), C)
    np.testing.assert_allclose(sol.eps_alpha[0], a[0], rtol=1e-12)  # the exponential's is unique
    assert mixed.stiffness_sum_bounds(T) is None  # the custom law has no closed form for it
    with pytest.raises(ep.InvalidArgument, match=r"shape \(2,\) for per-joint elements"):
        mixed.antagonistic_deflections([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
