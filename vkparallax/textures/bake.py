"""Baking: height -> tangent-space normals, colour -> height, normals -> height.

One implementation shared by the procedural sets and `vkparallax bake`, so a built-in
material and a baked user file agree on what a normal map means.

Units (SPEC §1): a texel of height h lies (1 - h) * height_scale below the polygon, in UV
units. The surface is therefore z(u, v) = h(u, v) * height_scale + const, and its normal is
n ∝ (-dz/du, -dz/dv, 1), with u along image columns (x̂ = image right) and v along image rows
(ŷ = image down): the DirectX convention. One texel is 1/W in u and 1/H in v, so

    n ∝ (-height_scale * W * dh/dcol, -height_scale * H * dh/drow, 1).

Derived with the material's default height scale, the normal map is the true normal of the
geometry the parallax march sees (a different --height-scale at render time makes them
disagree, as in any normal-map workflow). `strength` multiplies the slope on top of that.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, UsageError
from .io import LoadedImage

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
        raise UsageError(f"unknown kernel {kernel!r}: expected one of {', '.join(KERNELS)}")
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
        raise UsageError(f"unknown kernel {kernel!r}: expected one of {', '.join(KERNELS)}")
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
        raise InputError(
            f"cannot use normal map {img.path}: it is greyscale (expected RGB normals; "
            "for a height map use --height)"
        )
    n = img.pixels[..., :3] * 2.0 - 1.0
    if float(img.pixels[..., 2].max()) < 1.5 / 255:
        # Two-channel (BC5-style) normal map: blue is empty, rebuild z from x and y.
        n[..., 2] = np.sqrt(np.clip(1.0 - n[..., 0] ** 2 - n[..., 1] ** 2, 0.0, 1.0))
    if convention == "opengl":
        n[..., 1] = -n[..., 1]
    return renormalise(n)


@dataclass
class Baked:
    """The maps one bake made: unit normals (H, W, 3), height (H, W) in [0, 1], the height
    scale they belong together at, whether the height has more than 8 bits of information,
    and how it was done (for the user)."""

    normals: np.ndarray
    height: np.ndarray
    height_scale: float
    precise: bool
    how: str


def bake_maps(
    img: LoadedImage,
    source: str,
    *,
    height_scale: float = 0.05,
    kernel: str | None = None,
    strength: float = 1.0,
    wrap: bool = True,
    invert: bool = False,
    blur: float = 1.0,
    input_convention: str = "directx",
) -> Baked:
    """Normals and height from one decoded image that is a `source` (SOURCES): a height map
    gives normals (kernel, default sobel), a colour image a guessed height first, a normal map
    an integrated height (kernel: the one it was made with, default central) whose height
    scale comes out of the integration."""
    if source not in SOURCES:
        raise UsageError(f"bad bake source {source!r}: expected one of {', '.join(SOURCES)}")
    kernel = kernel or ("central" if source == "normal" else "sobel")
    precise = img.bits > 8
    if source == "normal":
        n = decode_normals(img, input_convention)
        h, height_scale = height_from_normals(n, kernel=kernel)
        how = f"normals from the input, height integrated (Poisson, {kernel} operator)"
        return Baked(n, h, height_scale, True, how)
    px = img.pixels
    if source == "height":
        h = px[..., 0] if img.mode in ("L", "LA") else luminance(px[..., :3])
        h = 1.0 - h if invert else h
    else:
        h = height_from_color(
            px[..., :3] if px.shape[2] >= 3 else px[..., 0], blur=blur, invert=invert
        )
        precise = precise or blur > 0
    n = normals_from_height(h, height_scale, strength=strength, kernel=kernel, wrap=wrap)
    how = (
        f"normals {kernel}, strength {strength:g}, "
        f"{'wrap-around' if wrap else 'extrapolated'} borders"
    )
    return Baked(n, np.asarray(h, np.float32), height_scale, precise, how)
