"""Build the API reference from the installed package's docstrings, offline, and check it.

``python docs/build_api.py [--out DIR]`` runs Sphinx (``docs/api``) in nitpicky mode with
warnings as errors: a cross-reference to an elastic-pin name that does not exist, a malformed
docstring or a module that fails to import stops the build. Needs the ``docs`` extra
(``pip install -e ".[docs]"``). The HTML goes to ``DIR`` (default ``docs/api/_build``).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=HERE / "api" / "_build")
    args = parser.parse_args(argv)
    from sphinx.cmd.build import build_main

    with tempfile.TemporaryDirectory() as work:
        # Generated stub pages go to a scratch copy of the sources, not into the checkout.
        source = Path(work) / "api"
        shutil.copytree(HERE / "api", source, ignore=shutil.ignore_patterns("_build", "generated"))
        status = build_main(
            ["-b", "html", "-n", "-W", "--keep-going", "-q", str(source), str(args.out)]
        )
    if status == 0:
        print(f"API reference written to {args.out / 'index.html'}")
    return status


if __name__ == "__main__":
    sys.exit(main())
