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
from .base import ActuatedRobot, Linearization, Measurement, StateLayout
from .elastic_joint import ElasticJointRobot, ElasticJointState
from .friction import Friction
from .variants import robot_variants

__all__ = [
    "ActuatedRobot",
    "AntagonisticRobot",
    "AntagonisticState",
    "Deflections",
    "ElasticJointRobot",
    "ElasticJointState",
    "Friction",
    "JointTorqueDerivatives",
    "Linearization",
    "Measurement",
    "MotorLoads",
    "MotorPositions",
    "StateLayout",
    "StiffnessDerivatives",
    "StiffnessRange",
    "robot_variants",
]
