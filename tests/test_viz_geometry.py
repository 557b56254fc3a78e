"""The arm's visual geometry: the URDF's meshes, the ghost's copy, sticks and the fallback."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from viz_pages import scene_commands

import elastic_pin as ep
from elastic_pin.viz import geometry
from elastic_pin.viz.viewer import Viewer

_ONE_LINK_WITH_MESH = """<robot name="probe">
<link name="base"/>
<link name="l1"><inertial><origin xyz="0 0 0.1"/><mass value="2"/>
<inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
<visual><geometry><mesh filename="meshes/broken.stl"/></geometry></visual></link>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
<origin xyz="0 0 0.2"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="5"/>
</joint>
</robot>
"""


def test_rigid_arm_without_urdf_is_drawn_as_sticks(one_link_path: Path) -> None:
    model = pin.buildModelFromUrdf(str(one_link_path))
    arm = ep.Arm(model)
    viewer = Viewer(arm)
    viewer.display(np.array([0.3]))
    paths = {c["path"] for c in scene_commands(viewer.static_html()) if c["type"] == "set_object"}
    assert any(p.startswith("/meshcat/elastic_pin/link/visuals/joint_") for p in paths)
    assert not any("/ghost/" in p for p in paths)


def test_the_urdf_geometry_of_a_bundled_arm() -> None:
    arm = ep.load_arm("two_link")
    geom = geometry.visual_geometry(arm)
    expected = pin.buildGeomFromUrdf(arm.model, str(arm.urdf_path), pin.GeometryType.VISUAL)
    assert [g.name for g in geom.geometryObjects] == [g.name for g in expected.geometryObjects]
    assert not any(g.name.startswith("joint_") for g in geom.geometryObjects)  # not sticks


def test_the_ghost_has_no_fixed_base_and_is_slightly_larger() -> None:
    arm = ep.load_arm("two_link")
    geom = geometry.visual_geometry(arm)
    ghost = geometry.ghost_geometry(geom)
    moving = [g for g in geom.geometryObjects if g.parentJoint != 0]
    assert moving and len(moving) < len(geom.geometryObjects)  # the base carries geometry
    assert [g.name for g in ghost.geometryObjects] == [g.name for g in moving]
    for g, original in zip(ghost.geometryObjects, moving, strict=True):
        assert np.allclose(g.meshScale, 1.06 * np.asarray(original.meshScale))
    assert len(geom.geometryObjects) > len(ghost.geometryObjects)  # the links' stay whole


def test_sticks_reach_every_joint_and_the_tool(one_link_path: Path) -> None:
    arm = ep.Arm(pin.buildModelFromUrdf(str(one_link_path)))
    sticks = geometry.stick_geometry(arm)
    names = [g.name for g in sticks.geometryObjects]
    assert "joint_1" in names and "tool" in names
    tool = arm.model.frames[arm.tool_frame_id]
    (segment,) = [g for g in sticks.geometryObjects if g.name == "tool"]
    # A cylinder from the joint to the tool frame: its centre halfway along the placement.
    half = 0.5 * np.asarray(tool.placement.translation)
    assert np.allclose(segment.placement.translation, half)


def test_an_unreadable_mesh_falls_back_to_sticks_and_says_so_where_the_viewer_is_made(
    tmp_path: Path,
) -> None:
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "broken.stl").write_text("not a mesh at all\n")
    path = tmp_path / "probe.urdf"
    path.write_text(_ONE_LINK_WITH_MESH)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ep.MeshFallbackWarning)
        arm = ep.load_arm(path)  # the file exists and lies inside: accepted at load time
    with pytest.warns(ep.MeshFallbackWarning, match="sticks") as record:
        Viewer(arm)
    assert record[0].filename == __file__  # this test's line, not the library's
    with pytest.warns(ep.MeshFallbackWarning) as record:
        sticks = geometry.visual_geometry(arm)
    assert record[0].filename == __file__
    assert any(g.name.startswith("joint_") for g in sticks.geometryObjects)
