"""Presentation: the Meshcat viewer of elastic-pin robots, its HTML export and screenshots.

:class:`Viewer` (:mod:`.viewer`) is the public API: ``display(x)``, ``play(result)``,
``export_html``, the camera and the visibility of each part. It holds a
:class:`~.scene.RobotScene` (:mod:`.scene`: the nodes, their construction, the scene recorder)
drawn over the arm geometry of :mod:`.geometry`, posed frame by frame by :mod:`.poses`, framed
with the camera maths of :mod:`.camera`, labelled by the legend of :mod:`.legend`, and written as
the self-contained page of :mod:`.page`. :mod:`.chromium` is the screenshot tool (headless
Chromium); :mod:`.server` the loopback Meshcat server of a live viewer, run as ``python -m
elastic_pin.viz.server``; :mod:`.robot_quantities` reads the two model quantities drawn from the
model contract. The names below are imported on first use, so ``import elastic_pin.viz`` loads
no meshcat (nor do :mod:`.camera`, :mod:`.chromium`, :mod:`.legend`, :mod:`.poses` and
:mod:`.robot_quantities`, which need none).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

# Where each name lives (imported on first use: the viewer needs meshcat).
_WHERE = {
    "CAMERA_FOV": ".camera",
    "PARTS": ".scene",
    "Viewer": ".viewer",
    "chromium_command": ".chromium",
    "export_html": ".viewer",
    "find_chromium": ".chromium",
    "joint_stiffness": ".robot_quantities",
    "motor_side_configuration": ".robot_quantities",
    "project": ".camera",
    "screenshot": ".chromium",
}
__all__ = sorted(_WHERE)

if TYPE_CHECKING:
    from .camera import CAMERA_FOV as CAMERA_FOV
    from .camera import project as project
    from .chromium import chromium_command as chromium_command
    from .chromium import find_chromium as find_chromium
    from .chromium import screenshot as screenshot
    from .robot_quantities import joint_stiffness as joint_stiffness
    from .robot_quantities import motor_side_configuration as motor_side_configuration
    from .scene import PARTS as PARTS
    from .viewer import Viewer as Viewer
    from .viewer import export_html as export_html


def __getattr__(name: str) -> object:
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
