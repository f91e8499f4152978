"""The argparse types of command-line values (numbers, vectors, colours, sizes): each turns
the text after a flag into a value or raises argparse.ArgumentTypeError, which the parser
reports as one line. Their ranges are the Scene's to check (scene_rules.py); these only
read the text. A low module: the Scene's field declarations name them as their flags' types."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def vec3(text: str) -> tuple[float, float, float]:
    """argparse type: X,Y,Z (three finite numbers)."""
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y,Z (three comma-separated numbers)")
    x, y, z = (finite_float(p) for p in parts)
    return x, y, z


def color3(text: str) -> tuple[float, float, float]:
    """argparse type: R,G,B in 0..1, or 0..255 when any component is above 1, or #RRGGBB."""
    t = text.strip()
    if t.startswith("#") and len(t) == 7:
        try:
            r, g, b = (int(t[i : i + 2], 16) / 255 for i in (1, 3, 5))
            return r, g, b
        except ValueError:
            pass
        raise argparse.ArgumentTypeError(f"{text!r} is not #RRGGBB")
    v = vec3(t)
    scale = 255.0 if max(v) > 1 else 1.0
    if min(v) < 0 or max(v) > 255:
        raise argparse.ArgumentTypeError(f"{text!r}: components must be in 0..1 or 0..255")
    return v[0] / scale, v[1] / scale, v[2] / scale


def background(text: str) -> tuple[float, float, float] | str:
    """argparse type of --background: `environment` (spec §7), `none` (alpha 0 where rays
    miss), or a colour (color3)."""
    t = text.strip()
    return t if t in ("environment", "none") else color3(text)


def size(text: str) -> tuple[int, int]:
    """argparse type: WxH, both positive integers."""
    try:
        w, h = (int(p) for p in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WxH (e.g. 800x600)") from None
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: width and height must be positive")
    return w, h


def integer(text: str) -> int:
    """argparse type: an integer (its range is the Scene's to check)."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    v = integer(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return v


def number_in(
    lo: float, hi: float, *, integer: bool = False, what: str = ""
) -> Callable[[str], float | int]:
    """An argparse type: a number (an integer with `integer`) in lo..hi; `what` names the
    unit or meaning in the message ("milliseconds", "0: any free port")."""
    kind = "an integer" if integer else "a number"

    def parse(text: str) -> float | int:
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {kind}") from None
        if not (lo <= v <= hi):  # also refuses NaN
            extra = f" ({what})" if what else ""
            raise argparse.ArgumentTypeError(f"{text!r}: expected {lo:g}..{hi:g}{extra}")
        return v

    return parse
