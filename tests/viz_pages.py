"""Reading what the viewer wrote: an exported page's commands, transforms and animation tracks."""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import pinocchio as pin
import umsgpack

import elastic_pin as ep


def scene_commands(html: str) -> list[dict]:
    """The meshcat commands an exported page replays, decoded."""
    match = re.search(r"var commands = (\[.*?\]);", html, re.S)
    assert match, "the page carries no command list"
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(match.group(1))]


def transforms(commands: list[dict]) -> dict[str, np.ndarray]:
    """Last set_transform of each path, as a 4×4 matrix (meshcat sends column-major)."""
    out = {}
    for c in commands:
        if c["type"] == "set_transform":
            out[c["path"]] = np.array(c["matrix"], dtype=float).reshape(4, 4).T
    return out


def animation_tracks(commands: list[dict]) -> dict[tuple[str, str], list[dict]]:
    """(path, property) → keyframes of the replay."""
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    tracks = {}
    for a in anim["animations"]:
        for track in a["clip"]["tracks"]:
            tracks[(a["path"], track["name"].lstrip("."))] = track["keys"]
    return tracks


def link_node(robot: ep.ActuatedRobot, part: str, joint: str) -> str:
    """Path of the first visual geometry attached to ``joint`` in part ``link`` or ``ghost``."""
    model = robot.arm.model
    geom = pin.buildGeomFromUrdf(model, str(robot.arm.urdf_path), pin.GeometryType.VISUAL)
    jid = model.getJointId(joint)
    name = next(g.name for g in geom.geometryObjects if g.parentJoint == jid)
    return f"/meshcat/elastic_pin/{part}/visuals/{name}"
