"""Per-frame pose computation of the viewer's nodes: rigid transforms and scales at a state.

A node's pose is a rigid transform (4, 4) and a scale (3,) or ``None`` (:data:`Pose`); the
viewer sends it as one matrix, or records poses frame by frame as an animation. Here are the
poses of the arm's geometries from Pinocchio's placements (:func:`geometry_poses`), of the
stiffness discs, each at the level of the colour scale the joint stiffness falls in and sized
by it (:func:`disc_poses`), of the contact force arrow (:func:`arrow_poses`), and of the
markers of joints at a position limit (:func:`stop_marker_poses`). meshcat cannot
animate visibility reliably, so hidden discs and arrows shrink to nothing instead. Only numpy
and Pinocchio are needed.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from .legend import STIFFNESS_COLOURS

__all__ = [
    "ARROW_HEAD",
    "DISC_RADIUS",
    "Pose",
    "arrow_poses",
    "colour_range",
    "disc_poses",
    "geometry_poses",
    "homogeneous",
    "rotation_from_y",
    "stop_marker_poses",
]

#: A node's pose, a rigid transform (shape ``(4, 4)``) and a scale (shape ``(3,)``, or
#: ``None``).
Pose = tuple[FloatArray, FloatArray | None]
#: Disc radius at the low and high end of the stiffness range [m].
DISC_RADIUS = (0.03, 0.075)
#: Length of the contact arrow's head [m].
ARROW_HEAD = 0.04
_DISC_OFFSET = 0.085  # along the joint axis, so the disc sits in front of the joint housing [m]
_HIDDEN_SCALE = 1e-6


def rotation_from_y(direction: FloatArray) -> FloatArray:
    """Rotation taking the y axis (three.js cylinders' axis) to ``direction``, shape ``(3, 3)``."""
    d = direction / np.linalg.norm(direction)
    return np.array(pin.Quaternion.FromTwoVectors(np.array([0.0, 1.0, 0.0]), d).matrix())


def homogeneous(R: FloatArray, p: FloatArray) -> FloatArray:
    """The rigid transform of rotation ``R`` (3, 3) and translation ``p`` (3,), shape (4, 4)."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def colour_range(lo: float, hi: float) -> tuple[float, float]:
    """The stiffness range [N·m/rad] of the colour scale: ``(lo, hi)``, widened if empty."""
    if hi - lo < 1e-6 * max(1.0, abs(hi)):
        pad = 0.1 * max(abs(hi), 1.0)
        return lo - pad, hi + pad
    return lo, hi


def geometry_poses(
    poses: dict[str, Pose], root: str, geom: pin.GeometryModel, gdata: pin.GeometryData
) -> None:
    """Add the pose of each geometry at its placement in ``gdata`` as ``root/visuals/NAME``."""
    for i, obj in enumerate(geom.geometryObjects):
        T = np.array(gdata.oMg[i].homogeneous)
        scale = np.asarray(obj.meshScale, dtype=float)
        poses[f"{root}/visuals/{obj.name}"] = (T, None if np.allclose(scale, 1.0) else scale)


def disc_poses(
    poses: dict[str, Pose],
    root: str,
    data: pin.Data,
    joints: list[int],
    S: FloatArray | None,
    stiffness_range: tuple[float, float],
) -> None:
    """Add the discs ``root/jointJ/levelB`` of ``joints`` at the joint placements of ``data``.

    Each joint shows the disc of the colour level its stiffness falls in, S[i] for joints[i]
    in [N·m/rad] mapped over ``stiffness_range``, with a radius growing from
    :data:`DISC_RADIUS` low to high; the other levels shrink away. ``S = None`` (link positions
    only) hides every disc.
    """
    levels = len(STIFFNESS_COLOURS)
    if S is None:
        hidden = np.full(3, _HIDDEN_SCALE)
        for j in joints:
            for b in range(levels):
                poses[f"{root}/joint{j}/level{b}"] = (np.eye(4), hidden)
        return
    lo, hi = stiffness_range
    for idx, j in enumerate(joints):
        oMi = data.oMi[j]
        motion = np.array(data.joints[j].S).reshape(6, -1)[:, 0]
        axis = np.array(oMi.rotation) @ motion[3:]
        if np.linalg.norm(axis) < 1e-9:  # prismatic joint: no disc
            axis = np.array(oMi.rotation) @ motion[:3]
        axis = axis / np.linalg.norm(axis)
        s = (float(S[idx]) - lo) / (hi - lo)
        level = int(np.clip(math.floor(s * levels), 0, levels - 1))
        radius = DISC_RADIUS[0] + float(np.clip(s, 0.0, 1.0)) * (DISC_RADIUS[1] - DISC_RADIUS[0])
        T = homogeneous(rotation_from_y(axis), np.array(oMi.translation) + _DISC_OFFSET * axis)
        for b in range(levels):
            r = radius if b == level else _HIDDEN_SCALE
            poses[f"{root}/joint{j}/level{b}"] = (T, np.array([r, 1.0, r]))


def arrow_poses(
    poses: dict[str, Pose],
    root: str,
    origin: FloatArray,
    force: FloatArray | None,
    scale: float,
) -> None:
    """Add the arrow ``root/shaft``, ``root/head`` from ``origin`` [m] along ``force`` [N].

    The arrow is ``scale`` [m/N] times the force long, its head :data:`ARROW_HEAD` of it; no
    force, or an arrow under 0.1 mm, shrinks away.
    """
    magnitude = 0.0 if force is None else float(np.linalg.norm(force))
    length = magnitude * scale
    if force is None or length < 1e-4:
        hidden = np.full(3, _HIDDEN_SCALE)
        T = homogeneous(np.eye(3), origin)
        poses[f"{root}/shaft"] = (T, hidden)
        poses[f"{root}/head"] = (T, hidden)
        return
    d = force / magnitude
    R = rotation_from_y(d)
    shaft = max(length - ARROW_HEAD, 1e-4)
    poses[f"{root}/shaft"] = (homogeneous(R, origin), np.array([1.0, shaft, 1.0]))
    poses[f"{root}/head"] = (homogeneous(R, origin + shaft * d), np.ones(3))


def stop_marker_poses(
    poses: dict[str, Pose],
    root: str,
    model: pin.Model,
    data: pin.Data,
    joints: list[int],
    at_limit: FloatArray | None,
) -> None:
    """Add the markers ``root/jointJ`` at the joint origins of ``data``: shown where
    ``at_limit`` (one entry per coordinate, shape ``(n,)``) is non-zero, shrunk away elsewhere
    and when ``at_limit`` is ``None``."""
    for j in joints:
        shown = at_limit is not None and at_limit[model.joints[j].idx_v] != 0
        T = homogeneous(np.eye(3), np.array(data.oMi[j].translation))
        poses[f"{root}/joint{j}"] = (T, np.ones(3) if shown else np.full(3, _HIDDEN_SCALE))
