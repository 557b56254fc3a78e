"""Presentation: the Meshcat viewer of elastic-pin robots, its HTML export and screenshots.

:class:`Viewer` (:mod:`.viewer`) draws a robot from the scene of :mod:`.scene` (links, the
motor-side ghost, stiffness discs, walls, contact arrow, target frame) over the arm geometry of
:mod:`.geometry`, frames it with the camera maths of :mod:`.camera`, labels it with the legend
of :mod:`.legend`, and writes the self-contained page of :mod:`.page`; :mod:`.screenshot` renders
such a page with headless Chromium; :mod:`.server` is the loopback Meshcat server of a live
viewer; :mod:`.robot_quantities` computes the two model quantities drawn. The names are
imported on first use, so ``import elastic_pin.viz`` loads no meshcat (nor do
:mod:`.robot_quantities` and :mod:`.screenshot`, which need none).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__all__ = ["has_variable_stiffness", "joint_stiffness", "motor_side_configuration"]

_WHERE = {
    "has_variable_stiffness": "robot_quantities",
    "joint_stiffness": "robot_quantities",
    "motor_side_configuration": "robot_quantities",
}

if TYPE_CHECKING:
    from .robot_quantities import (
        has_variable_stiffness as has_variable_stiffness,
    )
    from .robot_quantities import (
        joint_stiffness as joint_stiffness,
    )
    from .robot_quantities import (
        motor_side_configuration as motor_side_configuration,
    )


def __getattr__(name: str) -> object:
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
