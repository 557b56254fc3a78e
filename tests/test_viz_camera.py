"""Camera maths: projection through meshcat's default camera (closed forms) and framing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from elastic_pin.viz import camera


def test_projection_of_the_centre_and_the_edges_of_the_view() -> None:
    position = np.array([1.0, -2.0, 0.5])
    target = np.array([0.0, 0.0, 0.5])  # a horizontal view along (−1, 2, 0)/√5
    width, height = 800, 600
    depth = float(np.linalg.norm(target - position))
    half = depth * math.tan(camera.CAMERA_FOV / 2.0)  # half the view's height at the target
    right = np.array([2.0, 1.0, 0.0]) / math.sqrt(5.0)  # forward × z
    points = [
        target,
        target + half * np.array([0.0, 0.0, 1.0]),  # top edge
        target - half * np.array([0.0, 0.0, 1.0]),  # bottom edge
        target + half * width / height * right,  # right edge
    ]
    uvd = camera.project(points, position, target, width, height)
    assert uvd[0] == pytest.approx([400.0, 300.0, depth])
    assert uvd[1] == pytest.approx([400.0, 0.0, depth])
    assert uvd[2] == pytest.approx([400.0, 600.0, depth])
    assert uvd[3] == pytest.approx([800.0, 300.0, depth])


def _fits(points: np.ndarray, centre: np.ndarray, view: np.ndarray, distance: float) -> bool:
    uvd = camera.project(points, centre + distance * view, centre, 400, 300)
    return bool(
        np.all(
            (uvd[:, 2] > 0.05)
            & (np.abs(uvd[:, 0] - 200) <= 160)
            & (np.abs(uvd[:, 1] - 150) <= 120)
        )
    )


def test_fitting_distance_is_the_smallest_that_fits() -> None:
    rng = np.random.default_rng(3)
    points = rng.uniform(-0.5, 0.5, (40, 3))
    centre = np.zeros(3)
    view = camera.DEFAULT_VIEW / np.linalg.norm(camera.DEFAULT_VIEW)
    d = camera.fitting_distance(points, centre, view, 0.8)
    assert _fits(points, centre, view, d)
    assert not _fits(points, centre, view, 0.99 * d)


def test_framing_looks_at_the_centre_along_the_default_view() -> None:
    points = np.array([[0.0, 0.0, 0.0], [0.4, 0.2, 0.6], [0.1, -0.2, 0.3]])
    framing = camera.frame_points(points, reach=5.0)
    assert framing.target == pytest.approx([0.2, 0.0, 0.3])  # bounding box centre
    offset = framing.position - framing.target
    view = camera.DEFAULT_VIEW / np.linalg.norm(camera.DEFAULT_VIEW)
    assert offset / np.linalg.norm(offset) == pytest.approx(view)
    assert framing.radius == pytest.approx(max(np.linalg.norm(points - framing.target, axis=1)))
    assert _fits(points, framing.target, view, float(np.linalg.norm(offset)))
    # One point: the given reach is the radius; tiny sets still get 0.2 m.
    assert camera.frame_points(points[:1], reach=0.7).radius == 0.7
    assert camera.frame_points(np.zeros((2, 3)), reach=5.0).radius == 0.2
