"""What every environment reader checks from a file's header, before it decodes a pixel: the
declared size against the memory budget (vkparallax/budget.py, the rule the colour map
follows: $VKPARALLAX_MEMORY_LIMIT_MB or what the machine has), a size that is not empty, and
the 2:1 shape of an equirectangular map. The readers (hdr.py, exr.py) call `check_size` with
the width and height their header declares, so that a 61-byte header declaring
200000000 x 100000000 pixels is one line, not a MemoryError, and a 2 MB run-length file that
would expand to gigabytes is refused before it expands."""

from __future__ import annotations

from pathlib import Path

from .. import budget
from ..errors import UsageError

ENV_BPP = 48
"""Bytes per pixel of an environment at its peak, beside what the reader holds while it
decodes (its `decode_bpp`): the float32 radiance the reader returns (12), the prefilter's
float64 copy of it and its box filter's temporaries (environment/prefilter.py `reduce`).
Measured (peak RSS of reading and prefiltering, docs/hardening.md round 4): 39-40 B/px at
4096x2048 for .hdr, half DWAB and float ZIP .exr; 70-71 at 2048x1024, where the
prefilter's fixed ~60 MB of work arrays (covered by budget.BASE) is a larger share."""


def bad(path: Path | str, why: str) -> UsageError:
    """The one-line error of a file given to --environment."""
    return UsageError(f"bad value --environment {path}: {why}")


def check_size(path: Path | str, width: int, height: int, decode_bpp: int = 0) -> None:
    """UsageError (one line) for a declared size that is empty, not 2:1, or more than the
    memory available; `decode_bpp`: the bytes per pixel the reader itself holds while it
    decodes (its file buffer, the library's own copy), on top of ENV_BPP."""
    if width <= 0 or height <= 0:
        raise bad(path, f"its header declares an empty image ({width}x{height} pixels)")
    if width != 2 * height:
        raise bad(path, f"it is {width}x{height}: an equirectangular map is twice as wide as high")
    est = budget.Estimate(f"--environment {path} ({width}x{height} pixels)")
    est.add("base", budget.BASE)
    est.add("environment", (ENV_BPP + decode_bpp) * width * height)
    budget.check(est)
