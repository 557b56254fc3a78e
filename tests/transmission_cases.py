"""Transmission elements shared by the tests of :mod:`elastic_pin.transmissions`."""

from __future__ import annotations

import numpy as np

import elastic_pin as ep
from elastic_pin.transmissions import combine_elements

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

#: Elements acting on a joint axis of length 2: per-joint constants, and two jointwise mixes.
PER_JOINT_ELEMENTS = {
    "exponential_per_joint": lambda: ep.ExponentialSpring(k=[1000.0, 3000.0], b=[5.0, 20.0]),
    "quadratic_per_joint": lambda: ep.QuadraticSpring(k2=[1e5, -1e5], k1=[2e4, 5000.0]),
    "mixed_exponential_sinh": lambda: combine_elements(
        [ep.ExponentialSpring(2000.0, 10.0), ep.SinhSpring(200.0, 20.0)]
    ),
    "mixed_custom_quadratic": lambda: combine_elements(
        [duffing(), ep.QuadraticSpring(k2=-1e5, k1=5000.0, k0=-20.0)]
    ),
}

ALL_ELEMENTS = {**ELEMENTS, **PER_JOINT_ELEMENTS}


def sample_in_range(el: ep.TransmissionElement, rng: np.random.Generator, size: int) -> np.ndarray:
    lo, hi = (float(v) for v in el.working_range)
    lo, hi = max(lo, -0.15), min(hi, 0.15)
    return rng.uniform(lo + 0.02 * (hi - lo), hi - 0.02 * (hi - lo), size)


def sample_rows_in_range(
    el: ep.TransmissionElement, rng: np.random.Generator, rows: int, joints: int = 2
) -> np.ndarray:
    """Deflections of shape ``(rows, joints)`` inside the (scalar or per-joint) working range."""
    lo, hi = (np.broadcast_to(v, (joints,)) for v in el.working_range)
    lo, hi = np.maximum(lo, -0.15), np.minimum(hi, 0.15)
    t = rng.uniform(0.02, 0.98, (rows, joints))
    return lo + (hi - lo) * t
