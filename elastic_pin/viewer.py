"""Meshcat viewer: links, motor-side "ghost", stiffness, contact and target, live or offline.

:class:`Viewer` draws a robot over ``pinocchio.visualize.MeshcatVisualizer``: the links at q
(opaque) and, beside them, the configuration the motors impose (a translucent ghost), so that
the joint deflection is visible. For elastic joints (Zollo eqs. 1-2) the ghost is at the
joint-side motor positions θ_j = Cθ; for antagonistic joints (Palli eqs. 37-39) it is at the
link position the motors command, the root q̄ of the spring torque φ(q̄; α, β) = 0 (the
equilibrium without gravity), and each joint carries a disc whose colour and size give the joint
stiffness S = ∂φ/∂q (legend in the view). An elastic wall (Zollo eq. 42), the contact force on
the tool (a red arrow) and a target tool frame are drawn when given. The viewer either serves a
local Meshcat page (``live=True``: 127.0.0.1 only, URL printed, no browser opened unless asked,
server gone with the process) or
works offline; in both cases :meth:`Viewer.export_html` writes one self-contained HTML file that
replays a simulation as an animation with no server and no network. :func:`screenshot` renders
such a file with headless Chromium.
"""

from __future__ import annotations

import base64
import math
import os
import sys
import warnings
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ._validation import FloatArray, as_vector, positive_scalar
from .arm import Arm
from .environment import ElasticWall, Environment, as_environments
from .errors import InvalidArgument, MeshFallbackWarning, MissingDependency
from .models.base import ActuatedRobot
from .simulation import SimulationResult
from .viz.camera import CAMERA_FOV, frame_points, project
from .viz.chromium import chromium_command, find_chromium, screenshot
from .viz.legend import STIFFNESS_COLOURS, ghost_label, legend_png
from .viz.page import page_html
from .viz.robot_quantities import (
    has_variable_stiffness,
    joint_stiffness,
    motor_side_configuration,
)
from .viz.server import LiveServer, start_server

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
    raise MissingDependency(
        "elastic_pin.viewer needs meshcat: pip install 'meshcat>=0.3.2'"
    ) from exc

__all__ = [
    "CAMERA_FOV",
    "PARTS",
    "Viewer",
    "chromium_command",
    "export_html",
    "find_chromium",
    "joint_stiffness",
    "motor_side_configuration",
    "project",
    "screenshot",
]

#: Names of the scene parts that :meth:`Viewer.set_visible` switches.
PARTS = ("link", "ghost", "stiffness", "wall", "contact", "target", "tool", "legend")

_ROOT = "elastic_pin"
_CAMERA = "/Cameras/default"
_CAMERA_OBJECT = "/Cameras/default/rotated/<object>"
_LEGEND = _CAMERA_OBJECT + "/elastic_pin_legend"
_GHOST_RGBA = (0.98, 0.55, 0.10, 0.30)
_GHOST_INFLATE = 1.06  # the ghost is a slightly larger sleeve, so it never z-fights the links
_FORCE_RGB = (0.85, 0.10, 0.10)
_WALL_RGBA = (0.45, 0.55, 0.62, 0.45)
_HIDDEN_SCALE = 1e-6  # meshcat cannot animate visibility reliably; hidden parts shrink instead
_DISC_RADIUS = (0.03, 0.075)  # disc radius at the low and high end of the stiffness range [m]
_DISC_THICKNESS = 0.012
_DISC_OFFSET = 0.085  # along the joint axis, so the disc sits in front of the joint housing [m]

Pose = tuple[FloatArray, FloatArray | None]  # rigid transform (4, 4) and scale (3,) or None
TargetLike = ArrayLike | Callable[[float], ArrayLike]


def _rgb_int(rgb: Sequence[float]) -> int:
    r, g, b = (round(255 * max(0.0, min(1.0, c))) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


def _material(rgba: Sequence[float]) -> mg.MeshPhongMaterial:
    mat = mg.MeshPhongMaterial(color=_rgb_int(rgba))
    if len(rgba) > 3 and rgba[3] < 1.0:
        mat = mg.MeshPhongMaterial(color=_rgb_int(rgba), transparent=True, opacity=float(rgba[3]))
    return mat


def _shifted(geometry: mg.Geometry, offset: Sequence[float]) -> mg.Geometry:
    """Attach a constant offset to a meshcat geometry (its intrinsic transform)."""
    T = mtf.translation_matrix(list(offset))
    geometry.intrinsic_transform = lambda: T
    return geometry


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


def _rotation_from_y(direction: FloatArray) -> FloatArray:
    """Rotation taking the y axis (three.js cylinders' axis) to ``direction``."""
    d = direction / np.linalg.norm(direction)
    return np.array(pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), d).matrix())


def _homogeneous(R: FloatArray, p: FloatArray) -> FloatArray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


# -- the scene recorder --------------------------------------------------------------------------
class _Window:
    """Stands in for meshcat's ``ViewerWindow``: keeps the scene, optionally forwards it live.

    The scene tree is kept in memory exactly as ``meshcat-server`` keeps it, so the exported
    page is the same whether or not a server runs; with ``live`` the commands also go to the
    server (and from it to the browsers).
    """

    def __init__(self, live: Any | None, title: str) -> None:
        self.live = live
        self.title = title
        self.tree = SceneTree()
        self.web_url = None if live is None else live.web_url

    def send(self, command: Any) -> None:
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
        return page_html(self.title, commands, _ROOT)

    def close(self) -> None:
        if isinstance(self.live, LiveServer):
            self.live.close()  # the server this viewer started
        elif self.live is not None:
            self.live.zmq_socket.close(linger=0)  # a server of the user's: leave it running
        self.live = None


# -- geometry ----------------------------------------------------------------------------------
def _visual_geometry(arm: Arm) -> pin.GeometryModel:
    """The visual geometry of ``arm.model``: from its URDF, reduced like the arm, or sticks.

    The URDF is the text :func:`~elastic_pin.urdf_source.read_urdf` checked when the arm was
    loaded: its meshes are absolute paths inside the allowed folders or primitives, so nothing
    else is opened here. A mesh file that exists but cannot be read as a mesh makes the whole
    arm fall back to sticks, with a warning, rather than failing after a simulation.
    """
    source = arm.urdf_source
    if source is None:
        return _stick_geometry(arm)
    try:
        full = pin.buildModelFromXML(source.xml)
        geom = pin.buildGeomFromUrdfString(full, source.xml, pin.GeometryType.VISUAL)
    except (RuntimeError, ValueError, OSError) as exc:
        warnings.warn(
            MeshFallbackWarning(
                f"arm {arm.name!r}: cannot load the visual meshes of {source.path} ({exc}); "
                "drawing the arm as sticks"
            ),
            stacklevel=3,
        )
        return _stick_geometry(arm)
    if arm.kept_joints is not None:
        names = list(full.names)
        lock = [i for i in range(1, full.njoints) if names[i] not in arm.kept_joints]
        if lock:
            full, geom = pin.buildReducedModel(full, geom, lock, pin.neutral(full))
    if list(full.names) != list(arm.model.names):
        # The arm's model was edited after loading; draw it from its kinematics instead.
        return _stick_geometry(arm)
    return geom


def _stick_geometry(arm: Arm) -> pin.GeometryModel:
    """Spheres at the joints and cylinders along the links, for arms built without a URDF."""
    import coal

    model = arm.model
    geom = pin.GeometryModel()
    z = np.array([0.0, 0.0, 1.0])
    rgba = np.array([0.25, 0.45, 0.75, 1.0])
    for j in range(1, model.njoints):
        sphere = pin.GeometryObject(f"joint_{j}", j, pin.SE3.Identity(), coal.Sphere(0.03))
        sphere.meshColor = np.array([0.3, 0.3, 0.32, 1.0])
        geom.addGeometryObject(sphere)
        segment = np.array(model.jointPlacements[j].translation)
        parent = model.parents[j]
        _add_segment(geom, f"link_{j}", parent, segment, z, rgba)
    tool = model.frames[arm.tool_frame_id]
    _add_segment(geom, "tool", tool.parentJoint, np.array(tool.placement.translation), z, rgba)
    return geom


def _add_segment(
    geom: pin.GeometryModel,
    name: str,
    joint: int,
    segment: FloatArray,
    z: FloatArray,
    rgba: FloatArray,
) -> None:
    import coal

    length = float(np.linalg.norm(segment))
    if length < 1e-6:
        return
    R = np.array(pin.Quaternion.FromTwoVectors(z, segment / length).matrix())
    placement = pin.SE3(R, segment / 2.0)
    obj = pin.GeometryObject(name, joint, placement, coal.Cylinder(0.02, length))
    obj.meshColor = rgba
    geom.addGeometryObject(obj)


def _target_function(
    target: TargetLike | None, controller: Any | None
) -> Callable[[float], FloatArray] | None:
    """Normalize a target pose (6,), a function of time, or a controller's target."""
    source: Any = target
    name = "target"
    if source is None and controller is not None:
        # target_pose(t): the full pose for display (a law on m < 6 pose components keeps the
        # others at their value at q_d); target / x_d: a law whose target is a full pose.
        for attr in ("target_pose", "target", "x_d"):
            value = getattr(controller, attr, None)
            if value is not None:
                source, name = value, f"controller.{attr}"
                break
    if source is None:
        return None
    if callable(source):

        def at(t: float) -> FloatArray:
            return as_vector(name, source(t), 6)

        return at
    pose = as_vector(name, source, 6)
    return lambda t: pose


# -- the viewer ---------------------------------------------------------------------------------
class Viewer:
    """Meshcat view of an elastic-joint or antagonistic robot (or a rigid :class:`Arm`).

    Args:
        robot: The robot to draw; an :class:`~elastic_pin.arm.Arm` draws the rigid arm alone.
        environment: Environment(s) to draw: each :class:`~elastic_pin.environment.ElasticWall`
            as a translucent plate (other environments are not drawn).
        target: Target tool pose ``[x, y, z, roll, pitch, yaw]`` in [m] and [rad], shape
            ``(6,)``, or a function of time [s] returning it.
        controller: Read for a target when ``target`` is ``None``:
            ``controller.target_pose(t)``, ``controller.target(t)`` or ``controller.x_d`` (pose
            or function of time).
        live: Start (or connect to, with ``zmq_url``) a local Meshcat server and stream the
            scene to it; the page's URL is printed on stderr and available as :attr:`url`.
            The server started here listens on 127.0.0.1 only and ends with this process
            (:mod:`elastic_pin.viz.server`).
        open: With ``live``, also open the page in the default browser.
        zmq_url: Address of a running ``meshcat-server`` to use instead of starting one (its
            addresses and lifetime are then the user's affair).
        ghost: Draw the motor-side configuration as a translucent arm.
        deflection_scale: Exaggeration of the ghost's offset from the links (1 draws it true;
            the legend says when it is not).
        stiffness_range: Joint stiffness in [N·m/rad] mapped to the ends of the colour scale;
            default: the range met in the replay (or ±50 % around the displayed value).
        force_scale: Arrow length per contact force in [m/N]; default: the largest force of the
            replay draws 0.25 m (a single display draws 2 mm/N).
        camera: ``(position, target)`` of the camera in world coordinates [m]; default: framed
            on the arm (and, in a replay, on its whole motion).
        background: ``"light"`` (white to light grey, for figures) or ``"meshcat"`` (blue).
        grid: Show meshcat's ground grid (the z = 0 plane).
        title: Title of the exported page; default from the robot's name.

    Raises:
        InvalidArgument: A bad argument (named in the message).
    """

    def __init__(
        self,
        robot: ActuatedRobot | Arm,
        *,
        environment: Environment | Iterable[Environment] | None = None,
        target: TargetLike | None = None,
        controller: Any | None = None,
        live: bool = False,
        open: bool = False,
        zmq_url: str | None = None,
        ghost: bool = True,
        deflection_scale: float = 1.0,
        stiffness_range: tuple[float, float] | None = None,
        force_scale: float | None = None,
        camera: tuple[ArrayLike, ArrayLike] | None = None,
        background: str = "light",
        grid: bool = False,
        title: str | None = None,
    ) -> None:
        if isinstance(robot, Arm):
            self.robot: ActuatedRobot | None = None
            self.arm = robot
        elif isinstance(robot, ActuatedRobot):
            self.robot = robot
            self.arm = robot.arm
        else:
            raise InvalidArgument(
                f"`robot` must be an elastic-pin robot or Arm, got {type(robot).__name__}"
            )
        if background not in ("light", "meshcat"):
            raise InvalidArgument(f"`background` must be 'light' or 'meshcat', got {background!r}")
        scale = float(deflection_scale)
        if not math.isfinite(scale) or scale <= 0.0:
            raise InvalidArgument(f"`deflection_scale` must be positive, got {deflection_scale!r}")
        self.deflection_scale = scale
        self._walls = [e for e in as_environments(environment) if isinstance(e, ElasticWall)]
        self._has_environment = environment is not None
        self._target = _target_function(target, controller)
        self._variable_stiffness = has_variable_stiffness(self.robot)
        self._ghost = bool(ghost) and self.robot is not None
        self._stiffness_range = (
            None if stiffness_range is None else _range("stiffness_range", stiffness_range)
        )
        self._range_fixed = stiffness_range is not None
        self._force_scale = (
            None if force_scale is None else positive_scalar("force_scale", force_scale)
        )
        self._force_scale_fixed = force_scale is not None
        self._camera_fixed = camera is not None
        name = str(getattr(self.robot, "name", self.arm.name))
        self.title = title if title is not None else f"elastic-pin: {name}"

        live_window: LiveServer | ViewerWindow | None = None
        if live and zmq_url is None:
            live_window = start_server()
            print(f"elastic-pin: live viewer at {live_window.web_url}", file=sys.stderr)
        elif live:
            live_window = ViewerWindow(zmq_url=zmq_url, start_server=False, server_args=[])
        elif zmq_url is not None or open:
            raise InvalidArgument("`zmq_url` and `open` need `live=True`")
        if live_window is not None and open:
            live_window.open()
        self._window = _Window(live_window, self.title)
        try:
            self._build_scene(background, grid, camera)
        except BaseException:
            self._window.close()  # a viewer that failed to build leaves no server behind
            raise

    def _build_scene(
        self, background: str, grid: bool, camera: tuple[ArrayLike, ArrayLike] | None
    ) -> None:
        self.vis = meshcat.Visualizer(window=self._window)

        model = self.arm.model
        self._model = model
        self._data = model.createData()
        geom = _visual_geometry(self.arm)
        self._link_viz = self._load_arm(geom, f"{_ROOT}/link", None)
        self._link_geom = geom
        self._link_gdata = geom.createData()
        self._ghost_data = model.createData()
        if self._ghost:
            ghost_geom = geom.copy()
            # The fixed base has no motor side. (Names first: the bound list holds references
            # into the vector that removal shifts.)
            fixed = [o.name for o in ghost_geom.geometryObjects if o.parentJoint == 0]
            for name in fixed:
                ghost_geom.removeGeometryObject(name)
            for obj in ghost_geom.geometryObjects:
                obj.meshScale = np.asarray(obj.meshScale) * _GHOST_INFLATE
            self._ghost_geom = ghost_geom
            self._ghost_gdata = ghost_geom.createData()
            self._load_arm(ghost_geom, f"{_ROOT}/ghost", list(_GHOST_RGBA))
        self._scaled: set[str] = set()
        self._parts: dict[str, list[str]] = {
            "link": [f"{_ROOT}/link"],
            "ghost": [f"{_ROOT}/ghost"] if self._ghost else [],
        }
        self._revolute = [j for j in range(1, model.njoints) if model.joints[j].nv == 1]
        self._build_static_scene(background, grid)
        if self._variable_stiffness:
            self._build_stiffness_discs()
        if self._walls:
            self._build_walls()
        if self._walls or self._has_environment:
            self._build_arrow()
        if self._target is not None:
            self._build_triad(f"{_ROOT}/target", 0.12, 0.008, "target")
            self._build_triad(f"{_ROOT}/tool", 0.07, 0.005, "tool")
        if camera is not None:
            position, look_at = camera
            self.set_camera(position, look_at)
        else:
            self._frame_camera(self._points(np.array([pin.neutral(model)])))
        self._legend_key: tuple[Any, ...] | None = None
        self._frame_times: FloatArray | None = None
        self.display(pin.neutral(model))

    # -- public API -----------------------------------------------------------------------------
    @property
    def url(self) -> str | None:
        """URL of the live Meshcat page, or ``None`` offline."""
        return self._window.web_url

    @property
    def live_server(self) -> LiveServer | None:
        """The Meshcat server this viewer started (``None`` offline, after :meth:`close`, or
        when connected to a server of the user's through ``zmq_url``)."""
        live = self._window.live
        return live if isinstance(live, LiveServer) else None

    @property
    def camera_position(self) -> FloatArray:
        """Camera position in world coordinates [m], shape ``(3,)``."""
        return self._camera_position.copy()

    @property
    def camera_target(self) -> FloatArray:
        """Point the camera looks at in world coordinates [m], shape ``(3,)``."""
        return self._camera_target.copy()

    def set_camera(self, position: ArrayLike, target: ArrayLike) -> None:
        """Place the camera at ``position`` looking at ``target`` (world frame, [m], z up)."""
        p = as_vector("position", position, 3)
        c = as_vector("target", target, 3)
        if np.linalg.norm(p - c) < 1e-6:
            raise InvalidArgument("`position` and `target` of the camera must differ")
        # meshcat 0.3's orbit controls always look at the origin of the three.js world and
        # cannot be retargeted from Python; so the robot's world is shifted by −target (all
        # elastic-pin nodes hang under one root, the grid is shifted alike) and the camera is
        # placed at the offset. Its frame is rotated by +90° about x (three.js is y-up).
        offset = p - c
        shift = mtf.translation_matrix([float(-v) for v in c])
        self.vis[_ROOT].set_transform(shift)
        self.vis["/Grid"].set_transform(shift)
        self.vis[_CAMERA].set_transform(np.eye(4))
        self.vis[_CAMERA_OBJECT].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
        )
        self._camera_position = p
        self._camera_target = c

    def set_visible(self, part: str, visible: bool) -> None:
        """Show or hide a part of the scene: one of :data:`PARTS`."""
        if part not in PARTS:
            raise InvalidArgument(f"`part` must be one of {PARTS}, got {part!r}")
        for path in self._parts.get(part, []):
            self.vis[path].set_property("visible", bool(visible))

    def display(
        self, x: ArrayLike, *, t: float = 0.0, contact_force: ArrayLike | None = None
    ) -> None:
        """Draw one state.

        Args:
            x: Robot state, shape ``(nx,)``, or link positions q, shape ``(n,)`` (the ghost
                then coincides with the links).
            t: Time in [s] at which a time-varying target is drawn.
            contact_force: Force on the tool in [N], shape ``(3,)``; default: computed from the
                environment at this state.
        """
        xv = self._state(x, "x")
        n = self.arm.nv
        force = None if contact_force is None else as_vector("contact_force", contact_force, 3)
        if force is None and self._walls:
            force = self._environment_force(xv)
        if self._variable_stiffness and self._stiffness_range is None and xv.shape[0] > n:
            S = joint_stiffness(self.robot, xv)  # type: ignore[arg-type]
            self._stiffness_range = _widen((0.5 * float(S.min()), 1.5 * float(S.max())))
        if force is not None and self._force_scale is None:
            self._force_scale = 0.002
        self._update_legend()
        for path, (T, scale) in self._frame(xv, float(t), force).items():
            M = T if scale is None else T @ np.diag(np.append(scale, 1.0))
            self.vis[path].set_transform(M)

    def play(
        self,
        result: SimulationResult | ArrayLike,
        dt: float | None = None,
        *,
        fps: float = 30.0,
        speed: float = 1.0,
        loop: bool = True,
        autoplay: bool = True,
        pose_time: float | None = None,
    ) -> None:
        """Load a replay of ``result`` into the scene as a Meshcat animation.

        A live page plays it at once (with play/pause and a time slider under "Open Controls");
        the page written by :meth:`export_html` carries it too.

        Args:
            result: A :class:`~elastic_pin.simulation.SimulationResult`, or states (or link
                positions) sampled every ``dt``, shape ``(N, nx)`` or ``(N, n)``.
            dt: Sampling period in [s] of an array ``result``.
            fps: Frames per second of the animation.
            speed: Playback speed (2 plays twice as fast as real time).
            loop: Repeat the replay endlessly.
            autoplay: Start playing when the page opens.
            pose_time: Simulation time in [s] of the pose shown when the replay is not
                playing; default: the start.
        """
        times, states, forces = self._samples(result, dt)
        fps = positive_scalar("fps", fps)
        speed = positive_scalar("speed", speed)
        span = float(times[-1] - times[0])
        n_frames = max(1, math.floor(span * fps / speed + 1e-9) + 1)
        frame_times = times[0] + np.arange(n_frames) * speed / fps
        frame_states = _interpolate(frame_times, times, states)
        frame_forces = None if forces is None else _interpolate(frame_times, times, forces)
        if self._variable_stiffness and not self._range_fixed:
            S = np.array([joint_stiffness(self.robot, x) for x in frame_states])  # type: ignore[arg-type]
            self._stiffness_range = _widen((float(S.min()), float(S.max())))
        if frame_forces is not None and not self._force_scale_fixed:
            peak = float(np.max(np.linalg.norm(frame_forces, axis=1)))
            self._force_scale = 0.25 / peak if peak > 1e-9 else 0.002
        frames = [
            self._frame(
                frame_states[k],
                float(frame_times[k]),
                None if frame_forces is None else frame_forces[k],
            )
            for k in range(n_frames)
        ]
        if not self._camera_fixed:
            self._frame_camera(self._points(frame_states))
        self._update_legend()

        shown = 0 if pose_time is None else int(np.argmin(np.abs(frame_times - pose_time)))
        for path, (T, scale) in frames[shown].items():
            M = T if scale is None else T @ np.diag(np.append(scale, 1.0))
            self.vis[path].set_transform(M)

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
            for k in range(n_frames):
                with anim.at_frame(self.vis, k) as frame:
                    node = frame[path]
                    if moves:
                        node.set_transform(poses[k])
                    if rescales:
                        node.set_property("scale", "vector3", [float(v) for v in scales[k]])
        repetitions: float = math.inf if loop else 1
        self.vis.set_animation(anim, play=bool(autoplay), repetitions=repetitions)
        self._frame_times = frame_times

    def static_html(self) -> str:
        """The current scene (with its replay, if any) as one self-contained HTML page."""
        return self._window.get_scene()

    def export_html(
        self,
        result: SimulationResult | ArrayLike,
        path: str | os.PathLike[str],
        dt: float | None = None,
        **play_options: Any,
    ) -> Path:
        """Write a self-contained HTML replay of ``result`` (see :meth:`play` for the options).

        Returns:
            The path written.
        """
        self.play(result, dt, **play_options)
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(self.static_html(), encoding="utf-8")
        return out

    def close(self) -> None:
        """Stop the Meshcat server this viewer started (if any)."""
        self._window.close()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- scene construction ---------------------------------------------------------------------
    def _load_arm(
        self, geom: pin.GeometryModel, root: str, rgba: list[float] | None
    ) -> MeshcatVisualizer:
        viz = MeshcatVisualizer(self._model, None, geom)
        viz.initViewer(viewer=self.vis)
        with warnings.catch_warnings():
            # pinocchio warns once per geometry it cannot draw; say it once for the arm instead.
            warnings.simplefilter("ignore", UserWarning)
            viz.loadViewerModel(rootNodeName=root, visual_color=rgba)
        return viz

    def _build_static_scene(self, background: str, grid: bool) -> None:
        if background == "light":
            self.vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
            self.vis["/Background"].set_property("bottom_color", [0.80, 0.82, 0.86])
        self.vis["/Grid"].set_property("visible", bool(grid))
        self.vis["/Axes"].set_property("visible", False)

    def _build_stiffness_discs(self) -> None:
        paths = []
        for j in self._revolute:
            for b, rgb in enumerate(STIFFNESS_COLOURS):
                path = f"{_ROOT}/stiffness/joint{j}/level{b}"
                disc = mg.Cylinder(_DISC_THICKNESS, 1.0)
                self.vis[path].set_object(disc, _material(rgb))
                self._scaled.add(path)
        paths.append(f"{_ROOT}/stiffness")
        self._parts["stiffness"] = paths

    def _build_walls(self) -> None:
        paths = []
        for i, _wall in enumerate(self._walls):
            path = f"{_ROOT}/wall/wall{i}"
            self.vis[path].set_object(mg.Box([1.0, 1.0, 0.004]), _material(_WALL_RGBA))
            paths.append(path)
        self._parts["wall"] = paths
        self._place_walls(np.zeros(3), self._reach())

    def _place_walls(self, centre: FloatArray, radius: float) -> None:
        size = float(np.clip(2.0 * radius, 0.3, 4.0))
        for i, wall in enumerate(self._walls):
            n = wall.normal
            foot = centre - float((centre - wall.point) @ n) * n
            R = np.array(pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), n).matrix())
            # The plate's front face is the undeformed wall plane.
            T = _homogeneous(R, foot - 0.002 * n) @ np.diag([size, size, 1.0, 1.0])
            self.vis[f"{_ROOT}/wall/wall{i}"].set_transform(T)

    def _build_arrow(self) -> None:
        shaft = _shifted(mg.Cylinder(1.0, 0.008), [0.0, 0.5, 0.0])
        head = _shifted(mg.Cylinder(0.04, radiusTop=0.0, radiusBottom=0.02), [0.0, 0.02, 0.0])
        self.vis[f"{_ROOT}/contact/shaft"].set_object(shaft, _material(_FORCE_RGB))
        self.vis[f"{_ROOT}/contact/head"].set_object(head, _material(_FORCE_RGB))
        self._scaled.update({f"{_ROOT}/contact/shaft", f"{_ROOT}/contact/head"})
        self._parts["contact"] = [f"{_ROOT}/contact"]

    def _build_triad(self, root: str, length: float, width: float, part: str) -> None:
        colours = ((0.9, 0.1, 0.1), (0.1, 0.7, 0.1), (0.1, 0.2, 0.9))
        for axis, rgb in enumerate(colours):
            size = [width, width, width]
            size[axis] = length
            offset = [0.0, 0.0, 0.0]
            offset[axis] = length / 2.0
            self.vis[f"{root}/axis{axis}"].set_object(
                _shifted(mg.Box(size), offset), _material(rgb)
            )
        self.vis[f"{root}/origin"].set_object(mg.Sphere(1.5 * width), _material((0.2, 0.2, 0.2)))
        self._parts[part] = [root]

    def _update_legend(self) -> None:
        key = (
            self._stiffness_range if self._variable_stiffness else None,
            self._force_scale if "contact" in self._parts else None,
            self._target is not None,
        )
        if key == self._legend_key:
            return
        self._legend_key = key
        png, aspect = legend_png(
            ghost=self._ghost,
            ghost_label=ghost_label(self._variable_stiffness, self.deflection_scale),
            stiffness_range=self._stiffness_range if self._variable_stiffness else None,
            force_scale=self._force_scale if "contact" in self._parts else None,
            target=self._target is not None,
        )
        # The legend hangs 0.5 m in front of the camera (a child of the camera object), so it
        # stays in the top-left corner whatever the view: there the view is 0.77 m high and,
        # for windows at least 4:3, 1.02 m wide.
        width = 0.42
        height = width / aspect
        material = mg.MeshBasicMaterial(
            map=mg.ImageTexture(image=mg.PngImage(png)), transparent=True
        )
        self.vis[_LEGEND].set_object(_Plane(width, height), material)
        left, top = -0.49, 0.37
        self.vis[_LEGEND].set_transform(
            mtf.translation_matrix([left + width / 2.0, top - height / 2.0, -0.5])
        )
        self._parts["legend"] = [_LEGEND]

    # -- per-frame quantities -------------------------------------------------------------------
    def _state(self, x: ArrayLike, name: str) -> FloatArray:
        arr = np.asarray(x, dtype=float)
        n = self.arm.nv
        if self.robot is not None and arr.shape == (self.robot.nx,):
            return self.robot.check_state(arr, name)
        if arr.shape == (n,):
            return as_vector(name, arr, n)
        sizes = f"({self.robot.nx},) or ({n},)" if self.robot is not None else f"({n},)"
        raise InvalidArgument(f"`{name}` must have shape {sizes}, got shape {arr.shape}")

    def _link_and_motor(self, x: FloatArray) -> tuple[FloatArray, FloatArray | None]:
        n = self.arm.nv
        q = np.array(x[:n])
        if self.robot is None or x.shape[0] == n or not self._ghost:
            return q, (q.copy() if self._ghost else None)
        qm = motor_side_configuration(self.robot, x)
        return q, q + self.deflection_scale * (qm - q)

    def _frame(self, x: FloatArray, t: float, force: FloatArray | None) -> dict[str, Pose]:
        model, data = self._model, self._data
        q, qm = self._link_and_motor(x)
        poses: dict[str, Pose] = {}
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, self._link_geom, self._link_gdata)
        _geometry_poses(poses, f"{_ROOT}/link", self._link_geom, self._link_gdata)
        if qm is not None:
            gd = self._ghost_data
            pin.forwardKinematics(model, gd, qm)
            pin.updateGeometryPlacements(model, gd, self._ghost_geom, self._ghost_gdata)
            _geometry_poses(poses, f"{_ROOT}/ghost", self._ghost_geom, self._ghost_gdata)
        if self._variable_stiffness:
            self._stiffness_poses(poses, x)
        pin.updateFramePlacement(model, data, self.arm.tool_frame_id)
        tool = data.oMf[self.arm.tool_frame_id]
        if "contact" in self._parts:
            self._arrow_poses(poses, np.array(tool.translation), force)
        if self._target is not None:
            pose = self._target(t)
            R = pin.rpy.rpyToMatrix(pose[3:])
            poses[f"{_ROOT}/target"] = (_homogeneous(R, pose[:3]), None)
            poses[f"{_ROOT}/tool"] = (np.array(tool.homogeneous), None)
        return poses

    def _stiffness_poses(self, poses: dict[str, Pose], x: FloatArray) -> None:
        levels = len(STIFFNESS_COLOURS)
        if x.shape[0] == self.arm.nv:  # link positions only: no stiffness to show
            hidden = np.full(3, _HIDDEN_SCALE)
            for j in self._revolute:
                for b in range(levels):
                    poses[f"{_ROOT}/stiffness/joint{j}/level{b}"] = (np.eye(4), hidden)
            return
        S = joint_stiffness(self.robot, x)  # type: ignore[arg-type]
        lo, hi = self._stiffness_range or _widen((float(S.min()), float(S.max())))
        data = self._data
        for idx, j in enumerate(self._revolute):
            oMi = data.oMi[j]
            motion = np.array(data.joints[j].S).reshape(6, -1)[:, 0]
            axis = np.array(oMi.rotation) @ motion[3:]
            if np.linalg.norm(axis) < 1e-9:  # prismatic joint: no disc
                axis = np.array(oMi.rotation) @ motion[:3]
            axis = axis / np.linalg.norm(axis)
            s = (float(S[idx]) - lo) / (hi - lo)
            level = int(np.clip(math.floor(s * levels), 0, levels - 1))
            radius = _DISC_RADIUS[0] + float(np.clip(s, 0.0, 1.0)) * (
                _DISC_RADIUS[1] - _DISC_RADIUS[0]
            )
            T = _homogeneous(
                _rotation_from_y(axis), np.array(oMi.translation) + _DISC_OFFSET * axis
            )
            for b in range(levels):
                r = radius if b == level else _HIDDEN_SCALE
                poses[f"{_ROOT}/stiffness/joint{j}/level{b}"] = (T, np.array([r, 1.0, r]))

    def _arrow_poses(
        self, poses: dict[str, Pose], origin: FloatArray, force: FloatArray | None
    ) -> None:
        magnitude = 0.0 if force is None else float(np.linalg.norm(force))
        length = magnitude * (self._force_scale or 0.0)
        head = 0.04
        if force is None or length < 1e-4:
            hidden = np.full(3, _HIDDEN_SCALE)
            T = _homogeneous(np.eye(3), origin)
            poses[f"{_ROOT}/contact/shaft"] = (T, hidden)
            poses[f"{_ROOT}/contact/head"] = (T, hidden)
            return
        d = force / magnitude
        R = _rotation_from_y(d)
        shaft = max(length - head, 1e-4)
        poses[f"{_ROOT}/contact/shaft"] = (_homogeneous(R, origin), np.array([1.0, shaft, 1.0]))
        poses[f"{_ROOT}/contact/head"] = (_homogeneous(R, origin + shaft * d), np.ones(3))

    def _environment_force(self, x: FloatArray) -> FloatArray:
        n = self.arm.nv
        q = x[:n]
        dq = x[n : 2 * n] if x.shape[0] >= 2 * n else np.zeros(n)
        J = self.arm.geometric_jacobian(q)[:3]
        p = self.arm.tool_pose(q)[:3]
        v = J @ dq
        return sum((w.force(p, v) for w in self._walls), np.zeros(3))

    def _samples(
        self, result: SimulationResult | ArrayLike, dt: float | None
    ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        if isinstance(result, SimulationResult):
            if self.robot is not None and result.robot.nx != self.robot.nx:
                raise InvalidArgument(
                    f"`result` is of a robot with {result.robot.nx} states, the viewer's has "
                    f"{self.robot.nx}"
                )
            forces = np.asarray(result.contact_force, dtype=np.float64)
            if "contact" not in self._parts and bool(np.any(forces != 0.0)):
                self._build_arrow()
            times = np.asarray(result.time, dtype=np.float64)
            states = np.asarray(result.x, dtype=np.float64)
            return times, states, (forces if "contact" in self._parts else None)
        if dt is None:
            raise InvalidArgument("`dt` is needed when `result` is an array of states")
        step = positive_scalar("dt", dt)
        arr = np.asarray(result, dtype=float)
        if arr.ndim != 2 or arr.shape[0] < 1:
            raise InvalidArgument(f"`result` must be an (N, nx) or (N, n) array, got {arr.shape}")
        for row in arr[:1]:
            self._state(row, "result[0]")
        if not np.all(np.isfinite(arr)):
            raise InvalidArgument("`result` must be finite")
        times = step * np.arange(arr.shape[0], dtype=np.float64)
        return times, np.asarray(arr, dtype=np.float64), None

    def _points(self, states: FloatArray) -> FloatArray:
        """Joint origins and tool positions over ``states`` (link and ghost), shape ``(m, 3)``."""
        model = self._model
        data = model.createData()
        pts: list[FloatArray] = []
        step = max(1, len(states) // 60)
        for x in states[::step]:
            q, qm = self._link_and_motor(np.asarray(x))
            for config in (q,) if qm is None else (q, qm):
                pin.framesForwardKinematics(model, data, config)
                pts.extend(np.array(data.oMi[j].translation) for j in range(1, model.njoints))
                pts.append(np.array(data.oMf[self.arm.tool_frame_id].translation))
        return np.array(pts)

    def _reach(self) -> float:
        model = self._model
        total = sum(
            float(np.linalg.norm(model.jointPlacements[j].translation))
            for j in range(2, model.njoints)
        )
        total += float(np.linalg.norm(model.frames[self.arm.tool_frame_id].placement.translation))
        return max(total, 0.2)

    def _frame_camera(self, points: FloatArray) -> None:
        framing = frame_points(points, self._reach())
        self.set_camera(framing.position, framing.target)
        if self._walls:
            self._place_walls(framing.target, framing.radius)


# -- helpers ----------------------------------------------------------------------------------
def _geometry_poses(
    poses: dict[str, Pose], root: str, geom: pin.GeometryModel, gdata: pin.GeometryData
) -> None:
    for i, obj in enumerate(geom.geometryObjects):
        T = np.array(gdata.oMg[i].homogeneous)
        scale = np.asarray(obj.meshScale, dtype=float)
        poses[f"{root}/visuals/{obj.name}"] = (T, None if np.allclose(scale, 1.0) else scale)


def _interpolate(at: FloatArray, times: FloatArray, values: FloatArray) -> FloatArray:
    if len(times) == 1:
        return np.repeat(values[:1], len(at), axis=0)
    return np.column_stack([np.interp(at, times, values[:, i]) for i in range(values.shape[1])])


def _range(name: str, value: tuple[float, float]) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise InvalidArgument(f"`{name}` must be a pair (low, high), got {value!r}") from exc
    if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
        raise InvalidArgument(f"`{name}` must be finite with high > low, got {value!r}")
    return lo, hi


def _widen(span: tuple[float, float]) -> tuple[float, float]:
    lo, hi = span
    if hi - lo < 1e-6 * max(1.0, abs(hi)):
        pad = 0.1 * max(abs(hi), 1.0)
        return lo - pad, hi + pad
    return lo, hi


# -- module-level helpers -----------------------------------------------------------------------
def export_html(
    result: SimulationResult,
    path: str | os.PathLike[str],
    *,
    environment: Environment | Iterable[Environment] | None = None,
    target: TargetLike | None = None,
    controller: Any | None = None,
    fps: float = 30.0,
    speed: float = 1.0,
    loop: bool = True,
    autoplay: bool = True,
    pose_time: float | None = None,
    **viewer_options: Any,
) -> Path:
    """Write a self-contained HTML page that replays ``result`` (no server, no network).

    Args:
        result: The simulation to replay.
        path: File to write (its folder is created).
        environment: Environment(s) to draw (see :class:`Viewer`).
        target: Target tool pose (6,) or function of time (see :class:`Viewer`).
        controller: Read for a target when ``target`` is ``None``.
        fps: Frames per second of the animation.
        speed: Playback speed.
        loop: Repeat the replay endlessly.
        autoplay: Start playing when the page opens.
        pose_time: Time in [s] of the pose shown while not playing; default the start.
        **viewer_options: Further :class:`Viewer` options (``deflection_scale``, ``camera``...).

    Returns:
        The path written.
    """
    if not isinstance(result, SimulationResult):
        raise InvalidArgument(
            f"`result` must be a SimulationResult, got {type(result).__name__}; use "
            "Viewer.export_html for arrays of states"
        )
    viewer = Viewer(
        result.robot,
        environment=environment,
        target=target,
        controller=controller,
        **viewer_options,
    )
    return viewer.export_html(
        result, path, fps=fps, speed=speed, loop=loop, autoplay=autoplay, pose_time=pose_time
    )
