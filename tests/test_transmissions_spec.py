"""Elements from parameter-file entries (:mod:`elastic_pin.transmissions.spec`)."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin.transmissions import element_from_spec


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


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ([1, 2], "must be an object with a 'law' entry"),
        ({"k": 1.0}, "must be an object with a 'law' entry"),
        ({"law": "linear", "k": -1.0}, "`k` must be positive"),
    ],
)
def test_bad_entries_name_the_problem(spec, match) -> None:
    with pytest.raises(ep.InvalidArgument, match=match):
        element_from_spec(spec)  # type: ignore[arg-type]


def test_every_builtin_law_loads_with_a_per_joint_range() -> None:
    entries = {
        "linear": {"k": 1e4},
        "quadratic": {"k2": -1e5, "k1": 5000.0, "k0": -20.0},
        "exponential": {"k": 2000.0, "b": 10.0},
        "sinh": {"k": 200.0, "a": 20.0},
    }
    for law, constants in entries.items():
        el = element_from_spec({"law": law, **constants, "working_range": [None, [0.0, 0.1]]})
        assert el.law == law
        lo, hi = el.working_range
        assert float(lo) == -np.inf and hi.tolist() == [0.0, 0.1]
