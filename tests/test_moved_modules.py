"""Modules that moved keep their old import paths for one release, as the same objects.

``elastic_pin.transmissions`` became a package (element, laws, custom, jointwise, presets,
spec) and ``elastic_pin.higher_order`` split into ``elastic_pin.models.higher_order`` and
``elastic_pin.models.output_dynamics`` (whose result tuples are in
``elastic_pin.models.output_results``); the old paths re-export every name they had.
"""

from __future__ import annotations

import importlib

import pytest

import elastic_pin as ep

# Every name of the former modules' __all__ and where it lives now.
FORMER_TRANSMISSIONS = {
    "CustomSpring": "elastic_pin.transmissions.custom",
    "ExponentialSpring": "elastic_pin.transmissions.laws",
    "LinearSpring": "elastic_pin.transmissions.laws",
    "PairSolution": "elastic_pin.transmissions.presets",
    "QuadraticSpring": "elastic_pin.transmissions.laws",
    "SinhSpring": "elastic_pin.transmissions.laws",
    "TransmissionElement": "elastic_pin.transmissions.element",
    "WorkingRange": "elastic_pin.transmissions.element",
    "combine_elements": "elastic_pin.transmissions.jointwise",
    "element_from_spec": "elastic_pin.transmissions.spec",
}
FORMER_HIGHER_ORDER = {
    "AntagonisticOutputDynamics": "elastic_pin.models.output_dynamics",
    "DecouplingDeterminants": "elastic_pin.models.output_results",
    "ForwardDynamicsDerivatives": "elastic_pin.models.higher_order",
    "HigherOrderDynamics": "elastic_pin.models.higher_order",
    "InverseDynamicsDerivatives": "elastic_pin.models.higher_order",
    "LieDerivatives": "elastic_pin.models.output_results",
    "OutputDerivatives": "elastic_pin.models.output_results",
    "decoupling_matrix": "elastic_pin.models.output_dynamics",
    "lie_derivatives": "elastic_pin.models.output_dynamics",
}


@pytest.mark.parametrize(
    ("old_module", "names"),
    [
        ("elastic_pin.transmissions", FORMER_TRANSMISSIONS),
        ("elastic_pin.higher_order", FORMER_HIGHER_ORDER),
    ],
)
def test_old_import_paths_give_the_same_objects(old_module, names) -> None:
    old = importlib.import_module(old_module)
    assert set(names) <= set(old.__all__)
    for name, new_module in names.items():
        obj = getattr(old, name)
        assert obj is getattr(importlib.import_module(new_module), name), name
        assert obj.__module__ == new_module, name
    assert "moved" in (importlib.import_module("elastic_pin.higher_order").__doc__ or "")


def test_top_level_transmission_names_are_the_package_objects() -> None:
    from elastic_pin import transmissions

    for name in (
        "CustomSpring",
        "ExponentialSpring",
        "LinearSpring",
        "QuadraticSpring",
        "SinhSpring",
        "TransmissionElement",
        "WorkingRange",
    ):
        assert getattr(ep, name) is getattr(transmissions, name), name
    assert transmissions.__file__ is not None and transmissions.__file__.endswith("__init__.py")
