"""The demos: short scripts that show the library's API, run by ``elastic-pin demo NAME``.

Installed as ``elastic_pin.demos``. Each demo is a module of this package with

- ``run(out_dir: Path, duration: float | None = None, viewer: bool = False) -> list[Path]``:
  simulate headless, write the PNG figures and an HTML replay to ``out_dir``, return their
  paths; with ``viewer`` also serve the replay in a live Meshcat viewer;
- ``simulate(duration=None)`` and ``write_outputs(result, out_dir)``, the two halves of ``run``;
- ``DT`` (its control period [s]) and ``MAX_DURATION`` (the longest ``duration`` it accepts
  [s], from the memory its records take), which ``--duration`` is checked against before
  anything runs;
- ``VIEWER_OPTIONS`` (keyword arguments of :class:`elastic_pin.viz.Viewer`),
  ``SNAPSHOT_TIME`` [s] and ``README_FIGURE`` (a figure's file stem), used by
  ``docs/make_images.py`` for the README pictures;
- optionally ``ROBOTS``, the bundled robots it can run on (a tuple of names, the first the
  default): ``--robot NAME`` picks one and reaches ``run(..., robot=NAME)``; a demo without
  ``ROBOTS`` takes no ``--robot`` (and its ``run`` no ``robot`` keyword);
- optionally ``SWEEP = True``, a demo that runs :func:`elastic_pin.sweep`: ``--client ADDRESS``
  (a Dask scheduler, ``tcp://host:8786``) reaches ``run(..., client=ADDRESS)``; other demos
  take no ``--client``; such a demo may write no replay (``REPLAY = False``);
- a ``__main__`` entry, ``raise SystemExit(script_main(NAME))``, so
  ``python demos/NAME.py [--out DIR] [--duration S] [--viewer] [--robot NAME]`` works too.

The options and the way a demo is run from a command line (:func:`add_run_options`,
:func:`execute`, :func:`check_duration`) and the progress report of a demo's runs
(:class:`Progress`: run count, simulated time, time left) live here too: ``elastic-pin demo
NAME`` (:mod:`elastic_pin.cli`) and each demo script use the same code, and the demos never
import the command line.

Adding a demo is one entry in :data:`DEMOS`.
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, TextIO

from elastic_pin.errors import ElasticPinError, InvalidArgument

__all__ = [
    "DEMOS",
    "Demo",
    "Progress",
    "add_run_options",
    "check_client",
    "check_duration",
    "check_robot",
    "execute",
    "get",
    "names",
    "script_main",
    "single_run",
    "writable_folder",
]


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

    @property
    def robots(self) -> tuple[str, ...]:
        """The robots the demo can run on (its module's ``ROBOTS``, the first the default);
        empty when it takes no ``--robot``."""
        return tuple(getattr(self.load(), "ROBOTS", ()))

    @property
    def sweep(self) -> bool:
        """Whether the demo runs sweeps and takes ``--client`` (its module's ``SWEEP``)."""
        return bool(getattr(self.load(), "SWEEP", False))

    def run(
        self,
        out_dir: Path,
        duration: float | None = None,
        viewer: bool = False,
        robot: str | None = None,
        client: str | None = None,
    ) -> list[Path]:
        """Run the demo (see the module's ``run``); ``robot`` and ``client`` are passed on only
        when given.

        Raises:
            InvalidArgument: ``robot`` is not one of :attr:`robots` (the message lists them), or
                ``client`` is given to a demo that runs no sweep.
        """
        check_robot(self.name, robot)
        check_client(self.name, client)
        extra: dict[str, Any] = {} if robot is None else {"robot": robot}
        if client is not None:
            extra["client"] = client
        paths: list[Path] = self.load().run(
            Path(out_dir), duration=duration, viewer=viewer, **extra
        )
        return paths


#: The registry of the demos, demo name → :class:`Demo`.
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
        Demo(
            "stability_map",
            "stability_map",
            "Zollo et al. 2005 eqs. 6 and 26 on dexter_cable and dexter: steady error and "
            "stability over move length x K_P scale, one parameter sweep per panel",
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


def single_run(
    simulate: Callable[[float | None], Any],
    write_outputs: Callable[[Any, Path], list[Path]],
    viewer_options: dict[str, Any],
) -> Callable[..., list[Path]]:
    """The ``run`` of a demo whose ``simulate`` returns one :class:`~elastic_pin.SimulationResult`:
    simulate, write the outputs, and with ``viewer=True`` serve the replay live."""

    def run(out_dir: Path, duration: float | None = None, viewer: bool = False) -> list[Path]:
        result = simulate(duration)
        paths = write_outputs(result, out_dir)
        if viewer:
            from elastic_pin.viz import Viewer

            Viewer(result.robot, live=True, **viewer_options).play(result)
        return paths

    run.__doc__ = "Simulate, write figures and replay to ``out_dir``; ``viewer`` serves it live."
    return run


# -- progress of a demo's runs -------------------------------------------------------------------
def _clock_text(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 60.0:
        return f"{seconds:.0f} s"
    minutes, rest = divmod(round(seconds), 60)
    return f"{minutes} min {rest:02d} s"


class Progress:
    """Progress of a demo's simulations on stderr: which run of how many, and the time left.

    ``progress = Progress(runs)``, then ``ep.simulate(..., progress=progress.run(label))`` for
    each run. On a terminal each run's line is rewritten in place (at most every 0.2 s); when
    stderr is redirected (a log file, a pipe) each report is a plain line of its own, at every
    quarter of a run. The time left is extrapolated from the wall time spent so far, assuming
    the remaining runs cost what the finished part did per run.

    Args:
        runs: How many simulations the demo runs.
        stream: Where to write (default ``sys.stderr``, read when a report is written).
        clock: Wall clock in [s] (for tests).
    """

    def __init__(
        self,
        runs: int,
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if runs < 1:
            raise InvalidArgument(f"`runs` must be at least 1, got {runs}")
        self.runs = runs
        self.index = 0
        self._stream = stream
        self._clock = clock
        self._start = clock()
        self._open = False  # a terminal line waits for its newline

    @property
    def stream(self) -> TextIO:
        """The stream the reports go to."""
        return self._stream if self._stream is not None else sys.stderr

    def run(self, label: str) -> Callable[[float, float], None]:
        """Start the next run: the ``progress`` callback ``report(t, t_final)`` for simulate."""
        self._close_line()
        if self.index >= self.runs:
            raise InvalidArgument(
                f"`Progress` was made for {self.runs} runs; run {label!r} is one more"
            )
        self.index += 1
        index, start = self.index, self._clock()
        stream = self.stream
        terminal = stream.isatty()
        head = f"[{index:>{len(str(self.runs))}}/{self.runs}] {label}"
        state = {"next": 0.25, "shown": -1.0}

        def report(t: float, t_final: float) -> None:
            now = self._clock()
            done = t >= t_final - 1e-12
            fraction = min(1.0, t / t_final)
            if terminal:
                if not done and now - state["shown"] < 0.2:
                    return
                state["shown"] = now
            elif not done and fraction < state["next"]:
                return
            while state["next"] <= fraction:
                state["next"] += 0.25
            run_left = (now - start) * (1.0 - fraction) / fraction if fraction > 0 else 0.0
            overall = (index - 1 + fraction) / self.runs
            all_left = (now - self._start) * (1.0 - overall) / overall if overall > 0 else 0.0
            line = f"{head}: {t:.3f} / {t_final:.3f} s simulated"
            if done:
                line += f" in {_clock_text(now - start)}"
            else:
                line += f", {_clock_text(run_left)} left"
            if self.runs > 1 and (index < self.runs or not done):
                line += f"; about {_clock_text(all_left)} left in all"
            if terminal:
                print("\r" + line + "\x1b[K", end="\n" if done else "", file=stream, flush=True)
                self._open = not done
            else:
                print(line, file=stream, flush=True)

        if not terminal:
            print(head, file=stream, flush=True)
        return report

    def _close_line(self) -> None:
        if self._open:
            print(file=self.stream, flush=True)
            self._open = False


# -- running a demo from a command line ----------------------------------------------------------
def _duration(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got {text!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return value


def add_run_options(
    parser: argparse.ArgumentParser,
    robots: Sequence[str] | None = None,
    sweep: bool | None = None,
) -> None:
    """Add ``--out``, ``--duration``, ``--viewer``, ``--robot`` and ``--client`` to ``parser``.

    Args:
        parser: The parser to extend.
        robots: The demo's ``ROBOTS`` when it is known (a script): ``--robot`` then offers
            them as choices, and is left out when there are none. ``None`` (the
            ``elastic-pin demo`` command, before the name is parsed) adds a free ``--robot``
            that :func:`check_robot` checks against the demo.
        sweep: Whether the demo runs sweeps (a script): ``--client`` is left out when not.
            ``None`` (the ``elastic-pin demo`` command) adds it, checked by
            :func:`check_client`.
    """
    parser.add_argument(
        "--out", type=Path, default=None, help="output folder (default: ./out/NAME)"
    )
    parser.add_argument(
        "--duration",
        type=_duration,
        default=None,
        metavar="S",
        help="simulated time in seconds (default: the demo's own)",
    )
    parser.add_argument(
        "--viewer",
        action="store_true",
        help="also serve the replay in a live Meshcat viewer (127.0.0.1) until Ctrl-C",
    )
    if robots is None:
        parser.add_argument(
            "--robot",
            default=None,
            metavar="NAME",
            help="bundled robot, for demos that offer a choice (default: the demo's own)",
        )
    elif robots:
        parser.add_argument(
            "--robot",
            default=None,
            choices=list(robots),
            help=f"bundled robot to run on (default: {robots[0]})",
        )
    if sweep is None or sweep:
        parser.add_argument(
            "--client",
            default=None,
            metavar="ADDRESS",
            help="Dask scheduler to run a sweep demo's points on, e.g. tcp://host:8786 "
            "(default: local processes)",
        )


def check_robot(name: str, robot: str | None) -> None:
    """Check a ``--robot`` for demo ``name`` before anything runs.

    Raises:
        InvalidArgument: The demo takes no ``--robot``, or ``robot`` is not one of its
            ``ROBOTS`` (the message names ``--robot``, the value and the choices).
    """
    if robot is None:
        return
    robots = get(name).robots
    if not robots:
        raise InvalidArgument(f"`--robot` {robot!r}: the demo {name} runs on one robot only")
    if robot not in robots:
        raise InvalidArgument(
            f"`--robot` {robot!r} is not a robot of {name}; choose from {list(robots)}"
        )


def check_client(name: str, client: str | None) -> None:
    """Check a ``--client`` for demo ``name`` before anything runs.

    Raises:
        InvalidArgument: The demo runs no sweep (the message names ``--client``).
    """
    if client is not None and not get(name).sweep:
        raise InvalidArgument(f"`--client` {client!r}: the demo {name} runs no sweep")


def check_duration(name: str, duration: float | None) -> None:
    """Check a ``--duration`` for demo ``name`` before anything runs.

    It must be at least one control period ``DT`` of the demo, a whole number of periods (the
    demo does not round it silently), and at most the demo's ``MAX_DURATION``.

    Raises:
        InvalidArgument: It is not (the message names ``--duration``, the value and the bound).
    """
    if duration is None:
        return
    module = get(name).load()
    dt, longest = float(module.DT), float(module.MAX_DURATION)
    periods = round(duration / dt)
    if duration < dt * (1.0 - 1e-9):
        raise InvalidArgument(
            f"`--duration` {duration:g} s is shorter than one control period of {name} ({dt:g} s)"
        )
    if abs(periods * dt - duration) > 1e-9 * max(1.0, duration):
        raise InvalidArgument(
            f"`--duration` {duration:g} s is not a whole number of {name}'s control periods "
            f"({dt:g} s): try {periods * dt:g}"
        )
    if duration > longest:
        raise InvalidArgument(
            f"`--duration` {duration:g} s is longer than {name} runs ({longest:g} s at most, "
            "for the memory its records take)"
        )


def writable_folder(name: str, folder: Path) -> None:
    """Create ``folder`` if needed and check that files can be written in it.

    Raises:
        InvalidArgument: It is a file, or it cannot be created or written (the message names
            ``name`` and the folder).
    """
    if folder.exists() and not folder.is_dir():
        raise InvalidArgument(f"`{name}` {str(folder)!r} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / ".elastic-pin-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise InvalidArgument(f"`{name}` {str(folder)!r} cannot be written: {exc}") from exc


def execute(
    name: str,
    out: Path | None,
    duration: float | None,
    viewer: bool,
    robot: str | None = None,
    client: str | None = None,
) -> int:
    """Run demo ``name``, print the written paths on stdout; with ``viewer`` serve until Ctrl-C.

    ``robot`` (``--robot``) picks one of the demo's ``ROBOTS``; ``None`` is its default.
    ``client`` (``--client``) is the Dask scheduler of a sweep demo; ``None``: local processes.

    Returns:
        The exit status: 0, or 1 after printing an elastic-pin error on stderr.
    """
    try:
        demo = get(name)
        out_dir = out if out is not None else Path("out") / name
        # Both before minutes of simulation, not after.
        check_duration(name, duration)
        check_robot(name, robot)
        check_client(name, client)
        writable_folder("--out", out_dir)
        paths = demo.run(out_dir, duration=duration, viewer=viewer, robot=robot, client=client)
    except ElasticPinError as exc:
        print(f"elastic-pin: error: {exc}", file=sys.stderr)
        return 1
    for path in paths:
        print(path)
    sys.stdout.flush()
    if viewer:
        print("The live viewer is serving (URL above); press Ctrl-C to stop.", file=sys.stderr)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            print(file=sys.stderr)
    return 0


def script_main(name: str, argv: Sequence[str] | None = None) -> int:
    """``python demos/NAME.py [--out DIR] [--duration S] [--viewer] [--robot NAME]
    [--client ADDRESS]``."""
    demo = get(name)
    parser = argparse.ArgumentParser(
        prog=f"{name}.py", description=f"Run the demo {name}: {demo.description}."
    )
    add_run_options(parser, robots=demo.robots, sweep=demo.sweep)
    args = parser.parse_args(argv)
    robot, client = getattr(args, "robot", None), getattr(args, "client", None)
    return execute(name, args.out, args.duration, args.viewer, robot, client)
