"""The whole-image texture code of main @ 4030cfc, before #15 item 6 made it work in row
bands: the reference that the banded code (vkparallax.textures.maps, mips.texel_levels,
bake's *_map functions) must match bit for bit. Copied verbatim, except that errors are
plain ValueErrors. Not used by vkparallax itself."""

from __future__ import annotations

import struct
import zlib

import numpy as np

from vkparallax.imageio.images import LoadedImage


def _taps(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices (k, m) and weights (k, m) taking a length-n axis to max(1, n // 2)."""
    m = max(1, n // 2)
    if n == 2 * m:
        idx = np.stack([np.arange(m) * 2, np.arange(m) * 2 + 1])
        return idx, np.full((2, m), 0.5)
    scale = n / m  # input texels per output texel
    lo = np.arange(m) * scale
    hi = lo + scale
    first = np.floor(lo).astype(int)
    k = int((np.ceil(hi) - first).max())  # 3 for every odd n
    idx = first[None, :] + np.arange(k)[:, None]
    overlap = np.clip(np.minimum(idx + 1, hi[None, :]) - np.maximum(idx, lo[None, :]), 0, None)
    return np.minimum(idx, n - 1), overlap / scale


def _reduce(a: np.ndarray, axis: int) -> np.ndarray:
    n = a.shape[axis]
    if n == 1:
        return a
    idx, w = _taps(n)
    if idx.shape[0] == 2:  # even: the plain pairwise mean, no gather
        sl0 = [slice(None)] * a.ndim
        sl1 = [slice(None)] * a.ndim
        sl0[axis] = slice(0, None, 2)
        sl1[axis] = slice(1, None, 2)
        return 0.5 * (a[tuple(sl0)] + a[tuple(sl1)])
    shape = [1] * a.ndim
    shape[axis] = -1
    out = None
    for i, wt in zip(idx, w, strict=True):
        term = np.take(a, i, axis=axis) * wt.astype(np.float32).reshape(shape)
        out = term if out is None else out + term
    return out


def mip_chain(level0: np.ndarray) -> list[np.ndarray]:
    """Full chain down to 1x1 for a float32 (H, W, C) image (level 0 first)."""
    levels = [np.ascontiguousarray(level0, dtype=np.float32)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        a = _reduce(_reduce(levels[-1], 0), 1)
        levels.append(np.ascontiguousarray(a, dtype=np.float32))
    return levels


KERNELS = ("sobel", "scharr", "central")
"""Derivative kernels: central difference [-1, 0, 1]/2, smoothed across by [1,2,1]/4 (Sobel)
or [3,10,3]/16 (Scharr). All are exact on planes (the smoothing weights sum to 1)."""

SOBEL_DAMPING = 0.01
"""Tikhonov weight of the Sobel integration (see height_from_normals)."""

_SMOOTH = {"sobel": (1 / 4, 2 / 4, 1 / 4), "scharr": (3 / 16, 10 / 16, 3 / 16), "central": None}


def _shift(a: np.ndarray, d: int, axis: int, wrap: bool) -> np.ndarray:
    """a[i + d] along axis; at the borders wrap around, or extrapolate linearly (exact for
    planes) when wrap is False."""
    if wrap:
        return np.roll(a, -d, axis=axis)
    n = a.shape[axis]
    if n == 1:
        return a
    idx = np.clip(np.arange(n) + d, 0, n - 1)
    out = np.take(a, idx, axis=axis)
    # Linear extrapolation of the one missing sample: 2*a[edge] - a[edge -+ 1].
    edge = 0 if d < 0 else n - 1
    inner = 1 if d < 0 else n - 2
    sl = [slice(None)] * a.ndim
    sl[axis] = edge
    src_e = [slice(None)] * a.ndim
    src_e[axis] = edge
    src_i = [slice(None)] * a.ndim
    src_i[axis] = inner
    out[tuple(sl)] = 2 * a[tuple(src_e)] - a[tuple(src_i)]
    return out


def height_gradient(
    height: np.ndarray, kernel: str = "sobel", wrap: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """(dh/dcol, dh/drow) per texel of an (H, W) height map, float64."""
    if kernel not in KERNELS:
        raise ValueError(f"unknown kernel {kernel!r}: expected one of {', '.join(KERNELS)}")
    h = np.asarray(height, dtype=np.float64)
    gx = 0.5 * (_shift(h, 1, 1, wrap) - _shift(h, -1, 1, wrap))
    gy = 0.5 * (_shift(h, 1, 0, wrap) - _shift(h, -1, 0, wrap))
    s = _SMOOTH[kernel]
    if s is not None and h.shape[0] > 1:
        gx = s[0] * _shift(gx, -1, 0, wrap) + s[1] * gx + s[2] * _shift(gx, 1, 0, wrap)
    if s is not None and h.shape[1] > 1:
        gy = s[0] * _shift(gy, -1, 1, wrap) + s[1] * gy + s[2] * _shift(gy, 1, 1, wrap)
    return gx, gy


def normals_from_height(
    height: np.ndarray,
    height_scale: float = 0.05,
    *,
    strength: float = 1.0,
    kernel: str = "sobel",
    wrap: bool = True,
) -> np.ndarray:
    """Unit tangent-space normals (H, W, 3) float32, DirectX convention (module docstring).

    wrap: True treats the map as tiling (seamless normals at the borders); False extrapolates
    the border linearly (planes stay exact)."""
    h = np.asarray(height, dtype=np.float64)
    gx, gy = height_gradient(h, kernel, wrap)
    k = float(height_scale) * float(strength)
    n = np.empty(h.shape + (3,), np.float64)
    n[..., 0] = -k * h.shape[1] * gx
    n[..., 1] = -k * h.shape[0] * gy
    n[..., 2] = 1.0
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return n.astype(np.float32)


def renormalise(n: np.ndarray) -> np.ndarray:
    """Unit vectors; zero-length (or non-finite) ones become (0, 0, 1)."""
    n = np.asarray(n, dtype=np.float32)
    n = np.where(np.isfinite(n), n, 0.0)
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    bad = length[..., 0] < 1e-6
    n = n / np.maximum(length, 1e-12)
    n[bad] = (0.0, 0.0, 1.0)
    return n.astype(np.float32)


def luminance(rgb: np.ndarray) -> np.ndarray:
    """Rec. 709 luma of (H, W, >=3) floats in [0, 1] (grey images pass through)."""
    a = np.asarray(rgb, dtype=np.float64)
    if a.ndim == 2:
        return a
    if a.shape[-1] < 3:
        return a[..., 0]
    return a[..., 0] * 0.2126 + a[..., 1] * 0.7152 + a[..., 2] * 0.0722


def gaussian_blur(a: np.ndarray, sigma: float, wrap: bool = True) -> np.ndarray:
    """Separable Gaussian blur of an (H, W) map; sigma in texels (0: unchanged)."""
    a = np.asarray(a, dtype=np.float64)
    if sigma <= 0:
        return a
    r = max(1, int(np.ceil(3 * sigma)))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    for axis in (0, 1):
        n = a.shape[axis]
        idx = np.arange(n)
        out = np.zeros_like(a)
        for off, w in zip(range(-r, r + 1), k, strict=True):
            j = (idx + off) % n if wrap else np.clip(idx + off, 0, n - 1)
            out += w * np.take(a, j, axis=axis)
        a = out
    return a


def height_from_color(rgb: np.ndarray, *, blur: float = 1.0, invert: bool = False) -> np.ndarray:
    """A height guess from a colour image: luminance (bright = high), blurred, stretched to
    [0, 1]. float32 (H, W). The classic "derive the normal map from the colour" of the seed."""
    h = gaussian_blur(luminance(rgb), blur)
    if invert:
        h = 1.0 - h
    lo, hi = float(h.min()), float(h.max())
    h = (h - lo) / (hi - lo) if hi - lo > 1e-12 else np.ones_like(h)
    return h.astype(np.float32)


def _derivative_symbols(shape: tuple[int, int], kernel: str) -> tuple[np.ndarray, np.ndarray]:
    """Fourier symbols of height_gradient (wrap=True): d/dcol and d/drow as (H, W) complex."""
    hgt, wid = shape
    wx = 2 * np.pi * np.fft.fftfreq(wid)[None, :]
    wy = 2 * np.pi * np.fft.fftfreq(hgt)[:, None]
    dx = 1j * np.sin(wx) + 0 * wy
    dy = 1j * np.sin(wy) + 0 * wx
    s = _SMOOTH[kernel]
    if s is not None:
        # symmetric smoothing [a, b, a]: b + 2a cos(w)
        dx = dx * (s[1] + 2 * s[0] * np.cos(wy))
        dy = dy * (s[1] + 2 * s[0] * np.cos(wx))
    return dx, dy


def height_from_normals(normal: np.ndarray, *, kernel: str = "central") -> tuple[np.ndarray, float]:
    """Integrate a tangent-space normal map (DirectX convention) into a height map.

    A least-squares Poisson solve in the Fourier domain (Frankot-Chellappa), periodic, so the
    result tiles seamlessly; `kernel` names the difference operator the normals came from
    (matching it makes height -> normals -> height exact up to a constant and the frequencies
    that operator cannot see). Returns (height in [0, 1], height_scale): the depth range in
    UV units, i.e. the --height-scale at which these normals are the height's true normals.
    A flat map gives (all ones, 0.0)."""
    if kernel not in KERNELS:
        raise ValueError(f"unknown kernel {kernel!r}: expected one of {', '.join(KERNELS)}")
    n = renormalise(normal).astype(np.float64)
    nz = np.maximum(n[..., 2], 1e-3)  # a normal at/below the horizon: clamp the slope
    hgt, wid = n.shape[:2]
    # Slopes of z = h*scale per texel (z in UV units): dz/dcol = -nx/nz / W.
    gx = -n[..., 0] / nz / wid
    gy = -n[..., 1] / nz / hgt
    dx, dy = _derivative_symbols((hgt, wid), kernel)
    den = np.abs(dx) ** 2 + np.abs(dy) ** 2
    if kernel == "sobel":
        # Sobel's [1,2,1] smoothing is zero at the Nyquist frequency, so its inverse blows up
        # 8-bit quantisation noise there. Damp only what the smoothing removed: the penalty
        # (central - sobel) vanishes like w^4 at low frequencies, leaving them exact.
        cx, cy = _derivative_symbols((hgt, wid), "central")
        den = den + SOBEL_DAMPING * (np.abs(cx) ** 2 + np.abs(cy) ** 2 - den)
    num = np.conj(dx) * np.fft.fft2(gx) + np.conj(dy) * np.fft.fft2(gy)
    zf = np.where(den > 1e-12, num / np.where(den > 1e-12, den, 1.0), 0.0)
    z = np.real(np.fft.ifft2(zf))
    lo, hi = float(z.min()), float(z.max())
    if hi - lo < 1e-9:
        return np.ones((hgt, wid), np.float32), 0.0
    return ((z - lo) / (hi - lo)).astype(np.float32), hi - lo


# --- a whole bake: what the input is, the missing maps, the seed's RGBA encoding -------------

SOURCES = ("height", "color", "normal")


def encode_normals(n: np.ndarray) -> np.ndarray:
    """Unit normals -> RGB in [0, 1] as n * 0.5 + 0.5 (the texel encoding every normal map
    here uses: built-in materials, uploads and `bake` output)."""
    return np.clip(np.asarray(n) * 0.5 + 0.5, 0.0, 1.0)


def detect_source(mode: str, pixels: np.ndarray) -> tuple[str, str]:
    """(what a decoded image is -- height, normal or color -- and why): grey is a height,
    RGB that decodes to unit vectors pointing up is a normal map, grey stored as RGB is a
    height, anything else a colour image."""
    if mode in ("L", "LA"):
        return "height", "greyscale"
    rgb = pixels[..., :3].astype(np.float64) * 2 - 1
    length = np.linalg.norm(rgb, axis=-1)
    if np.median(np.abs(length - 1)) < 0.06 and np.mean(rgb[..., 2] > 0.2) > 0.95:
        return "normal", "its RGB decodes to unit vectors pointing up"
    if np.ptp(pixels[..., :3], axis=-1).max() < 1.5 / 255:
        return "height", "grey stored as RGB"
    return "color", "colour that does not decode to normals"


def quantise(a: np.ndarray, bits: int) -> np.ndarray:
    """[0, 1] floats -> uint8 (bits 8) or uint16 (bits 16) texels, rounded."""
    top = 65535 if bits == 16 else 255
    return np.clip(np.rint(a * top), 0, top).astype(np.uint16 if bits == 16 else np.uint8)


def encode_normal_height(
    normals: np.ndarray, height: np.ndarray, *, convention: str = "directx", bits: int = 8
) -> np.ndarray:
    """The seed's normal+height texture: (H, W, 4) texels, normals in RGB (`convention`'s
    green axis), height in A (1 = top)."""
    enc = np.empty(height.shape + (4,), np.float64)
    enc[..., :3] = encode_normals(normals)
    if convention == "opengl":
        enc[..., 1] = 1.0 - enc[..., 1]
    enc[..., 3] = np.clip(height, 0, 1)
    return quantise(enc, bits)


def decode_normals(img: LoadedImage, convention: str = "directx") -> np.ndarray:
    """Unit DirectX-convention normals (H, W, 3) from a decoded RGB(A) normal map."""
    if img.mode in ("L", "LA"):
        raise ValueError("greyscale")
    n = img.pixels[..., :3] * 2.0 - 1.0
    if float(img.pixels[..., 2].max()) < 1.5 / 255:
        # Two-channel (BC5-style) normal map: blue is empty, rebuild z from x and y.
        n[..., 2] = np.sqrt(np.clip(1.0 - n[..., 0] ** 2 - n[..., 1] ** 2, 0.0, 1.0))
    if convention == "opengl":
        n[..., 1] = -n[..., 1]
    return renormalise(n)


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def encode_png(pixels: np.ndarray) -> bytes:
    """PNG bytes of (H, W[, C]) uint8 or uint16 pixels, C in 1..4 (L, LA, RGB, RGBA).

    Pillow cannot write 16-bit RGB(A) or grey+alpha PNGs; this writer can (Up filter)."""
    a = np.asarray(pixels)
    if a.ndim == 2:
        a = a[..., None]
    if a.dtype not in (np.uint8, np.uint16) or a.ndim != 3 or not 1 <= a.shape[2] <= 4:
        raise ValueError(f"encode_png: expected (H, W, 1..4) uint8/uint16, got {a.shape} {a.dtype}")
    h, w, c = a.shape
    depth = 8 if a.dtype == np.uint8 else 16
    ctype = {1: 0, 2: 4, 3: 2, 4: 6}[c]
    rows = np.frombuffer(a.astype(">u2" if depth == 16 else np.uint8).tobytes(), np.uint8)
    rows = rows.reshape(h, -1)
    up = rows.copy()
    up[1:] = rows[1:] - rows[:-1]  # filter 2 (Up), modulo 256 by uint8 wrap-around
    raw = np.concatenate([np.full((h, 1), 2, np.uint8), up], axis=1).tobytes()
    return (
        b"\x89PNG\r\n\x1a\n"
        + _png_chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, ctype, 0, 0, 0))
        + _png_chunk(b"IDAT", zlib.compress(raw, 6))
        + _png_chunk(b"IEND", b"")
    )


def _rgba8(img: LoadedImage) -> np.ndarray:
    """RGBA of a colour file: uint8, or uint16 for a 16-bit file (kept at 16 bits)."""
    a = img.pixels
    if img.mode in ("L", "LA"):
        a = np.concatenate([a[..., :1]] * 3 + ([a[..., 1:2]] if img.has_alpha else []), -1)
    if a.shape[2] == 3:
        a = np.concatenate([a, np.ones(a.shape[:2] + (1,), np.float32)], -1)
    if img.bits == 16:
        return np.clip(np.rint(a * 65535), 0, 65535).astype(np.uint16)
    return np.clip(np.rint(a * 255), 0, 255).astype(np.uint8)


def texture_levels(color: np.ndarray, normal: np.ndarray, height: np.ndarray, bits: int) -> dict:
    """Material.texture_levels() of main: the quantised mip chains of the three maps."""

    def q(levels: list[np.ndarray], dtype: type) -> list[np.ndarray]:
        top = float(np.iinfo(dtype).max)
        return [np.clip(np.rint(lv * top), 0, top).astype(dtype) for lv in levels]

    enc = np.ones(normal.shape[:2] + (4,), np.float32)
    enc[..., :3] = encode_normals(normal)
    return {
        "color": q(
            mip_chain(color.astype(np.float32) / float(np.iinfo(color.dtype).max)), color.dtype.type
        ),
        "normal": q(mip_chain(enc), np.uint8),
        "height": q(
            mip_chain(height.astype(np.float32)[..., None]), np.uint16 if bits > 8 else np.uint8
        ),
    }


def material_maps(
    color=None, normal=None, height=None, convention="directx", invert=False, height_scale=0.05
):
    """material_from_files of main on LoadedImages: (RGBA8 colour, float normals, float
    height, height bits)."""
    h_bits = 8
    if height is not None:
        px = height.pixels
        h = px[..., 0] if height.mode in ("L", "LA") else luminance(px[..., :3])
        h = h.astype(np.float32)
        h_bits = height.bits
    elif normal is not None and normal.has_alpha:
        h = normal.pixels[..., -1]
        h_bits = normal.bits
    else:
        h = None
    if h is not None and invert:
        h = 1.0 - h
    if normal is not None:
        n = decode_normals(normal, convention)
    elif h is not None:
        n = normals_from_height(h, height_scale, kernel="sobel", wrap=True)
    else:
        n = np.array([[[0.0, 0.0, 1.0]]], np.float32)
    if h is None:
        h = np.ones((1, 1), np.float32)
    if color is not None:
        c = _rgba8(color)
    else:
        c = np.full((1, 1, 4), 180, np.uint8)
        c[..., 3] = 255
    return c, n, np.clip(h, 0.0, 1.0).astype(np.float32), h_bits
