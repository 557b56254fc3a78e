"""The straight-line pose path with a quintic time law (control/trajectory.py, Zollo §5)."""

from __future__ import annotations

import numpy as np
from elastic_pin.control.references import as_reference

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


# 8th-order central difference weights, for offsets −4h … 4h.
FD8 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])


def test_quintic_line_is_a_reference_with_exact_derivatives() -> None:
    """Each derivative (orders 1-6) against the 8th-order central difference of the one below."""
    path = control.QuinticLine(
        [0.2, -0.1, 0.4, 0.0, 0.3, -1.0], [0.5, 0.2, 0.1, 0.5, -0.2, 1.0], 3.0, 0.5
    )
    assert isinstance(path, control.Reference)
    assert path.size == 6 and path.continuity == 2
    assert as_reference("x_d", path, 6) is path
    h = 1e-4
    for t in (0.6, 1.1, 2.0, 2.9, 3.4):
        d = path.derivatives(t, 6)
        assert d.shape == (7, 6)
        for k in range(6):
            fd = sum(w * path.derivatives(t + (i - 4) * h, 6)[k] for i, w in enumerate(FD8)) / h
            scale = max(1.0, float(np.abs(d[k + 1]).max()))
            assert np.allclose(fd, d[k + 1], rtol=0, atol=1e-8 * scale), (t, k)
        # The rows agree with the value, velocity and acceleration methods.
        assert np.allclose(d[0], path(t), rtol=1e-14, atol=1e-15)
        assert np.allclose(d[1], path.velocity(t), rtol=1e-13, atol=1e-15)
        assert np.allclose(d[2], path.acceleration(t), rtol=1e-13, atol=1e-15)
    assert np.array_equal(path.derivatives(0.5, 6)[6], np.zeros(6))  # degree 5 in t


def test_quintic_line_is_continuous_to_order_two_and_rests_outside_the_move() -> None:
    a, b, T = np.zeros(2), np.array([1.0, -2.0]), 2.0
    path = control.QuinticLine(a, b, T, t_start=1.0)
    before, start = path.derivatives(1.0 - 1e-12, 4), path.derivatives(1.0, 4)
    end, after = path.derivatives(3.0 - 1e-12, 4), path.derivatives(3.0, 4)
    for left, right in ((before, start), (end, after)):
        assert np.allclose(left[:3], right[:3], rtol=0, atol=1e-9)  # C²
    # The third derivative jumps: s'''(0) = 60 on the right of the start, 0 after the end.
    assert np.allclose(start[3], 60.0 / T**3 * (b - a), rtol=1e-14)
    assert np.allclose(end[3], 60.0 / T**3 * (b - a), rtol=1e-9)
    assert np.array_equal(after[3], np.zeros(2)) and np.array_equal(before[3], np.zeros(2))
    assert np.array_equal(path.derivatives(0.0, 3)[0], a)
    assert np.array_equal(path.derivatives(7.0, 3), np.vstack((b, np.zeros((3, 2)))))
    # As a Reference it adds to the other references.
    total = path + control.Constant([0.5, 0.5])
    shift = np.array([[0.5], [0.0], [0.0], [0.0]])
    assert np.allclose(total.derivatives(2.0, 3), path.derivatives(2.0, 3) + shift)
