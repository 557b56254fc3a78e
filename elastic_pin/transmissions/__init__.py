"""Transmission elements: force–deflection laws of the elastic elements of antagonistic joints.

An element maps the deflection ε [m] of an elastic transmission to its force F(ε) [N] (Palli et
al. 2007, §V) and gives F with its derivatives up to the third in one call
(``element.derivatives(eps, upto=3)``), the potential P(ε) = ∫₀^ε F (``element.potential``),
its open working range (``element.working_range``) and the antagonistic preset (the two
deflections that give a prescribed force difference and stiffness sum). The package is laid
out by concept:

- :mod:`~elastic_pin.transmissions.element`: the contract :class:`TransmissionElement`,
  :class:`WorkingRange`, :class:`ForceKernel` and the shared argument checks;
- :mod:`~elastic_pin.transmissions.laws`: linear, quadratic (eq. 40), exponential (eq. 47) and
  sinh (qbmove-like) laws;
- :mod:`~elastic_pin.transmissions.custom`: :class:`CustomSpring`, a user-defined law;
- :mod:`~elastic_pin.transmissions.jointwise`: different laws on different joints,
  :func:`combine_elements`;
- :mod:`~elastic_pin.transmissions.presets`: the antagonistic pair solver (closed forms'
  range check, safeguarded Newton) and :class:`PairSolution`;
- :mod:`~elastic_pin.transmissions.spec`: :func:`element_from_spec` for parameter files.
"""

from .custom import CustomSpring
from .element import ForceKernel, TransmissionElement, WorkingRange
from .jointwise import JointwiseElement, combine_elements
from .laws import ExponentialSpring, LinearSpring, QuadraticSpring, SinhSpring
from .presets import PairSolution
from .spec import element_from_spec

__all__ = [
    "CustomSpring",
    "ExponentialSpring",
    "ForceKernel",
    "JointwiseElement",
    "LinearSpring",
    "PairSolution",
    "QuadraticSpring",
    "SinhSpring",
    "TransmissionElement",
    "WorkingRange",
    "combine_elements",
    "element_from_spec",
]
