"""Node poses: stiffness discs (level and size from S), the contact arrow, geometry scales."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import elastic_pin as ep
from elastic_pin.viz import poses
from elastic_pin.viz.legend import STIFFNESS_COLOURS

LEVELS = len(STIFFNESS_COLOURS)


@pytest.fixture(scope="module")
def placed() -> tuple[pin.Model, pin.Data]:
    model = ep.load_arm("two_link").model
    data = model.createData()
    pin.forwardKinematics(model, data, np.array([0.3, -0.4]))
    return model, data


def _shown(found: dict, root: str, j: int) -> list[tuple[int, float]]:
    out = []
    for b in range(LEVELS):
        _, scale = found[f"{root}/joint{j}/level{b}"]
        if scale[0] > 1e-3:
            out.append((b, float(scale[0])))
    return out


def test_each_disc_shows_the_level_and_size_of_its_stiffness(
    placed: tuple[pin.Model, pin.Data],
) -> None:
    _, data = placed
    found: dict = {}
    lo, hi = 10.0, 50.0
    S = np.array([lo + (hi - lo) * 0.55, hi + 5.0])  # level 4 of 8; above the range
    poses.disc_poses(found, "discs", data, [1, 2], S, (lo, hi))
    r0, r1 = poses.DISC_RADIUS
    assert _shown(found, "discs", 1) == [(4, pytest.approx(r0 + 0.55 * (r1 - r0)))]
    assert _shown(found, "discs", 2) == [(LEVELS - 1, pytest.approx(r1))]  # clipped at the top
    # The disc's axis (its y) is the joint axis, the links' y; it sits 0.085 m along it.
    T, _ = found["discs/joint2/level7"]
    axis = data.oMi[2].rotation @ np.array([0.0, 1.0, 0.0])
    assert abs(float(T[:3, 1] @ axis)) == pytest.approx(1.0)
    assert np.allclose(T[:3, 3], data.oMi[2].translation + 0.085 * T[:3, 1])
    poses.disc_poses(found, "discs", data, [1, 2], None, (lo, hi))
    assert _shown(found, "discs", 1) == [] and _shown(found, "discs", 2) == []


def test_the_arrow_is_as_long_as_the_force_times_the_scale() -> None:
    found: dict = {}
    origin = np.array([0.1, 0.2, 0.3])
    f = np.array([30.0, 0.0, 40.0])  # 50 N
    poses.arrow_poses(found, "arrow", origin, f, 0.004)  # 0.2 m
    (T_shaft, s_shaft), (T_head, s_head) = found["arrow/shaft"], found["arrow/head"]
    d = f / 50.0
    assert np.allclose(T_shaft[:3, 1], d) and np.allclose(T_shaft[:3, 3], origin)
    assert s_shaft[1] + poses.ARROW_HEAD == pytest.approx(0.2)
    assert np.allclose(T_head[:3, 3], origin + (0.2 - poses.ARROW_HEAD) * d)
    assert np.array_equal(s_head, np.ones(3))
    for force in (None, np.zeros(3), np.array([0.0, 0.0, 1e-3])):  # no arrow under 0.1 mm
        poses.arrow_poses(found, "arrow", origin, force, 0.004)
        assert np.all(found["arrow/shaft"][1] < 1e-5), force


def test_colour_range_is_widened_only_when_empty() -> None:
    assert poses.colour_range(10.0, 50.0) == (10.0, 50.0)
    assert poses.colour_range(20.0, 20.0) == pytest.approx((18.0, 22.0))
    assert poses.colour_range(0.0, 0.0) == pytest.approx((-0.1, 0.1))


def test_geometry_poses_carry_a_scale_only_when_it_is_not_one() -> None:
    arm = ep.load_arm("two_link")
    geom = pin.buildGeomFromUrdf(arm.model, str(arm.urdf_path), pin.GeometryType.VISUAL)
    geom.geometryObjects[0].meshScale = np.array([2.0, 2.0, 2.0])
    data, gdata = arm.model.createData(), geom.createData()
    pin.forwardKinematics(arm.model, data, np.zeros(2))
    pin.updateGeometryPlacements(arm.model, data, geom, gdata)
    found: dict = {}
    poses.geometry_poses(found, "arm", geom, gdata)
    assert len(found) == len(geom.geometryObjects)
    for i, g in enumerate(geom.geometryObjects):
        T, scale = found[f"arm/visuals/{g.name}"]
        assert np.allclose(T, gdata.oMg[i].homogeneous)
        assert (scale is None) == (i != 0)
