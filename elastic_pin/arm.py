"""The rigid arm: a URDF turned into a Pinocchio model with the quantities the papers use.

An :class:`Arm` wraps one ``pin.Model`` and its own ``pin.Data`` and exposes the rigid-body
terms of Zollo eq. 1 and Palli eq. 1: the inertia matrix M(q), the Coriolis matrix S(q, q̇)
(Christoffel form, so that Ṁ − 2S is skew-symmetric, property P2), the gravity vector
g(q) = ∂U_g/∂q and its Jacobian ∂g/∂q (property P3, eq. 3), the tool pose as the 6-vector
x = [p, roll, pitch, yaw] with the analytic Jacobian ẋ = J_A(q) q̇ used by Zollo's law (eq. 5),
and the geometric Jacobian. Any fixed-base URDF works: revolute, prismatic and continuous joints
(the last read as revolute joints with infinite limits, so every joint has one coordinate);
example-robot-data arms are found through its installed data directory and reduced to their
arm joints.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import metadata, resources
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ._validation import FloatArray, as_vector
from .errors import InvalidArgument, UnknownFrame, UnknownRobot, URDFError
from .urdf_source import (
    DEFAULT_MAX_FILE_SIZE,
    DEFAULT_MAX_JOINTS,
    DEFAULT_MAX_LINKS,
    URDFSource,
    read_urdf,
)
from .urdf_tree import build_model, check_body_inertias, check_inertia, refuse_free_joints

__all__ = [
    "Arm",
    "ToolKinematics",
    "bundled_robot_file",
    "example_robot_data_dir",
    "load_arm",
    "robot_names",
    "rpy_rate_map",
]

# Arms of example-robot-data known by name: URDF path inside the data directory, the joints
# that form the arm (the others are locked at their neutral value) and the tool frame.
_EXAMPLE_ROBOT_DATA_ARMS: dict[str, tuple[str, tuple[str, ...] | None, str]] = {
    "panda": (
        "panda_description/urdf/panda.urdf",
        tuple(f"panda_joint{i}" for i in range(1, 8)),
        "panda_hand_tcp",
    ),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", None, "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", None, "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", None, "tool0"),
}

_RPY_SINGULAR_COS = 1e-9


def rpy_rate_map(rpy: FloatArray) -> FloatArray:
    """E⁻¹(rpy): the roll-pitch-yaw rates of an angular velocity, d(rpy)/dt = E⁻¹ω.

    With Pinocchio's angles, R = R_z(yaw) R_y(pitch) R_x(roll), and ω in world axes,
    ω = E(rpy) d(rpy)/dt. So the analytic Jacobian of the pose [p, rpy] (Zollo eq. 5) is
    J_A = [J_v; E⁻¹J_ω] from the geometric [J_v; J_ω], and a task force f on the angles acts
    on the joints as J_ωᵀE⁻ᵀf. :meth:`Arm.tool_kinematics` and the Cartesian compliance law
    both take the map from here. Called once per control sample, so ``rpy`` is not checked.

    Args:
        rpy: Roll, pitch, yaw in [rad], shape ``(3,)``.

    Returns:
        E⁻¹, shape ``(3, 3)`` (a new array).

    Raises:
        InvalidArgument: At pitch = ±π/2, where E is singular.
    """
    if abs(math.cos(rpy[1])) < _RPY_SINGULAR_COS:
        raise InvalidArgument(
            f"`rpy` {rpy}: at pitch = ±π/2 roll-pitch-yaw angles are singular, their rates "
            "are undefined"
        )
    return pin.rpy.computeRpyJacobianInverse(rpy, pin.WORLD)


@dataclass(frozen=True)
class ToolKinematics:
    """Tool pose and Jacobians at one configuration, from a single kinematics pass.

    Attributes:
        pose: Tool pose ``[x, y, z, roll, pitch, yaw]`` in [m] and [rad], shape ``(6,)``.
        analytic_jacobian: ∂pose/∂q, shape ``(6, n)``.
        geometric_jacobian: Spatial velocity ``[v, ω]`` of the tool origin in world-aligned
            axes per unit q̇, shape ``(6, n)``.
        rotation: Tool orientation in the world frame, shape ``(3, 3)``.
    """

    pose: FloatArray
    analytic_jacobian: FloatArray
    geometric_jacobian: FloatArray
    rotation: FloatArray


def example_robot_data_dir() -> Path:
    """Directory holding example-robot-data's ``*_description`` folders.

    Located from the installed distribution (``cmeel.prefix/share/example-robot-data/robots``),
    without importing ``example_robot_data``.
    """
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as exc:  # pragma: no cover - dependency is required
        raise UnknownRobot("example-robot-data is not installed") from exc
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not path.is_dir():  # pragma: no cover - depends on the wheel's layout
        raise UnknownRobot(f"example-robot-data's robots directory not found at {path}")
    return path


def _bundled_dir() -> Path:
    return Path(str(resources.files("elastic_pin.urdf")))


def robot_names() -> list[str]:
    """Names of the bundled robots, sorted.

    Each is a name that :func:`~elastic_pin.robots.load_robot` and :func:`load_arm` accept.
    """
    return sorted(p.stem for p in _bundled_dir().glob("*.json"))


def bundled_robot_file(name: str) -> dict[str, Any]:
    """The parsed parameter sidecar of a bundled robot (with ``"urdf"`` made absolute)."""
    path = _bundled_dir() / f"{name}.json"
    if not path.is_file():
        raise UnknownRobot(f"`name` {name!r} is not a bundled robot; choose from {robot_names()}")
    with path.open() as fh:
        spec: dict[str, Any] = json.load(fh)
    spec["urdf"] = str(_bundled_dir() / spec["urdf"])
    return spec


def load_arm(
    name_or_path: str | Path,
    tool_frame: str | None = None,
    *,
    joints: list[str] | tuple[str, ...] | None = None,
    package_dirs: Sequence[str | os.PathLike[str]] | None = None,
    allow_external_meshes: bool = False,
    max_links: int = DEFAULT_MAX_LINKS,
    max_joints: int = DEFAULT_MAX_JOINTS,
    max_file_size: int = DEFAULT_MAX_FILE_SIZE,
) -> Arm:
    """Load an arm by bundled name, example-robot-data name, or URDF path.

    The URDF is read by :func:`~elastic_pin.urdf_source.read_urdf` before Pinocchio parses
    it: files over the size limits are refused, and meshes are taken only from the URDF's
    folder and ``package_dirs`` (others are drawn as simple shapes, with one
    :class:`~elastic_pin.errors.MeshFallbackWarning`). Continuous joints become revolute joints
    with infinite position limits (the angle is the coordinate, so nq = nv); floating and planar
    joints are refused unless ``joints`` leaves them out, which locks them (a fixed base).

    Args:
        name_or_path: ``"two_link"``, ``"dexter"`` (see :func:`robot_names`), an
            example-robot-data arm (``"panda"``, ``"ur3"``, ``"ur5"``, ``"ur10"``, or any
            ``<name>_description/urdf/<name>.urdf`` there), or the path to a URDF file.
        tool_frame: Frame whose pose is the task variable. Default: the bundled or known
            robot's tool frame, else the last frame of the model.
        joints: Names of the joints that form the arm; the others are locked at their neutral
            value. Default: the known arm joints, else every joint.
        package_dirs: Folders holding the packages that ``package://PKG/...`` mesh URIs name
            (each searched as ``DIR/PKG/...``, or ``DIR/...`` when ``DIR`` is named ``PKG``).
            example-robot-data's folder is added for its own URDFs.
        allow_external_meshes: Also read meshes outside the URDF's folder and
            ``package_dirs`` (absolute paths, ``file://``, ``..``). Only for URDFs you trust:
            the viewer embeds mesh files in the pages it writes.
        max_links: Most links (and joints of any type) accepted.
        max_joints: Most moving joints accepted (Pinocchio's memory grows with their cube).
        max_file_size: Largest URDF file accepted in [bytes].

    Raises:
        UnknownRobot: No such name or file.
        URDFError: The file is over a limit or cannot be parsed; its tree is broken (a link
            with two parents, a loop, a zero axis: the message names the joint or link); it
            has a floating or planar joint, no moving joint, or joints that move no inertia;
            a joint's limits have lower > upper; a link's mass is negative or not finite; or a
            moving body's inertia is not that of a rigid body (the message names the links and
            the principal moments).
        UnknownFrame: ``tool_frame`` is not a frame of the model.
    """
    name = str(name_or_path)
    default_joints: tuple[str, ...] | None = None
    default_tool: str | None = None
    if name in robot_names():
        spec = bundled_robot_file(name)
        path = Path(spec["urdf"])
        default_tool = spec.get("tool_frame")
        label = name
    elif name in _EXAMPLE_ROBOT_DATA_ARMS:
        rel, default_joints, default_tool = _EXAMPLE_ROBOT_DATA_ARMS[name]
        path = example_robot_data_dir() / rel
        label = name
    elif Path(name).suffix == "" and (example_robot_data_dir() / f"{name}_description").is_dir():
        path = example_robot_data_dir() / f"{name}_description" / "urdf" / f"{name}.urdf"
        label = name
    else:
        path = Path(name).expanduser()
        if not path.is_file():
            raise UnknownRobot(
                f"`name_or_path` {name!r} is neither a bundled robot {robot_names()}, nor a known "
                f"example-robot-data arm {sorted(_EXAMPLE_ROBOT_DATA_ARMS)}, nor a URDF file"
            )
        label = path.stem
    if not path.is_file():
        raise UnknownRobot(f"`name_or_path` {name!r}: URDF file {path} does not exist")
    dirs = [Path(d) for d in ([] if package_dirs is None else _as_list(package_dirs))]
    dirs += _example_robot_data_packages(path)
    source = read_urdf(
        path,
        package_dirs=dirs,
        allow_external_meshes=allow_external_meshes,
        max_links=max_links,
        max_joints=max_joints,
        max_file_size=max_file_size,
    )
    model = build_model(source.xml, source.continuous_joints, path)
    keep = tuple(joints) if joints is not None else default_joints
    if keep is not None:
        model = _reduce(model, keep, path)
    refuse_free_joints(model, path)
    if model.nv == 0:
        raise URDFError(
            f"URDF file {path} has no moving joint (all its links are joined by fixed joints): "
            "elastic-pin models arms with at least one revolute, continuous or prismatic joint"
        )
    arm = Arm(
        model,
        tool_frame=tool_frame if tool_frame is not None else default_tool,
        name=label,
        urdf_source=source,
        kept_joints=keep,
    )
    check_body_inertias(arm.model, path)
    return arm


def _as_list(dirs: Sequence[str | os.PathLike[str]] | str | os.PathLike[str]) -> list[Any]:
    return [dirs] if isinstance(dirs, (str, os.PathLike)) else list(dirs)


def _example_robot_data_packages(path: Path) -> list[Path]:
    """example-robot-data's package folder, for its own URDFs.

    Its URDFs name meshes ``package://example-robot-data/robots/...``: the package folder is
    the ``share`` folder above its data directory.
    """
    try:
        data_dir = example_robot_data_dir().resolve()
    except UnknownRobot:  # pragma: no cover - example-robot-data is a dependency
        return []
    return [data_dir.parent.parent] if path.resolve().is_relative_to(data_dir) else []


def _reduce(model: pin.Model, keep: tuple[str, ...], path: Path) -> pin.Model:
    names = list(model.names)
    missing = [j for j in keep if j not in names]
    if missing:
        raise InvalidArgument(f"`joints` {missing} are not joints of {path}; it has {names[1:]}")
    lock = [i for i in range(1, model.njoints) if names[i] not in keep]
    if not lock:
        return model
    return pin.buildReducedModel(model, lock, pin.neutral(model))


class Arm:
    """Rigid multibody arm over one ``pin.Model`` and its own ``pin.Data``.

    All methods take link positions ``q`` of shape ``(n,)`` in [rad] (or [m] for prismatic
    joints) and return fresh arrays that the caller may keep.

    Args:
        model: The Pinocchio model; it is not modified (its armature must be zero, since rotor
            inertia belongs to the motor equation of the elastic-joint model).
        tool_frame: Name of the tool frame; default: the model's last frame.
        name: Label of the arm.
        urdf_path: File the model came from, when it came from one (the viewer draws its
            meshes); read by :func:`~elastic_pin.urdf_source.read_urdf` with
            ``package_dirs``, so its meshes obey the same rules as in :func:`load_arm`.
        package_dirs: Where ``package://`` meshes of ``urdf_path`` are looked for.
        kept_joints: The joints kept when the URDF was reduced to an arm.
        urdf_source: The URDF as already read (instead of ``urdf_path``).
    """

    def __init__(
        self,
        model: pin.Model,
        tool_frame: str | None = None,
        *,
        name: str = "arm",
        urdf_path: Path | str | None = None,
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
        kept_joints: tuple[str, ...] | None = None,
        urdf_source: URDFSource | None = None,
    ) -> None:
        if not isinstance(model, pin.Model):
            raise InvalidArgument(f"`model` must be a pinocchio.Model, got {type(model).__name__}")
        if model.nv == 0:
            raise URDFError(f"`model` {model.name!r} has no moving joint")
        if model.nq != model.nv:
            bad = [
                model.names[i]
                for i in range(1, model.njoints)
                if model.joints[i].nq != model.joints[i].nv
            ]
            raise URDFError(
                f"`model` joints {bad} have more coordinates than velocities (continuous, "
                "spherical, planar or floating joints); elastic-pin needs one angle or length "
                "per joint (load_arm reads a URDF's continuous joints as revolute joints with "
                "infinite limits)"
            )
        if np.any(np.asarray(model.armature) != 0.0):
            raise InvalidArgument(
                "`model.armature` must be zero: rotor inertia belongs to the motor equation "
                f"(motor_inertia), got {np.asarray(model.armature)}"
            )
        if urdf_source is None and urdf_path is not None:
            urdf_source = read_urdf(urdf_path, package_dirs=package_dirs or ())
        self.model = model
        self.data = model.createData()
        self.name = name
        #: The URDF the model came from, as read and checked (``None`` for a bare model).
        self.urdf_source = urdf_source
        self.urdf_path = None if urdf_source is None else urdf_source.path
        self.package_dirs = [] if urdf_source is None else list(urdf_source.package_dirs)
        self.kept_joints = kept_joints
        frame = tool_frame if tool_frame is not None else model.frames[len(model.frames) - 1].name
        if not model.existFrame(frame):
            names = [f.name for f in model.frames]
            raise UnknownFrame(
                f"`tool_frame` {frame!r} is not a frame of {name!r}; frames: {names}"
            )
        self.tool_frame = frame
        self.tool_frame_id = model.getFrameId(frame)
        check_inertia(model, self.data, name)

    # -- sizes ---------------------------------------------------------------------------
    @property
    def nv(self) -> int:
        """Number of joints n."""
        return int(self.model.nv)

    @property
    def joint_names(self) -> list[str]:
        """Names of the n joints, in coordinate order."""
        return list(self.model.names)[1:]

    @property
    def lower_limits(self) -> FloatArray:
        """Lower position limits, shape ``(n,)`` (−∞ for a continuous joint)."""
        return np.array(self.model.lowerPositionLimit, dtype=float)

    @property
    def upper_limits(self) -> FloatArray:
        """Upper position limits, shape ``(n,)`` (+∞ for a continuous joint)."""
        return np.array(self.model.upperPositionLimit, dtype=float)

    def _q(self, q: ArrayLike, name: str = "q") -> FloatArray:
        return as_vector(name, q, self.nv)

    # -- dynamics terms (Zollo eq. 1) -------------------------------------------------------
    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Link inertia matrix M(q) in [kg·m²], shape ``(n, n)``, symmetric positive definite."""
        M = pin.crba(self.model, self.data, self._q(q))
        return np.array(M, dtype=float)

    def coriolis_matrix(self, q: ArrayLike, dq: ArrayLike) -> FloatArray:
        """Coriolis matrix S(q, q̇) in Christoffel form (Ṁ − 2S skew), shape ``(n, n)``."""
        C = pin.computeCoriolisMatrix(self.model, self.data, self._q(q), self._q(dq, "dq"))
        return np.array(C, dtype=float)

    def coriolis(self, q: ArrayLike, dq: ArrayLike) -> FloatArray:
        """Centrifugal and Coriolis torques S(q, q̇) q̇ in [N·m], shape ``(n,)``."""
        q = self._q(q)
        dq = self._q(dq, "dq")
        c = pin.nonLinearEffects(self.model, self.data, q, dq)
        return np.array(c, dtype=float) - self.gravity(q)

    def gravity(self, q: ArrayLike) -> FloatArray:
        """Gravity torques g(q) = (∂U_g/∂q)ᵀ in [N·m], shape ``(n,)``."""
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, self._q(q)))

    def gravity_jacobian(self, q: ArrayLike) -> FloatArray:
        """∂g/∂q = ∂²U_g/∂q² in [N·m/rad], shape ``(n, n)`` (Zollo property P3)."""
        dg = pin.computeGeneralizedGravityDerivatives(self.model, self.data, self._q(q))
        return np.array(dg, dtype=float)

    def potential_energy(self, q: ArrayLike) -> float:
        """Gravity potential U_g(q) in [J], zero at the height of the base frame."""
        return float(pin.computePotentialEnergy(self.model, self.data, self._q(q)))

    def kinetic_energy(self, q: ArrayLike, dq: ArrayLike) -> float:
        """Link kinetic energy ½ q̇ᵀ M(q) q̇ in [J]."""
        return float(
            pin.computeKineticEnergy(self.model, self.data, self._q(q), self._q(dq, "dq"))
        )

    def forward_dynamics(self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Link accelerations M⁻¹(τ − S q̇ − g) in [rad/s²] (articulated-body algorithm)."""
        return np.array(
            pin.aba(
                self.model,
                self.data,
                self._q(q),
                self._q(dq, "dq"),
                self._q(tau, "tau"),
                pin.Convention.WORLD,
            )
        )

    def inverse_dynamics(self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike) -> FloatArray:
        """Joint torques M q̈ + S q̇ + g in [N·m] (recursive Newton-Euler)."""
        return np.array(
            pin.rnea(self.model, self.data, self._q(q), self._q(dq, "dq"), self._q(ddq, "ddq"))
        )

    # -- kinematics (Zollo eq. 5) ----------------------------------------------------------
    def tool_placement(self, q: ArrayLike) -> pin.SE3:
        """Placement of the tool frame in the world frame."""
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return pin.SE3(self.data.oMf[self.tool_frame_id])

    def tool_pose(self, q: ArrayLike) -> FloatArray:
        """Tool pose ``[x, y, z, roll, pitch, yaw]`` in [m] and [rad], shape ``(6,)``.

        The angles are Pinocchio's roll-pitch-yaw: R = R_z(yaw) R_y(pitch) R_x(roll).
        """
        oMf = self.tool_placement(q)
        return np.concatenate((oMf.translation, pin.rpy.matrixToRpy(oMf.rotation)))

    def geometric_jacobian(self, q: ArrayLike) -> FloatArray:
        """Tool Jacobian ``[v; ω]`` in world-aligned axes at the tool origin, shape ``(6, n)``."""
        J = pin.computeFrameJacobian(
            self.model, self.data, self._q(q), self.tool_frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        # Pinocchio returns a (6,) vector for a one-joint arm; keep the documented shape.
        return np.array(J, dtype=float).reshape(6, self.nv)

    def analytic_jacobian(self, q: ArrayLike) -> FloatArray:
        """Analytic Jacobian ∂x/∂q of the pose 6-vector (position, RPY), shape ``(6, n)``.

        Raises:
            InvalidArgument: At pitch = ±π/2, where roll-pitch-yaw angles are singular.
        """
        return self.tool_kinematics(q).analytic_jacobian

    def tool_kinematics(self, q: ArrayLike) -> ToolKinematics:
        """Pose, analytic and geometric Jacobians with one forward-kinematics pass."""
        q = self._q(q)
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacement(model, data, self.tool_frame_id)
        oMf = data.oMf[self.tool_frame_id]
        Jg = np.array(
            pin.getFrameJacobian(model, data, self.tool_frame_id, pin.LOCAL_WORLD_ALIGNED)
        ).reshape(6, self.nv)
        R = np.array(oMf.rotation)
        rpy = pin.rpy.matrixToRpy(R)
        if abs(np.cos(rpy[1])) < _RPY_SINGULAR_COS:
            raise InvalidArgument(
                f"`q` {q} puts the tool at pitch {rpy[1]:.6f} rad, where roll-pitch-yaw angles "
                "are singular (pitch = ±π/2)"
            )
        # ω = E(rpy) d(rpy)/dt with ω in world axes, so d(rpy)/dt = E⁻¹ ω.
        Ja = np.vstack((Jg[:3], rpy_rate_map(rpy) @ Jg[3:]))
        pose = np.concatenate((np.array(oMf.translation), rpy))
        return ToolKinematics(pose=pose, analytic_jacobian=Ja, geometric_jacobian=Jg, rotation=R)

    def random_configuration(self, rng: np.random.Generator | None = None) -> FloatArray:
        """A configuration drawn uniformly within the joint limits clipped to ±π.

        The clip keeps continuous joints (infinite limits) at one turn.
        """
        rng = np.random.default_rng() if rng is None else rng
        lo = np.maximum(self.lower_limits, -np.pi)
        hi = np.minimum(self.upper_limits, np.pi)
        return rng.uniform(lo, hi)

    def __repr__(self) -> str:
        return f"Arm({self.name!r}, n={self.nv}, tool_frame={self.tool_frame!r})"
