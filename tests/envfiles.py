"""Environment files shaped like real downloads, for the environment tests and the fuzz
suite: Radiance .hdr (flat or run-length, LF or CRLF header) and OpenEXR written by OpenEXR
itself (any compression, scanline or tiled, RGB / RGBA / Y, half or float)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenEXR


def rgbe(rgb: np.ndarray) -> np.ndarray:
    """(H, W, 4) uint8 RGBE of non-negative radiance (Ward's encoding)."""
    m = rgb.max(-1)
    e = np.ceil(np.log2(np.maximum(m, 1e-30)))
    e = np.where(m * 2.0**-e >= 1.0, e + 1, e)  # mantissa < 1
    mant = rgb * (256.0 / 2.0**e)[..., None]
    out = np.zeros(rgb.shape[:2] + (4,), np.uint8)
    ok = m > 1e-30
    out[ok, :3] = np.floor(mant[ok]).astype(np.uint8)
    out[ok, 3] = (e[ok] + 128).astype(np.uint8)
    return out


def decode_rgbe(q: np.ndarray) -> np.ndarray:
    e = q[..., 3].astype(np.int32)
    return np.where(e[..., None] > 0, q[..., :3] * np.ldexp(1.0, e - 136)[..., None], 0.0)


def rle_row(row: np.ndarray) -> bytes:
    """One channel of a scanline in the new run-length encoding."""
    out, w, x = bytearray(), len(row), 0
    while x < w:  # runs of equal bytes as runs, the rest as literals (<= 128)
        run = 1
        while x + run < w and run < 127 and row[x + run] == row[x]:
            run += 1
        if run >= 3:
            out += bytes([128 + run, row[x]])
            x += run
        else:
            n = min(128, w - x)
            out += bytes([n]) + row[x : x + n].tobytes()
            x += n
    return bytes(out)


def hdr_header(w: int, h: int, crlf: bool = False) -> bytes:
    nl = "\r\n" if crlf else "\n"
    return f"#?RADIANCE{nl}FORMAT=32-bit_rle_rgbe{nl}{nl}-Y {h} +X {w}{nl}".encode()


def hdr_bytes(q: np.ndarray, rle: bool, crlf: bool = False) -> bytes:
    """A whole .hdr file of RGBE texels."""
    h, w = q.shape[:2]
    out = bytearray(hdr_header(w, h, crlf))
    for y in range(h):
        if not rle:
            out += q[y].tobytes()
            continue
        out += bytes([2, 2, w >> 8, w & 255])
        for c in range(4):
            out += rle_row(q[y, :, c])
    return bytes(out)


def write_hdr(path: Path, q: np.ndarray, rle: bool, crlf: bool = False) -> Path:
    path.write_bytes(hdr_bytes(q, rle, crlf))
    return path


COMPRESSIONS = ["NO", "RLE", "ZIPS", "ZIP", "PIZ", "PXR24", "B44", "B44A", "DWAA", "DWAB"]
COMPRESSIONS += [c for c in ("ZSTD", "HTJ2K32", "HTJ2K256") if hasattr(OpenEXR, f"{c}_COMPRESSION")]
LOSSLESS = {"NO", "RLE", "ZIPS", "ZIP", "PIZ"}


def write_exr(
    path: Path,
    pixels: np.ndarray,
    *,
    channels: str = "RGB",
    compression: str = "ZIP",
    tiled: bool = False,
) -> Path:
    """An EXR of (H, W, len(channels)) pixels (their dtype: float16 half, float32 float)."""
    header = {
        "compression": getattr(OpenEXR, f"{compression}_COMPRESSION"),
        "type": OpenEXR.tiledimage if tiled else OpenEXR.scanlineimage,
    }
    if tiled:
        t = OpenEXR.TileDescription()
        t.xSize, t.ySize, t.mode = 16, 16, OpenEXR.ONE_LEVEL
        header["tiles"] = t
    planes = {c: np.ascontiguousarray(pixels[..., i]) for i, c in enumerate(channels)}
    OpenEXR.File(header, planes).write(str(path))
    return path


def sky(h: int = 32, seed: int = 3) -> np.ndarray:
    """(h, 2h, 3) float32 smooth positive radiance with a bright sun (like an outdoor HDRI)."""
    rng = np.random.default_rng(seed)
    v = np.linspace(0, 1, h)[:, None, None]
    u = np.linspace(0, 1, 2 * h)[None, :, None]
    img = 0.3 + 0.7 * (1 - v) * np.array([0.6, 0.8, 1.0]) + 0.05 * np.sin(6 * u)
    img = img + 0.01 * rng.random((h, 2 * h, 3))
    img[h // 4, h // 2] = 40.0
    return img.astype(np.float32)
