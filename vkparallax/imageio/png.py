"""PNG files of 8- or 16-bit pixels with 1-4 channels, written by hand.

Why not Pillow: it cannot write 16-bit RGB(A) or grey+alpha PNGs (`--bit-depth 16`, 16-bit
maps in tests); this writer can. Rows are Up-filtered and zlib-compressed band by band, so a
large image never exists twice."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .bands import band_rows


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def _png_parts(pixels: np.ndarray, level: int = 6) -> Iterator[bytes]:
    """The PNG of (H, W[, C]) uint8/uint16 pixels as a sequence of byte strings, the rows
    filtered and compressed in bands (no whole-image copy beyond the compressed data)."""
    a = np.asarray(pixels)
    if a.ndim == 2:
        a = a[..., None]
    if a.dtype not in (np.uint8, np.uint16) or a.ndim != 3 or not 1 <= a.shape[2] <= 4:
        raise ValueError(f"encode_png: expected (H, W, 1..4) uint8/uint16, got {a.shape} {a.dtype}")
    h, w, c = a.shape
    depth = 8 if a.dtype == np.uint8 else 16
    ctype = {1: 0, 2: 4, 3: 2, 4: 6}[c]
    yield b"\x89PNG\r\n\x1a\n"
    yield _png_chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, ctype, 0, 0, 0))
    z = zlib.compressobj(level)
    step = band_rows(w, c, a.itemsize)
    prev = None
    for r0 in range(0, h, step):
        band = np.ascontiguousarray(a[r0 : r0 + step], ">u2" if depth == 16 else np.uint8)
        rows = band.view(np.uint8).reshape(band.shape[0], -1)
        up = np.empty((rows.shape[0], rows.shape[1] + 1), np.uint8)
        up[:, 0] = 2  # filter 2 (Up), modulo 256 by uint8 wrap-around
        up[0, 1:] = rows[0] if prev is None else rows[0] - prev
        np.subtract(rows[1:], rows[:-1], out=up[1:, 1:])
        prev = rows[-1].copy()
        data = z.compress(up.tobytes())
        if data:
            yield _png_chunk(b"IDAT", data)
    yield _png_chunk(b"IDAT", z.flush())
    yield _png_chunk(b"IEND", b"")


def encode_png(pixels: np.ndarray, level: int = 6) -> bytes:
    """PNG bytes of (H, W[, C]) uint8 or uint16 pixels, C in 1..4 (L, LA, RGB, RGBA), at zlib
    `level` (0-9).

    Pillow cannot write 16-bit RGB(A) or grey+alpha PNGs; this writer can (Up filter)."""
    return b"".join(_png_parts(pixels, level))


def write_png(path: str | Path, pixels: np.ndarray, level: int = 6) -> None:
    """encode_png straight into a file, band by band (a large image never exists twice)."""
    with open(path, "wb") as f:
        for part in _png_parts(pixels, level):
            f.write(part)


def png_header(path: Path) -> tuple[int, int, int] | None:
    """(width, height, bit depth) from a PNG's IHDR, or None for anything else."""
    try:
        with open(path, "rb") as f:
            head = f.read(29)
    except OSError:
        return None
    if len(head) < 29 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    w, h, depth = struct.unpack(">IIB", head[16:25])
    return w, h, depth
