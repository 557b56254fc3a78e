"""The replay marks a joint while it is at one of its position limits (issue 11, point 1)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from viz_pages import animation_tracks, scene_commands, transforms

import elastic_pin as ep
from elastic_pin.viz.legend import legend_png
from elastic_pin.viz.viewer import Viewer

STOPS = "/meshcat/elastic_pin/stops"


def result_with_stop(robot: ep.ElasticJointRobot, at_stop: bool) -> ep.SimulationResult:
    """1 s sampled at 10 Hz; with ``at_stop`` joint 2 is past its upper limit from 0.3 to 0.6 s."""
    time = np.linspace(0.0, 1.0, 11)
    q = np.tile([0.3, 0.5], (11, 1))
    if at_stop:
        q[3:7, 1] = robot.arm.upper_limits[1] + 1e-4
    x = np.array([robot.state(qk, theta=qk) for qk in q])
    return ep.SimulationResult(
        robot=robot,
        time=time,
        x=x,
        u=np.zeros((11, robot.nu)),
        contact_force=np.zeros((11, 3)),
        method="rk4",
        step=1e-3,
    )


def test_replay_marks_a_joint_at_its_stop_and_nothing_without(
    two_link_robot: ep.ElasticJointRobot,
) -> None:
    res = result_with_stop(two_link_robot, at_stop=True)
    assert [c.joint for c in res.joint_limit_contacts] == ["joint2"]
    viewer = Viewer(two_link_robot)
    viewer.play(res, fps=10.0)
    commands = scene_commands(viewer.static_html())
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    assert {f"{STOPS}/joint1", f"{STOPS}/joint2"} <= objects
    scales = {
        path: [np.linalg.norm(k["value"]) for k in keys]
        for (path, prop), keys in animation_tracks(commands).items()
        if prop == "scale" and path.startswith(STOPS)
    }
    assert f"{STOPS}/joint1" not in scales  # never at a stop: never shown, no track
    shown = np.array(scales[f"{STOPS}/joint2"]) > 0.5
    assert list(np.flatnonzero(shown)) == [3, 4, 5, 6]  # the frames at 0.3 .. 0.6 s
    # The marker sits at the joint's origin.
    data = two_link_robot.arm.model.createData()
    pin.forwardKinematics(two_link_robot.arm.model, data, res.q[0])
    T = transforms(commands)[f"{STOPS}/joint2"]
    assert np.allclose(T[:3, 3], data.oMi[2].translation, atol=1e-12)

    plain = Viewer(two_link_robot)
    plain.play(result_with_stop(two_link_robot, at_stop=False), fps=10.0)
    assert not any(STOPS in c["path"] for c in scene_commands(plain.static_html()))


def test_legend_has_a_row_for_the_stop_markers() -> None:
    options = {"ghost": True, "ghost_label": "g", "stiffness_range": None, "force_scale": None}
    with_stops, aspect = legend_png(**options, target=False, stops=True)  # type: ignore[arg-type]
    without, aspect_plain = legend_png(**options, target=False)  # type: ignore[arg-type]
    assert with_stops != without and aspect < aspect_plain  # one row taller
