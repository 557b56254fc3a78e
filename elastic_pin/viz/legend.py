"""The viewer's legend: a small picture, drawn with Pillow, of what each colour means.

The links, the ghost (what it shows, and its exaggeration), the stiffness colour scale
(:data:`STIFFNESS_COLOURS`, also the colours of the viewer's discs) with the range it spans,
the length scale of the contact force arrow, the markers of joints at a position limit, and the
target and tool frames. The viewer
hangs the picture in front of its camera, so it stays in a corner of the view; this module only
draws it, and needs no meshcat.
"""

from __future__ import annotations

import io
from typing import Any

__all__ = ["STIFFNESS_COLOURS", "STOP_RGB", "ghost_label", "legend_png"]

#: Colour of the markers of joints at a position limit (on their stops), RGB in [0, 1].
STOP_RGB = (0.85, 0.0, 0.75)

#: The colours of the stiffness levels, soft (dark blue) to stiff (yellow), as RGB in [0, 1]
#: (Viridis sampled at 8 points).
STIFFNESS_COLOURS = (
    (0.267, 0.005, 0.329),
    (0.275, 0.194, 0.496),
    (0.213, 0.359, 0.552),
    (0.153, 0.498, 0.558),
    (0.122, 0.632, 0.530),
    (0.288, 0.758, 0.428),
    (0.626, 0.854, 0.223),
    (0.993, 0.906, 0.144),
)


def ghost_label(variable_stiffness: bool, deflection_scale: float) -> str:
    """The legend's text for the ghost: what it shows, and by how much it is exaggerated."""
    if variable_stiffness:
        label = "ghost: link position the motors command (phi = 0)"
    else:
        label = "ghost: motor positions theta (joint side)"
    if deflection_scale != 1.0:
        label += f", deflection x{deflection_scale:g}"
    return label


def legend_png(
    *,
    ghost: bool,
    ghost_label: str,
    stiffness_range: tuple[float, float] | None,
    force_scale: float | None,
    target: bool,
    stops: bool = False,
) -> tuple[bytes, float]:
    """The legend as a PNG (drawn with Pillow, which meshcat requires) and its aspect ratio.

    The text is ASCII: Pillow's built-in font has no Greek letters, and a system font would
    make the pictures depend on the machine.

    Args:
        ghost: Show the ghost's row.
        ghost_label: Its text (see :func:`ghost_label`).
        stiffness_range: Joint stiffness [N·m/rad] at the ends of the colour bar; ``None``
            draws no bar.
        force_scale: Arrow length per contact force [m/N]; ``None`` draws no arrow row.
        target: Show the row of the target and tool frames.
        stops: Show the row of the markers of joints at a position limit.

    Returns:
        The PNG bytes and the picture's width / height.
    """
    from PIL import Image, ImageDraw, ImageFont

    scale = 2
    width = 330 * scale
    rows: list[tuple[str, Any]] = [("swatch", ((90, 100, 120), "links at q (solid)"))]
    if ghost:
        rows.append(("swatch", ((250, 170, 100), ghost_label)))
    if stiffness_range is not None:
        rows.append(("bar", stiffness_range))
    if force_scale is not None:
        label = f"contact force on the tool, 0.1 m = {0.1 / force_scale:.3g} N"
        rows.append(("swatch", ((217, 26, 26), label)))
    if stops:
        stop_rgb = tuple(int(255 * v) for v in STOP_RGB)
        rows.append(("swatch", (stop_rgb, "joint at a position limit (on its stop)")))
    if target:
        label = "target frame (large) and tool frame, x y z = r g b"
        rows.append(("swatch", ((30, 30, 30), label)))
    line = 22 * scale
    height = (10 + 22 * len(rows) + (26 if stiffness_range is not None else 0)) * scale
    img = Image.new("RGBA", (width, height), (255, 255, 255, 215))
    draw = ImageDraw.Draw(img)
    try:
        font = ImageFont.load_default(size=12 * scale)
    except TypeError:  # pragma: no cover - Pillow < 10.1
        font = ImageFont.load_default()
    y = 6 * scale
    for kind, value in rows:
        if kind == "swatch":
            rgb, text = value
            draw.rectangle(
                [8 * scale, y + 3 * scale, 26 * scale, y + 15 * scale], fill=(*rgb, 255)
            )
            draw.text((34 * scale, y + 1 * scale), text, fill=(20, 20, 20, 255), font=font)
            y += line
        else:
            lo, hi = value
            draw.text(
                (8 * scale, y),
                "joint stiffness S [N m/rad] (disc colour and size)",
                fill=(20, 20, 20, 255),
                font=font,
            )
            y += 18 * scale
            n = len(STIFFNESS_COLOURS)
            x0, x1 = 8 * scale, width - 10 * scale
            for b, rgb in enumerate(STIFFNESS_COLOURS):
                a = x0 + (x1 - x0) * b // n
                c = x0 + (x1 - x0) * (b + 1) // n
                fill = (*(int(255 * v) for v in rgb), 255)
                draw.rectangle([a, y, c, y + 10 * scale], fill=fill)
            y += 12 * scale
            draw.text((x0, y), f"{lo:.3g}", fill=(20, 20, 20, 255), font=font)
            label = f"{hi:.3g}"
            w = draw.textlength(label, font=font)
            draw.text((x1 - w, y), label, fill=(20, 20, 20, 255), font=font)
            y += 18 * scale
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue(), width / height
