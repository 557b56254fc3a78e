"""The installed package is the only package: no import-path tricks, no second copies."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import elastic_pin as ep
from elastic_pin import control

ROOT = Path(__file__).resolve().parents[1]


def test_the_package_has_one_folder() -> None:
    (folder,) = ep.__path__
    assert Path(folder).name == "elastic_pin"


def test_nothing_outside_the_package_is_importable_as_elastic_pin() -> None:
    for name in ("tests", "benchmarks", "docs", "elastic_pin"):
        assert importlib.util.find_spec(f"elastic_pin.{name}") is None, name


def test_card_folders_are_subpackages() -> None:
    """``control/``, ``demos/`` and ``urdf/`` of the checkout install as subpackages."""
    import elastic_pin.demos
    import elastic_pin.urdf

    for module in (control, elastic_pin.demos, elastic_pin.urdf):
        assert module.__name__.startswith("elastic_pin.")
        assert module.__spec__ is not None and module.__spec__.parent == module.__name__
    assert control.CartesianCompliance.__module__ == "elastic_pin.control.compliance"


def test_import_control_from_the_checkout_does_not_give_the_controllers() -> None:
    # `python -c` puts the current folder first on sys.path, as a user in the checkout has it.
    probe = (
        "try:\n"
        "    import control\n"
        "except ImportError as exc:\n"
        "    print('refused:', exc)\n"
        "else:\n"
        "    print('found', getattr(control, 'CartesianCompliance', None) is not None)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout
    # python-control, where installed, is shadowed by the folder too: the error says so.
    assert out.startswith("refused:") and "from elastic_pin import control" in out, out
