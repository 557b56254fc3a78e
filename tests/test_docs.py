"""Every public name of the installed package has a docstring: the API reference is made of them.

The reference (``python docs/build_api.py``, run by CI) is generated from the docstrings, and
autodoc silently leaves out an undocumented member, so these tests make "every public name
documented" a checked fact: every public module and package has a docstring; every class and
function its ``__all__`` lists (the public classes and functions it defines when it has no
``__all__``) has one, and so has every public method and property those classes define; the
fields of a named tuple or dataclass are described in its ``Attributes`` (or ``Args``) section.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import inspect
import pkgutil
import re
from types import ModuleType

import pytest

# `control/`, `demos/` and `urdf/` of the checkout install as these subpackages (package-dir);
# an editable install maps them through an import hook that pkgutil cannot list, so the walk
# starts from them as well as from the package.
CARD_PACKAGES = ("elastic_pin.control", "elastic_pin.demos", "elastic_pin.urdf")


def _public_modules() -> list[str]:
    """Names of every public module and package of ``elastic_pin`` (none with a ``_`` part)."""
    found: set[str] = set()
    todo = ["elastic_pin", *CARD_PACKAGES]
    while todo:
        name = todo.pop()
        if name in found:
            continue
        found.add(name)
        module = importlib.import_module(name)
        for info in pkgutil.iter_modules(getattr(module, "__path__", []), f"{name}."):
            if not info.name.rpartition(".")[2].startswith("_"):
                todo.append(info.name)
    return sorted(found)


MODULES = _public_modules()


def _generated_doc(cls: type) -> str | None:
    """The docstring Python writes for an undocumented dataclass or named tuple."""
    if dataclasses.is_dataclass(cls):
        return cls.__name__ + str(inspect.signature(cls)).replace(" -> None", "")
    fields = getattr(cls, "_fields", None)
    if issubclass(cls, tuple) and fields is not None:
        return f"{cls.__name__}({', '.join(fields)})"
    return None


def _class_doc(cls: type) -> str:
    doc = (vars(cls).get("__doc__") or "").strip()
    return "" if doc == _generated_doc(cls) else doc


def _function(member: object) -> object | None:
    """The function behind a method, static or class method or property; None otherwise."""
    if isinstance(member, (staticmethod, classmethod)):
        return member.__func__
    if isinstance(member, property):
        return member.fget
    if isinstance(member, functools.cached_property):
        return member.func
    if inspect.isfunction(member):
        return member
    return None


def _member_doc(cls: type, name: str) -> str:
    """The docstring the reference shows for ``cls.name``: its own, else (an override) the one
    of the base class it overrides, as autodoc inherits it."""
    for klass in cls.__mro__:
        function = _function(vars(klass).get(name))
        if function is not None and (function.__doc__ or "").strip():
            return function.__doc__
    return ""


def _fields(cls: type) -> list[str]:
    """The public fields of a dataclass or named tuple (none for other classes)."""
    if dataclasses.is_dataclass(cls):
        names = [field.name for field in dataclasses.fields(cls)]
    elif issubclass(cls, tuple):
        names = list(getattr(cls, "_fields", ()))
    else:
        names = []
    return [name for name in names if not name.startswith("_")]


def _described_fields(doc: str) -> set[str]:
    """The names the Google-style ``Attributes:`` and ``Args:`` sections of ``doc`` describe
    (a dataclass or named tuple takes its fields as constructor arguments)."""
    names, inside = set(), False
    for line in inspect.cleandoc(doc).splitlines():
        if line.strip() in ("Attributes:", "Args:"):
            inside = True
        elif inside and line and not line.startswith(" "):
            inside = False
        elif inside and (entry := re.match(r" +(\w+)(?: \(.*?\))?:", line)):
            names.add(entry.group(1))
    return names


def _public_api(module: ModuleType) -> dict[str, object]:
    """The module's public classes and functions of elastic-pin: those ``__all__`` lists, or
    without ``__all__`` the public ones it defines."""
    if hasattr(module, "__all__"):
        names = list(module.__all__)
    else:
        names = [
            name
            for name, value in vars(module).items()
            if not name.startswith("_") and getattr(value, "__module__", None) == module.__name__
        ]
    api = {}
    for name in names:
        value = getattr(module, name)
        home = getattr(value, "__module__", None) or ""
        ours = home == "elastic_pin" or home.startswith("elastic_pin.")
        if ours and (inspect.isclass(value) or inspect.isfunction(value)):
            api[name] = value
    return api


def test_the_walk_reaches_every_layer() -> None:
    for name in (
        "elastic_pin",
        "elastic_pin.models.base",
        "elastic_pin.transmissions.laws",
        "elastic_pin.simulation.simulator",
        "elastic_pin.analysis",
        "elastic_pin.viz.viewer",
        "elastic_pin.plots",
        "elastic_pin.cli",
        "elastic_pin.viewer",
        "elastic_pin.higher_order",
        "elastic_pin.control.compliance",
        "elastic_pin.demos.zollo_dexter",
        "elastic_pin.urdf",
    ):
        assert name in MODULES, name
    assert not [name for name in MODULES if "._" in name]


@pytest.mark.parametrize("name", MODULES)
def test_module_has_a_docstring(name: str) -> None:
    assert (importlib.import_module(name).__doc__ or "").strip(), f"{name} has no docstring"


@pytest.mark.parametrize("name", MODULES)
def test_public_names_have_docstrings(name: str) -> None:
    missing = []
    for public, value in _public_api(importlib.import_module(name)).items():
        if inspect.isclass(value):
            doc = _class_doc(value)
            if not doc:
                missing.append(public)
            described = _described_fields(doc)
            missing += [f"{public}.{field}" for field in _fields(value) if field not in described]
            for member_name, member in vars(value).items():
                if member_name.startswith("_") or _function(member) is None:
                    continue
                if not _member_doc(value, member_name).strip():
                    missing.append(f"{public}.{member_name}")
        elif not (value.__doc__ or "").strip():
            missing.append(public)
    assert not missing, f"{name}: undocumented {', '.join(missing)}"
