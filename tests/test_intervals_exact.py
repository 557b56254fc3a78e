"""Every public operation of elastic_pin.analysis.intervals encloses the exact result, checked
with exact rational arithmetic (fractions.Fraction) on the float endpoints, on point and
near-point intervals where the float result is rounded (so that a lower end rounded up, or an
upper end rounded down, by one ulp is caught); sin and cos against Taylor series with a
rigorous remainder bound."""

from __future__ import annotations

import itertools
from fractions import Fraction

import numpy as np
import pytest

from elastic_pin.analysis.intervals import (
    Interval,
    cross,
    dot,
    matmul,
    matvec,
    reciprocal,
    stack,
)

# Pairs whose float sum / difference / product is rounded up, and pairs where it is rounded
# down (checked in the tests): each end of the enclosure is then exercised.
PAIRS = [(0.1, 3.0), (0.1, 0.2), (0.7, 0.1), (1.1, 2.2), (-0.3, 0.7), (1e-3, 7.1), (2.5, -0.3)]


def _exact(x: object) -> Fraction:
    return Fraction(float(x))  # type: ignore[arg-type]


def _assert_encloses(iv: Interval, exact: list[Fraction] | Fraction, index: object = ...) -> None:
    lo = np.atleast_1d(np.asarray(iv.lo, dtype=float)).ravel()
    hi = np.atleast_1d(np.asarray(iv.hi, dtype=float)).ravel()
    values = exact if isinstance(exact, list) else [exact]
    assert len(values) == len(lo)
    for a, b, v in zip(lo, hi, values, strict=True):
        assert _exact(a) <= v <= _exact(b), (a, v, b, index)
        # Either the exact value is a float, or it lies strictly inside.
        if _exact(a) == v or v == _exact(b):
            assert Fraction(float(v)) == v


def _near_point(x: float, ulps: int = 2) -> Interval:
    lo, hi = x, x
    for _ in range(ulps):
        lo, hi = np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)
    return Interval.hull(lo, hi)


def _rounding_directions(op, exact_op) -> set[int]:
    """Signs of (float result − exact result) over PAIRS: both must occur."""
    signs = set()
    for a, b in PAIRS:
        d = _exact(op(a, b)) - exact_op(_exact(a), _exact(b))
        signs.add((d > 0) - (d < 0))
    return signs


OPS = [
    ("add", lambda x, y: x + y, lambda a, b: a + b),
    ("sub", lambda x, y: x - y, lambda a, b: a - b),
    ("mul", lambda x, y: x * y, lambda a, b: a * b),
    ("radd", lambda x, y: y.__radd__(x), lambda a, b: a + b),
    ("rsub", lambda x, y: y.__rsub__(x), lambda a, b: a - b),
    ("rmul", lambda x, y: y.__rmul__(x), lambda a, b: a * b),
]


@pytest.mark.parametrize(("name", "op", "exact_op"), OPS, ids=[o[0] for o in OPS])
def test_arithmetic_encloses_the_exact_result_of_point_intervals(name, op, exact_op) -> None:
    reflected = name.startswith("r")
    float_op = exact_op  # the same expression on floats rounds to nearest
    assert _rounding_directions(float_op, exact_op) >= {-1, 1}, "inputs must round both ways"
    for a, b in PAIRS:
        x, y = Interval.point(a), Interval.point(b)
        result = op(a, y) if reflected else op(x, y)
        _assert_encloses(result, exact_op(_exact(a), _exact(b)), (name, a, b))
        if not reflected:
            # An array operand is taken as a point interval.
            _assert_encloses(op(x, b), exact_op(_exact(a), _exact(b)), (name, a, b))


@pytest.mark.parametrize(("name", "op", "exact_op"), OPS[:3], ids=[o[0] for o in OPS[:3]])
def test_arithmetic_encloses_every_corner_of_near_point_intervals(name, op, exact_op) -> None:
    for a, b in PAIRS:
        for sa, sb in itertools.product((1.0, -1.0), repeat=2):
            x, y = _near_point(sa * a), _near_point(sb * b)
            z = op(x, y)
            for u, v in itertools.product((x.lo, x.hi), (y.lo, y.hi)):
                exact = exact_op(_exact(u), _exact(v))
                assert _exact(z.lo) <= exact <= _exact(z.hi), (name, u, v)


def test_the_product_of_0_1_and_3_is_enclosed_strictly() -> None:
    # The float product 0.30000000000000004 is above the exact one: an unrounded (or
    # upward-rounded) lower end excludes the exact product.
    p = Interval.point(0.1) * Interval.point(3.0)
    exact = Fraction(0.1) * 3
    assert _exact(0.1 * 3.0) > exact
    assert _exact(p.lo) < exact < _exact(p.hi)


def test_negation_is_exact() -> None:
    x = Interval.hull([-0.1, 0.2], [0.3, 0.7])
    y = -x
    assert np.array_equal(y.lo, [-0.3, -0.7]) and np.array_equal(y.hi, [0.1, -0.2])


def test_reciprocal_encloses_the_exact_inverse() -> None:
    for k in (3.0, 7.0, 300.0, 500.0, 0.1, -3.0, 1e-3, 12345.678):
        r = reciprocal(Interval.point(k))
        exact = 1 / _exact(k)
        assert _exact(r.lo) < exact < _exact(r.hi), k
        # Near-point intervals: every point's inverse inside.
        x = _near_point(k)
        rx = reciprocal(x)
        for end in (x.lo, x.hi):
            assert _exact(rx.lo) <= 1 / _exact(end) <= _exact(rx.hi)
    # An exact inverse (a power of two) is enclosed too.
    r = reciprocal(Interval.point(4.0))
    assert r.lo <= 0.25 <= r.hi
    # An interval holding zero has no bounded inverse.
    r = reciprocal(Interval.hull(-1.0, 2.0))
    assert r.lo == -np.inf and r.hi == np.inf


def _matrix(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    # Decimal fractions: their float products and sums are rounded.
    return np.round(rng.uniform(-3.0, 3.0, shape), 1) + 0.1


def test_matvec_and_matmul_enclose_the_exact_products() -> None:
    rng = np.random.default_rng(11)
    A, B, v = _matrix(rng, (3, 4)), _matrix(rng, (4, 2)), _matrix(rng, (4,))
    Av = matvec(Interval.point(A), Interval.point(v))
    exact_Av = [
        sum((_exact(A[i, j]) * _exact(v[j]) for j in range(4)), Fraction(0)) for i in range(3)
    ]
    _assert_encloses(Av, exact_Av, "matvec")
    AB = matmul(Interval.point(A), Interval.point(B))
    exact_AB = [
        sum((_exact(A[i, j]) * _exact(B[j, k]) for j in range(4)), Fraction(0))
        for i in range(3)
        for k in range(2)
    ]
    _assert_encloses(AB, exact_AB, "matmul")
    # The float products are rounded: the test exercises the rounding allowance.
    assert any(_exact(f) != e for f, e in zip((A @ v), exact_Av, strict=True))
    # Near-point operands: every corner product inside.
    An, vn = _near_point(float(A[0, 0])), _near_point(float(v[0]))
    Ai = Interval(A.copy(), A.copy())
    Ai.lo[0, 0], Ai.hi[0, 0] = An.lo, An.hi
    vi = Interval(v.copy(), v.copy())
    vi.lo[0], vi.hi[0] = vn.lo, vn.hi
    out = matvec(Ai, vi)
    for a00, v0 in itertools.product((An.lo, An.hi), (vn.lo, vn.hi)):
        Ae, ve = A.copy(), v.copy()
        Ae[0, 0], ve[0] = a00, v0
        exact = [
            sum((_exact(Ae[i, j]) * _exact(ve[j]) for j in range(4)), Fraction(0))
            for i in range(3)
        ]
        for i in range(3):
            assert _exact(out.lo[i]) <= exact[i] <= _exact(out.hi[i])


def test_dot_and_cross_enclose_the_exact_results() -> None:
    u, w = np.array([0.1, 0.7, -1.3]), np.array([3.0, 0.2, 0.9])
    U, W = Interval.point(u), Interval.point(w)
    _assert_encloses(
        dot(U, W), sum((_exact(a) * _exact(b) for a, b in zip(u, w, strict=True)), Fraction(0))
    )
    e = [_exact(a) for a in u], [_exact(b) for b in w]
    exact_cross = [
        e[0][1] * e[1][2] - e[0][2] * e[1][1],
        e[0][2] * e[1][0] - e[0][0] * e[1][2],
        e[0][0] * e[1][1] - e[0][1] * e[1][0],
    ]
    _assert_encloses(cross(U, W), exact_cross)


def _sin_cos(x: float) -> tuple[tuple[Fraction, Fraction], tuple[Fraction, Fraction]]:
    """Rigorous enclosures of sin x and cos x for |x| ≤ 10 from Taylor series in Fractions: the
    terms decrease from the (k > |x|)-th on, and the tail of an alternating series with
    decreasing terms is bounded by its first term."""
    a = Fraction(x)
    assert abs(a) <= 10
    s = c = Fraction(0)
    term_s, term_c = a, Fraction(1)  # a^(2k+1)/(2k+1)!, a^(2k)/(2k)!
    k = 0
    while True:
        s += (-1) ** k * term_s
        c += (-1) ** k * term_c
        term_c = term_s * a / (2 * k + 2)
        term_s = term_c * a / (2 * k + 3)
        k += 1
        if 2 * k > abs(a) + 2 and abs(term_c) < Fraction(1, 10**40):
            bound = abs(term_c) + abs(term_s)
            return (s - bound, s + bound), (c - bound, c + bound)


TRIG_POINTS = [
    0.1,
    0.5,
    1.0,
    float(np.pi / 2),
    float(np.pi),
    2.0,
    3.0,
    -0.7,
    -2.9,
    4.71238898038469,
    6.283185307179586,
    7.9,
    1e-8,
]


@pytest.mark.parametrize("x", TRIG_POINTS)
def test_sin_and_cos_enclose_the_exact_values(x: float) -> None:
    (s_lo, s_hi), (c_lo, c_hi) = _sin_cos(x)
    for iv in (Interval.point(x), _near_point(x, 1)):
        S, C = iv.sin(), iv.cos()
        assert _exact(S.lo) <= s_lo and s_hi <= _exact(S.hi), (x, S)
        assert _exact(C.lo) <= c_lo and c_hi <= _exact(C.hi), (x, C)
        # and tight: a few ulps beyond the argument's width, not the trivial [−1, 1]
        slack = 2e-15 + float(iv.hi - iv.lo)
        assert S.hi - S.lo < slack and C.hi - C.lo < slack
    # A wider interval: the values at its ends enclosed too.
    iv = Interval.hull(x - 0.25, x + 0.25)
    for end in (x - 0.25, x + 0.25):
        (a, b), (c, d) = _sin_cos(end)
        assert _exact(iv.sin().lo) <= a and b <= _exact(iv.sin().hi)
        assert _exact(iv.cos().lo) <= c and d <= _exact(iv.cos().hi)


def test_midpoint_radius_and_width() -> None:
    x = Interval.hull([0.1, -3.3, 1e-300], [0.30000000000000004, 7.1, 5e-300])
    m, r = x.mid, x.rad
    for i in range(3):
        lo, hi = _exact(x.lo[i]), _exact(x.hi[i])
        assert lo <= _exact(m[i]) <= hi
        assert _exact(m[i]) - _exact(r[i]) <= lo and hi <= _exact(m[i]) + _exact(r[i])
    assert np.array_equal(x.width, x.hi - x.lo)


def test_predicates_and_stack() -> None:
    x = Interval.hull([-1.0, 0.0, 0.5], [1.0, 2.0, 0.7])
    assert list(x.contains([1.0, -1e-300, 0.6])) == [True, False, True]
    assert list(x.contains_zero()) == [True, True, False]
    y = Interval.hull([1.0, 2.5, 0.0], [3.0, 3.0, 1.0])
    assert list(x.intersects(y)) == [True, False, True]
    assert list(x.interior_of(y)) == [False, False, True]
    assert not Interval.hull(0.5, 0.7).interior_of(Interval.hull(0.5, 1.0))
    s = stack([x, y], axis=-1)
    assert s.shape == (3, 2) and np.array_equal(s.lo[:, 1], y.lo)
    assert np.array_equal(x[1:].hi, [2.0, 0.7])
