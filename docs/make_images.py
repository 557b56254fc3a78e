"""Regenerate the README pictures in docs/images/: per demo, a viewer screenshot and one figure.

For each demo of the registry (``elastic_pin.demos.DEMOS``, or the names given) the demo runs
headless with its default duration into a temporary folder; its figure ``README_FIGURE`` is
copied to ``docs/images/<name>_plot.png`` (and any ``README_EXTRA_FIGURES`` to
``docs/images/<name>_<stem>.png``) and its HTML replay, paused at ``SNAPSHOT_TIME``, is
rendered by headless Chromium to ``docs/images/<name>_viewer.png`` (a demo that writes no
replay, such as the sweep ``stability_map``, gets its figure only). Nothing is drawn by hand.

Usage (from the repository root, with elastic-pin installed and Chromium available)::

    python docs/make_images.py                 # every demo
    python docs/make_images.py vsa_stiffness   # some of them
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

from elastic_pin import demos
from elastic_pin.viz import screenshot

IMAGES = Path(__file__).resolve().parent / "images"
#: Size of the viewer screenshots [px].
WIDTH, HEIGHT = 960, 600


def make_images(name: str, out_dir: Path) -> list[Path]:
    """Run demo ``name`` and write its README pictures into ``out_dir``."""
    demo = demos.get(name)
    module = demo.load()
    with tempfile.TemporaryDirectory(prefix=f"elastic-pin-{name}-") as tmp:
        paths = demo.run(Path(tmp))
        figures = [p for p in paths if p.suffix == ".png"]
        pages = [p for p in paths if p.suffix == ".html"]
        if not figures or (not pages and getattr(module, "REPLAY", True)):
            raise SystemExit(f"demo {name!r} wrote no figure or no HTML replay: {paths}")
        wanted = getattr(module, "README_FIGURE", figures[0].stem)
        figure = next((p for p in figures if p.stem == wanted), figures[0])
        out_dir.mkdir(parents=True, exist_ok=True)
        plot = out_dir / f"{name}_plot.png"
        shutil.copyfile(figure, plot)
        # Further figures a demo wants in the README: docs/images/<name>_<stem>.png.
        extra = []
        for stem in getattr(module, "README_EXTRA_FIGURES", ()):
            source = next(p for p in figures if p.stem == stem)
            extra.append(Path(shutil.copyfile(source, out_dir / f"{name}_{stem}.png")))
        if not pages:
            return [plot, *extra]
        shot = screenshot(
            pages[0],
            out_dir / f"{name}_viewer.png",
            width=WIDTH,
            height=HEIGHT,
            at_time=float(getattr(module, "SNAPSHOT_TIME", 0.0)),
        )
    return [shot, plot, *extra]


def main(argv: list[str] | None = None) -> int:
    """Command line: ``make_images.py [NAME ...] [--out DIR]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="demos to do (default: all registered)")
    parser.add_argument("--out", type=Path, default=IMAGES, help=f"folder (default {IMAGES})")
    args = parser.parse_args(argv)
    for name in args.names or demos.names():
        for path in make_images(name, args.out):
            print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
