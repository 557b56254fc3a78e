"""Actuated robot models: the rigid arm plus motors and transmissions (DESIGN.md layer 2)."""

from .base import ActuatedRobot, Linearization, Measurement
from .elastic_joint import ElasticJointRobot, ElasticJointState

__all__ = [
    "ActuatedRobot",
    "ElasticJointRobot",
    "ElasticJointState",
    "Linearization",
    "Measurement",
]
