"""Simple shapes in place of refused meshes, so that a URDF with a bad mesh still draws.

:func:`replace_with_primitive` rewrites the ``<geometry>`` of a visual or collision element
whose mesh :func:`~elastic_pin.urdf_source.read_urdf` refused: a visual takes the link's own
primitive collision shape (box, cylinder or sphere) where it has one; otherwise the element
becomes the box of the link's inertia (the box of uniform density with the same mass and
principal moments, in the principal axes, sides clipped to [5 mm, 5 m]), or a 2 cm sphere for a
link without a usable mass or inertia.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

__all__ = ["replace_with_primitive"]

_FALLBACK_SPHERE_RADIUS = 0.02  # [m], for a link with no mass to size a box from
_BOX_SIDE_LIMITS = (0.005, 5.0)  # [m], keeps a box from a degenerate inertia visible and sane
_PRIMITIVES = ("box", "cylinder", "sphere")


def replace_with_primitive(link: ET.Element, node: ET.Element) -> None:
    """Put a primitive in place of the refused mesh of ``node`` (a visual or collision).

    Args:
        link: The ``<link>`` element that holds ``node``.
        node: Its ``<visual>`` or ``<collision>`` element; its ``<geometry>`` and ``<origin>``
            are replaced in place.
    """
    geometry = node.find("geometry")
    assert geometry is not None
    origin = node.find("origin")
    shape: ET.Element | None = None
    placement: ET.Element | None = origin
    if node.tag == "visual":
        for collision in link.findall("collision"):
            primitive = next(
                (g for g in collision.findall("geometry/*") if g.tag in _PRIMITIVES), None
            )
            if primitive is not None:
                shape, placement = primitive, collision.find("origin")
                break
    if shape is None:
        shape, placement = _inertia_box(link, origin)
    for child in list(geometry):
        geometry.remove(child)
    geometry.append(_copy(shape))
    if origin is not None:
        node.remove(origin)
    if placement is not None:
        node.insert(0, _copy(placement))


def _copy(element: ET.Element) -> ET.Element:
    return ET.fromstring(ET.tostring(element))


def _floats(text: str | None, count: int, default: float = 0.0) -> list[float]:
    try:
        values = [float(v) for v in (text or "").split()]
    except ValueError:
        values = []
    return values if len(values) == count else [default] * count


def _inertia_box(
    link: ET.Element, origin: ET.Element | None
) -> tuple[ET.Element, ET.Element | None]:
    """The uniform box with the link's mass and principal moments, in its principal axes."""
    inertial = link.find("inertial")
    mass_node = None if inertial is None else inertial.find("mass")
    inertia = None if inertial is None else inertial.find("inertia")
    try:
        mass = float(mass_node.get("value", "0")) if mass_node is not None else 0.0
    except ValueError:
        mass = 0.0
    if inertial is None or inertia is None or not mass > 0.0 or not math.isfinite(mass):
        return ET.Element("sphere", radius=str(_FALLBACK_SPHERE_RADIUS)), origin
    try:
        ixx, iyy, izz, ixy, ixz, iyz = (
            float(inertia.get(k, "0")) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
        )
    except ValueError:
        return ET.Element("sphere", radius=str(_FALLBACK_SPHERE_RADIUS)), origin
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    if not np.all(np.isfinite(tensor)):
        return ET.Element("sphere", radius=str(_FALLBACK_SPHERE_RADIUS)), origin
    moments, axes = np.linalg.eigh(tensor)
    if np.linalg.det(axes) < 0.0:
        axes[:, 0] = -axes[:, 0]
    # A uniform box of sides a, b, c has I_1 = m (b² + c²) / 12, ...: a² = 6 (I_2 + I_3 − I_1) / m.
    total = moments.sum()
    sides = np.sqrt(np.maximum(6.0 * (total - 2.0 * moments) / mass, 0.0))
    sides = np.clip(sides, *_BOX_SIDE_LIMITS)
    centre = inertial.find("origin")
    xyz = _floats(None if centre is None else centre.get("xyz"), 3)
    rpy = _floats(None if centre is None else centre.get("rpy"), 3)
    rotation = np.array(pin.rpy.rpyToMatrix(np.array(rpy))) @ axes
    box_rpy = pin.rpy.matrixToRpy(rotation)
    placement = ET.Element(
        "origin",
        xyz=" ".join(f"{v:.9g}" for v in xyz),
        rpy=" ".join(f"{v:.9g}" for v in box_rpy),
    )
    return ET.Element("box", size=" ".join(f"{v:.9g}" for v in sides)), placement
