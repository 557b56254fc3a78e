"""The viewer's scene: the meshcat nodes of one robot, how they are built and how they are posed.

Every node hangs under ``/meshcat/elastic_pin`` (:data:`ROOT`): the links at q (``link/``),
the translucent ghost at the configuration the motors command (``ghost/``), per revolute joint
a disc whose colour level and size give the joint stiffness (``stiffness/jointJ/levelB``),
the elastic walls (``wall/``), the contact force arrow (``contact/``), and the target and tool
frames (``target/``, ``tool/``); the legend hangs in front of the camera. :class:`RobotScene`
builds them once and gives their poses at a state, which the viewer shows or records as an
animation. :class:`SceneRecorder` stands in for meshcat's window: it keeps the scene tree (a
page can be written with or without a server) and forwards commands to a live server if any.
meshcat is imported here, guarded, for the whole viewer.
"""

from __future__ import annotations

import base64
import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..arm import Arm
from ..environment import ElasticWall
from ..errors import MissingDependency
from ..models.base import ActuatedRobot
from .geometry import ghost_geometry, visual_geometry
from .legend import ghost_label, legend_png
from .page import page_html
from .poses import (
    Pose,
    arrow_poses,
    colour_range,
    disc_poses,
    geometry_poses,
    homogeneous,
    stop_marker_poses,
)
from .robot_quantities import has_variable_stiffness, joint_stiffness, motor_side_configuration
from .server import LiveServer
from .shapes import add_arrow, add_discs, add_stop_markers, add_triad, material

try:
    import meshcat
    import meshcat.geometry as mg
    import meshcat.transformations as mtf
    import umsgpack
    from meshcat.animation import Animation
    from meshcat.servers.tree import SceneTree, find_node, walk
    from meshcat.visualizer import ViewerWindow
    from pinocchio.visualize import MeshcatVisualizer
except ImportError as exc:  # pragma: no cover - meshcat is a dependency of elastic-pin
    raise MissingDependency("elastic_pin.viz needs meshcat: pip install 'meshcat>=0.3.2'") from exc

__all__ = ["PARTS", "ROOT", "RobotScene", "SceneRecorder", "connect"]

#: Names of the scene parts that the viewer's ``set_visible`` switches.
PARTS = ("link", "ghost", "stiffness", "wall", "contact", "stops", "target", "tool", "legend")
#: The node under which every elastic-pin node hangs (``/meshcat/elastic_pin``).
ROOT = "elastic_pin"

_CAMERA = "/Cameras/default"
_CAMERA_OBJECT = "/Cameras/default/rotated/<object>"
_LEGEND = _CAMERA_OBJECT + "/elastic_pin_legend"
_GHOST_RGBA = (0.98, 0.55, 0.10, 0.30)
_WALL_RGBA = (0.45, 0.55, 0.62, 0.45)


class SceneRecorder:
    """Stands in for meshcat's ``ViewerWindow``: keeps the scene, optionally forwards it live.

    The scene tree is kept in memory exactly as ``meshcat-server`` keeps it, so the exported
    page is the same whether or not a server runs; with ``live`` the commands also go to the
    server (and from it to the browsers).

    Args:
        live: The server to forward to: a :class:`~elastic_pin.viz.server.LiveServer` (closed
            with the recorder) or a ``ViewerWindow`` of the user's (left running); or ``None``.
        title: Title of the page :meth:`get_scene` writes.
    """

    def __init__(self, live: Any | None, title: str) -> None:
        self.live = live
        self.title = title
        self.tree = SceneTree()
        self.web_url = None if live is None else live.web_url

    def send(self, command: Any) -> None:
        """Apply one meshcat command to the kept tree (and forward it live)."""
        data = command.lower()
        path = [p for p in str(data["path"]).split("/") if p]
        blob = umsgpack.packb(data)
        kind = data["type"]
        if kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:
            node = find_node(self.tree, path)
            if kind == "set_transform":
                node.transform = blob
            elif kind == "set_object":
                node.object = blob
                node.properties = []
            elif kind == "set_property":
                node.properties.append(blob)
            elif kind == "set_animation":
                node.animation = blob
        if self.live is not None:
            self.live.send(command)

    def get_scene(self) -> str:
        """The self-contained HTML page of the current scene (meshcat's ``static_html``)."""
        blobs: list[bytes] = []
        animations: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                blobs.append(node.object)
            blobs.extend(node.properties)
            if node.transform is not None:
                blobs.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        # Animations last: every animated node exists by then.
        commands = [base64.b64encode(b).decode("ascii") for b in blobs + animations]
        return page_html(self.title, commands, ROOT)

    def close(self) -> None:
        """Stop the server the viewer started, or disconnect from the user's (idempotent)."""
        if isinstance(self.live, LiveServer):
            self.live.close()  # the server this viewer started
        elif self.live is not None:
            self.live.zmq_socket.close(linger=0)  # a server of the user's: leave it running
        self.live = None


def connect(zmq_url: str) -> ViewerWindow:
    """A connection to a running ``meshcat-server`` of the user's at ``zmq_url``."""
    return ViewerWindow(zmq_url=zmq_url, start_server=False, server_args=[])


# -- shapes ------------------------------------------------------------------------------------
class _Plane(mg.Geometry):
    """three.js PlaneGeometry (meshcat 0.3 has none), used for the legend."""

    def __init__(self, width: float, height: float) -> None:
        super().__init__()
        self.width = width
        self.height = height

    def lower(self, object_data: Any) -> dict[str, Any]:
        del object_data
        return {
            "uuid": self.uuid,
            "type": "PlaneGeometry",
            "width": self.width,
            "height": self.height,
            "widthSegments": 1,
            "heightSegments": 1,
        }


def _load_arm(
    vis: meshcat.Visualizer,
    model: pin.Model,
    geom: pin.GeometryModel,
    root: str,
    rgba: list[float] | None,
) -> None:
    viz = MeshcatVisualizer(model, None, geom)
    viz.initViewer(viewer=vis)
    with warnings.catch_warnings():
        # pinocchio warns once per geometry it cannot draw; say it once for the arm instead.
        warnings.simplefilter("ignore", UserWarning)
        viz.loadViewerModel(rootNodeName=root, visual_color=rgba)


def _show_legend(vis: meshcat.Visualizer, png: bytes, aspect: float) -> None:
    # The legend hangs 0.5 m in front of the camera (a child of the camera object), so it
    # stays in the top-left corner whatever the view: there the view is 0.77 m high and,
    # for windows at least 4:3, 1.02 m wide.
    width = 0.42
    height = width / aspect
    material = mg.MeshBasicMaterial(map=mg.ImageTexture(image=mg.PngImage(png)), transparent=True)
    vis[_LEGEND].set_object(_Plane(width, height), material)
    left, top = -0.49, 0.37
    vis[_LEGEND].set_transform(
        mtf.translation_matrix([left + width / 2.0, top - height / 2.0, -0.5])
    )


# -- the scene ---------------------------------------------------------------------------------
class RobotScene:
    """The nodes of one robot's scene, built once, and their poses at any state.

    Args:
        window: Where the scene's commands go (a :class:`SceneRecorder`).
        arm: The arm to draw.
        robot: The robot it belongs to, or ``None`` for a rigid arm (no ghost, no discs).
        ghost: Draw the ghost at the configuration the motors command.
        deflection_scale: Exaggeration of the ghost's offset from the links.
        walls: Walls to draw as plates.
        contact: Draw the contact force arrow from the start.
        target: Target tool pose as a function of time [s], shape ``(6,)``, or ``None``.
        background: ``"light"`` or ``"meshcat"``.
        grid: Show meshcat's ground grid.
        stacklevel: Where a mesh fallback warning points, counted from this call's caller.

    Attributes:
        vis: The meshcat visualizer the scene is drawn with.
        parts: Scene paths of each part of :data:`PARTS` drawn so far.
        stiffness_range: Stiffness [N·m/rad] at the ends of the colour scale, once known.
        force_scale: Arrow length per contact force [m/N], once known.
    """

    def __init__(
        self,
        window: SceneRecorder,
        arm: Arm,
        robot: ActuatedRobot | None,
        *,
        ghost: bool,
        deflection_scale: float,
        walls: list[ElasticWall],
        contact: bool,
        target: Callable[[float], FloatArray] | None,
        background: str,
        grid: bool,
        stacklevel: int = 1,
    ) -> None:
        vis = self.vis = meshcat.Visualizer(window=window)
        self.arm, self.robot = arm, robot
        self.ghost = ghost and robot is not None
        self.deflection_scale = deflection_scale
        self.variable_stiffness = has_variable_stiffness(robot)
        self.walls, self.target = walls, target
        self.stiffness_range: tuple[float, float] | None = None
        self.force_scale: float | None = None
        self._legend_key: tuple[Any, ...] | None = None
        model = self._model = arm.model
        self._data, self._ghost_data = model.createData(), model.createData()
        self._link_geom = visual_geometry(arm, stacklevel=stacklevel + 1)
        self._link_gdata = self._link_geom.createData()
        _load_arm(vis, model, self._link_geom, f"{ROOT}/link", None)
        if self.ghost:
            self._ghost_geom = ghost_geometry(self._link_geom)
            self._ghost_gdata = self._ghost_geom.createData()
            _load_arm(vis, model, self._ghost_geom, f"{ROOT}/ghost", list(_GHOST_RGBA))
        self._scaled: set[str] = set()  # nodes whose scale a replay may animate
        self.parts: dict[str, list[str]] = {
            "link": [f"{ROOT}/link"],
            "ghost": [f"{ROOT}/ghost"] if self.ghost else [],
        }
        self._revolute = [j for j in range(1, model.njoints) if model.joints[j].nv == 1]
        if background == "light":
            vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
            vis["/Background"].set_property("bottom_color", [0.80, 0.82, 0.86])
        vis["/Grid"].set_property("visible", bool(grid))
        vis["/Axes"].set_property("visible", False)
        if self.variable_stiffness:
            self._scaled.update(add_discs(vis, ROOT, self._revolute))
            self.parts["stiffness"] = [f"{ROOT}/stiffness"]
        if walls:
            self.parts["wall"] = [f"{ROOT}/wall/wall{i}" for i in range(len(walls))]
            for path in self.parts["wall"]:
                vis[path].set_object(mg.Box([1.0, 1.0, 0.004]), material(_WALL_RGBA))
            self.place_walls(np.zeros(3), self.reach())
        if contact:
            self.add_contact_arrow()
        if target is not None:
            for part, length, width in (("target", 0.12, 0.008), ("tool", 0.07, 0.005)):
                add_triad(vis, f"{ROOT}/{part}", length, width)
                self.parts[part] = [f"{ROOT}/{part}"]

    @property
    def has_contact(self) -> bool:
        """Whether the contact force arrow is drawn."""
        return "contact" in self.parts

    def add_contact_arrow(self) -> None:
        """Add the arrow of the contact force on the tool (a shaft and a head)."""
        self._scaled.update(add_arrow(self.vis, ROOT))
        self.parts["contact"] = [f"{ROOT}/contact"]

    @property
    def has_stop_markers(self) -> bool:
        """Whether the joints carry the markers shown while at a position limit."""
        return "stops" in self.parts

    def add_stop_markers(self) -> None:
        """Add a marker per joint, shown while the joint is at one of its limits."""
        self._scaled.update(add_stop_markers(self.vis, ROOT, self._revolute))
        self.parts["stops"] = [f"{ROOT}/stops"]

    def set_visible(self, part: str, visible: bool) -> None:
        """Show or hide the nodes of ``part`` (one of :data:`PARTS`; absent parts: nothing)."""
        for path in self.parts.get(part, []):
            self.vis[path].set_property("visible", bool(visible))

    def place_camera(self, position: FloatArray, target: FloatArray) -> None:
        """Put the camera at ``position`` looking at ``target`` (world frame [m], z up)."""
        # meshcat 0.3's orbit controls always look at the origin of the three.js world and
        # cannot be retargeted from Python; so the robot's world is shifted by −target (all
        # elastic-pin nodes hang under one root, the grid is shifted alike) and the camera is
        # placed at the offset. Its frame is rotated by +90° about x (three.js is y-up).
        offset = position - target
        shift = mtf.translation_matrix([float(-v) for v in target])
        self.vis[ROOT].set_transform(shift)
        self.vis["/Grid"].set_transform(shift)
        self.vis[_CAMERA].set_transform(np.eye(4))
        self.vis[_CAMERA_OBJECT].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
        )

    def place_walls(self, centre: FloatArray, radius: float) -> None:
        """Size the wall plates to the scene (radius [m]) and centre them in front of it."""
        size = float(np.clip(2.0 * radius, 0.3, 4.0))
        for i, wall in enumerate(self.walls):
            n = wall.normal
            foot = centre - float((centre - wall.point) @ n) * n
            R = np.array(pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), n).matrix())
            # The plate's front face is the undeformed wall plane.
            T = homogeneous(R, foot - 0.002 * n) @ np.diag([size, size, 1.0, 1.0])
            self.vis[f"{ROOT}/wall/wall{i}"].set_transform(T)

    def update_legend(self) -> None:
        """Draw the legend again if what it says changed (stiffness range, force scale)."""
        stiffness_range = self.stiffness_range if self.variable_stiffness else None
        force_scale = self.force_scale if self.has_contact else None
        key = (stiffness_range, force_scale, self.target is not None, self.has_stop_markers)
        if key == self._legend_key:
            return
        self._legend_key = key
        png, aspect = legend_png(
            ghost=self.ghost,
            ghost_label=ghost_label(self.variable_stiffness, self.deflection_scale),
            stiffness_range=stiffness_range,
            force_scale=force_scale,
            target=self.target is not None,
            stops=self.has_stop_markers,
        )
        _show_legend(self.vis, png, aspect)
        self.parts["legend"] = [_LEGEND]

    def link_and_motor(self, x: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        """Link configuration q of a state (or of link positions) and the ghost's, if drawn."""
        n = self.arm.nv
        q = np.array(x[:n])
        if self.robot is None or x.shape[0] == n or not self.ghost:
            return q, (q.copy() if self.ghost else None)
        qm = motor_side_configuration(self.robot, x)
        return q, q + self.deflection_scale * (qm - q)

    def contact_force(self, x: FloatArray) -> FloatArray:
        """Force of the walls on the tool at state ``x`` (or link positions) [N], ``(3,)``."""
        n = self.arm.nv
        q = x[:n]
        dq = x[n : 2 * n] if x.shape[0] >= 2 * n else np.zeros(n)
        J = self.arm.geometric_jacobian(q)[:3]
        p = self.arm.tool_pose(q)[:3]
        v = J @ dq
        return sum((w.force(p, v) for w in self.walls), np.zeros(3))

    def poses(
        self,
        x: FloatArray,
        t: float,
        force: FloatArray | None,
        at_limit: FloatArray | None = None,
    ) -> dict[str, Pose]:
        """Pose of every moving node at state ``x``, time ``t`` [s] and contact ``force`` [N];
        ``at_limit`` (n,) is non-zero for the joints at a position limit."""
        model, data = self._model, self._data
        q, qm = self.link_and_motor(x)
        poses: dict[str, Pose] = {}
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, self._link_geom, self._link_gdata)
        geometry_poses(poses, f"{ROOT}/link", self._link_geom, self._link_gdata)
        if qm is not None:
            gd = self._ghost_data
            pin.forwardKinematics(model, gd, qm)
            pin.updateGeometryPlacements(model, gd, self._ghost_geom, self._ghost_gdata)
            geometry_poses(poses, f"{ROOT}/ghost", self._ghost_geom, self._ghost_gdata)
        if self.variable_stiffness:
            S = None  # link positions alone carry no stiffness: the discs hide
            if self.robot is not None and x.shape[0] != self.arm.nv:
                S = joint_stiffness(self.robot, x)
            span = self.stiffness_range
            if span is None and S is not None:
                span = colour_range(float(S.min()), float(S.max()))
            disc_poses(poses, f"{ROOT}/stiffness", data, self._revolute, S, span or (0.0, 1.0))
        if self.has_stop_markers:
            stop_marker_poses(poses, f"{ROOT}/stops", model, data, self._revolute, at_limit)
        pin.updateFramePlacement(model, data, self.arm.tool_frame_id)
        tool = data.oMf[self.arm.tool_frame_id]
        if self.has_contact:
            origin = np.array(tool.translation)
            arrow_poses(poses, f"{ROOT}/contact", origin, force, self.force_scale or 0.0)
        if self.target is not None:
            pose = self.target(t)
            R = pin.rpy.rpyToMatrix(pose[3:])
            poses[f"{ROOT}/target"] = (homogeneous(R, pose[:3]), None)
            poses[f"{ROOT}/tool"] = (np.array(tool.homogeneous), None)
        return poses

    def show(self, poses: dict[str, Pose]) -> None:
        """Send ``poses`` to the scene (the scale goes into each node's transform)."""
        for path, (T, scale) in poses.items():
            self.vis[path].set_transform(
                T if scale is None else T @ np.diag(np.append(scale, 1.0))
            )

    def animate(
        self, frames: list[dict[str, Pose]], fps: float, *, loop: bool, play: bool
    ) -> None:
        """Record ``frames`` (poses at ``fps`` frames per second) as the scene's animation.

        Only nodes that move, or whose scale changes (discs, arrow), get a track.
        """
        anim = Animation(default_framerate=fps)
        for path in frames[0]:
            poses = [f[path][0] for f in frames]
            scales: list[FloatArray] = []
            for f in frames:
                sc = f[path][1]
                scales.append(np.ones(3) if sc is None else sc)
            moves = any(not np.allclose(P, poses[0], atol=1e-9) for P in poses)
            rescales = path in self._scaled and any(
                not np.allclose(sc, scales[0], atol=1e-12) for sc in scales
            )
            if not (moves or rescales):
                continue
            for k in range(len(frames)):
                with anim.at_frame(self.vis, k) as frame:
                    node = frame[path]
                    if moves:
                        node.set_transform(poses[k])
                    if rescales:
                        node.set_property("scale", "vector3", [float(v) for v in scales[k]])
        repetitions: float = math.inf if loop else 1
        self.vis.set_animation(anim, play=play, repetitions=repetitions)

    def points(self, states: FloatArray) -> FloatArray:
        """Joint origins and tool positions over ``states`` (link and ghost), shape ``(m, 3)``."""
        model = self._model
        data = model.createData()
        pts: list[FloatArray] = []
        step = max(1, len(states) // 60)
        for x in states[::step]:
            q, qm = self.link_and_motor(np.asarray(x))
            for config in (q,) if qm is None else (q, qm):
                pin.framesForwardKinematics(model, data, config)
                pts.extend(np.array(data.oMi[j].translation) for j in range(1, model.njoints))
                pts.append(np.array(data.oMf[self.arm.tool_frame_id].translation))
        return np.array(pts)

    def reach(self) -> float:
        """Length of the arm from its first joint to the tool [m] (at least 0.2 m)."""
        model = self._model
        total = sum(
            float(np.linalg.norm(model.jointPlacements[j].translation))
            for j in range(2, model.njoints)
        )
        total += float(np.linalg.norm(model.frames[self.arm.tool_frame_id].placement.translation))
        return max(total, 0.2)
