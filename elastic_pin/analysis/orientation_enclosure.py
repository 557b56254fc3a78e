"""Enclosures of the tool's roll-pitch-yaw angles, of the rate map E⁻¹ and of its derivatives over
boxes, for the Cartesian law's orientation rows in the certified equilibria.

With Pinocchio's angles, R = R_z(y) R_y(p) R_x(r), the angles are p = asin(−R₂₀),
r = atan2(R₂₁, R₂₂), y = atan2(R₁₀, R₀₀), and the rate map (ω = E d(rpy)/dt, ω in world axes) is

    E⁻¹ = [[c_y/c_p, s_y/c_p, 0], [−s_y, c_y, 0], [c_y t_p, s_y t_p, 1]],   t_p = s_p/c_p,

with ∂E⁻¹/∂p = [[c_y t_p/c_p, s_y t_p/c_p, 0], [0, 0, 0], [c_y/c_p², s_y/c_p², 0]] and
∂E⁻¹/∂y = [[−s_y/c_p, c_y/c_p, 0], [−c_y, −s_y, 0], [−s_y t_p, c_y t_p, 0]] (E⁻¹ does not
depend on r). The interval atan2 over a box of (x, y) that avoids the branch cut {x ≤ 0, y = 0}
is the hull of its values at the four corners (the angle is continuous on the box and its
extremes over a convex set away from the origin are at vertices); asin is monotone. Both are
widened by 10⁻¹⁴ rad (many ulps of π; libm's atan2/asin are within a few ulps). A box is
marked *not smooth* where the enclosure meets the branch cut of roll or yaw (the ±π wrap),
where the pitch may come within 0.01 rad of π/2 (the RPY singularity, and Pinocchio's special case
within 0.001 rad of it), or where an angle error may leave (−π, π) (the law's wrap); there the
residual is not enclosed and the branch and bound leaves the box undecided.
"""

from __future__ import annotations

import numpy as np

from .intervals import Interval, reciprocal, stack

__all__ = ["rate_map", "rpy_angles"]

_ANGLE_WIDEN = 1e-14  # [rad]
_PITCH_MARGIN = 0.01  # [rad] from ±π/2


def _atan2(y: Interval, x: Interval) -> tuple[Interval, np.ndarray]:
    """atan2(y, x) enclosed entrywise, and where the box avoids the branch cut."""
    ok = ~((x.lo <= 0.0) & (y.lo <= 0.0) & (y.hi >= 0.0))
    with np.errstate(all="ignore"):
        corners = [np.arctan2(a, b) for a in (y.lo, y.hi) for b in (x.lo, x.hi)]
    lo = np.minimum(np.minimum(corners[0], corners[1]), np.minimum(corners[2], corners[3]))
    hi = np.maximum(np.maximum(corners[0], corners[1]), np.maximum(corners[2], corners[3]))
    return Interval(lo - _ANGLE_WIDEN, hi + _ANGLE_WIDEN), np.asarray(ok)


def rpy_angles(R: Interval) -> tuple[Interval, np.ndarray]:
    """Roll, pitch, yaw ``(B, 3)`` [rad] enclosed over rotation-matrix enclosures ``(B, 3, 3)``,
    and per box whether the enclosure is away from the wrap and the singularity."""
    s = -R[..., 2, 0]
    pitch = Interval(
        np.arcsin(np.clip(s.lo, -1.0, 1.0)) - _ANGLE_WIDEN,
        np.arcsin(np.clip(s.hi, -1.0, 1.0)) + _ANGLE_WIDEN,
    )
    bound = 0.5 * np.pi - _PITCH_MARGIN
    ok = (pitch.lo > -bound) & (pitch.hi < bound)
    roll, ok_r = _atan2(R[..., 2, 1], R[..., 2, 2])
    yaw, ok_y = _atan2(R[..., 1, 0], R[..., 0, 0])
    return stack([roll, pitch, yaw]), np.asarray(ok & ok_r & ok_y)


def rate_map(rpy: Interval) -> tuple[Interval, Interval, Interval]:
    """E⁻¹, ∂E⁻¹/∂p and ∂E⁻¹/∂y, each ``(B, 3, 3)``, over angle enclosures ``(B, 3)`` with a
    pitch inside (−π/2, π/2) (module docstring); elsewhere the entries may be infinite."""
    with np.errstate(all="ignore"):
        return _rate_map(rpy)


def _rate_map(rpy: Interval) -> tuple[Interval, Interval, Interval]:
    p, y = rpy[..., 1], rpy[..., 2]
    cp = Interval(np.maximum(p.cos().lo, 1e-300), p.cos().hi)
    sp, cy, sy = p.sin(), y.cos(), y.sin()
    ic = reciprocal(cp)
    tp = sp * ic
    zero = Interval.point(np.zeros(p.shape))
    one = Interval.point(np.ones(p.shape))

    def matrix(rows: list[list[Interval]]) -> Interval:
        return stack([stack(row, axis=-1) for row in rows], axis=-2)

    E_inv = matrix([[cy * ic, sy * ic, zero], [-sy, cy, zero], [cy * tp, sy * tp, one]])
    dp = matrix(
        [
            [cy * tp * ic, sy * tp * ic, zero],
            [zero, zero, zero],
            [cy * ic * ic, sy * ic * ic, zero],
        ]
    )
    dy = matrix([[-(sy * ic), cy * ic, zero], [-cy, -sy, zero], [-(sy * tp), cy * tp, zero]])
    return E_inv, dp, dy
