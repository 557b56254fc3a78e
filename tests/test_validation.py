"""The argument checks shared by the constructors (elastic_pin/_validation.py)."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin._validation import as_vector, short_repr


def test_short_repr_rounds_summarizes_and_quotes() -> None:
    assert short_repr(np.array([1.0, 2.123456])) == "[1.     2.1235]"
    assert short_repr("two_link") == "'two_link'"
    long = short_repr(np.arange(1000.0))
    assert "..." in long and len(long) < 200
    assert len(short_repr("x" * 1000)) == 200


def test_error_messages_name_the_argument_and_the_value() -> None:
    with pytest.raises(ep.InvalidArgument, match=r"`q` must be finite, got \[ 0. nan\]"):
        as_vector("q", [0.0, np.nan], 2)
