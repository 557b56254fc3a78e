"""The Meshcat viewer: links, motor-side "ghost", stiffness, contact and target, live or offline.

:class:`Viewer` draws a robot over ``pinocchio.visualize.MeshcatVisualizer``: the links at q
(opaque) and, beside them, the configuration the motors impose (a translucent ghost), so that
the joint deflection is visible. For elastic joints (Zollo eqs. 1-2) the ghost is at the
joint-side motor positions θ_j = Cθ; for antagonistic joints (Palli eqs. 37-39) it is at the
link position the motors command, the root q̄ of the spring torque φ(q̄; α, β) = 0 (the
equilibrium without gravity), and each joint carries a disc whose colour and size give the joint
stiffness S = ∂φ/∂q (legend in the view). An elastic wall (Zollo eq. 42), the contact force on
the tool (a red arrow) and a target tool frame are drawn when given; in the replay of a result, a
joint at one of its position limits (on its hard stop) carries a magenta sphere while it is
there. The viewer either serves a local Meshcat page (``live=True``: 127.0.0.1 only, to
requests naming this machine only, URL printed, no browser opened unless asked, server gone
with the process) or works offline; in both cases :meth:`Viewer.export_html` writes one
self-contained HTML file that replays a simulation as an animation with no server and no
network. An unknown option or a bad output path is refused before any work is done. The
class is the public API (Pinocchio's ``display(q)`` and ``play(...)``); the scene it holds
(:class:`~elastic_pin.viz.scene.RobotScene`) builds and poses the nodes.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_vector, positive_scalar
from ..arm import Arm
from ..environment import ElasticWall, Environment, as_environments
from ..errors import InvalidArgument
from ..models.base import ActuatedRobot
from ..simulation import SimulationResult
from .camera import frame_points
from .options import checked_call, keyword_names, refuse_unknown
from .output import output_file, write_file
from .poses import colour_range
from .robot_quantities import joint_stiffness
from .samples import checked_state, interpolate_samples, replay_samples
from .scene import PARTS, RobotScene, SceneRecorder, connect
from .server import LiveServer, start_server

__all__ = ["PARTS", "TargetLike", "Viewer", "export_html"]

#: A target tool pose ``[x, y, z, roll, pitch, yaw]`` (6,), or a function of time giving it.
TargetLike = ArrayLike | Callable[[float], ArrayLike]


class Viewer:
    """Meshcat view of an elastic-joint or antagonistic robot, or of a rigid arm alone.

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
            The server started here listens on 127.0.0.1 only, answers only requests whose
            ``Host`` and ``Origin`` name this machine (403 otherwise), and ends with this
            process (:mod:`elastic_pin.viz.server`).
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
        InvalidArgument: A bad argument (named in the message), or an unknown option (the
            message lists the accepted ones); raised before any server is started.
    """

    @checked_call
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
        self.robot, self.arm = _robot_and_arm(robot)
        if background not in ("light", "meshcat"):
            raise InvalidArgument(f"`background` must be 'light' or 'meshcat', got {background!r}")
        scale = float(deflection_scale)
        if not math.isfinite(scale) or scale <= 0.0:
            raise InvalidArgument(f"`deflection_scale` must be positive, got {deflection_scale!r}")
        self.deflection_scale = scale
        walls = [e for e in as_environments(environment) if isinstance(e, ElasticWall)]
        target_at = _target_function(target, controller)
        fixed_range = None if stiffness_range is None else _range(stiffness_range)
        fixed_scale = None if force_scale is None else positive_scalar("force_scale", force_scale)
        self._range_fixed = fixed_range is not None
        self._force_scale_fixed = fixed_scale is not None
        self._camera_fixed = camera is not None
        name = self.arm.name if self.robot is None else self.robot.name
        self.title = title if title is not None else f"elastic-pin: {name}"

        self._window = SceneRecorder(_live_window(live, zmq_url, open), self.title)
        try:
            # stacklevel 3: a mesh fallback warning points at the caller of Viewer(...), past
            # the frame of the checked_call wrapper.
            self._scene = RobotScene(
                self._window,
                self.arm,
                self.robot,
                ghost=bool(ghost),
                deflection_scale=scale,
                walls=walls,
                contact=bool(walls) or environment is not None,
                target=target_at,
                background=background,
                grid=grid,
                stacklevel=3,
            )
            self.vis = self._scene.vis
            self._scene.stiffness_range = fixed_range
            self._scene.force_scale = fixed_scale
            neutral = pin.neutral(self.arm.model)
            if camera is not None:
                position, look_at = camera
                self.set_camera(position, look_at)
            else:
                self._frame_camera(self._scene.points(np.array([neutral])))
            self.display(neutral)
        except BaseException:
            self._window.close()  # a viewer that failed to build leaves no server behind
            raise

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

    @checked_call
    def set_camera(self, position: ArrayLike, target: ArrayLike) -> None:
        """Place the camera at ``position`` looking at ``target`` (world frame, [m], z up)."""
        p = as_vector("position", position, 3)
        c = as_vector("target", target, 3)
        if np.linalg.norm(p - c) < 1e-6:
            raise InvalidArgument("`position` and `target` of the camera must differ")
        self._scene.place_camera(p, c)
        self._camera_position = p
        self._camera_target = c

    @checked_call
    def set_visible(self, part: str, visible: bool) -> None:
        """Show or hide a part of the scene: one of :data:`PARTS`."""
        if part not in PARTS:
            raise InvalidArgument(f"`part` must be one of {PARTS}, got {part!r}")
        self._scene.set_visible(part, visible)

    @checked_call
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
        scene = self._scene
        xv = checked_state(self.robot, self.arm, x, "x")
        force = None if contact_force is None else as_vector("contact_force", contact_force, 3)
        if force is None and scene.walls:
            force = scene.contact_force(xv)
        unknown_range = scene.variable_stiffness and scene.stiffness_range is None
        if unknown_range and self.robot is not None and xv.shape[0] > self.arm.nv:
            S = joint_stiffness(self.robot, xv)
            scene.stiffness_range = colour_range(0.5 * float(S.min()), 1.5 * float(S.max()))
        if force is not None and scene.force_scale is None:
            scene.force_scale = 0.002
        scene.update_legend()
        scene.show(scene.poses(xv, float(t), force))

    @checked_call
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
        scene = self._scene
        times, states, forces = replay_samples(self.robot, self.arm, result, dt)
        if forces is not None and not scene.has_contact and bool(np.any(forces != 0.0)):
            scene.add_contact_arrow()  # a result with contact draws the arrow
        if not scene.has_contact:
            forces = None
        at_limit = result.at_joint_limit if isinstance(result, SimulationResult) else None
        if at_limit is not None and at_limit.any() and not scene.has_stop_markers:
            scene.add_stop_markers()  # a result with a joint at its stop marks the joint
        fps = positive_scalar("fps", fps)
        speed = positive_scalar("speed", speed)
        span = float(times[-1] - times[0])
        n_frames = max(1, math.floor(span * fps / speed + 1e-9) + 1)
        frame_times = times[0] + np.arange(n_frames) * speed / fps
        frame_states = interpolate_samples(frame_times, times, states)
        frame_forces = None if forces is None else interpolate_samples(frame_times, times, forces)
        if scene.variable_stiffness and self.robot is not None and not self._range_fixed:
            S = np.array([joint_stiffness(self.robot, x) for x in frame_states])
            scene.stiffness_range = colour_range(float(S.min()), float(S.max()))
        if frame_forces is not None and not self._force_scale_fixed:
            peak = float(np.max(np.linalg.norm(frame_forces, axis=1)))
            scene.force_scale = 0.25 / peak if peak > 1e-9 else 0.002
        # A joint is marked from a sample at its stop until the next sample (no interpolation).
        sample = np.clip(np.searchsorted(times, frame_times + 1e-12, side="right") - 1, 0, None)
        frames = [
            scene.poses(
                frame_states[k],
                float(frame_times[k]),
                None if frame_forces is None else frame_forces[k],
                None if at_limit is None else at_limit[sample[k]],
            )
            for k in range(n_frames)
        ]
        if not self._camera_fixed:
            self._frame_camera(scene.points(frame_states))
        scene.update_legend()
        shown = 0 if pose_time is None else int(np.argmin(np.abs(frame_times - pose_time)))
        scene.show(frames[shown])
        scene.animate(frames, fps, loop=loop, play=bool(autoplay))

    def static_html(self) -> str:
        """The current scene (with its replay, if any) as one self-contained HTML page."""
        return self._window.get_scene()

    @checked_call
    def export_html(
        self,
        result: SimulationResult | ArrayLike,
        path: str | os.PathLike[str],
        dt: float | None = None,
        **play_options: Any,
    ) -> Path:
        """Write a self-contained HTML replay of ``result`` (see :meth:`play` for the options).

        Args:
            result: What :meth:`play` takes.
            path: File to write (its missing folders are created).
            dt: Sampling period in [s] of an array ``result``.
            **play_options: Further :meth:`play` options (``fps``, ``speed``...).

        Returns:
            The path written.

        Raises:
            InvalidArgument: An unknown option, or a ``path`` that is a folder, is not a
                regular file or lies under a file: raised before the replay is built.
        """
        own = ["result", "path", "dt"]
        play = [name for name in keyword_names(Viewer.play) if name not in own]
        refuse_unknown("Viewer.export_html", play_options, own + play)
        out = output_file(path)
        self.play(result, dt, **play_options)
        write_file(out, self.static_html())
        return out

    def close(self) -> None:
        """Stop the Meshcat server this viewer started (if any)."""
        self._window.close()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _frame_camera(self, points: FloatArray) -> None:
        framing = frame_points(points, self._scene.reach())
        self.set_camera(framing.position, framing.target)
        if self._scene.walls:
            self._scene.place_walls(framing.target, framing.radius)


def _robot_and_arm(robot: object) -> tuple[ActuatedRobot | None, Arm]:
    """The robot drawn (``None`` for a rigid arm alone) and its arm."""
    if isinstance(robot, Arm):
        return None, robot
    if isinstance(robot, ActuatedRobot):
        return robot, robot.arm
    raise InvalidArgument(
        f"`robot` must be an elastic-pin robot or Arm, got {type(robot).__name__}"
    )


def _live_window(live: bool, zmq_url: str | None, open_page: bool) -> Any:
    """The live window to stream to: a LiveServer of ours, a ViewerWindow of the user's (with
    ``zmq_url``), or ``None`` offline; its page opened in the browser with ``open_page``."""
    live_window: Any = None
    if live and zmq_url is not None:
        live_window = connect(zmq_url)
    elif live:
        live_window = start_server()
        print(f"elastic-pin: live viewer at {live_window.web_url}", file=sys.stderr)
    elif zmq_url is not None or open_page:
        raise InvalidArgument("`zmq_url` and `open` need `live=True`")
    if live_window is not None and open_page:
        live_window.open()
    return live_window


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


def _range(value: tuple[float, float]) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise InvalidArgument(
            f"`stiffness_range` must be a pair (low, high), got {value!r}"
        ) from exc
    if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
        raise InvalidArgument(f"`stiffness_range` must be finite with high > low, got {value!r}")
    return lo, hi


@checked_call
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
        path: File to write (its missing folders are created).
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

    Raises:
        InvalidArgument: A bad argument, an unknown option (the message lists the accepted
            ones), or a ``path`` that is a folder, is not a regular file or lies under a file:
            raised before the viewer is built.
    """
    if not isinstance(result, SimulationResult):
        raise InvalidArgument(
            f"`result` must be a SimulationResult, got {type(result).__name__}; use "
            "Viewer.export_html for arrays of states"
        )
    own = keyword_names(export_html)
    others = [name for name in keyword_names(Viewer) if name not in own and name != "robot"]
    refuse_unknown("export_html", viewer_options, own + others)
    output_file(path)
    with Viewer(
        result.robot,
        environment=environment,
        target=target,
        controller=controller,
        **viewer_options,
    ) as viewer:
        return viewer.export_html(
            result, path, fps=fps, speed=speed, loop=loop, autoplay=autoplay, pose_time=pose_time
        )
