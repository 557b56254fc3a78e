"""Actuated robot models: the rigid arm plus motors and transmissions (DESIGN.md layer 2)."""

from .antagonistic import (
    AntagonisticRobot,
    AntagonisticState,
    Deflections,
    JointTorqueDerivatives,
    MotorLoads,
    MotorPositions,
    StiffnessDerivatives,
    StiffnessRange,
)
from .base import AbaDerivatives, ActuatedRobot, Linearization, Measurement, StateLayout
from .elastic_joint import ElasticJointRobot, ElasticJointState
from .friction import Friction
from .kinds import BatchDerivative, ModelKind, robot_kinds
from .variants import robot_variants

__all__ = [
    "AbaDerivatives",
    "ActuatedRobot",
    "AntagonisticRobot",
    "AntagonisticState",
    "BatchDerivative",
    "Deflections",
    "ElasticJointRobot",
    "ElasticJointState",
    "Friction",
    "JointTorqueDerivatives",
    "Linearization",
    "Measurement",
    "ModelKind",
    "MotorLoads",
    "MotorPositions",
    "StateLayout",
    "StiffnessDerivatives",
    "StiffnessRange",
    "robot_kinds",
    "robot_variants",
]
