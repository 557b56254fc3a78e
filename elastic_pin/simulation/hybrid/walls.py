"""The elastic walls and other environments of the refined pass: their values and forces.

An :class:`~elastic_pin.environment.ElasticWall` is a constraint of the refined pass
(:mod:`~elastic_pin.simulation.hybrid.events`) with its own events: its penetration δ and the
force it would push with, s = K_e δ − D_e ṗ·n, decide when it engages and releases; the other
environments push through their own force law wherever they touch the tool. Both act on the
joints through J_pᵀ of the tool frame.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..._validation import FloatArray
from ...environment import ElasticWall, Environment
from ...models.base import ActuatedRobot

__all__ = ["Walls"]


class Walls:
    """The environments of one run, as the refined pass sees them.

    Args:
        robot: The plant (its arm's tool frame).
        envs: The environments.

    Attributes:
        walls: The elastic walls (constraints with events).
        loose: The other environments (evaluated at every node).
    """

    def __init__(self, robot: ActuatedRobot, envs: list[Environment]) -> None:
        arm = robot.arm
        self.n = robot.n
        self._model, self._data, self._fid = arm.model, arm.data, arm.tool_frame_id
        self.walls = [e for e in envs if isinstance(e, ElasticWall)]
        self.loose = [e for e in envs if not isinstance(e, ElasticWall)]

    def tool(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The tool's position [m], velocity [m/s] and positional Jacobian J_p ``(3, n)``."""
        model, data, fid, n = self._model, self._data, self._fid, self.n
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        Jp = np.array(J).reshape(6, n)[:3]
        return np.array(data.oMf[fid].translation), Jp @ v, Jp

    def values(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """δ and s = K_e δ − D_e ṗ·n of every wall."""
        if not self.walls:
            return np.zeros(0), np.zeros(0)
        p, pv, _ = self.tool(q, v)
        delta = np.array([w.penetration(p) for w in self.walls])
        s = np.array(
            [
                w.stiffness * d - w.damping * float(pv @ w.normal)
                for w, d in zip(self.walls, delta, strict=True)
            ]
        )
        return delta, s

    def torque(
        self, q: FloatArray, v: FloatArray, on: np.ndarray
    ) -> tuple[FloatArray | None, float]:
        """Joint torques J_pᵀf of the walls ``on`` (boolean, one per wall, their force law
        without the clamp) and of the other environments at (q, q̇), and the force's magnitude
        [N]; ``None`` and 0 when nothing pushes."""
        p, pv, Jp = self.tool(q, v)
        f = np.zeros(3)
        for wall, active in zip(self.walls, on, strict=True):
            if active:
                depth = wall.penetration(p)
                f += (wall.stiffness * depth - wall.damping * float(pv @ wall.normal)) * (
                    wall.normal
                )
        for env in self.loose:
            if env.in_contact(p):
                f += env.force(p, pv)
        if not f.any():
            return None, 0.0
        return Jp.T @ f, float(np.linalg.norm(f))
