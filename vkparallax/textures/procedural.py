"""Built-in procedural materials: deterministic (seeded numpy), 512x512, no downloads.

Each set's normal map is derived from its height with `bake.normals_from_height` at the set's
own default height_scale, so the shading normals match the geometry the march sees (the same
function `vkparallax bake` uses). Heights are in [0, 1], 1 = the polygon plane (spec §1).
A built set is kept on disk between processes (textures/cache.py), so a process reads it back
instead of building it again.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from .bake import gaussian_blur, normals_from_height
from .cache import on_disk
from .material import Material

SIZE = 512


def _smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def fractal_noise(
    shape: tuple[int, int], seed: int, beta: float = 2.0, cutoff: float = 0.0
) -> np.ndarray:
    """Periodic (tiling) 1/f^beta noise in [0, 1]: white noise shaped in the Fourier domain.

    cutoff: drop frequencies below this (cycles per image), so large blotches vanish."""
    rng = np.random.default_rng(seed)
    white = rng.standard_normal(shape)
    fy = np.fft.fftfreq(shape[0])[:, None] * shape[0]
    fx = np.fft.rfftfreq(shape[1])[None, :] * shape[1]
    f = np.hypot(fx, fy)
    amp = np.where(f > max(cutoff, 0.5), 1.0 / np.maximum(f, 1.0) ** (beta / 2), 0.0)
    a = np.fft.irfft2(np.fft.rfft2(white) * amp, s=shape)
    lo, hi = a.min(), a.max()
    return ((a - lo) / (hi - lo)).astype(np.float64)


def _rgba(rgb: np.ndarray) -> np.ndarray:
    out = np.full(rgb.shape[:2] + (4,), 255, np.uint8)
    out[..., :3] = np.clip(np.rint(rgb * 255), 0, 255).astype(np.uint8)
    return out


def _finish(
    name: str,
    color: np.ndarray,
    height: np.ndarray,
    height_scale: float,
    description: str,
    wrap: bool = True,
    roughness: np.ndarray | float = 0.6,
    metallic: np.ndarray | float = 0.0,
    **defaults: object,
) -> Material:
    height = np.clip(height, 0.0, 1.0).astype(np.float32)
    normal = normals_from_height(height, height_scale, kernel="sobel", wrap=wrap)
    return Material(
        name=name,
        color=_rgba(color),
        normal=normal,
        height=height,
        height_scale=height_scale,
        height_bits=8,
        description=description,
        defaults=dict(defaults),
        orm=_orm(height, roughness, metallic),
        orm_maps=("occlusion", "roughness", "metallic"),
    )


def _orm(height: np.ndarray, roughness: np.ndarray | float, metallic: np.ndarray | float):
    """(H, W, 3) uint8 packed occlusion, roughness, metallic for --shading pbr: occlusion
    from the height (the deepest texels get 45 % of the environment light)."""
    out = np.empty(height.shape + (3,), np.float64)
    out[..., 0] = 0.45 + 0.55 * np.sqrt(height)
    out[..., 1] = roughness
    out[..., 2] = metallic
    return np.clip(np.rint(out * 255), 0, 255).astype(np.uint8)


@functools.cache
@on_disk
def bricks() -> Material:
    """Running-bond bricks, 8 courses x 4 bricks, bevelled, with deep grey mortar joints."""
    n = SIZE
    rows, cols = 8, 4
    bh, bw = n // rows, n // cols  # 64 x 128 texels
    mortar = 5.0  # half-width of a joint in texels... the joint is 2*mortar wide
    y, x = np.mgrid[0:n, 0:n].astype(np.float64) + 0.5
    row = (y // bh).astype(int)
    xs = (x + (row % 2) * (bw / 2)) % n  # every other course shifted by half a brick
    col = (xs // bw).astype(int)
    # Distance to the nearest joint centre line, in texels.
    dy = np.minimum(y % bh, bh - y % bh)
    dx = np.minimum(xs % bw, bw - xs % bw)
    edge = np.minimum(dx, dy)
    rng = np.random.default_rng(1)
    brick_id = (row * cols + col) % (rows * cols)
    tone = rng.uniform(-1, 1, rows * cols)[brick_id]
    grain = fractal_noise((n, n), seed=2, beta=1.2)
    chips = fractal_noise((n, n), seed=3, beta=2.2)
    bevel = _smoothstep(mortar, mortar + 6.0, edge)  # 0 in the joint -> 1 on the face
    face = 1.0 - 0.06 * (chips - 0.5) ** 2 * 4 - 0.03 * grain
    mortar_h = 0.12 + 0.08 * grain
    height = mortar_h + (face - mortar_h) * bevel
    brick_rgb = np.stack([0.62 + 0.08 * tone, 0.24 + 0.04 * tone, 0.16 + 0.02 * tone], -1)
    brick_rgb = brick_rgb * (0.85 + 0.3 * grain)[..., None]
    mortar_rgb = np.stack([0.58, 0.57, 0.54]) * (0.8 + 0.35 * grain)[..., None]
    t = _smoothstep(mortar, mortar + 2.0, edge)[..., None]
    color = mortar_rgb * (1 - t) + brick_rgb * t
    return _finish(
        "bricks",
        color,
        height,
        0.06,
        "running-bond red bricks with deep grey mortar joints: occlusion and the steep "
        "joint walls POM is for",
        roughness=0.95 - 0.2 * t[..., 0] + 0.05 * (grain - 0.5),
    )


@functools.cache
@on_disk
def cobbles() -> Material:
    """Rounded stones on a jittered (tiling) Voronoi grid, with sandy gaps."""
    n = SIZE
    g = 7  # cells per side
    rng = np.random.default_rng(11)
    pts = (np.mgrid[0:g, 0:g].transpose(1, 2, 0) + rng.uniform(0.15, 0.85, (g, g, 2))) / g
    y, x = (np.mgrid[0:n, 0:n].astype(np.float64) + 0.5) / n
    cy = np.floor(y * g).astype(int)
    cx = np.floor(x * g).astype(int)
    d1 = np.full((n, n), np.inf)
    d2 = np.full((n, n), np.inf)
    id1 = np.zeros((n, n), int)
    for oy in (-1, 0, 1):
        for ox in (-1, 0, 1):
            jy, jx = cy + oy, cx + ox
            p = pts[jy % g, jx % g]  # wrap: the pattern tiles
            py = p[..., 0] + np.floor_divide(jy, g)
            px = p[..., 1] + np.floor_divide(jx, g)
            d = np.hypot(py - y, px - x)
            closer = d < d1
            d2 = np.where(closer, d1, np.minimum(d2, d))
            id1 = np.where(closer, (jy % g) * g + jx % g, id1)
            d1 = np.where(closer, d, d1)
    # Distance to the cell border ~ (d2 - d1)/2, in UV; a stone is a dome of that profile.
    border = (d2 - d1) * 0.5 * n  # texels
    r = 0.5 * n / g  # nominal stone radius in texels
    gap = 3.0
    prof = np.clip((border - gap) / (r * 0.8), 0.0, 1.0)
    # Round off the crease the border distance has along each cell's medial axis.
    prof = np.minimum(prof, gaussian_blur(prof, 4.0))
    radial = np.clip(1.0 - (d1 * n / (1.4 * r)) ** 2, 0.0, 1.0)
    dome = np.sqrt(1.0 - (1.0 - prof) ** 2) * (0.75 + 0.25 * radial)
    tone = rng.uniform(-1, 1, g * g)[id1]
    rough = fractal_noise((n, n), seed=12, beta=1.8)
    stone_h = 0.35 + 0.6 * dome + 0.05 * (rough - 0.5) + 0.05 * tone * dome
    sand = 0.08 + 0.1 * fractal_noise((n, n), seed=13, beta=0.8)
    height = np.where(border > gap, stone_h, sand)
    height = np.maximum(height, sand)
    stone_rgb = np.stack([0.50 + 0.06 * tone, 0.47 + 0.04 * tone, 0.43 + 0.02 * tone], -1)
    stone_rgb = stone_rgb * ((0.8 + 0.4 * rough) * (0.8 + 0.2 * dome))[..., None]
    sand_rgb = np.stack([0.55, 0.46, 0.33]) * (0.7 + 0.5 * sand)[..., None]
    t = _smoothstep(gap - 0.5, gap + 1.5, border)[..., None]
    color = sand_rgb * (1 - t) + stone_rgb * t
    return _finish(
        "cobbles",
        color,
        height,
        0.08,
        "rounded cobblestones with sandy gaps: smooth curved silhouettes and self-occlusion "
        "on round shapes",
        roughness=0.9 - 0.45 * t[..., 0],
    )


@functools.cache
@on_disk
def shapes() -> Material:
    """The classic four: a dome, a pyramid, a hole and a ring on one flat plane."""
    n = SIZE
    base = 0.5  # the plane: the dome, pyramid and ring rise to 1 (the polygon), the hole to 0
    y, x = (np.mgrid[0:n, 0:n].astype(np.float64) + 0.5) / n
    height = np.full((n, n), base)
    r = 0.17
    # top-left: a dome (hemisphere profile)
    d = np.hypot(x - 0.25, y - 0.25) / r
    height = np.where(d < 1, base + (1 - base) * np.sqrt(np.clip(1 - d * d, 0, 1)), height)
    # top-right: a square pyramid
    p = np.maximum(np.abs(x - 0.75), np.abs(y - 0.25)) / r
    height = np.where(p < 1, base + (1 - base) * (1 - p), height)
    # bottom-left: a hole (spherical bowl down to 0)
    d = np.hypot(x - 0.25, y - 0.75) / r
    height = np.where(d < 1, base - base * np.sqrt(np.clip(1 - d * d, 0, 1)), height)
    # bottom-right: a ring (torus, round cross-section)
    rr, tube = 0.6 * r, 0.4 * r
    t = np.abs(np.hypot(x - 0.75, y - 0.75) - rr) / tube
    height = np.where(t < 1, base + (1 - base) * np.sqrt(np.clip(1 - t * t, 0, 1)), height)
    # Colour: a light checkerboard so the parallax shift is visible, shapes tinted by quadrant.
    check = ((np.floor(x * 16) + np.floor(y * 16)) % 2)[..., None]
    plane = np.array([0.80, 0.78, 0.72]) * (0.9 + 0.1 * check)
    tint = np.where(
        (x < 0.5)[..., None],
        np.where((y < 0.5)[..., None], [0.85, 0.35, 0.25], [0.25, 0.45, 0.85]),
        np.where((y < 0.5)[..., None], [0.95, 0.75, 0.25], [0.30, 0.70, 0.35]),
    )
    on_shape = (np.abs(height - base) > 1e-6)[..., None]
    color = np.where(on_shape, tint * (0.9 + 0.1 * check), plane)
    return _finish(
        "shapes",
        color,
        height,
        0.1,
        "the classic four on a flat plane at h=0.5: a dome, a pyramid (top row), a hole and "
        "a ring: known geometry to judge each marching method",
        wrap=True,
        # the four shapes are metals, each tinted by its colour; the plane is not
        roughness=np.where(on_shape[..., 0], 0.3, 0.55) + 0.05 * check[..., 0],
        metallic=np.where(on_shape[..., 0], 1.0, 0.0),
    )


@functools.cache
@on_disk
def noise() -> Material:
    """Fine tiling fractal noise down to single texels: stresses mipmaps and aliasing."""
    n = SIZE
    h = fractal_noise((n, n), seed=21, beta=1.0, cutoff=8.0)
    h = _smoothstep(0.15, 0.85, h)
    speck = fractal_noise((n, n), seed=22, beta=0.3)
    base = np.array([0.35, 0.55, 0.60])
    hi = np.array([0.95, 0.90, 0.75])
    color = base * (1 - h[..., None]) + hi * h[..., None]
    color = color * (0.85 + 0.3 * speck)[..., None]
    return _finish(
        "noise",
        color,
        h,
        0.03,
        "fine tiling fractal noise with detail down to one texel: shows mip filtering and "
        "aliasing at distance and grazing angles",
        roughness=0.35 + 0.5 * speck,
    )


BUILTIN: dict[str, Callable[[], Material]] = {
    "bricks": bricks,
    "cobbles": cobbles,
    "shapes": shapes,
    "noise": noise,
}
"""Built-in materials by name, in listing order; the first is the default."""
