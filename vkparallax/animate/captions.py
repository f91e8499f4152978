"""Captions burnt into frames: white text on an opaque black box at the bottom left, in the
font Pillow ships (Aileron, embedded: no font file needed), sized to the frame. Only the
strip under the caption is touched, so a caption costs little even at 4K; tests compare
frames made with `--caption none`, so captions never stand between a frame and `render`.

Templates (`fill_template`) allow the documented fields with plain, bounded format specs only:
they come from the command line and from keyframe files."""

from __future__ import annotations

import re
import string
import threading
from collections.abc import Iterable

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


# -- templates ------------------------------------------------------------------------------
# A caption template is a format string over the documented fields only: `{name}` or
# `{name:spec}` with a plain format spec ([[fill]align][sign][z][#][0][width][,|_][.prec][type])
# whose width and precision are bounded. No attribute or index lookups, no conversions, no
# nested fields: a template from the command line or a keyframe file must not be able to
# reach into Python objects ({mode.__class__.__mro__}) or ask for a 10 MB string.
MAX_WIDTH = 200
"""The widest a field may be padded to (characters)."""
MAX_PRECISION = 20
"""The most digits after the point a field may ask for."""
_SPEC = re.compile(
    r"(?:(?P<fill>[^{}])?(?P<align>[<>=^]))?(?P<sign>[-+ ])?z?#?0?(?P<width>\d+)?[,_]?"
    r"(?:\.(?P<precision>\d+))?[bcdeEfFgGnosxX%]?"
)


def parse_template(text: str, known: Iterable[str]) -> list[tuple[str, str | None, str]]:
    """(literal text, field name or None, format spec) parts of a caption template, or
    ValueError (one line) naming what is not allowed."""
    names = set(known)
    try:
        raw = list(string.Formatter().parse(text))
    except ValueError as e:
        raise ValueError(f"{e} (write {{{{ and }}}} for braces)") from None
    parts: list[tuple[str, str | None, str]] = []
    for literal, name, spec, conversion in raw:
        if name is None:
            parts.append((literal, None, ""))
            continue
        if name not in names:
            if name == "" or not name.isidentifier() or name.split(".")[0] in names:
                raise ValueError(
                    f"field {{{name}}}: expected a plain field name (no attribute, index or "
                    "positional fields)"
                )
            raise ValueError(f"unknown field {{{name}}}")
        if conversion is not None:
            raise ValueError(f"field {{{name}!{conversion}}}: conversions are not allowed")
        m = _SPEC.fullmatch(spec or "")
        if m is None:
            raise ValueError(f"field {{{name}:{spec}}}: not a plain format spec")
        if int(m["width"] or 0) > MAX_WIDTH:
            raise ValueError(f"field {{{name}:{spec}}}: width over {MAX_WIDTH}")
        if int(m["precision"] or 0) > MAX_PRECISION:
            raise ValueError(f"field {{{name}:{spec}}}: precision over {MAX_PRECISION}")
        parts.append((literal, name, spec or ""))
    return parts


def fill_template(text: str, fields: dict) -> str:
    """The template with its fields filled in (ValueError, one line, for anything
    `parse_template` refuses or a spec that does not suit the field's value)."""
    out = []
    for literal, name, spec in parse_template(text, fields):
        out.append(literal)
        if name is not None:
            try:
                out.append(format(fields[name], spec))
            except (ValueError, TypeError) as e:
                raise ValueError(f"field {{{name}:{spec}}}: {e}") from None
    return "".join(out)
