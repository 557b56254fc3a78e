"""The meshcat shapes of the viewer's markers: triads, the contact arrow, discs, stop markers.

Materials from RGB(A) in [0, 1]; the target and tool frames as x y z triads (r g b); the
contact force arrow (a unit shaft and a head along y, scaled per frame by
:func:`~elastic_pin.viz.poses.arrow_poses`); the stiffness discs, one per joint and colour
level; and a sphere per joint that shows while the joint is at one of its position limits (on
its hard stop, :mod:`elastic_pin.simulation.hybrid.stops`). Each ``add_*`` returns the scene paths
whose scale a replay animates. Imported by :mod:`.scene`, after its guarded meshcat import.
"""

from __future__ import annotations

from collections.abc import Sequence

import meshcat
import meshcat.geometry as mg
import meshcat.transformations as mtf

from .legend import STIFFNESS_COLOURS, STOP_RGB
from .poses import ARROW_HEAD

__all__ = [
    "FORCE_RGB",
    "add_arrow",
    "add_discs",
    "add_stop_markers",
    "add_triad",
    "material",
    "shifted",
]

#: Colour of the contact force arrow, RGB in [0, 1].
FORCE_RGB = (0.85, 0.10, 0.10)
_DISC_THICKNESS = 0.012
_STOP_RADIUS = 0.035  # [m]


def _rgb_int(rgb: Sequence[float]) -> int:
    r, g, b = (round(255 * max(0.0, min(1.0, c))) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


def material(rgba: Sequence[float]) -> mg.MeshPhongMaterial:
    """A Phong material of colour ``rgba`` (translucent when a fourth entry < 1 is given)."""
    mat = mg.MeshPhongMaterial(color=_rgb_int(rgba))
    if len(rgba) > 3 and rgba[3] < 1.0:
        mat = mg.MeshPhongMaterial(color=_rgb_int(rgba), transparent=True, opacity=float(rgba[3]))
    return mat


def shifted(geometry: mg.Geometry, offset: Sequence[float]) -> mg.Geometry:
    """Attach a constant offset to a meshcat geometry (its intrinsic transform)."""
    T = mtf.translation_matrix(list(offset))
    geometry.intrinsic_transform = lambda: T
    return geometry


def add_triad(vis: meshcat.Visualizer, root: str, length: float, width: float) -> None:
    """A frame's x y z axes (red, green, blue) of ``length`` and ``width`` [m] at ``root``."""
    colours = ((0.9, 0.1, 0.1), (0.1, 0.7, 0.1), (0.1, 0.2, 0.9))
    for axis, rgb in enumerate(colours):
        size = [width, width, width]
        size[axis] = length
        offset = [0.0, 0.0, 0.0]
        offset[axis] = length / 2.0
        vis[f"{root}/axis{axis}"].set_object(shifted(mg.Box(size), offset), material(rgb))
    vis[f"{root}/origin"].set_object(mg.Sphere(1.5 * width), material((0.2, 0.2, 0.2)))


def add_discs(vis: meshcat.Visualizer, root: str, joints: list[int]) -> list[str]:
    """One disc per joint and stiffness level (one level shows at a time); their paths."""
    paths = []
    for j in joints:
        for b, rgb in enumerate(STIFFNESS_COLOURS):
            path = f"{root}/stiffness/joint{j}/level{b}"
            vis[path].set_object(mg.Cylinder(_DISC_THICKNESS, 1.0), material(rgb))
            paths.append(path)
    return paths


def add_arrow(vis: meshcat.Visualizer, root: str) -> list[str]:
    """The contact force arrow, a unit shaft and a head along y from the origin; their paths."""
    shaft = shifted(mg.Cylinder(1.0, 0.008), [0.0, 0.5, 0.0])
    head = shifted(mg.Cylinder(ARROW_HEAD, radiusTop=0.0, radiusBottom=0.02), [0.0, 0.02, 0.0])
    vis[f"{root}/contact/shaft"].set_object(shaft, material(FORCE_RGB))
    vis[f"{root}/contact/head"].set_object(head, material(FORCE_RGB))
    return [f"{root}/contact/shaft", f"{root}/contact/head"]


def add_stop_markers(vis: meshcat.Visualizer, root: str, joints: list[int]) -> list[str]:
    """One sphere per joint at ``root/stops/jointJ``, shown while the joint is at a limit."""
    paths = []
    for j in joints:
        path = f"{root}/stops/joint{j}"
        vis[path].set_object(mg.Sphere(_STOP_RADIUS), material(STOP_RGB))
        paths.append(path)
    return paths
