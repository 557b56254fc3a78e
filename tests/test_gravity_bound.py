"""The gravity bound α of property P3 (elastic_pin/analysis/gravity_bound.py, Zollo eq. 3)."""

from __future__ import annotations

from pathlib import Path

import pytest

import elastic_pin as ep
from elastic_pin import analysis

ONE_LINK = Path(__file__).parent / "data" / "one_link.urdf"


@pytest.mark.parametrize("name", ["two_link", "dexter", "panda", "ur5", str(ONE_LINK)])
def test_certified_gravity_bound_is_never_below_sampled(name: str) -> None:
    arm = ep.load_arm(name)
    bound = analysis.gravity_lipschitz(arm, samples=300)
    assert bound.sampled > 0.0
    assert bound.certified >= bound.sampled * (1 - 1e-12)


def test_gravity_bound_of_a_pendulum_is_m_g_l_over_2() -> None:
    # g(q) = m g₀ (l/2) cos q, so ∂g/∂q = −m g₀ (l/2) sin q and α = m g₀ l/2 exactly.
    bound = analysis.gravity_lipschitz(ep.load_arm(ONE_LINK), samples=2000)
    assert bound.certified == pytest.approx(1.0 * 9.81 * 0.25, rel=1e-12)
    assert bound.sampled == pytest.approx(1.0 * 9.81 * 0.25, rel=1e-5)
