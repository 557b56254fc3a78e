"""The scene: where links, ghost, discs, walls and arrows are drawn, and the meshes built."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import built_meshes
from viz_pages import scene_commands, transforms

import elastic_pin as ep
from elastic_pin.viz.legend import STIFFNESS_COLOURS
from elastic_pin.viz.poses import DISC_RADIUS
from elastic_pin.viz.scene import SceneRecorder
from elastic_pin.viz.viewer import Viewer


def test_display_places_links_at_q_and_ghost_at_motor_positions(
    two_link_robot: ep.ElasticJointRobot,
) -> None:
    q = np.array([0.4, -0.7])
    theta = np.array([0.5, -0.5])
    viewer = Viewer(two_link_robot)
    viewer.display(two_link_robot.state(q, theta=theta))
    T = transforms(scene_commands(viewer.static_html()))
    model = two_link_robot.arm.model
    data = model.createData()
    geom = pin.buildGeomFromUrdf(model, str(two_link_robot.arm.urdf_path), pin.GeometryType.VISUAL)
    gdata = geom.createData()
    checked = 0
    for part, config in (("link", q), ("ghost", theta)):
        pin.forwardKinematics(model, data, config)
        pin.updateGeometryPlacements(model, data, geom, gdata)
        for i, g in enumerate(geom.geometryObjects):
            path = f"/meshcat/elastic_pin/{part}/visuals/{g.name}"
            if part == "ghost" and g.parentJoint == 0:
                assert path not in T  # the fixed base has no motor side
                continue
            M = T[path]
            rot = M[:3, :3] / np.linalg.norm(M[:3, :3], axis=0)  # the ghost is inflated
            assert np.allclose(M[:3, 3], gdata.oMg[i].translation, atol=1e-12), path
            assert np.allclose(rot, gdata.oMg[i].rotation, atol=1e-12), path
            checked += 1
    assert checked >= 4


def test_stiffness_discs_show_colour_level_and_size(two_link_vsa: ep.AntagonisticRobot) -> None:
    q = np.array([0.3, 0.5])
    S = np.array([50.0, 10.0])
    viewer = Viewer(two_link_vsa, stiffness_range=(10.0, 50.0))
    viewer.display(two_link_vsa.rest_state(q, S))
    T = transforms(scene_commands(viewer.static_html()))
    levels = len(STIFFNESS_COLOURS)
    lo_r, hi_r = DISC_RADIUS
    for j, expected_level, radius in ((1, levels - 1, hi_r), (2, 0, lo_r)):
        shown = []
        for b in range(levels):
            M = T[f"/meshcat/elastic_pin/stiffness/joint{j}/level{b}"]
            size = np.linalg.norm(M[:3, 0])  # the disc radius scales the local x axis
            if size > 1e-3:
                shown.append((b, size))
        assert shown == [(expected_level, pytest.approx(radius))]


def test_contact_force_arrow_and_wall(two_link_robot: ep.ElasticJointRobot) -> None:
    wall = ep.ElasticWall(point=[0.0, 0.0, 0.3], normal=[0.0, 0.0, -1.0], stiffness=1e4)
    q = np.array([0.3, 0.5])
    f = np.array([0.0, 0.0, -40.0])
    viewer = Viewer(two_link_robot, environment=wall, force_scale=0.005)
    viewer.display(two_link_robot.rest_state(q), contact_force=f)
    T = transforms(scene_commands(viewer.static_html()))
    tool = two_link_robot.arm.tool_pose(q)[:3]
    shaft = T["/meshcat/elastic_pin/contact/shaft"]
    head = T["/meshcat/elastic_pin/contact/head"]
    # The shaft starts at the tool and points along f; shaft + head (0.04 m) = 0.005 m/N · 40 N.
    assert np.allclose(shaft[:3, 3], tool)
    assert np.allclose(shaft[:3, 1] / np.linalg.norm(shaft[:3, 1]), [0.0, 0.0, -1.0])
    assert np.linalg.norm(shaft[:3, 1]) + 0.04 == pytest.approx(0.2)
    assert np.allclose(head[:3, 3], tool + (0.2 - 0.04) * np.array([0.0, 0.0, -1.0]))
    plate = T["/meshcat/elastic_pin/wall/wall0"]
    assert plate[2, 3] == pytest.approx(0.3 + 0.002)  # front face on the plane z = 0.3
    # Without contact the arrow shrinks away.
    viewer.display(two_link_robot.rest_state(q), contact_force=np.zeros(3))
    T = transforms(scene_commands(viewer.static_html()))
    assert np.linalg.norm(T["/meshcat/elastic_pin/contact/shaft"][:3, 1]) < 1e-5


@pytest.mark.browser
def test_headless_chromium_builds_every_mesh(
    two_link_robot: ep.ElasticJointRobot, two_link_swing: ep.SimulationResult, tmp_path: Path
) -> None:
    page = ep.export_html(two_link_swing, tmp_path / "replay.html")
    built = built_meshes(page)
    geom = pin.buildGeomFromUrdf(
        two_link_robot.arm.model, str(two_link_robot.arm.urdf_path), pin.GeometryType.VISUAL
    )
    moving = sum(g.parentJoint != 0 for g in geom.geometryObjects)
    assert built == len(geom.geometryObjects) + moving  # links + ghost


def test_the_recorder_keeps_the_tree_as_meshcats_server_does() -> None:
    import meshcat
    import meshcat.geometry as mg

    recorder = SceneRecorder(None, "probe")
    vis = meshcat.Visualizer(window=recorder)
    vis["elastic_pin/a"].set_object(mg.Box([1.0, 1.0, 1.0]))
    vis["elastic_pin/a"].set_property("visible", False)
    vis["elastic_pin/b"].set_object(mg.Sphere(0.5))
    vis["elastic_pin/b"].set_transform(np.diag([2.0, 2.0, 2.0, 1.0]))
    vis["elastic_pin/b"].set_transform(np.eye(4))  # only the last transform is kept
    vis["elastic_pin/a"].set_object(mg.Sphere(0.1))  # a new object drops a's properties
    commands = scene_commands(recorder.get_scene())
    kinds = [(c["type"], c["path"]) for c in commands]
    assert kinds == [
        ("set_object", "/meshcat/elastic_pin/a"),
        ("set_object", "/meshcat/elastic_pin/b"),
        ("set_transform", "/meshcat/elastic_pin/b"),
    ]
    assert np.allclose(transforms(commands)["/meshcat/elastic_pin/b"], np.eye(4))
    vis["elastic_pin/a"].delete()
    paths = {c["path"] for c in scene_commands(recorder.get_scene())}
    assert paths == {"/meshcat/elastic_pin/b"}
    vis.delete()  # the whole scene
    assert scene_commands(recorder.get_scene()) == []
    assert "<title>probe</title>" in recorder.get_scene()
