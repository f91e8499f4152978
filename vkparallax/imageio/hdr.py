"""Reading Radiance .hdr (RGBE) files.

Decoded here: Pillow cannot read them, and the maintained readers that can (the imageio
library's FreeImage plugin, OpenCV) are large native dependencies this project does not otherwise
need; the format is small (a text header, a resolution line, then scanlines of RGBE pixels,
flat or in the "new" run-length encoding, both handled below).

The reader is bounded by the header (docs/hardening.md, round 4): it reads at most HEADER_MAX
bytes looking for the header, checks the declared size against the memory budget (the
caller's `Limits`: environment/limits.py) before it allocates a pixel, and then reads only
the bytes that many scanlines can take (a run-length scanline of width W is at most
4 + 4 (W + ceil(W / 128)) bytes), never the rest of the file. A run-length scanline must
declare the header's width; header lines may end in CRLF, as files written on Windows do."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .images import Limits

HEADER_MAX = 64 << 10
"""The most bytes of header (text lines and the resolution line) a file may have."""
_MAGIC = (b"#?RADIANCE", b"#?RGBE")
_SIZE = re.compile(rb"-Y +(\d{1,12}) +\+X +(\d{1,12})")
_BAND = 256
"""Scanlines converted from RGBE to float at a time (bounds the float temporaries)."""


@dataclass(frozen=True)
class HdrHeader:
    width: int
    height: int
    offset: int
    """Where the first scanline starts."""


def _lines(path: Path, head: bytes, limits: Limits) -> tuple[list[bytes], int]:
    """The header's text lines (before the blank line) and the offset after the resolution
    line; `limits.bad`'s error when there is no complete header in `head`."""
    lines: list[bytes] = []
    pos = 0
    while True:
        end = head.find(b"\n", pos)
        if end < 0:
            raise limits.bad(path, f"truncated header (no end in its first {HEADER_MAX} bytes)")
        line = head[pos:end].rstrip(b"\r")
        pos = end + 1
        if line or not lines:
            lines.append(line)
            continue
        end = head.find(b"\n", pos)  # the blank line: the resolution line follows
        if end < 0:
            raise limits.bad(path, "truncated header (no resolution line)")
        lines.append(head[pos:end].rstrip(b"\r"))
        return lines, end + 1


def probe(path: Path, limits: Limits) -> HdrHeader:
    """The declared size of a .hdr file, from its header alone."""
    try:
        with open(path, "rb") as f:
            head = f.read(HEADER_MAX)
    except OSError as e:
        raise limits.bad(path, f"cannot read it ({e.strerror or e})") from None
    if not head.startswith(_MAGIC):
        raise limits.bad(path, "not a Radiance .hdr file (no #?RADIANCE header)")
    lines, offset = _lines(path, head, limits)
    header = b"\n".join(lines[:-1]).decode("latin-1")
    fmt = re.search(r"^FORMAT=(.*)$", header, re.M)
    if fmt and fmt.group(1).strip() != "32-bit_rle_rgbe":
        raise limits.bad(path, "only the RGBE format is supported, not XYZE")
    m = _SIZE.fullmatch(lines[-1].strip())
    if not m:
        raise limits.bad(path, "expected the standard '-Y H +X W' orientation line")
    return HdrHeader(width=int(m.group(2)), height=int(m.group(1)), offset=offset)


def max_body(width: int, height: int) -> int:
    """The most bytes `height` scanlines of `width` pixels can take (flat or run-length)."""
    return height * (4 + 4 * (width + -(-width // 128)))


def _rle_row(buf: bytes, pos: int, w: int, planes: bytearray) -> int:
    """Decode one run-length scanline's four channel planes (after its 4-byte marker) into
    `planes` (4 * w bytes); the position after it. ValueError when corrupt or truncated."""
    size = len(buf)
    for c in range(4):
        x, base = 0, c * w
        while x < w:
            if pos >= size:
                raise ValueError
            n = buf[pos]
            pos += 1
            if n > 128:
                n -= 128
                if x + n > w or pos >= size:
                    raise ValueError
                planes[base + x : base + x + n] = buf[pos : pos + 1] * n
                pos += 1
            else:
                if n == 0 or x + n > w or pos + n > size:
                    raise ValueError
                planes[base + x : base + x + n] = buf[pos : pos + n]
                pos += n
            x += n
    return pos


def _rgbe(path: Path, buf: bytes, w: int, h: int, limits: Limits) -> np.ndarray:
    """(h, w, 4) uint8 RGBE scanlines of the body `buf`."""
    rgbe = np.empty((h, w, 4), np.uint8)
    planes = bytearray(4 * w)
    pos, size = 0, len(buf)
    for y in range(h):
        head = buf[pos : pos + 4]
        if 8 <= w < 32768 and len(head) == 4 and head[0] == 2 and head[1] == 2 and head[2] < 128:
            declared = head[2] << 8 | head[3]
            if declared != w:
                raise limits.bad(
                    path, f"scanline {y} is run-length encoded {declared} pixels wide, not {w}"
                )
            try:
                pos = _rle_row(buf, pos + 4, w, planes)
            except ValueError:
                raise limits.bad(path, f"corrupt or truncated pixel data (scanline {y})") from None
            rgbe[y] = np.frombuffer(planes, np.uint8).reshape(4, w).T
        else:
            if pos + 4 * w > size:
                raise limits.bad(path, f"corrupt or truncated pixel data (scanline {y})")
            rgbe[y] = np.frombuffer(buf, np.uint8, 4 * w, pos).reshape(w, 4)
            pos += 4 * w
    return rgbe


def to_float(rgbe: np.ndarray) -> np.ndarray:
    """(H, W, 3) float32 radiance of RGBE texels (exact: mantissa * 2^(e - 136), 0 for e = 0),
    in bands of scanlines."""
    h, w = rgbe.shape[:2]
    out = np.empty((h, w, 3), np.float32)
    for y in range(0, h, _BAND):
        q = rgbe[y : y + _BAND]
        e = q[..., 3:].astype(np.int32)
        val = np.ldexp(q[..., :3].astype(np.float32), e - 136)
        out[y : y + _BAND] = np.where(e > 0, val, np.float32(0))
    return out


def read_hdr(path: Path, limits: Limits) -> np.ndarray:
    """(H, W, 3) float32 radiance of a Radiance .hdr (RGBE) file; `limits.bad`'s error (one
    line: a UsageError for --environment) for a file that is not one, is corrupt, or declares
    more pixels than the memory allows."""
    path = Path(path)
    hdr = probe(path, limits)
    w, h = hdr.width, hdr.height
    limits.check_size(path, w, h, decode_bpp=4 + 5)  # the RGBE texels, the body read
    try:
        with open(path, "rb") as f:
            f.seek(hdr.offset)
            buf = f.read(max_body(w, h))
    except OSError as e:
        raise limits.bad(path, f"cannot read it ({e.strerror or e})") from None
    return to_float(_rgbe(path, buf, w, h, limits))
