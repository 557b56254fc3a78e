"""The viewer's public API: arguments, imports, targets, replays, live serving, and the shim."""

from __future__ import annotations

import base64
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from viz_pages import animation_tracks, link_node, scene_commands, transforms

import elastic_pin as ep
from elastic_pin import viz
from elastic_pin.viz.viewer import Viewer

# -- import and arguments ---------------------------------------------------------------------


def test_import_elastic_pin_does_not_load_meshcat_or_matplotlib(tmp_path: Path) -> None:
    code = (
        "import sys, elastic_pin\n"
        "assert 'meshcat' not in sys.modules and 'matplotlib' not in sys.modules\n"
        "import elastic_pin.viz\n"
        "assert 'meshcat' not in sys.modules, 'elastic_pin.viz imports meshcat'\n"
        "elastic_pin.Viewer\n"
        "assert 'meshcat' in sys.modules\n"
    )
    # Outside the checkout, whose elastic_pin/ folder would shadow the installed package.
    subprocess.run([sys.executable, "-c", code], cwd=tmp_path, check=True)


def test_the_old_module_gives_the_same_objects() -> None:
    from elastic_pin import viewer as old
    from elastic_pin.viz import poses, viewer

    assert set(viz.__all__) <= set(old.__all__)
    for name in viz.__all__:
        assert getattr(old, name) is getattr(viz, name), name
    assert old.TargetLike is viewer.TargetLike
    assert old.Pose is poses.Pose
    assert set(old.__all__) == {*viz.__all__, "TargetLike", "Pose"}
    assert ep.viewer is old and ep.viz is viz
    assert ep.Viewer is viz.Viewer is viewer.Viewer
    assert ep.export_html is viz.export_html is viewer.export_html
    assert viz.screenshot.__module__ == "elastic_pin.viz.chromium"  # the function, not a module
    assert not hasattr(ep, "meshcat_server")
    with pytest.raises(ModuleNotFoundError):
        __import__("elastic_pin.meshcat_server")


def test_bad_arguments_are_named(two_link_robot: ep.ElasticJointRobot) -> None:
    with pytest.raises(ep.InvalidArgument, match="`deflection_scale`"):
        Viewer(two_link_robot, deflection_scale=0.0)
    with pytest.raises(ep.InvalidArgument, match="`robot`"):
        Viewer("two_link")  # type: ignore[arg-type]
    viewer = Viewer(two_link_robot)
    with pytest.raises(ep.InvalidArgument, match="`part`"):
        viewer.set_visible("links", False)
    with pytest.raises(ep.InvalidArgument, match="`dt`"):
        viewer.play(np.zeros((3, two_link_robot.nx)))
    with pytest.raises(ep.InvalidArgument, match="`x`"):
        viewer.display(np.zeros(3))
    with pytest.raises(ep.InvalidArgument, match="`target`"):
        Viewer(two_link_robot, target=np.zeros(5))


# -- targets and replays -----------------------------------------------------------------------


class _PoseController:
    """A stand-in for a Cartesian controller that exposes its set point as ``x_d``."""

    x_d = np.array([0.5, 0.0, 0.4, 0.0, 0.3, 0.0])

    def __call__(self, t: float, m: ep.Measurement) -> np.ndarray:
        return np.zeros(2)


def test_target_frame_from_pose_function_or_controller(
    two_link_robot: ep.ElasticJointRobot,
) -> None:
    viewer = Viewer(two_link_robot, controller=_PoseController())
    viewer.display(np.zeros(2))
    T = transforms(scene_commands(viewer.static_html()))["/meshcat/elastic_pin/target"]
    assert np.allclose(T[:3, 3], [0.5, 0.0, 0.4])
    assert np.allclose(T[:3, :3], pin.rpy.rpyToMatrix(np.array([0.0, 0.3, 0.0])))

    def moving(t: float) -> np.ndarray:
        return np.array([0.5 + t, 0.0, 0.4, 0.0, 0.0, 0.0])

    viewer = Viewer(two_link_robot, target=moving)
    viewer.play(np.zeros((11, 2)), dt=0.1, fps=10.0)
    keys = animation_tracks(scene_commands(viewer.static_html()))[
        ("/meshcat/elastic_pin/target", "position")
    ]
    assert [k["value"][0] for k in keys] == pytest.approx(0.5 + 0.1 * np.arange(11))


def test_replay_animates_the_links_along_the_result(
    two_link_robot: ep.ElasticJointRobot, two_link_swing: ep.SimulationResult
) -> None:
    viewer = Viewer(two_link_robot)
    viewer.play(two_link_swing, fps=20.0)
    tracks = animation_tracks(scene_commands(viewer.static_html()))
    path = link_node(two_link_robot, "link", "joint2")
    keys = tracks[(path, "position")]
    assert len(keys) == 11  # 0.5 s at 20 frames per second, both ends included
    # Joint 2's geometry follows forward kinematics of the recorded q at each frame time.
    model = two_link_robot.arm.model
    data = model.createData()
    geom = pin.buildGeomFromUrdf(model, str(two_link_robot.arm.urdf_path), pin.GeometryType.VISUAL)
    gdata = geom.createData()
    gid = next(i for i, g in enumerate(geom.geometryObjects) if path.endswith(g.name))
    for key in keys[::5]:
        t = key["time"] / 20.0  # keyframe times count frames
        q = np.array([np.interp(t, two_link_swing.time, two_link_swing.q[:, i]) for i in range(2)])
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geom, gdata)
        assert np.allclose(key["value"], gdata.oMg[gid].translation, atol=1e-9), t
    # The fixed base does not move, so it carries no track.
    assert not any("base_link" in p for p, _ in tracks)


def test_live_viewer_serves_the_scene_on_localhost(two_link_robot: ep.ElasticJointRobot) -> None:
    viewer = Viewer(two_link_robot, live=True)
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
        path = link_node(two_link_robot, "link", "joint2")
        assert np.allclose(theirs[path], ours[path])
    finally:
        viewer.close()
    assert not server.running  # close() ends the server it started
    assert viewer.live_server is None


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
    T = transforms(scene_commands(page.read_text(encoding="utf-8")))
    target = T["/meshcat/elastic_pin/target"]
    world = T["/meshcat/elastic_pin"]  # the scene is shifted so the camera looks at its target
    pose = law.target_pose(0.0)
    assert np.allclose((world @ target)[:3, 3], world[:3, 3] + pose[:3], atol=1e-12)
    assert np.allclose(target[:3, :3], pin.rpy.rpyToMatrix(pose[3:]), atol=1e-12)
