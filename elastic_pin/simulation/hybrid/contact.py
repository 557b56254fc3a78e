"""The environment's push on the tool during a simulation (Zollo eq. 40).

An :class:`~elastic_pin.environment.Environment` gives a force on the tool from its position
and velocity; the simulator turns it into joint torques J_p(q)ᵀf through the translational part
of the tool's geometric Jacobian, skipping the Jacobian when no environment is in contact, and
records the force at every sample like a load cell.

Away from the environments most nodes need no kinematics at all. For an arm of revolute joints,
∂p/∂q_i = ω_i × (p − o_i) has norm at most ‖p − o_i‖, and that distance from joint i to the tool
is at most the sum of the lengths of the fixed placements after it, R_i
(:func:`tool_speed_bounds`), in every configuration; so ‖p(q) − p(q')‖ ≤ Σ R_i ‖q_i − q'_i‖
along the segment from q' to q. A node q for which that bound is below the clearance c at a
configuration q' out of contact (:meth:`~elastic_pin.environment.Environment.clearance`) is
out of contact too: it is skipped (:class:`ContactTorque`, and :class:`ClearanceScreen` for a
batch). The test keeps a margin of 1e-9 m, far above the rounding of the kinematics, so a
skipped node is one the full test would find out of contact, and the results are the same.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..._validation import FloatArray
from ...arm import Arm
from ...environment import Environment
from ...models.base import ActuatedRobot

__all__ = [
    "ClearanceScreen",
    "ContactTorque",
    "contact_force",
    "external_torque_function",
    "tool_speed_bounds",
]

#: Margin of the clearance test in [m] (the kinematics' rounding is about 1e-15 m).
CLEARANCE_MARGIN = 1e-9
_REVOLUTE = frozenset(
    {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
)


def tool_speed_bounds(arm: Arm) -> FloatArray | None:
    """R with ‖∂p/∂q_i‖ ≤ R_i in [m/rad] in every configuration, p the tool origin; shape
    ``(n,)``. ``None`` unless every joint is revolute with one coordinate.

    R_i is the sum of the lengths of the placements from joint i to the tool frame: the distance
    from joint i's axis to the tool is at most the distance from its origin, which a chain of
    rotations and those translations cannot make longer.
    """
    model = arm.model
    joints = model.joints
    if any(joints[j].shortname() not in _REVOLUTE for j in range(1, model.njoints)):
        return None
    frame = model.frames[arm.tool_frame_id]
    chain = [j for j in model.supports[frame.parentJoint] if j > 0]
    lengths = [float(np.linalg.norm(model.jointPlacements[j].translation)) for j in chain]
    tail = float(np.linalg.norm(frame.placement.translation))
    R = np.zeros(arm.nv)
    for k, j in enumerate(chain):  # joint j's origin to the tool: the placements after it
        R[joints[j].idx_v] = sum(lengths[k + 1 :]) + tail
    return R


def _tool_position_velocity(
    robot: ActuatedRobot, x: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    arm = robot.arm
    n = robot.n
    J = pin.computeFrameJacobian(
        arm.model, arm.data, x[:n], arm.tool_frame_id, pin.LOCAL_WORLD_ALIGNED
    ).reshape(6, n)[:3]
    p = arm.data.oMf[arm.tool_frame_id].translation
    return np.array(p), J @ x[n : 2 * n], np.array(J)


def contact_force(robot: ActuatedRobot, envs: list[Environment], x: FloatArray) -> FloatArray:
    """Total force of the environments on the tool at state ``x`` in [N], shape ``(3,)``."""
    p, v, _ = _tool_position_velocity(robot, x)
    return sum((e.force(p, v) for e in envs), np.zeros(3))


def external_torque_function(
    robot: ActuatedRobot, envs: list[Environment]
) -> ContactTorque | None:
    """``torque(x)``: the joint torques J_p(q)ᵀf of the contact force, ``None`` out of contact;
    or ``None`` when there is no environment."""
    return ContactTorque(robot, envs) if envs else None


class ContactTorque:
    """``torque(x)``: the joint torques J_p(q)ᵀf of the contact force, ``None`` out of contact.

    Out of contact it keeps the configuration of its last kinematics and the clearance there,
    and skips the kinematics of a state whose joints cannot have brought the tool into contact
    since (module docstring); the answers are those of the full test.

    Args:
        robot: The robot.
        envs: The environments (at least one).

    Attributes:
        speed_bounds: R of :func:`tool_speed_bounds`, or ``None`` (no skipping).
    """

    def __init__(self, robot: ActuatedRobot, envs: list[Environment]) -> None:
        self._robot = robot
        self._envs = envs
        self._n = robot.n
        self.speed_bounds = tool_speed_bounds(robot.arm)
        self._bounds = np.zeros(robot.n) if self.speed_bounds is None else self.speed_bounds
        self._q_ref = np.zeros(robot.n)
        self._clear = 0.0  # no reference yet

    def clearance(self, q: FloatArray) -> float:
        """The clearance of the tool at link positions ``q`` minus the margin, in [m]; at most
        0 (never skip) in contact, for an environment that gives none, or without bounds."""
        arm = self._robot.arm
        pin.forwardKinematics(arm.model, arm.data, q)
        p = pin.updateFramePlacement(arm.model, arm.data, arm.tool_frame_id).translation
        if self.speed_bounds is None:
            return 0.0
        return min(e.clearance(p) for e in self._envs) - CLEARANCE_MARGIN

    def __call__(self, x: FloatArray) -> FloatArray | None:
        """J_p(q)ᵀf in [N·m], ``(n,)``, at the state ``x``, or ``None`` out of contact."""
        q = x[: self._n]
        if self._clear > 0.0 and float(self._bounds @ np.abs(q - self._q_ref)) < self._clear:
            return None
        arm = self._robot.arm
        pin.forwardKinematics(arm.model, arm.data, q)
        p = pin.updateFramePlacement(arm.model, arm.data, arm.tool_frame_id).translation
        if not any(e.in_contact(p) for e in self._envs):
            if self.speed_bounds is not None:
                self._clear = min(e.clearance(p) for e in self._envs) - CLEARANCE_MARGIN
                self._q_ref[:] = q
            return None
        self._clear = 0.0
        p, v, J = _tool_position_velocity(self._robot, x)
        f = sum((e.force(p, v) for e in self._envs), np.zeros(3))
        return J.T @ f

    def touches(self, q_nodes: FloatArray, v_nodes: FloatArray) -> bool:
        """Whether the tool touches an environment at any of the nodes, taken in order.

        Args:
            q_nodes: Link positions, ``(..., n)``.
            v_nodes: Link velocities, the same shape.
        """
        n = self._n
        node = np.zeros(2 * n)
        for q, v in zip(q_nodes.reshape(-1, n), v_nodes.reshape(-1, n), strict=True):
            node[:n] = q
            node[n:] = v
            if self(node) is not None:
                return True
        return False


class ClearanceScreen:
    """The members of a batch that may touch an environment in a period, in one expression.

    Per member it keeps a configuration out of contact and the clearance there (0 until the
    first one) and tests all members' nodes against them at once, as :class:`ContactTorque`
    does for one run; the others need no kinematics.

    Args:
        externals: Each member's contact torque (``None``: no environment).
        n: Joints.
    """

    def __init__(self, externals: list[ContactTorque | None], n: int) -> None:
        self._q_ref = np.zeros((len(externals), n))
        self._clear = np.zeros(len(externals))
        self._bounds = np.array(
            [
                np.zeros(n) if e is None or e.speed_bounds is None else e.speed_bounds
                for e in externals
            ]
        )

    def near(self, q_nodes: FloatArray, valid: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Positions j in ``idx`` of the members whose nodes may touch an environment.

        Args:
            q_nodes: Link positions of the nodes, ``(S, stages, members, n)``, member j of
                ``idx`` in column j.
            valid: Which of the S steps each member takes, ``(S, members)``.
            idx: The members, indices into ``externals``.
        """
        moved = np.abs(q_nodes - self._q_ref[idx])
        reach = (moved * self._bounds[idx]).sum(axis=3)  # (S, stages, members)
        reach = np.where(valid[:, None, :], reach, 0.0).max(axis=(0, 1))
        return np.flatnonzero(~(reach < self._clear[idx]))  # NaN nodes count as near

    def update(self, i: int, q: FloatArray, external: ContactTorque) -> None:
        """Member ``i``'s new reference: link positions ``q`` out of contact."""
        self._clear[i] = external.clearance(q)
        self._q_ref[i] = q
