"""The argument checks shared by the constructors (elastic_pin/_validation.py)."""

from __future__ import annotations

from pathlib import Path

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


# -- parameter files nested or sized without bound ---------------------------------------------
DEEP = 100_000


@pytest.mark.parametrize(
    "text",
    ["[" * DEEP + "]" * DEEP, '{"a": ' * DEEP + "1" + "}" * DEEP, "[" * 900 + "]" * 900],
    ids=["lists", "objects", "just under the recursion limit"],
)
def test_a_deeply_nested_parameter_file_is_refused_naming_the_file(
    tmp_path: Path, text: str
) -> None:
    path = tmp_path / "deep.json"
    path.write_text(text)
    with pytest.raises(ep.ParameterFileError, match="nest more than 32 levels") as info:
        ep.load_robot(path)
    assert info.value.source == str(path) and str(path) in str(info.value)


def test_deeply_nested_parsed_data_is_refused_before_it_is_walked() -> None:
    nested: list[object] = []
    for _ in range(DEEP):
        nested = [nested]
    data = {"schema": 1, "kind": "elastic_joint", "tool_frame": nested}
    with pytest.raises(ep.ParameterFileError, match=r"params\.json: arrays and objects nest"):
        ep.validate_robot_file(data, "params.json")


def test_a_parameter_file_over_the_size_bound_is_refused_unread(tmp_path: Path) -> None:
    path = tmp_path / "big.json"
    with path.open("w") as f:  # sparse: 64 MiB of nothing, then the object
        f.seek(64 << 20)
        f.write("{}")
    with pytest.raises(ep.ParameterFileError, match="over 1048576 bytes") as info:
        ep.load_robot(path)
    assert info.value.source == str(path)
