"""A URDF's kinematic tree checked and normalized, so that each refusal names its real cause.

Pinocchio's URDF parser reports a broken tree in terms of its own bookkeeping ("no body named
l2"), accepts a link with two parents by dropping one of its joints, and turns a continuous
joint into a unit-circle joint with two coordinates (cos q, sin q) per velocity. The functions
here run on the URDF text before it is parsed and on the model just after:

- :func:`normalize_tree` checks the tree (unique names, joints naming existing links, one parent
  per link, no loop, one root, a known type and a nonzero finite axis per joint, position
  limits with lower ≤ upper, finite non-negative masses and finite inertias) and rewrites
  every continuous joint as a revolute joint with placeholder limits of ±1e300;
- :func:`build_model` parses the text and sets those joints' position limits to ±∞ (and their
  effort and velocity limits to ∞ where the URDF gave none, as Pinocchio does for continuous
  joints). A revolute joint with infinite limits has the angle itself as its coordinate, so
  nq = nv and the dynamics equal those of Pinocchio's continuous joint under
  q ↔ (cos q, sin q) exactly;
- :func:`refuse_free_joints` refuses floating and planar joints by name (elastic-pin models
  fixed-base arms), :func:`check_inertia` explains a singular inertia matrix M(q) by the
  joints that move no inertia and the links they carry, and :func:`check_body_inertias`
  refuses a moving body whose inertia no rigid body has (a negative principal moment, or one
  above the sum of the other two), naming its links and the moments.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import URDFError

__all__ = [
    "build_model",
    "check_body_inertias",
    "check_inertia",
    "normalize_tree",
    "refuse_free_joints",
]

# What urdfdom can parse for "unbounded" (it refuses "inf"); build_model turns it into ±∞.
_UNBOUNDED = 1e300
_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
_AXIS_TYPES = ("revolute", "continuous", "prismatic", "planar")
# M is singular when its smallest eigenvalue is below this fraction of its largest: the
# smallest ratio of an example-robot-data robot is 1.2e-7 (pr2), a singular one is at round-off
# (1e-17; icub at q = 0, where two neck axes align).
_SINGULAR = 1e-12
_MOST_NAMES = 12  # names listed in one message before "and N more"
# Once M is known to be singular, a diagonal entry below this fraction of the largest counts as
# "moves no inertia": far below a real link (a 1 g finger 1 mm from its axis against 2.5 kg·m²
# is 4e-10 of it), far above crba's round-off (1e-16).
_NO_INERTIA = 1e-12
# A body's principal moments may miss the physical bounds (≥ 0, each ≤ the sum of the other
# two) by this fraction of their sum: files print 6 significant digits, whose rounding moves
# the moments of a body at a bound (a thin disc, Izz = Ixx + Iyy) by up to 5e-7 of the largest.
_MOMENT_ROUNDING = 1e-6
# ... or by the moment of the body's mass at this distance from its centre [m]: nothing at the
# scale of a robot (icub's point-mass links carry moments of 1e-18 kg·m² with round-off 1e-20).
_MOMENT_LENGTH = 1e-6


def _names(items: Sequence[str]) -> str:
    shown = list(items[:_MOST_NAMES])
    more = f" and {len(items) - _MOST_NAMES} more" if len(items) > _MOST_NAMES else ""
    return f"{shown}{more}"


def normalize_tree(root: ET.Element, file: Path) -> tuple[str, ...]:
    """Check the URDF's tree in place and rewrite its continuous joints as revolute joints.

    A ``<robot>`` without a ``name`` gets the file's stem (urdfdom refuses it otherwise).

    Args:
        root: The parsed ``<robot>`` element; modified in place.
        file: The URDF file, for the messages.

    Returns:
        The names of the joints that were continuous, in file order.

    Raises:
        URDFError: No links; duplicate link or joint names; a joint without a name, a parent or
            a child, naming a link that does not exist, of an unknown type, with a zero or
            non-finite axis, or (revolute or prismatic) with position limits that are not
            numbers or have lower > upper; a link with two parent joints; a loop; links not
            connected to the root; a link whose mass is negative or not a finite number, or
            whose inertia has an entry that is not a finite number.
    """
    if not root.get("name"):
        root.set("name", file.stem)
    links = [link.get("name", "") for link in root.findall("link")]
    if not links:
        raise URDFError(f"URDF file {file} has no <link>: it describes no robot")
    _unique(file, "link", links)
    joints = root.findall("joint")
    _unique(file, "joint", [j.get("name", "") for j in joints])
    parent_of: dict[str, tuple[str, str]] = {}  # child link -> (joint, parent link)
    known = set(links)
    for joint in joints:
        name = joint.get("name", "")
        kind = joint.get("type", "")
        if kind not in _JOINT_TYPES:
            raise URDFError(
                f"URDF file {file}: joint {name!r} has type {kind!r}; URDF joint types are "
                f"{list(_JOINT_TYPES)}"
            )
        ends = []
        for end in ("parent", "child"):
            node = joint.find(end)
            link = None if node is None else node.get("link")
            if not link:
                raise URDFError(f"URDF file {file}: joint {name!r} has no <{end} link=...>")
            if link not in known:
                raise URDFError(
                    f"URDF file {file}: joint {name!r} names {end} link {link!r}, which is not "
                    "a <link> of the file"
                )
            ends.append(link)
        parent, child = ends
        if child in parent_of:
            other = parent_of[child][0]
            raise URDFError(
                f"URDF file {file}: link {child!r} is the child of two joints, {other!r} and "
                f"{name!r}; a URDF is a tree (one parent per link), so closed chains cannot be "
                "written in it: make one of the two joints end at a new link, or leave it out"
            )
        parent_of[child] = (name, parent)
        if kind in _AXIS_TYPES:
            _check_axis(file, joint, name)
        if kind in ("revolute", "prismatic"):
            _check_limits(file, joint, name)
    _check_connected(file, links, parent_of)
    for node in root.findall("link"):
        _check_inertial(file, node)
    continuous = []
    for joint in joints:
        if joint.get("type") == "continuous":
            _make_revolute(joint)
            continuous.append(joint.get("name", ""))
    return tuple(continuous)


def _unique(file: Path, kind: str, names: list[str]) -> None:
    if "" in names:
        raise URDFError(f"URDF file {file}: a <{kind}> has no name")
    twice = sorted(name for name, count in Counter(names).items() if count > 1)
    if twice:
        raise URDFError(f"URDF file {file}: {kind} names {twice} are used more than once")


def _check_axis(file: Path, joint: ET.Element, name: str) -> None:
    axis = joint.find("axis")
    if axis is None:
        return  # URDF's default axis is (1, 0, 0)
    text = axis.get("xyz", "1 0 0")
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise URDFError(
            f"URDF file {file}: joint {name!r} has axis xyz={text!r}; an axis is three finite "
            "numbers"
        )
    if math.hypot(*values) == 0.0:
        raise URDFError(
            f"URDF file {file}: joint {name!r} has the zero axis xyz={text!r}, so it moves "
            'nothing; give its direction (for example xyz="0 0 1"), or make it fixed'
        )


def _number(text: str | None) -> float | None:
    try:
        return float(text if text is not None else "0")
    except ValueError:
        return None


def _check_limits(file: Path, joint: ET.Element, name: str) -> None:
    limit = joint.find("limit")
    if limit is None:
        return  # urdfdom names the missing <limit> of a revolute or prismatic joint
    texts = {end: limit.get(end, "0") for end in ("lower", "upper")}
    values = {end: _number(text) for end, text in texts.items()}
    for end, value in values.items():
        if value is None or math.isnan(value):
            raise URDFError(
                f"URDF file {file}: joint {name!r} has <limit {end}={texts[end]!r}>, which is "
                "not a number"
            )
    lower, upper = values["lower"], values["upper"]
    assert lower is not None and upper is not None
    if lower > upper:
        raise URDFError(
            f"URDF file {file}: joint {name!r} has <limit lower={texts['lower']!r} "
            f"upper={texts['upper']!r}>, lower above upper; the joint could be nowhere (swap "
            "them if they were written in the wrong order)"
        )


def _check_inertial(file: Path, link: ET.Element) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    name = link.get("name", "")
    mass = inertial.find("mass")
    text = "0" if mass is None else mass.get("value", "0")
    value = _number(text)
    if value is None or not math.isfinite(value) or value < 0.0:
        raise URDFError(
            f"URDF file {file}: link {name!r} has <mass value={text!r}>; a mass is a finite "
            "number ≥ 0 [kg]"
        )
    inertia = inertial.find("inertia")
    if inertia is None:
        return
    for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        entry = inertia.get(key, "0")
        number = _number(entry)
        if number is None or not math.isfinite(number):
            raise URDFError(
                f"URDF file {file}: link {name!r} has <inertia {key}={entry!r}>; inertia "
                "entries are finite numbers [kg·m²]"
            )


def _check_connected(file: Path, links: list[str], parent_of: dict[str, tuple[str, str]]) -> None:
    roots = [link for link in links if link not in parent_of]
    for start in links:
        seen = [start]
        link = start
        while link in parent_of:
            link = parent_of[link][1]
            if link in seen:
                loop = seen[seen.index(link) :]
                # Start at the link that comes first in the file, whichever link was started from.
                first = min(range(len(loop)), key=lambda i: links.index(loop[i]))
                loop = loop[first:] + loop[:first]
                joints = [parent_of[lk][0] for lk in loop]
                raise URDFError(
                    f"URDF file {file}: joints {joints} form a loop through links {loop}; a "
                    "URDF is a tree, so closed chains cannot be written in it"
                )
            seen.append(link)
    if len(roots) > 1:
        raise URDFError(
            f"URDF file {file}: links {_names(roots)} have no parent joint; a URDF has one root "
            "link, so join the others to the tree (a fixed joint for rigidly attached parts)"
        )


def _make_revolute(joint: ET.Element) -> None:
    joint.set("type", "revolute")
    limit = joint.find("limit")
    if limit is None:
        limit = ET.SubElement(joint, "limit")
    limit.set("lower", f"{-_UNBOUNDED:g}")
    limit.set("upper", f"{_UNBOUNDED:g}")
    for key in ("effort", "velocity"):
        if limit.get(key) is None:
            limit.set(key, f"{_UNBOUNDED:g}")


def build_model(xml: str, continuous: Sequence[str], file: Path) -> pin.Model:
    """Parse the text :func:`normalize_tree` rewrote into a ``pin.Model`` with exact limits.

    Args:
        xml: The URDF text.
        continuous: The joints that were continuous: their position limits become ±∞.
        file: The URDF file, for the messages.

    Raises:
        URDFError: Pinocchio cannot parse the text.
    """
    try:
        model = pin.buildModelFromXML(xml)
    except (RuntimeError, ValueError, OSError) as exc:
        raise URDFError(f"cannot parse URDF file {file}: {exc}") from exc
    lower = np.array(model.lowerPositionLimit, dtype=float)
    upper = np.array(model.upperPositionLimit, dtype=float)
    effort = np.array(model.effortLimit, dtype=float)
    velocity = np.array(model.velocityLimit, dtype=float)
    for name in continuous:
        joint = model.getJointId(name)
        iq, iv = model.idx_qs[joint], model.idx_vs[joint]
        lower[iq], upper[iq] = -math.inf, math.inf
        for limits in (effort, velocity):
            if limits[iv] >= _UNBOUNDED:
                limits[iv] = math.inf
    model.lowerPositionLimit = lower
    model.upperPositionLimit = upper
    model.effortLimit = effort
    model.velocityLimit = velocity
    return model


def refuse_free_joints(model: pin.Model, file: Path) -> None:
    """Refuse floating and planar joints, naming them and saying how to fix the base.

    Raises:
        URDFError: The model has a joint with more coordinates than one angle or length.
    """
    for joint in range(1, model.njoints):
        short = model.joints[joint].shortname()
        if short == "JointModelFreeFlyer":
            kind = "floating"
        elif short == "JointModelPlanar":
            kind = "planar"
        elif model.joints[joint].nv != 1 or model.joints[joint].nq != 1:
            kind = short
        else:
            continue
        name = model.names[joint]
        raise URDFError(
            f"URDF file {file}: joint {name!r} is {kind}; elastic-pin models fixed-base arms "
            "with one angle or length per joint. Fix the base: remove the joint (start the URDF "
            f'at its child link) or make it type="fixed", or pass load_arm(..., joints=[...]) '
            "naming the arm's joints, which locks the others (this one at the identity)"
        )


def check_inertia(model: pin.Model, data: pin.Data, label: str) -> None:
    """Refuse an arm whose inertia matrix M(q) is singular at every configuration.

    M is tested at the neutral configuration and, if singular there, at one seeded random
    configuration within the limits: a singularity of the configuration alone (icub's neck
    roll and yaw axes align at q = 0) passes, one of the model (a massless link) does not.
    The message names the joints that move no inertia (their diagonal entry of M is zero: the
    links they carry have no mass, or only mass on the joint axis) and those links, or else the
    joints whose columns of M are dependent (the eigenvector of M's smallest eigenvalue).

    Raises:
        URDFError: M(q) is singular at both configurations.
    """
    M = _mass_matrix(model, data, pin.neutral(model))
    if not _singular(M):
        return
    rng = np.random.default_rng(0)
    lower = np.maximum(np.asarray(model.lowerPositionLimit), -np.pi)
    upper = np.minimum(np.asarray(model.upperPositionLimit), np.pi)
    M = _mass_matrix(model, data, rng.uniform(lower, upper))
    if not _singular(M):
        return
    scale = float(np.max(np.abs(np.diag(M))))
    names = list(model.names)
    diagonal = [M[model.idx_vs[j], model.idx_vs[j]] for j in range(model.njoints)]
    empty = [j for j in range(1, model.njoints) if diagonal[j] <= _NO_INERTIA * scale]
    if empty:
        carried = sorted(
            {
                frame.name
                for frame in model.frames
                if frame.type == pin.FrameType.BODY
                and any(frame.parentJoint in model.subtrees[j] for j in empty)
            }
        )
        raise URDFError(
            f"arm {label!r}: joints {_names([names[j] for j in empty])} move no inertia, so the "
            f"inertia matrix M(q) is singular: the links they carry, {_names(carried)}, have no "
            "mass (no <inertial>, or zero mass and inertia) or only mass on the joint axis. "
            "Give those links their mass and inertia, or leave the joints out with "
            "load_arm(..., joints=[...])"
        )
    weights = np.abs(np.linalg.eigh(M)[1][:, 0])
    dependent = [names[i + 1] for i in np.flatnonzero(weights > 1e-6 * weights.max())]
    raise URDFError(
        f"arm {label!r}: the inertia matrix M(q) is singular at every configuration: joints "
        f"{_names(dependent)} move the links together along one direction (for example two "
        "joints on the same axis with nothing of mass between them); remove or lock one of them"
    )


def check_body_inertias(model: pin.Model, file: Path) -> None:
    """Refuse a body the arm moves whose rotational inertia no rigid body has.

    Checked on the model as simulated, after fixed joints merged their links into one body and
    locked joints their subtrees: a placeholder inertia on a sensor fixed to the base, or one
    that a heavier link it is fixed to absorbs, does not enter M(q) and passes. The inertia of
    each moving body about its centre of mass must have principal moments ≥ 0, each at most
    the sum of the other two (the triangle inequality: I₁ + I₂ − I₃ = 2∫x₃² dm ≥ 0), within a
    rounding tolerance of 1e-6 of their sum plus the moment of the body's mass at 1 µm.

    Args:
        model: The arm's model (reduced to the arm's joints).
        file: The URDF file, for the messages.

    Raises:
        URDFError: A body's principal moments break a bound; the message names the joint, the
            links of the body, the moments [kg·m²] and the bound.
    """
    for joint in range(1, model.njoints):
        inertia = model.inertias[joint]
        C = np.array(inertia.inertia, dtype=float)
        moments = np.linalg.eigvalsh((C + C.T) / 2.0)
        total = float(np.sum(moments))
        slack = _MOMENT_ROUNDING * max(total, 0.0) + float(inertia.mass) * _MOMENT_LENGTH**2
        small, largest = float(moments[0]), float(moments[2])
        if small < -slack:
            problem = f"the moment {small:.6g} is negative"
        elif largest > total - largest + slack:
            problem = (
                f"the moment {largest:.6g} exceeds the sum of the other two, {total - largest:.6g}"
            )
        else:
            continue
        links = sorted(
            frame.name
            for frame in model.frames
            if frame.type == pin.FrameType.BODY and frame.parentJoint == joint
        )
        shown = ", ".join(f"{m:.6g}" for m in moments)
        raise URDFError(
            f"URDF file {file}: the body that joint {model.names[joint]!r} moves (links "
            f"{_names(links)}) has principal moments of inertia [{shown}] kg·m² about its "
            f"centre of mass, and {problem}: no rigid body has that inertia (principal moments "
            "are ≥ 0 and each is at most the sum of the other two). Correct the <inertia> of "
            "those links"
        )


def _mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    M = np.array(pin.crba(model, data, q), dtype=float)
    return np.triu(M) + np.triu(M, 1).T


def _singular(M: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        return True
    eigenvalues = np.linalg.eigvalsh(M)
    return bool(eigenvalues[0] <= _SINGULAR * eigenvalues[-1])
