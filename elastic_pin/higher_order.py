"""Former location of the higher-order dynamics, kept as a thin shim for one release.

The general jerk/snap Newton-Euler pass on the rigid arm moved to
:mod:`elastic_pin.models.higher_order` (:class:`HigherOrderDynamics`,
:class:`InverseDynamicsDerivatives`, :class:`ForwardDynamicsDerivatives`), and the antagonistic
robot's Lie derivatives and decoupling matrix (Palli eqs. 14-22) to
:mod:`elastic_pin.models.output_dynamics` (:class:`AntagonisticOutputDynamics`,
:class:`LieDerivatives`, :class:`OutputDerivatives`, :class:`DecouplingDeterminants`,
:func:`lie_derivatives`, :func:`decoupling_matrix`). This module re-exports those names (the
same objects); import them from their new modules instead.
"""

from .models.higher_order import (
    ForwardDynamicsDerivatives,
    HigherOrderDynamics,
    InverseDynamicsDerivatives,
)
from .models.output_dynamics import (
    AntagonisticOutputDynamics,
    DecouplingDeterminants,
    LieDerivatives,
    OutputDerivatives,
    decoupling_matrix,
    lie_derivatives,
)

__all__ = [
    "AntagonisticOutputDynamics",
    "DecouplingDeterminants",
    "ForwardDynamicsDerivatives",
    "HigherOrderDynamics",
    "InverseDynamicsDerivatives",
    "LieDerivatives",
    "OutputDerivatives",
    "decoupling_matrix",
    "lie_derivatives",
]
