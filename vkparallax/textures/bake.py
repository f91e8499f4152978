"""Baking: height -> tangent-space normals, colour -> height, normals -> height.

One implementation shared by the procedural sets and `vkparallax bake`, so a built-in
material and a baked user file agree on what a normal map means.

Units (spec §1): a texel of height h lies (1 - h) * height_scale below the polygon, in UV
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
from numpy.typing import ArrayLike

from ..errors import InputError, UsageError
from ..imageio.images import LoadedImage
from .maps import RowMap, array_map, image_map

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
    sl: list[slice | int] = [slice(None)] * a.ndim
    sl[axis] = edge
    src_e: list[slice | int] = [slice(None)] * a.ndim
    src_e[axis] = edge
    src_i: list[slice | int] = [slice(None)] * a.ndim
    src_i[axis] = inner
    out[tuple(sl)] = 2 * a[tuple(src_e)] - a[tuple(src_i)]
    return out


def _padded_rows(h: RowMap, r0: int, r1: int, wrap: bool) -> np.ndarray:
    """Rows r0-1 .. r1 of a one-channel map as float64 (r1 - r0 + 2, W): beyond the borders
    the rows `_shift` gives there (wrapped around, or extrapolated linearly)."""
    n = h.height
    if wrap or n == 1:
        return h.gather(np.arange(r0 - 1, r1 + 1) % n)[..., 0].astype(np.float64)
    real = h.rows(max(0, r0 - 1), min(n, r1 + 1))[..., 0].astype(np.float64)
    parts = [real]
    if r0 == 0:
        parts.insert(0, (2 * real[0] - real[1])[None])
    if r1 == n:
        parts.append((2 * real[-1] - real[-2])[None])
    return np.concatenate(parts) if len(parts) > 1 else real


def _gradient_rows(
    h: RowMap, r0: int, r1: int, kernel: str, wrap: bool
) -> tuple[np.ndarray, np.ndarray]:
    """height_gradient's rows r0..r1 from the map's rows r0-1..r1 (same values, bit for bit,
    as the whole-array computation: every step is elementwise along rows)."""
    n, w = h.height, h.width
    hb = _padded_rows(h, r0, r1, wrap)
    gxb = 0.5 * (_shift(hb, 1, 1, wrap) - _shift(hb, -1, 1, wrap))
    if not wrap and n > 1:
        # At the top and bottom borders _shift extrapolates gx itself, which is not gx of
        # the extrapolated height row (equal in exact arithmetic, not in floating point).
        if r0 == 0:
            gxb[0] = 2 * gxb[1] - gxb[2]
        if r1 == n:
            gxb[-1] = 2 * gxb[-2] - gxb[-3]
    gy = 0.5 * (hb[2:] - hb[:-2])
    s = _SMOOTH[kernel]
    if s is not None and n > 1:
        gx = s[0] * gxb[:-2] + s[1] * gxb[1:-1] + s[2] * gxb[2:]
    else:
        gx = gxb[1:-1]
    if s is not None and w > 1:
        gy = s[0] * _shift(gy, -1, 1, wrap) + s[1] * gy + s[2] * _shift(gy, 1, 1, wrap)
    return gx, gy


def _check_kernel(kernel: str) -> None:
    if kernel not in KERNELS:
        raise UsageError(f"unknown kernel {kernel!r}: expected one of {', '.join(KERNELS)}")


def _as_float(a: ArrayLike) -> np.ndarray:
    a = np.asarray(a)
    return a if a.dtype.kind == "f" else a.astype(np.float64)


def height_gradient(
    height: np.ndarray, kernel: str = "sobel", wrap: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """(dh/dcol, dh/drow) per texel of an (H, W) height map, float64."""
    _check_kernel(kernel)
    h = _as_float(height)
    return _gradient_rows(array_map(h), 0, h.shape[0], kernel, wrap)


def normals_map(
    height: RowMap,
    height_scale: float = 0.05,
    *,
    strength: float = 1.0,
    kernel: str = "sobel",
    wrap: bool = True,
) -> RowMap:
    """normals_from_height of a one-channel map, made a row band at a time (each band reads
    one row more above and below)."""
    _check_kernel(kernel)
    k = float(height_scale) * float(strength)
    hgt, wid = height.height, height.width

    def rows(r0: int, r1: int) -> np.ndarray:
        gx, gy = _gradient_rows(height, r0, r1, kernel, wrap)
        n = np.empty(gx.shape + (3,), np.float64)
        n[..., 0] = -k * wid * gx
        n[..., 1] = -k * hgt * gy
        n[..., 2] = 1.0
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        return n.astype(np.float32)

    return RowMap(wid, hgt, 3, rows)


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
    m = array_map(_as_float(height))
    return normals_map(m, height_scale, strength=strength, kernel=kernel, wrap=wrap).full()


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


def _kernel(sigma: float) -> tuple[int, np.ndarray]:
    r = max(1, int(np.ceil(3 * sigma)))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    return r, k / k.sum()


def _blur_rows(a: RowMap, r0: int, r1: int, sigma: float, wrap: bool) -> np.ndarray:
    """gaussian_blur's rows r0..r1 (float64 (r1 - r0, W)) from rows r0-r .. r1+r of `a`."""
    r, k = _kernel(sigma)
    n, rows = a.height, r1 - r0
    j = np.arange(r0 - r, r1 + r)
    block = a.gather(j % n if wrap else np.clip(j, 0, n - 1))[..., 0].astype(np.float64)
    out = np.zeros((rows, a.width))
    for i, w in enumerate(k):
        out += w * block[i : i + rows]
    cols = np.arange(a.width)
    across = np.zeros_like(out)
    for off, w in zip(range(-r, r + 1), k, strict=True):
        c = (cols + off) % a.width if wrap else np.clip(cols + off, 0, a.width - 1)
        across += w * np.take(out, c, axis=1)
    return across


def gaussian_blur(a: np.ndarray, sigma: float, wrap: bool = True) -> np.ndarray:
    """Separable Gaussian blur of an (H, W) map; sigma in texels (0: unchanged)."""
    a = np.asarray(a, dtype=np.float64)
    if sigma <= 0:
        return a
    m = array_map(a)
    blurred = RowMap(
        a.shape[1], a.shape[0], 1, lambda r0, r1: _blur_rows(m, r0, r1, sigma, wrap)[..., None]
    )
    return blurred.full(np.float64)[..., 0]


def _luma_map(rgb: RowMap) -> RowMap:
    """luminance of each band (one channel, float64); one channel passes through."""
    if rgb.channels == 1:
        return rgb.map(lambda x: x.astype(np.float64))
    return rgb.map(lambda x: luminance(x)[..., None], 1)


def color_height_map(rgb: RowMap, *, blur: float = 1.0, invert: bool = False) -> RowMap:
    """height_from_color of a colour (3 channels) or grey (1) map in bands: one pass finds
    the range of the blurred luminance, the rows are then made again and stretched."""
    luma = _luma_map(rgb)

    def blurred(r0: int, r1: int) -> np.ndarray:
        h = _blur_rows(luma, r0, r1, blur, True) if blur > 0 else luma.rows(r0, r1)[..., 0]
        return 1.0 - h if invert else h

    lo, hi = np.inf, -np.inf
    step = luma.band()
    for r0 in range(0, luma.height, step):
        b = blurred(r0, min(luma.height, r0 + step))
        lo, hi = min(lo, float(b.min())), max(hi, float(b.max()))

    def rows(r0: int, r1: int) -> np.ndarray:
        h = blurred(r0, r1)
        h = (h - lo) / (hi - lo) if hi - lo > 1e-12 else np.ones_like(h)
        return h.astype(np.float32)[..., None]

    return RowMap(luma.width, luma.height, 1, rows)


def height_from_color(rgb: np.ndarray, *, blur: float = 1.0, invert: bool = False) -> np.ndarray:
    """A height guess from a colour image: luminance (bright = high), blurred, stretched to
    [0, 1]. float32 (H, W). The classic "derive the normal map from the colour" of the seed."""
    a = np.asarray(rgb)
    m = array_map(a if a.ndim == 2 or a.shape[-1] >= 3 else a[..., 0])
    return color_height_map(m, blur=blur, invert=invert).full()[..., 0]


def _symbols(
    wx: np.ndarray, wy: np.ndarray, kernel: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """conj of the Fourier symbols of height_gradient (wrap=True), d/dcol and d/drow, and
    the denominator of the least-squares solve, at column frequencies wx (1, n) and row
    frequencies wy (m, 1)."""
    sx, sy = np.sin(wx), np.sin(wy)
    s = _SMOOTH[kernel]
    # symmetric smoothing [a, b, a]: b + 2a cos(w) across the derivative
    mx = s[1] + 2 * s[0] * np.cos(wy) if s is not None else np.ones_like(wy)
    my = s[1] + 2 * s[0] * np.cos(wx) if s is not None else np.ones_like(wx)
    ax, ay = sx * mx, sy * my  # dx = i*ax, dy = i*ay
    den = ax**2 + ay**2
    if kernel == "sobel":
        # Sobel's [1,2,1] smoothing is zero at the Nyquist frequency, so its inverse blows up
        # 8-bit quantisation noise there. Damp only what the smoothing removed: the penalty
        # (central - sobel) vanishes like w^4 at low frequencies, leaving them exact.
        den = den + SOBEL_DAMPING * (sx**2 + sy**2 - den)
    return -1j * ax, -1j * ay, den


def integrate_normals(normal: RowMap, *, kernel: str = "central") -> tuple[np.ndarray, float]:
    """height_from_normals of a normal map given in bands. The slopes are gathered as two
    float32 images (8 bytes a texel) and solved with real float32 FFTs (half spectra,
    complex64): about 20 bytes a texel at the peak."""
    _check_kernel(kernel)
    hgt, wid = normal.height, normal.width
    gx = np.empty((hgt, wid), np.float32)
    gy = np.empty((hgt, wid), np.float32)
    step = normal.band()
    for r0 in range(0, hgt, step):
        r1 = min(hgt, r0 + step)
        n = renormalise(normal.rows(r0, r1))
        nz = np.maximum(n[..., 2], 1e-3)  # a normal at/below the horizon: clamp the slope
        # Slopes of z = h*scale per texel (z in UV units): dz/dcol = -nx/nz / W.
        gx[r0:r1] = -n[..., 0] / nz / wid
        gy[r0:r1] = -n[..., 1] / nz / hgt
    spec = np.fft.rfft2(gx)
    del gx
    spec_y = np.fft.rfft2(gy)
    del gy
    wx = 2 * np.pi * np.fft.rfftfreq(wid)[None, :]
    wy = 2 * np.pi * np.fft.fftfreq(hgt)[:, None]
    step = max(1, (4 << 20) // max(1, spec.shape[1]))
    for r0 in range(0, hgt, step):
        r1 = min(hgt, r0 + step)
        cx, cy, den = _symbols(wx, wy[r0:r1], kernel)
        num = cx * spec[r0:r1] + cy * spec_y[r0:r1]
        ok = den > 1e-12
        spec[r0:r1] = np.where(ok, num / np.where(ok, den, 1.0), 0.0)
    del spec_y
    z = np.fft.irfft2(spec, s=(hgt, wid))
    del spec
    lo, hi = float(z.min()), float(z.max())
    if hi - lo < 1e-9:
        return np.ones((hgt, wid), np.float32), 0.0
    z -= lo
    z /= hi - lo
    return z.astype(np.float32, copy=False), hi - lo


def height_from_normals(normal: np.ndarray, *, kernel: str = "central") -> tuple[np.ndarray, float]:
    """Integrate a tangent-space normal map (DirectX convention) into a height map.

    A least-squares Poisson solve in the Fourier domain (Frankot-Chellappa), periodic, so the
    result tiles seamlessly; `kernel` names the difference operator the normals came from
    (matching it makes height -> normals -> height exact up to a constant and the frequencies
    that operator cannot see). Returns (height in [0, 1], height_scale): the depth range in
    UV units, i.e. the --height-scale at which these normals are the height's true normals.
    A flat map gives (all ones, 0.0). Computed in float32 (integrate_normals)."""
    _check_kernel(kernel)
    return integrate_normals(array_map(np.asarray(normal, np.float32)), kernel=kernel)


# --- a whole bake: what the input is, the missing maps, the seed's RGBA encoding -------------

SOURCES = ("height", "color", "normal")


def encode_normals(n: np.ndarray) -> np.ndarray:
    """Unit normals -> RGB in [0, 1] as n * 0.5 + 0.5 (the texel encoding every normal map
    here uses: built-in materials, uploads and `bake` output)."""
    return np.clip(np.asarray(n) * 0.5 + 0.5, 0.0, 1.0)


def detect_source(mode: str, img: LoadedImage | np.ndarray) -> tuple[str, str]:
    """(what a decoded image is -- height, normal or color -- and why): grey is a height,
    RGB that decodes to unit vectors pointing up is a normal map, grey stored as RGB is a
    height, anything else a colour image. `img`: the LoadedImage (or float pixels in
    [0, 1]); looked at in bands, with the exact median of the whole image."""
    if mode in ("L", "LA"):
        return "height", "greyscale"
    if isinstance(img, np.ndarray):
        img = LoadedImage(None, np.asarray(img, np.float32), mode, 16)
    px = image_map(img, slice(0, 3))
    total, near, up, ptp = px.height * px.width, 0, 0, 0.0
    below, above = -np.inf, np.inf  # largest deviation < T, smallest >= T
    t = 0.06
    for band in px.bands():
        rgb = band.astype(np.float64) * 2 - 1
        dev = np.abs(np.linalg.norm(rgb, axis=-1) - 1)
        small = dev < t
        near += int(small.sum())
        if small.any():
            below = max(below, float(dev[small].max()))
        if not small.all():
            above = min(above, float(dev[~small].min()))
        up += int((rgb[..., 2] > 0.2).sum())
        ptp = max(ptp, float(np.ptp(band, axis=-1).max()))
    # median(dev) < T, without sorting 134 M values: count those below T; for an even count
    # the median is the mean of the middle two, which can straddle T.
    k = total // 2
    if total % 2:
        median_small = near >= k + 1
    else:
        median_small = near >= k + 1 or (near == k and (below + above) / 2 < t)
    if median_small and up / total > 0.95:
        return "normal", "its RGB decodes to unit vectors pointing up"
    if ptp < 1.5 / 255:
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
    green axis), height in A (1 = top). Elementwise, so bands of rows may be encoded apart."""
    enc = np.empty(height.shape + (4,), np.float64)
    enc[..., :3] = encode_normals(normals)
    if convention == "opengl":
        enc[..., 1] = 1.0 - enc[..., 1]
    enc[..., 3] = np.clip(height, 0, 1)
    return quantise(enc, bits)


def normals_of_image(img: LoadedImage, convention: str = "directx") -> RowMap:
    """decode_normals in bands: unit DirectX-convention normals of an RGB(A) normal map."""
    if img.mode in ("L", "LA"):
        raise InputError(
            f"cannot use normal map {img.path}: it is greyscale (expected RGB normals; "
            "for a height map use --height)"
        )
    # Two-channel (BC5-style) normal map: blue is empty, rebuild z from x and y.
    blue = np.asarray(img.data[..., 2].max()).astype(np.float32) / img.top
    two = float(blue) < 1.5 / 255

    def rows(r0: int, r1: int) -> np.ndarray:
        n = img.float_rows(r0, r1)[..., :3] * 2.0 - 1.0
        if two:
            n[..., 2] = np.sqrt(np.clip(1.0 - n[..., 0] ** 2 - n[..., 1] ** 2, 0.0, 1.0))
        if convention == "opengl":
            n[..., 1] = -n[..., 1]
        return renormalise(n)

    return RowMap(img.data.shape[1], img.data.shape[0], 3, rows)


def decode_normals(img: LoadedImage, convention: str = "directx") -> np.ndarray:
    """Unit DirectX-convention normals (H, W, 3) from a decoded RGB(A) normal map."""
    return normals_of_image(img, convention).full()


def height_of_image(img: LoadedImage) -> RowMap:
    """The height an image holds: grey is the value itself, colour its luminance (float64;
    = R for grey stored as RGB)."""
    if img.mode in ("L", "LA"):
        return image_map(img, slice(0, 1))
    return _luma_map(image_map(img, slice(0, 3)))


@dataclass
class Baked:
    """The maps one bake made, as row-band maps: unit normals (H, W, 3), height (H, W, 1) in
    [0, 1], the height scale they belong together at, whether the height has more than 8
    bits of information, and how it was done (for the user)."""

    normal_map: RowMap
    height_map: RowMap
    height_scale: float
    precise: bool
    how: str

    @property
    def normals(self) -> np.ndarray:
        """The whole (H, W, 3) float32 normals (12 bytes a texel: small maps and tests)."""
        return self.normal_map.full()

    @property
    def height(self) -> np.ndarray:
        """The whole (H, W) float32 height."""
        return self.height_map.full()[..., 0]

    def encode(self, convention: str = "directx", bits: int = 8) -> np.ndarray:
        """encode_normal_height of the two maps, a band at a time."""
        h, w = self.height_map.height, self.height_map.width
        out = np.empty((h, w, 4), np.uint16 if bits == 16 else np.uint8)
        step = self.normal_map.band()
        for r0 in range(0, h, step):
            r1 = min(h, r0 + step)
            n, hh = self.normal_map.rows(r0, r1), self.height_map.rows(r0, r1)[..., 0]
            out[r0:r1] = encode_normal_height(n, hh, convention=convention, bits=bits)
        return out

    def height_texels(self, bits: int = 8) -> np.ndarray:
        """The height alone as (H, W, 1) texels of `bits`."""
        return self.height_map.map(lambda h: quantise(np.clip(h, 0, 1), bits)).full(
            np.uint16 if bits == 16 else np.uint8
        )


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
    scale comes out of the integration. Only the integration holds whole-image floats."""
    if source not in SOURCES:
        raise UsageError(f"bad bake source {source!r}: expected one of {', '.join(SOURCES)}")
    kernel = kernel or ("central" if source == "normal" else "sobel")
    _check_kernel(kernel)
    precise = img.bits > 8
    if source == "normal":
        n = normals_of_image(img, input_convention)
        h, height_scale = integrate_normals(n, kernel=kernel)
        how = f"normals from the input, height integrated (Poisson, {kernel} operator)"
        return Baked(n, array_map(h), height_scale, True, how)
    if source == "height":
        hmap = height_of_image(img)
        hmap = hmap.map(lambda x: 1.0 - x) if invert else hmap
    else:
        rgb = image_map(img, slice(0, 3) if img.data.shape[2] >= 3 else slice(0, 1))
        hmap = color_height_map(rgb, blur=blur, invert=invert)
        precise = precise or blur > 0
    n = normals_map(hmap, height_scale, strength=strength, kernel=kernel, wrap=wrap)
    how = (
        f"normals {kernel}, strength {strength:g}, "
        f"{'wrap-around' if wrap else 'extrapolated'} borders"
    )
    return Baked(n, hmap.map(lambda x: np.asarray(x, np.float32)), height_scale, precise, how)
