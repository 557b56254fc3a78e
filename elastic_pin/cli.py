"""The ``elastic-pin`` command: list the demos, run one headless, optionally serve it live.

``elastic-pin list`` prints the registered demos (:mod:`elastic_pin.demos`), one line each.
``elastic-pin demo NAME [--out DIR] [--duration S] [--viewer]`` simulates the demo without a
display, writes its PNG figures and its self-contained HTML replay to ``DIR`` (default
``./out/NAME``) and prints their paths, one a line on stdout (progress goes to stderr); with
``--viewer`` it also serves the replay on a local Meshcat page and keeps serving until Ctrl-C.
``python -m elastic_pin`` is the same command.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from . import __version__
from .errors import ElasticPinError

__all__ = ["main"]


def _duration(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got {text!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return value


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
    demo.add_argument("--out", type=Path, default=None, help="output folder (default: ./out/NAME)")
    demo.add_argument(
        "--duration",
        type=_duration,
        default=None,
        metavar="S",
        help="simulated time in seconds (default: the demo's own)",
    )
    demo.add_argument(
        "--viewer",
        action="store_true",
        help="also serve the replay in a live Meshcat viewer (127.0.0.1) until Ctrl-C",
    )
    return parser


def _list() -> int:
    from .demos import DEMOS

    width = max(len(name) for name in DEMOS)
    for name, demo in DEMOS.items():
        print(f"{name:<{width}}  {demo.description}")
    return 0


def _demo(name: str, out: Path | None, duration: float | None, viewer: bool) -> int:
    from .demos import get

    demo = get(name)
    out_dir = out if out is not None else Path("out") / name
    paths = demo.run(out_dir, duration=duration, viewer=viewer)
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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "list":
            return _list()
        return _demo(args.name, args.out, args.duration, args.viewer)
    except ElasticPinError as exc:
        print(f"elastic-pin: error: {exc}", file=sys.stderr)
        return 1
