"""The contact sheet (`--contact-sheet sheet.png`): every job's output (a clip's first frame)
as a thumbnail with its name under it, in job order, in a near-square grid (ceil(sqrt(n))
columns unless given: --sheet-columns with a product's modes x methods x sizes makes one row
per material x view, so the sheet reads like the seed's figure). A job that failed gets a
grey cell with its name, so a gap is visible rather than silently closed up. An .exr job's
cell shows its radiance sRGB-encoded."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ..errors import VkParallaxError
from ..imageio.read import read_rgba

THUMB = 192
"""Default thumbnail width in pixels (the height keeps the first output's aspect)."""
_BG = (24, 24, 24, 255)
_MISSING = (70, 70, 70, 255)


def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1
        return ImageFont.load_default()


def _fit(
    text: str,
    font: ImageFont.FreeTypeFont | ImageFont.ImageFont,
    width: int,
    draw: ImageDraw.ImageDraw,
) -> str:
    if draw.textlength(text, font=font) <= width:
        return text
    while text and draw.textlength("…" + text, font=font) > width:
        text = text[1:]
    return "…" + text


def _exr_image(path: Path) -> Image.Image:
    """An .exr job's linear radiance as its thumbnail shows it: sRGB-encoded (spec §7.5,
    exposure 0, no tone mapping; a sheet has no scene to take them from), alpha kept."""
    from ..imageio.exr import read_exr
    from ..tonemap import display, quantise

    data = np.nan_to_num(np.asarray(read_exr(path), np.float64), nan=0.0)
    out = np.full(data.shape[:2] + (4,), 255, np.uint8)
    out[..., :3] = quantise(display(data[..., :3]))
    if data.shape[2] > 3:
        out[..., 3] = quantise(data[..., 3])
    return Image.fromarray(out, "RGBA")


def contact_sheet(
    entries: list[tuple[str, Path | np.ndarray | None]],
    *,
    columns: int | None = None,
    thumb: int = THUMB,
) -> np.ndarray:
    """(label, image path, an (H, W, 4) image -- a clip's first frame -- or None for a
    missing one) -> (H, W, 4) uint8 sheet."""
    if not entries:
        raise ValueError("contact_sheet: no entries")
    images: list[Image.Image | None] = []
    for _, path in entries:
        if path is None:
            images.append(None)
            continue
        if isinstance(path, np.ndarray):
            images.append(Image.fromarray(np.ascontiguousarray(path), "RGBA"))
            continue
        try:
            if Path(path).suffix.lower() == ".exr":
                images.append(_exr_image(Path(path)))
                continue
            images.append(Image.fromarray(read_rgba(Path(path)), "RGBA"))
        except (OSError, RuntimeError, VkParallaxError):  # (RuntimeError: OpenEXR's)
            images.append(None)
    first = next((im for im in images if im is not None), None)
    aspect = first.height / first.width if first is not None else 0.75
    tw, th = thumb, max(1, round(thumb * aspect))
    cols = columns or math.ceil(math.sqrt(len(entries)))
    cols = max(1, min(cols, len(entries)))
    rows = math.ceil(len(entries) / cols)
    font = _font(max(10, thumb // 14))
    pad = max(4, thumb // 32)
    label_h = round(font.size * 1.4) if hasattr(font, "size") else 14
    cell_w, cell_h = tw + 2 * pad, th + label_h + 2 * pad
    sheet = Image.new("RGBA", (cols * cell_w, rows * cell_h), _BG)
    draw = ImageDraw.Draw(sheet)
    for k, ((label, _), im) in enumerate(zip(entries, images, strict=True)):
        x, y = (k % cols) * cell_w + pad, (k // cols) * cell_h + pad
        if im is None:
            draw.rectangle((x, y, x + tw - 1, y + th - 1), fill=_MISSING)
            label = f"failed: {label}"
        else:
            t = im.copy()
            t.thumbnail((tw, th), Image.Resampling.LANCZOS)
            sheet.paste(t, (x + (tw - t.width) // 2, y + (th - t.height) // 2))
        draw.text(
            (x, y + th + pad // 2),
            _fit(label, font, tw, draw),
            fill=(235, 235, 235, 255),
            font=font,
        )
    return np.asarray(sheet)
