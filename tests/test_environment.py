"""Environments that push on the tool: the elastic wall's law and its arguments (Zollo eq. 42)."""

from __future__ import annotations

import numpy as np
import pytest

import elastic_pin as ep
from elastic_pin.environment import as_environments


def test_wall_force_is_the_spring_damper_law_along_the_normal() -> None:
    wall = ep.ElasticWall([0.5, 0.0, 0.0], [-2.0, 0.0, 0.0], stiffness=1e4, damping=50.0)
    assert np.allclose(wall.normal, [-1.0, 0.0, 0.0])  # normalized
    inside = np.array([0.52, 0.1, -0.3])  # 2 cm behind the plane
    assert wall.penetration(inside) == pytest.approx(0.02)
    assert wall.in_contact(inside)
    # At rest: K_e δ along the normal (into free space).
    assert np.allclose(wall.force(inside, np.zeros(3)), [-200.0, 0.0, 0.0])
    # Moving further in adds damping; tangential velocity does not.
    assert np.allclose(wall.force(inside, np.array([0.4, 3.0, 0.0])), [-220.0, 0.0, 0.0])
    # Moving out fast: the damper would pull, the wall never does.
    assert np.array_equal(wall.force(inside, np.array([-10.0, 0.0, 0.0])), np.zeros(3))
    outside = np.array([0.49, 0.0, 0.0])
    assert not wall.in_contact(outside)
    assert wall.clearance(outside) == pytest.approx(0.01) and wall.clearance(inside) == 0.0
    assert np.array_equal(wall.force(outside, np.array([5.0, 0.0, 0.0])), np.zeros(3))


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"normal": [0, 0, 0]}, "normal"),
        ({"point": [0, 0]}, "point"),
        ({"stiffness": -1.0}, "stiffness"),
        ({"stiffness": 0.0}, "stiffness"),
        ({"stiffness": "abc"}, "stiffness"),
        ({"stiffness": True}, "stiffness"),
        ({"stiffness": float("nan")}, "stiffness"),
        ({"damping": -2.0}, "damping"),
        ({"damping": "1"}, "damping"),
        ({"damping": float("inf")}, "damping"),
    ],
)
def test_wall_arguments_are_checked_by_name(kwargs: dict, argument: str) -> None:
    args = {"point": [0, 0, 0], "normal": [0, 0, 1], "stiffness": 1e3, "damping": 0.0}
    args.update(kwargs)
    with pytest.raises(ep.InvalidArgument, match=f"`{argument}`"):
        ep.ElasticWall(**args)


def test_environments_are_one_or_several() -> None:
    wall = ep.ElasticWall([0, 0, 0], [0, 0, 1], 1e3)
    assert as_environments(None) == []
    assert as_environments(wall) == [wall]
    assert as_environments([wall, wall]) == [wall, wall]
    with pytest.raises(ep.InvalidArgument, match="`environment`"):
        as_environments([wall, "floor"])  # type: ignore[list-item]
    with pytest.raises(TypeError):
        ep.Environment()  # type: ignore[abstract]
