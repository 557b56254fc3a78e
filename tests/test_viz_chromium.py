"""The screenshot tool: finding the browser, its command line, paused copies, real renders."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import chromium_or_skip

import elastic_pin as ep
from elastic_pin.viz import camera, chromium


def _pixels(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as img:
        return np.asarray(img.convert("RGB"), dtype=int)


# -- without a browser ----------------------------------------------------------------------


def test_find_chromium_honours_the_environment(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    exe = tmp_path / "my-chromium"
    exe.write_text("#!/bin/sh\n")
    monkeypatch.setenv("ELASTIC_PIN_CHROMIUM", str(exe))
    assert chromium.find_chromium() is None  # not executable: not a browser
    exe.chmod(0o755)
    assert chromium.find_chromium() == str(exe)
    monkeypatch.delenv("ELASTIC_PIN_CHROMIUM")
    monkeypatch.setenv("PATH", str(tmp_path))
    assert chromium.find_chromium() is None  # nothing of that name on the PATH


def test_the_browser_gets_no_network() -> None:
    cmd = chromium.chromium_command(
        "chromium", "/tmp/profile", width=640, height=480, time_budget_ms=1500
    )
    assert cmd[:2] == ["chromium", "--headless"]
    assert "--host-resolver-rules=MAP * ~NOTFOUND" in cmd
    assert "--window-size=640,480" in cmd
    assert "--virtual-time-budget=1500" in cmd
    assert "--user-data-dir=/tmp/profile" in cmd


def test_screenshot_errors_say_what_is_missing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    page = tmp_path / "page.html"
    page.write_text("<!DOCTYPE html><html><body></body></html>", encoding="utf-8")
    monkeypatch.setenv("ELASTIC_PIN_CHROMIUM", str(tmp_path / "absent"))
    with pytest.raises(ep.ElasticPinError, match="no Chromium found"):
        chromium.screenshot(page, tmp_path / "shot.png")
    with pytest.raises(ep.InvalidArgument, match="`html_path`"):
        chromium.screenshot(tmp_path / "absent.html", tmp_path / "shot.png", chromium="x")
    true = shutil.which("true")
    if true is not None:  # a "browser" that exits at once and writes nothing
        with pytest.raises(ep.ElasticPinError, match="wrote no screenshot"):
            chromium.screenshot(page, tmp_path / "shot.png", chromium=true)
        assert not (tmp_path / "shot.png").exists()


def test_paused_copy_stops_the_replay_before_the_page_ends(tmp_path: Path) -> None:
    page = tmp_path / "page.html"
    original = "<html><body><p>scene</p></body></html>"
    page.write_text(original, encoding="utf-8")
    folder = tmp_path / "copies"
    folder.mkdir()
    copy = chromium.paused_copy(page, 0.25, folder)
    html = copy.read_text(encoding="utf-8")
    assert copy.parent == folder and page.read_text(encoding="utf-8") == original
    assert html.startswith("<html><body><p>scene</p><script>")
    assert "a.pause(); a.seek(0.25);" in html
    assert html.endswith("</script>\n</body></html>") and html.count("</body>") == 1
    page.write_text("not a page", encoding="utf-8")
    with pytest.raises(ep.InvalidArgument, match="not a meshcat page"):
        chromium.paused_copy(page, 0.25, folder)


# -- a real browser ---------------------------------------------------------------------------


@pytest.mark.browser
def test_headless_chromium_draws_the_arm(
    two_link_robot: ep.ElasticJointRobot, two_link_swing: ep.SimulationResult, tmp_path: Path
) -> None:
    exe = chromium_or_skip()
    width, height = 640, 480
    t_shown = 0.2
    viewer = ep.Viewer(two_link_robot)
    page = viewer.export_html(
        two_link_swing, tmp_path / "replay.html", autoplay=False, pose_time=t_shown
    )
    full = chromium.screenshot(
        page, tmp_path / "full.png", width=width, height=height, chromium=exe
    )
    # The same scene with the arm (links and ghost) switched off: what an empty scene looks like.
    viewer.set_visible("link", False)
    viewer.set_visible("ghost", False)
    empty_page = tmp_path / "empty.html"
    empty_page.write_text(viewer.static_html(), encoding="utf-8")
    empty = chromium.screenshot(empty_page, tmp_path / "empty.png", width=width, height=height)
    a, b = _pixels(full), _pixels(empty)
    assert a.shape == (height, width, 3)
    changed = np.abs(a - b).sum(axis=2) > 60
    assert changed.sum() > 800, f"only {changed.sum()} pixels show the arm"
    # Where the arm must be: project its joints and tool at the pose shown with the camera
    # the viewer chose; every one of them is drawn, and nothing is drawn far from the arm.
    k = int(np.argmin(np.abs(two_link_swing.time - t_shown)))
    q = two_link_swing.q[k]
    model = two_link_robot.arm.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    points = [data.oMi[j].translation for j in (1, 2)]
    points.append(data.oMf[two_link_robot.arm.tool_frame_id].translation)
    mids = [0.5 * (points[0] + points[1]), 0.5 * (points[1] + points[2])]
    uv = camera.project(points + mids, viewer.camera_position, viewer.camera_target, width, height)
    rows, cols = np.nonzero(changed)
    for u, v, _ in uv:
        near = (np.abs(cols - u) <= 8) & (np.abs(rows - v) <= 8)
        assert near.any(), f"nothing drawn near the projected point ({u:.0f}, {v:.0f})"
    lo, hi = uv[:, :2].min(axis=0) - 60, uv[:, :2].max(axis=0) + 60
    outside = (cols < lo[0]) | (cols > hi[0]) | (rows < lo[1]) | (rows > hi[1])
    assert outside.mean() < 0.02
