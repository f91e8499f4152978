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

import numpy as np

from ..errors import UsageError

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
