"""The arm's visual geometry for the viewer: its URDF's meshes, or sticks drawn from its model.

:func:`visual_geometry` builds a ``pin.GeometryModel`` for ``arm.model`` from the URDF text that
:func:`~elastic_pin.urdf_source.read_urdf` checked when the arm was loaded (so the only mesh
files it opens are those that passed the folder and XML rules, checked again here with
:func:`~elastic_pin.urdf_source.check_mesh` in case a file changed since), reduced like the arm
when joints were locked. Arms built without a URDF, edited after loading, or whose mesh files
no longer pass or cannot be read as meshes are drawn by :func:`stick_geometry`: spheres at the
joints, cylinders along the links and to the tool frame (the last cases with a
:class:`~elastic_pin.errors.MeshFallbackWarning`).
:func:`ghost_geometry` derives the ghost's geometry from the links'.
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..arm import Arm
from ..errors import MeshFallbackWarning
from ..urdf_source import check_mesh

__all__ = ["ghost_geometry", "stick_geometry", "visual_geometry"]

_GHOST_INFLATE = 1.06  # the ghost is a slightly larger sleeve, so it never z-fights the links


def visual_geometry(arm: Arm, *, stacklevel: int = 1) -> pin.GeometryModel:
    """The visual geometry of ``arm.model``: from its URDF, reduced like the arm, or sticks.

    The URDF is the text :func:`~elastic_pin.urdf_source.read_urdf` checked when the arm was
    loaded: its meshes are absolute paths inside the allowed folders or primitives, so nothing
    else is opened here. Each mesh is checked again (:func:`~elastic_pin.urdf_source.check_mesh`,
    a ``stat`` when unchanged): one that no longer passes (replaced by a link, given a
    ``<!DOCTYPE`` or a texture outside) makes the whole arm fall back to sticks, with a
    warning, and so does a mesh file that exists but cannot be read as a mesh, rather than
    failing after a simulation.

    Args:
        arm: The arm.
        stacklevel: Where the fallback warning points: 1 at the line calling this function,
            2 at its caller, and so on (the viewer points it at the line that made the viewer).
    """
    source = arm.urdf_source
    if source is None:
        return stick_geometry(arm)
    for mesh in source.meshes:
        if mesh.path is None or mesh.element != "visual":
            continue
        reason = check_mesh(mesh.path, source.roots, source.allow_external_meshes)
        if reason is not None:
            warnings.warn(
                MeshFallbackWarning(
                    f"arm {arm.name!r}: mesh {mesh.filename!r} of {source.path} changed since "
                    f"the arm was loaded and is refused now ({reason}); drawing the arm as "
                    "sticks"
                ),
                stacklevel=stacklevel + 1,
            )
            return stick_geometry(arm)
    try:
        full = pin.buildModelFromXML(source.xml)
        geom = pin.buildGeomFromUrdfString(full, source.xml, pin.GeometryType.VISUAL)
    except (RuntimeError, ValueError, OSError) as exc:
        warnings.warn(
            MeshFallbackWarning(
                f"arm {arm.name!r}: cannot load the visual meshes of {source.path} ({exc}); "
                "drawing the arm as sticks"
            ),
            stacklevel=stacklevel + 1,
        )
        return stick_geometry(arm)
    if arm.kept_joints is not None:
        names = list(full.names)
        lock = [i for i in range(1, full.njoints) if names[i] not in arm.kept_joints]
        if lock:
            full, geom = pin.buildReducedModel(full, geom, lock, pin.neutral(full))
    if list(full.names) != list(arm.model.names):
        # The arm's model was edited after loading; draw it from its kinematics instead.
        return stick_geometry(arm)
    return geom


def ghost_geometry(geom: pin.GeometryModel) -> pin.GeometryModel:
    """The ghost's geometry: ``geom`` without the fixed base (it has no motor side), inflated.

    A copy, 6 % larger than the links, so that the translucent ghost never z-fights them.
    """
    ghost = geom.copy()
    # Names first: the bound list holds references into the vector that removal shifts.
    fixed = [o.name for o in ghost.geometryObjects if o.parentJoint == 0]
    for name in fixed:
        ghost.removeGeometryObject(name)
    for obj in ghost.geometryObjects:
        obj.meshScale = np.asarray(obj.meshScale) * _GHOST_INFLATE
    return ghost


def stick_geometry(arm: Arm) -> pin.GeometryModel:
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
