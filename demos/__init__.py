"""The demos: short scripts that show the library's API, run by ``elastic-pin demo NAME``.

Installed as ``elastic_pin.demos``. Each demo is a module of this package with

- ``run(out_dir: Path, duration: float | None = None, viewer: bool = False) -> list[Path]``:
  simulate headless, write the PNG figures and an HTML replay to ``out_dir``, return their
  paths; with ``viewer`` also serve the replay in a live Meshcat viewer;
- ``simulate(duration=None)`` and ``write_outputs(result, out_dir)``, the two halves of ``run``;
- ``VIEWER_OPTIONS`` (keyword arguments of :class:`elastic_pin.viewer.Viewer`),
  ``SNAPSHOT_TIME`` [s] and ``README_FIGURE`` (a figure's file stem), used by
  ``docs/make_images.py`` for the README pictures;
- a ``__main__`` entry, so ``python demos/NAME.py [--out DIR] [--duration S] [--viewer]``
  works too.

Adding a demo is one entry in :data:`DEMOS`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from elastic_pin.errors import InvalidArgument

__all__ = ["DEMOS", "Demo", "get", "names"]


@dataclass(frozen=True)
class Demo:
    """One registered demo.

    Attributes:
        name: The name given to ``elastic-pin demo``.
        module: Module name inside ``elastic_pin.demos``.
        description: One line on what it shows.
    """

    name: str
    module: str
    description: str

    def load(self) -> ModuleType:
        """Import the demo's module."""
        return importlib.import_module(f"{__name__}.{self.module}")

    def run(
        self, out_dir: Path, duration: float | None = None, viewer: bool = False
    ) -> list[Path]:
        """Run the demo (see the module's ``run``)."""
        paths: list[Path] = self.load().run(Path(out_dir), duration=duration, viewer=viewer)
        return paths


#: The registry: demo name → :class:`Demo`.
DEMOS: dict[str, Demo] = {
    demo.name: demo
    for demo in (
        Demo(
            "passive_two_link",
            "passive_two_link",
            "passive elastic two-link arm released under gravity: links swing, motors follow "
            "through the springs",
        ),
        Demo(
            "vsa_stiffness",
            "vsa_stiffness",
            "antagonistic two-link VSA holds a pose while its joint stiffness is changed "
            "(motor PD around the static presets)",
        ),
        Demo(
            "palli_two_link",
            "palli_two_link",
            "Palli et al. 2007 Figs. 3-4: feedback linearization of the two-link VSA, joint "
            "steps, sinusoid and coordinated move with a sinusoidal stiffness, velocities from "
            "state-variable filters",
        ),
        Demo(
            "zollo_dexter",
            "zollo_dexter",
            "Zollo et al. 2005 section 5 on Dexter: compliance control with on-line vs constant "
            "gravity compensation, lower gains, a wall impact, and a stability scan",
        ),
    )
}


def names() -> list[str]:
    """Names of the registered demos, in registry order."""
    return list(DEMOS)


def get(name: str) -> Demo:
    """The registered demo ``name``.

    Raises:
        InvalidArgument: No demo has that name (the message lists them).
    """
    try:
        return DEMOS[name]
    except KeyError:
        raise InvalidArgument(f"`name` {name!r} is not a demo; choose from {names()}") from None
