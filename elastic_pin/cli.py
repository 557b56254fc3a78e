"""The ``elastic-pin`` command: list the demos, run one headless, optionally serve it live.

``elastic-pin list`` prints the registered demos (:mod:`elastic_pin.demos`), one line each.
``elastic-pin demo NAME [--out DIR] [--duration S] [--viewer] [--robot R] [--client A]``
simulates the demo without a display, writes its PNG figures and its self-contained HTML
replay to ``DIR`` (default ``./out/NAME``) and prints their paths, one a line on stdout
(progress goes to stderr); ``--robot`` picks one of the robots a demo offers (its ``ROBOTS``:
``zollo_dexter`` runs on ``dexter_cable`` or ``dexter``); ``--client tcp://host:8786`` runs a
sweep demo's points (``stability_map``) on a Dask scheduler; with ``--viewer`` it also serves
the replay on a local Meshcat page and keeps serving until Ctrl-C.
``python -m elastic_pin`` is the same command.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from . import __version__, demos

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="elastic-pin",
        description="Demos of elastic-pin: elastic-joint and variable-stiffness robot arms.",
    )
    parser.add_argument("--version", action="version", version=f"elastic-pin {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    commands.add_parser("list", help="list the demos", description="List the demos.")
    demo = commands.add_parser(
        "demo",
        help="run a demo headless and write its figures and HTML replay",
        description=(
            "Run a demo without a display, write its PNG figures and HTML replay, print their "
            "paths."
        ),
    )
    demo.add_argument("name", help="demo name (see `elastic-pin list`)")
    demos.add_run_options(demo)
    return parser


def _list() -> int:
    width = max(len(name) for name in demos.DEMOS)
    for name, demo in demos.DEMOS.items():
        print(f"{name:<{width}}  {demo.description}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    args = _parser().parse_args(argv)
    if args.command == "list":
        return _list()
    return demos.execute(args.name, args.out, args.duration, args.viewer, args.robot, args.client)
