"""The straight-line pose path with a quintic time law (control/trajectory.py, Zollo §5)."""

from __future__ import annotations

import numpy as np

from elastic_pin import control


def test_quintic_line_boundary_conditions() -> None:
    a, b = np.zeros(6), np.arange(6.0)
    path = control.QuinticLine(a, b, duration=2.0, t_start=1.0)
    for t in (0.0, 1.0):
        assert np.array_equal(path(t), a)
        assert np.array_equal(path.velocity(t), np.zeros(6))
        assert np.array_equal(path.acceleration(t), np.zeros(6))
    for t in (3.0, 5.0):
        assert np.allclose(path(t), b, atol=0)
        assert np.allclose(path.velocity(t), 0.0, atol=0)
        assert np.allclose(path.acceleration(t), 0.0, atol=1e-15)
    assert np.allclose(path(2.0), 0.5 * b)  # symmetric law: half way at half time
    h = 1e-5
    for t in (1.3, 2.0, 2.7):  # derivatives against central differences
        assert np.allclose(path.velocity(t), (path(t + h) - path(t - h)) / (2 * h), atol=1e-8)
        acc = (path.velocity(t + h) - path.velocity(t - h)) / (2 * h)
        assert np.allclose(path.acceleration(t), acc, atol=1e-7)
