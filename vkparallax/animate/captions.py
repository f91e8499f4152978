"""Captions burnt into frames: white text on an opaque black box at the bottom left, in the
font Pillow ships (Aileron, embedded: no font file needed), sized to the frame. Only the
strip under the caption is touched, so a caption costs little even at 4K; tests compare
frames made with `--caption none`, so captions never stand between a frame and `render`."""

from __future__ import annotations

import threading

import numpy as np
from PIL import Image, ImageDraw, ImageFont

_local = threading.local()  # FreeType faces are not safe to share between threads


def font_size(height: int) -> int:
    """Caption text height for a frame `height` pixels tall."""
    return max(10, round(height / 24))


def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    cache = getattr(_local, "fonts", None)
    if cache is None:
        cache = _local.fonts = {}
    f = cache.get(size)
    if f is None:
        try:
            f = ImageFont.load_default(size=size)
        except TypeError:  # Pillow < 10.1: the bitmap font, one size
            f = ImageFont.load_default()
        cache[size] = f
    return f


def draw(rgba: np.ndarray, text: str | None, *, inplace: bool = False) -> np.ndarray:
    """The frame (H, W, 3|4 uint8) with `text` drawn at the bottom left (None or '': as is).
    A copy unless `inplace`."""
    if not text:
        return rgba
    out = rgba if inplace else rgba.copy()
    h, w = out.shape[:2]
    font = _font(font_size(h))
    pad = max(2, h // 80)
    probe = ImageDraw.Draw(Image.new("L", (1, 1)))
    left, top, right, bottom = probe.textbbox((0, 0), text, font=font)
    box_w, box_h = right - left + 2 * pad, bottom - top + 2 * pad
    y0 = max(0, h - pad - box_h)  # the strip of rows the box covers, `pad` above the bottom
    strip = out[y0 : y0 + box_h]
    img = Image.fromarray(np.ascontiguousarray(strip), "RGBA" if out.shape[2] == 4 else "RGB")
    d = ImageDraw.Draw(img)
    d.rectangle((pad, 0, min(w - 1, pad + box_w - 1), box_h - 1), fill=(0, 0, 0, 255))
    d.text((2 * pad - left, pad - top), text, fill=(255, 255, 255, 255), font=font)
    strip[...] = np.asarray(img)
    return out
