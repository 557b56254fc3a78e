"""The screenshot tool: exported pages rendered by headless Chromium, with no network.

:func:`screenshot` renders an HTML page, typically a replay written by
:func:`~elastic_pin.viz.viewer.export_html`, to a PNG file; with ``at_time`` it first writes a
copy of the page whose replay is paused at that time (:func:`paused_copy`). The browser comes
from :func:`find_chromium` and runs with the command line of :func:`chromium_command`: a
software renderer, a throw-away profile, and a resolver that maps every host name to nothing,
so a page that needs the network fails instead of fetching. This module needs no meshcat (it
is named after the browser so that ``elastic_pin.viz.screenshot`` stays the function).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..errors import ElasticPinError, InvalidArgument

__all__ = ["chromium_command", "find_chromium", "paused_copy", "screenshot"]


def find_chromium() -> str | None:
    """Path of a Chromium (or Chrome) executable: ``$ELASTIC_PIN_CHROMIUM``, then the PATH."""
    env = os.environ.get("ELASTIC_PIN_CHROMIUM")
    if env:
        return env if os.access(env, os.X_OK) else None
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    return None


def chromium_command(
    chromium: str, user_data_dir: str, *, width: int, height: int, time_budget_ms: int
) -> list[str]:
    """The headless Chromium command line used by :func:`screenshot` (without the action)."""
    return [
        chromium,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        "--use-angle=swiftshader",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-dev-shm-usage",
        "--no-first-run",
        "--hide-scrollbars",
        "--mute-audio",
        # The page must not need the network; make sure it gets none.
        "--host-resolver-rules=MAP * ~NOTFOUND",
        f"--user-data-dir={user_data_dir}",
        f"--window-size={width},{height}",
        f"--virtual-time-budget={time_budget_ms}",
    ]


def screenshot(
    html_path: str | os.PathLike[str],
    png_path: str | os.PathLike[str],
    *,
    width: int = 1280,
    height: int = 720,
    time_budget_ms: int = 3000,
    chromium: str | None = None,
    timeout: float = 120.0,
    at_time: float | None = None,
) -> Path:
    """Render an HTML page (e.g. a replay from ``export_html``) to PNG with headless Chromium.

    Args:
        html_path: The page.
        png_path: The PNG to write.
        width: Window width in pixels.
        height: Window height in pixels.
        time_budget_ms: Virtual time the page runs before the shot in [ms].
        chromium: Browser executable; default :func:`find_chromium`.
        timeout: Wall-clock limit of the browser run in [s].
        at_time: Pause the page's replay at this replay time in [s] (the simulation time for
            a replay at normal speed starting at 0) before the shot; default: as the page is.

    Returns:
        The PNG written (an absolute path).

    Raises:
        ElasticPinError: No browser, or it failed to write the screenshot.
        InvalidArgument: ``html_path`` is not a file (or, with ``at_time``, not a page).
    """
    exe = chromium or find_chromium()
    if exe is None:
        raise ElasticPinError(
            "no Chromium found: install it (Debian: apt-get install chromium) or set "
            "$ELASTIC_PIN_CHROMIUM"
        )
    page = Path(html_path).resolve()
    if not page.is_file():
        raise InvalidArgument(f"`html_path` {str(html_path)!r} is not a file")
    out = Path(png_path).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.exists():
        out.unlink()
    with tempfile.TemporaryDirectory(prefix="elastic-pin-chromium-") as profile:
        if at_time is not None:
            page = paused_copy(page, float(at_time), Path(profile))
        cmd = chromium_command(
            exe, profile, width=width, height=height, time_budget_ms=time_budget_ms
        )
        cmd += [f"--screenshot={out}", page.as_uri()]
        try:
            proc = subprocess.run(
                cmd, capture_output=True, text=True, timeout=timeout, check=False
            )
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise ElasticPinError(f"Chromium {exe} failed to render {page}: {exc}") from exc
    if not out.is_file() or out.stat().st_size == 0:
        tail = "\n".join(proc.stderr.strip().splitlines()[-5:])
        raise ElasticPinError(
            f"Chromium {exe} wrote no screenshot of {page} (exit {proc.returncode}): {tail}"
        )
    return out


def paused_copy(page: Path, at_time: float, folder: Path) -> Path:
    """A copy of ``page`` in ``folder`` whose meshcat replay stops at ``at_time`` [s] once loaded.

    Raises:
        InvalidArgument: ``page`` has no ``</body>`` to put the pause before.
    """
    html = page.read_text(encoding="utf-8")
    pause = (
        "<script>(function () { var a = viewer.animator;"
        " if (a && a.actions.length) { a.pause();"
        f" a.seek({at_time!r}); }} }})();</script>\n</body>"
    )
    if "</body>" not in html:
        raise InvalidArgument(f"`html_path` {str(page)!r} is not a meshcat page (no </body>)")
    copy = folder / "paused.html"
    copy.write_text(html.replace("</body>", pause, 1), encoding="utf-8")
    return copy
