"""Camera maths of the viewer: projection through meshcat's default camera, and framing.

meshcat's default camera is a perspective camera with a vertical field of view of 75°
(:data:`CAMERA_FOV`), z up. :func:`project` maps world points to the pixels of such a view, so
tests and figures can find where something is drawn; :func:`fitting_distance` is the smallest
distance at which a set of points fills at most 80 % of a 4:3 view; :func:`frame_points` places
the camera on the default viewing direction (:data:`DEFAULT_VIEW`) at that distance from the
centre of the points. Everything here is numpy: no meshcat needed.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray

__all__ = ["CAMERA_FOV", "DEFAULT_VIEW", "Framing", "fitting_distance", "frame_points", "project"]

#: Vertical field of view of meshcat's default perspective camera, 75° [rad].
CAMERA_FOV = math.radians(75.0)
#: Direction from the framed centre to the camera (not normalized), world frame.
DEFAULT_VIEW = np.array([0.3, -1.0, 0.35])


class Framing(NamedTuple):
    """A camera placement that frames a set of points.

    Attributes:
        position: Camera position in world coordinates [m], shape ``(3,)``.
        target: Point looked at (the centre of the points) [m], shape ``(3,)``.
        radius: Radius of the framed region around ``target`` [m].
    """

    position: FloatArray
    target: FloatArray
    radius: float


def project(
    points: ArrayLike, position: ArrayLike, target: ArrayLike, width: int, height: int
) -> FloatArray:
    """Pixel coordinates of world points in a view of meshcat's default camera.

    The camera (vertical field of view :data:`CAMERA_FOV`, z up) sits at ``position`` and looks
    at ``target``; pixels count from the top-left corner of a ``width`` × ``height`` window.

    Returns:
        Columns ``[u, v, depth]``: pixel coordinates and the distance along the view in [m],
        shape ``(m, 3)``.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    p = np.asarray(position, dtype=float)
    forward = np.asarray(target, dtype=float) - p
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = pts - p
    depth = d @ forward
    t = math.tan(CAMERA_FOV / 2.0)
    x_ndc = (d @ right) / (depth * t * width / height)
    y_ndc = (d @ up) / (depth * t)
    return np.column_stack(((x_ndc + 1.0) * width / 2.0, (1.0 - y_ndc) * height / 2.0, depth))


def fitting_distance(
    points: FloatArray, centre: FloatArray, view: FloatArray, radius: float
) -> float:
    """Smallest camera distance that keeps ``points`` inside 80 % of a 4:3 view.

    Args:
        points: World points [m], shape ``(m, 3)``.
        centre: Point looked at [m], shape ``(3,)``.
        view: Unit direction from ``centre`` to the camera, shape ``(3,)``.
        radius: Size of the region [m]; the search runs from 0.5 to 20 times it (plus 1 m).

    Returns:
        The distance in [m] (to 2⁻⁴⁰ of the search interval); the far end of the search when
        even that does not fit.
    """

    def fits(distance: float) -> bool:
        uvd = project(points, centre + distance * view, centre, 400, 300)
        inside = (uvd[:, 2] > 0.05) & (np.abs(uvd[:, 0] - 200) <= 160)
        return bool(np.all(inside & (np.abs(uvd[:, 1] - 150) <= 120)))

    lo, hi = 0.5 * radius, 20.0 * radius + 1.0
    if not fits(hi):
        return hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if fits(mid):
            hi = mid
        else:
            lo = mid
    return hi


def frame_points(points: FloatArray, reach: float) -> Framing:
    """The camera on :data:`DEFAULT_VIEW` that frames ``points``, shape ``(m, 3)``.

    A single point (an arm at one configuration, seen from its base) is framed with the radius
    ``reach`` [m]; several are framed around the centre of their bounding box, with the radius
    of the farthest point from it (at least 0.2 m).
    """
    if len(points) == 1:
        centre = np.array(points[0], dtype=float)
        radius = float(reach)
    else:
        lo, hi = points.min(axis=0), points.max(axis=0)
        centre = 0.5 * (lo + hi)
        radius = max(float(np.max(np.linalg.norm(points - centre, axis=1))), 0.2)
    view = DEFAULT_VIEW / np.linalg.norm(DEFAULT_VIEW)
    distance = fitting_distance(points, centre, view, radius)
    return Framing(centre + distance * view, centre, radius)
