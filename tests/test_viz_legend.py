"""The legend picture: its rows, the stiffness colour bar, and the ghost's label."""

from __future__ import annotations

import io

import numpy as np

from elastic_pin.viz import legend


def _image(png: bytes) -> np.ndarray:
    from PIL import Image

    with Image.open(io.BytesIO(png)) as img:
        return np.asarray(img.convert("RGB"), dtype=int)


def _has_colour(img: np.ndarray, rgb: tuple[float, float, float]) -> bool:
    target = np.array([int(255 * v) for v in rgb])
    return bool(np.any(np.all(img == target, axis=2)))


def test_the_colour_bar_shows_every_stiffness_level() -> None:
    png, aspect = legend.legend_png(
        ghost=True,
        ghost_label=legend.ghost_label(True, 1.0),
        stiffness_range=(10.0, 50.0),
        force_scale=None,
        target=False,
    )
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    img = _image(png)
    assert img.shape[1] / img.shape[0] == aspect
    assert all(_has_colour(img, rgb) for rgb in legend.STIFFNESS_COLOURS)
    plain, _ = legend.legend_png(
        ghost=True, ghost_label="ghost", stiffness_range=None, force_scale=None, target=False
    )
    assert not any(_has_colour(_image(plain), rgb) for rgb in legend.STIFFNESS_COLOURS)


def test_each_part_adds_a_row() -> None:
    def height(**parts: object) -> int:
        options = {
            "ghost": False,
            "ghost_label": "",
            "stiffness_range": None,
            "force_scale": None,
            "target": False,
        }
        png, _ = legend.legend_png(**{**options, **parts})  # type: ignore[arg-type]
        return _image(png).shape[0]

    base = height()
    row = height(ghost=True) - base
    assert row > 0
    assert height(force_scale=0.005) - base == row
    assert height(target=True) - base == row
    assert height(stiffness_range=(1.0, 2.0)) > base + row  # title, bar and numbers


def test_the_ghost_label_says_what_the_ghost_shows_and_its_exaggeration() -> None:
    assert legend.ghost_label(False, 1.0) == "ghost: motor positions theta (joint side)"
    assert legend.ghost_label(True, 1.0) == "ghost: link position the motors command (phi = 0)"
    assert legend.ghost_label(False, 20.0).endswith(", deflection x20")
