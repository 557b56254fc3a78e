"""Former home of the viewer, kept for one release: import from :mod:`elastic_pin.viz` instead.

Everything this module offered now lives in the package ``elastic_pin.viz`` and is re-exported
here unchanged (the same objects): ``Viewer``, ``export_html`` and ``TargetLike`` in
``elastic_pin.viz.viewer``; ``PARTS`` in ``elastic_pin.viz.scene``; ``Pose`` in
``elastic_pin.viz.poses``; ``screenshot``, ``find_chromium`` and ``chromium_command`` in
``elastic_pin.viz.chromium`` (the screenshot tool); ``project`` and ``CAMERA_FOV`` in
``elastic_pin.viz.camera``; ``joint_stiffness`` and ``motor_side_configuration`` in
``elastic_pin.viz.robot_quantities``. All but ``TargetLike`` and ``Pose`` are also names of
``elastic_pin.viz`` itself. The live viewer's server, once ``elastic_pin.meshcat_server``, is
``elastic_pin.viz.server``.
"""

from __future__ import annotations

from .viz.camera import CAMERA_FOV, project
from .viz.chromium import chromium_command, find_chromium, screenshot
from .viz.poses import Pose
from .viz.robot_quantities import joint_stiffness, motor_side_configuration
from .viz.scene import PARTS
from .viz.viewer import TargetLike, Viewer, export_html

__all__ = [
    "CAMERA_FOV",
    "PARTS",
    "Pose",
    "TargetLike",
    "Viewer",
    "chromium_command",
    "export_html",
    "find_chromium",
    "joint_stiffness",
    "motor_side_configuration",
    "project",
    "screenshot",
]
