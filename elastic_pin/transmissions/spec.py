"""Transmission elements from the entries of the bundled robots' parameter files.

A parameter file (``urdf/<name>.json``) describes an antagonistic robot's elastic element as a
JSON object such as ``{"law": "exponential", "k": 2000.0, "b": 10.0}``: the ``law`` names one
of the built-in laws of :mod:`~elastic_pin.transmissions.laws` (linear, quadratic of Palli
eq. 40, exponential of eq. 47, sinh), the other keys are its constructor's constants, keys
ending in ``_reason`` document a value and are ignored, and an optional ``"working_range":
[lower, upper]`` uses ``null`` for ±∞. :func:`element_from_spec` turns such an entry into an
element and names the entry and the key in its errors.
"""

from __future__ import annotations

import math
from typing import Any

from ..errors import InvalidArgument
from .element import TransmissionElement
from .laws import BUILTIN_LAWS

__all__ = ["element_from_spec"]

_LAWS: dict[str, type[TransmissionElement]] = {cls.law: cls for cls in BUILTIN_LAWS}


def element_from_spec(spec: dict[str, Any], where: str = "spring") -> TransmissionElement:
    """Build a built-in element from a parameter-file entry such as
    ``{"law": "exponential", "k": 2000.0, "b": 10.0}`` (keys ending in ``_reason`` ignored,
    optional ``"working_range": [lower, upper]`` with ``null`` for ±∞).

    Args:
        spec: The parsed JSON object.
        where: Where the entry sits in the file, for messages (e.g. ``"spring"``).

    Raises:
        InvalidArgument: Not an object with a known ``law``, or wrong constants for the law.
    """
    if not isinstance(spec, dict) or "law" not in spec:
        raise InvalidArgument(f"`{where}` must be an object with a 'law' entry, got {spec!r}")
    law = spec["law"]
    if law not in _LAWS:
        raise InvalidArgument(f"`{where}.law` must be one of {sorted(_LAWS)}, got {law!r}")
    kwargs = {
        k: v
        for k, v in spec.items()
        if k not in ("law", "working_range") and not k.endswith("_reason")
    }
    rng = spec.get("working_range")
    if rng is not None:
        lo, hi = rng
        kwargs["working_range"] = (-math.inf if lo is None else lo, math.inf if hi is None else hi)
    try:
        return _LAWS[law](**kwargs)
    except TypeError as exc:
        raise InvalidArgument(f"`{where}` has wrong constants for law {law!r}: {exc}") from exc
