"""The viewer: scene contents, replay animation, self-contained export, and a real browser."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from conftest import built_meshes

import elastic_pin as ep
from elastic_pin import viewer as V  # noqa: N812
from elastic_pin.viz import legend

# -- helpers --------------------------------------------------------------------------------


def scene_commands(html: str) -> list[dict]:
    """The meshcat commands an exported page replays, decoded."""
    match = re.search(r"var commands = (\[.*?\]);", html, re.S)
    assert match, "the page carries no command list"
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(match.group(1))]


def transforms(commands: list[dict]) -> dict[str, np.ndarray]:
    """Last set_transform of each path, as a 4×4 matrix (meshcat sends column-major)."""
    out = {}
    for c in commands:
        if c["type"] == "set_transform":
            out[c["path"]] = np.array(c["matrix"], dtype=float).reshape(4, 4).T
    return out


def animation_tracks(commands: list[dict]) -> dict[tuple[str, str], list[dict]]:
    """(path, property) → keyframes of the replay."""
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    tracks = {}
    for a in anim["animations"]:
        for track in a["clip"]["tracks"]:
            tracks[(a["path"], track["name"].lstrip("."))] = track["keys"]
    return tracks


@pytest.fixture(scope="module")
def two_link() -> ep.ElasticJointRobot:
    robot = ep.load_robot("two_link")
    assert isinstance(robot, ep.ElasticJointRobot)
    return robot


@pytest.fixture(scope="module")
def swing(two_link: ep.ElasticJointRobot) -> ep.SimulationResult:
    q0 = ep.robot_spec("two_link").start_configuration
    x0 = two_link.state(q0, theta=q0)
    return ep.simulate(two_link, None, x0, t_final=0.5, dt_control=1e-2)


@pytest.fixture(scope="module")
def vsa() -> ep.AntagonisticRobot:
    robot = ep.load_robot("two_link_vsa")
    assert isinstance(robot, ep.AntagonisticRobot)
    return robot


def link_node(robot: ep.ActuatedRobot, part: str, joint: str) -> str:
    """Path of the first visual geometry attached to ``joint`` in part ``link`` or ``ghost``."""
    model = robot.arm.model
    geom = pin.buildGeomFromUrdf(model, str(robot.arm.urdf_path), pin.GeometryType.VISUAL)
    jid = model.getJointId(joint)
    name = next(g.name for g in geom.geometryObjects if g.parentJoint == jid)
    return f"/meshcat/elastic_pin/{part}/visuals/{name}"


# -- import and arguments ---------------------------------------------------------------------


def test_import_elastic_pin_does_not_load_meshcat_or_matplotlib() -> None:
    code = (
        "import sys, elastic_pin\n"
        "assert 'meshcat' not in sys.modules and 'matplotlib' not in sys.modules\n"
        "elastic_pin.Viewer\n"
        "assert 'meshcat' in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_bad_arguments_are_named(two_link: ep.ElasticJointRobot) -> None:
    with pytest.raises(ep.InvalidArgument, match="`deflection_scale`"):
        V.Viewer(two_link, deflection_scale=0.0)
    with pytest.raises(ep.InvalidArgument, match="`robot`"):
        V.Viewer("two_link")  # type: ignore[arg-type]
    viewer = V.Viewer(two_link)
    with pytest.raises(ep.InvalidArgument, match="`part`"):
        viewer.set_visible("links", False)
    with pytest.raises(ep.InvalidArgument, match="`dt`"):
        viewer.play(np.zeros((3, two_link.nx)))
    with pytest.raises(ep.InvalidArgument, match="`x`"):
        viewer.display(np.zeros(3))
    with pytest.raises(ep.InvalidArgument, match="`target`"):
        V.Viewer(two_link, target=np.zeros(5))


# -- what is drawn ------------------------------------------------------------------------------


def test_display_places_links_at_q_and_ghost_at_motor_positions(
    two_link: ep.ElasticJointRobot,
) -> None:
    q = np.array([0.4, -0.7])
    theta = np.array([0.5, -0.5])
    viewer = V.Viewer(two_link)
    viewer.display(two_link.state(q, theta=theta))
    T = transforms(scene_commands(viewer.static_html()))
    model = two_link.arm.model
    data = model.createData()
    geom = pin.buildGeomFromUrdf(model, str(two_link.arm.urdf_path), pin.GeometryType.VISUAL)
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


def test_stiffness_discs_show_colour_level_and_size(vsa: ep.AntagonisticRobot) -> None:
    q = np.array([0.3, 0.5])
    S = np.array([50.0, 10.0])
    viewer = V.Viewer(vsa, stiffness_range=(10.0, 50.0))
    viewer.display(vsa.rest_state(q, S))
    T = transforms(scene_commands(viewer.static_html()))
    levels = len(legend.STIFFNESS_COLOURS)
    lo_r, hi_r = V._DISC_RADIUS
    for j, expected_level, radius in ((1, levels - 1, hi_r), (2, 0, lo_r)):
        shown = []
        for b in range(levels):
            M = T[f"/meshcat/elastic_pin/stiffness/joint{j}/level{b}"]
            size = np.linalg.norm(M[:3, 0])  # the disc radius scales the local x axis
            if size > 1e-3:
                shown.append((b, size))
        assert shown == [(expected_level, pytest.approx(radius))]


def test_contact_force_arrow_and_wall(two_link: ep.ElasticJointRobot) -> None:
    wall = ep.ElasticWall(point=[0.0, 0.0, 0.3], normal=[0.0, 0.0, -1.0], stiffness=1e4)
    q = np.array([0.3, 0.5])
    f = np.array([0.0, 0.0, -40.0])
    viewer = V.Viewer(two_link, environment=wall, force_scale=0.005)
    viewer.display(two_link.rest_state(q), contact_force=f)
    T = transforms(scene_commands(viewer.static_html()))
    tool = two_link.arm.tool_pose(q)[:3]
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
    viewer.display(two_link.rest_state(q), contact_force=np.zeros(3))
    T = transforms(scene_commands(viewer.static_html()))
    assert np.linalg.norm(T["/meshcat/elastic_pin/contact/shaft"][:3, 1]) < 1e-5


class _PoseController:
    """A stand-in for a Cartesian controller that exposes its set point as ``x_d``."""

    x_d = np.array([0.5, 0.0, 0.4, 0.0, 0.3, 0.0])

    def __call__(self, t: float, m: ep.Measurement) -> np.ndarray:
        return np.zeros(2)


def test_target_frame_from_pose_function_or_controller(two_link: ep.ElasticJointRobot) -> None:
    viewer = V.Viewer(two_link, controller=_PoseController())
    viewer.display(np.zeros(2))
    T = transforms(scene_commands(viewer.static_html()))["/meshcat/elastic_pin/target"]
    assert np.allclose(T[:3, 3], [0.5, 0.0, 0.4])
    assert np.allclose(T[:3, :3], pin.rpy.rpyToMatrix(np.array([0.0, 0.3, 0.0])))

    def moving(t: float) -> np.ndarray:
        return np.array([0.5 + t, 0.0, 0.4, 0.0, 0.0, 0.0])

    viewer = V.Viewer(two_link, target=moving)
    viewer.play(np.zeros((11, 2)), dt=0.1, fps=10.0)
    keys = animation_tracks(scene_commands(viewer.static_html()))[
        ("/meshcat/elastic_pin/target", "position")
    ]
    assert [k["value"][0] for k in keys] == pytest.approx(0.5 + 0.1 * np.arange(11))


def test_replay_animates_the_links_along_the_result(
    two_link: ep.ElasticJointRobot, swing: ep.SimulationResult
) -> None:
    viewer = V.Viewer(two_link)
    viewer.play(swing, fps=20.0)
    tracks = animation_tracks(scene_commands(viewer.static_html()))
    path = link_node(two_link, "link", "joint2")
    keys = tracks[(path, "position")]
    assert len(keys) == 11  # 0.5 s at 20 frames per second, both ends included
    # Joint 2's geometry follows forward kinematics of the recorded q at each frame time.
    model = two_link.arm.model
    data = model.createData()
    geom = pin.buildGeomFromUrdf(model, str(two_link.arm.urdf_path), pin.GeometryType.VISUAL)
    gdata = geom.createData()
    gid = next(i for i, g in enumerate(geom.geometryObjects) if path.endswith(g.name))
    for key in keys[::5]:
        t = key["time"] / 20.0  # keyframe times count frames
        q = np.array([np.interp(t, swing.time, swing.q[:, i]) for i in range(2)])
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geom, gdata)
        assert np.allclose(key["value"], gdata.oMg[gid].translation, atol=1e-9), t
    # The fixed base does not move, so it carries no track.
    assert not any("base_link" in p for p, _ in tracks)


def test_rigid_arm_without_urdf_is_drawn_as_sticks(one_link_path: Path) -> None:
    model = pin.buildModelFromUrdf(str(one_link_path))
    arm = ep.Arm(model)
    viewer = V.Viewer(arm)
    viewer.display(np.array([0.3]))
    paths = {c["path"] for c in scene_commands(viewer.static_html()) if c["type"] == "set_object"}
    assert any(p.startswith("/meshcat/elastic_pin/link/visuals/joint_") for p in paths)
    assert not any("/ghost/" in p for p in paths)


def test_live_viewer_serves_the_scene_on_localhost(two_link: ep.ElasticJointRobot) -> None:
    viewer = V.Viewer(two_link, live=True)
    server = viewer.live_server
    assert server is not None
    try:
        assert viewer.url is not None and viewer.url.startswith("http://127.0.0.1:")
        q = np.array([0.1, 0.2])
        viewer.display(q)
        # The server keeps the scene for browsers that connect later: ask it for its page.
        served = server.get_scene()
        blobs = re.findall(r"octet-binary;base64,([A-Za-z0-9+/=]+)", served)
        commands = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
        ours = transforms(scene_commands(viewer.static_html()))
        theirs = transforms(commands)
        path = link_node(two_link, "link", "joint2")
        assert np.allclose(theirs[path], ours[path])
    finally:
        viewer.close()
    assert not server.running  # close() ends the server it started
    assert viewer.live_server is None


@pytest.mark.browser
def test_headless_chromium_builds_every_mesh(
    two_link: ep.ElasticJointRobot, swing: ep.SimulationResult, tmp_path: Path
) -> None:
    page = ep.export_html(swing, tmp_path / "replay.html")
    built = built_meshes(page)
    geom = pin.buildGeomFromUrdf(
        two_link.arm.model, str(two_link.arm.urdf_path), pin.GeometryType.VISUAL
    )
    moving = sum(g.parentJoint != 0 for g in geom.geometryObjects)
    assert built == len(geom.geometryObjects) + moving  # links + ghost


def test_replay_shows_the_target_of_a_planar_compliance_law(tmp_path: Path) -> None:
    """A law on m < 6 pose components gives the viewer a full pose through target_pose."""
    from elastic_pin import control

    robot = ep.load_robot("two_link")
    q_d = np.array([-0.37, 1.67])
    law = control.CartesianCompliance(
        robot, robot.arm.tool_pose(q_d)[[0, 2]], 3000.0, 5.0, q_d=q_d
    )
    assert np.allclose(law.target_pose(0.0), robot.arm.tool_pose(q_d))
    res = ep.simulate(robot, law, robot.rest_state(q_d + 0.1), 0.05)
    page = ep.export_html(res, tmp_path / "replay.html", controller=law)
    assert page.stat().st_size > 0
