"""Environment occlusion from the height field in numpy (spec §7.4, docs/pbr.md), twice:

- the renderer's model, for the reference renderer: per texel the steepest rise in 8
  azimuths (`horizon_slopes`, glsl/horizon.comp's twin), the visibility they give at the
  height scale in the ORM texture's alpha (vkparallax/textures/occlusion.py, shared with the
  renderer), sampled as the shader samples it (`sky`), and the diffuse (multi-bounce) and
  specular factors it gives (glsl/occlusion.glsl);
- independently of it, the brute force the model is held to (`brute_visibility`): many
  cosine-weighted directions per point, each ray marched over the height field in small
  steps until it is hidden or rises above the relief.

Both read the height field as the device does: the uploaded level-0 texels, bilinear, repeat
addressing, the surface point at height h (0..1) times the height scale D (uv units)."""

from __future__ import annotations

import hashlib

import numpy as np

from ..heightfield import HORIZON_AZIMUTHS, HORIZON_STEPS, horizon_distances
from ..scene import Scene, height_scale_of
from ..textures.material import Material
from ..textures.occlusion import orm_with_sky, visibility
from .sampling import Sampler


def height_texels(material: Material) -> np.ndarray:
    """(H, W) float64: the height map's level 0 as the device's cells hold it (16-bit)."""
    t = material.texture_levels()["height"].levels[0][..., 0]
    h16 = t.astype(np.float64) * (257.0 if t.dtype == np.uint8 else 1.0)
    return h16 / 65535.0


def bilinear(heights: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Heights at texel-centre coordinates q (..., 2) (texel i's centre at i), repeat."""
    hh, ww = heights.shape
    c = np.floor(q)
    f = q - c
    i0 = np.mod(c[..., 0], ww).astype(np.int64)
    j0 = np.mod(c[..., 1], hh).astype(np.int64)
    i1, j1 = (i0 + 1) % ww, (j0 + 1) % hh
    fx, fy = f[..., 0], f[..., 1]
    top = heights[j0, i0] * (1 - fx) + heights[j0, i1] * fx
    bottom = heights[j1, i0] * (1 - fx) + heights[j1, i1] * fx
    return top * (1 - fy) + bottom * fy


def horizon_slopes(heights: np.ndarray, texels: np.ndarray) -> np.ndarray:
    """(N, 8) glsl/horizon.comp's slopes at texels (N, 2) integer (i, j): per azimuth k * 45
    degrees the steepest rise (height per uv unit, >= 0) over its geometric distances."""
    hh, ww = heights.shape
    size = np.array([ww, hh], np.float64)
    q0 = np.asarray(texels, np.float64)
    h0 = bilinear(heights, q0)
    first, growth = horizon_distances((ww, hh))
    out = np.zeros((len(q0), HORIZON_AZIMUTHS))
    for k in range(HORIZON_AZIMUTHS):
        a = k * np.pi / 4
        d = np.array([np.cos(a), np.sin(a)]) * size
        t = first
        for _ in range(HORIZON_STEPS):
            out[:, k] = np.maximum(out[:, k], (bilinear(heights, q0 + t * d) - h0) / t)
            t *= growth
    return out


def diffuse_occlusion(v: np.ndarray, albedo: np.ndarray) -> np.ndarray:
    """(N, 3) Jimenez et al. 2016's multi-bounce fit, at most 1 (occlusion.glsl)."""
    v = v[:, None]
    a = 2.0404 * albedo - 0.3324
    b = -4.7951 * albedo + 0.6417
    c = 2.7552 * albedo + 0.6903
    return np.maximum(v, np.minimum(((v * a + b) * v + c) * v, 1.0))


def specular_occlusion(v: np.ndarray, nv: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """(N,) Lagarde and de Rousiers 2014's specular occlusion (occlusion.glsl)."""
    return np.clip((nv + v) ** np.exp2(-16.0 * alpha - 1.0) - 1.0 + v, 0.0, 1.0)


_SLOPES: dict[str, np.ndarray] = {}
"""Every texel's slopes per height map (by content): the twin is slow on a 1K map."""


def all_slopes(material: Material) -> np.ndarray:
    """(H, W, 8) the twin's slopes of every texel, rounded to half floats as the device
    stores them (cached by the height map's content)."""
    heights = height_texels(material)
    key = hashlib.sha1(heights.tobytes() + str(heights.shape).encode()).hexdigest()
    hit = _SLOPES.get(key)
    if hit is None:
        hh, ww = heights.shape
        j, i = np.mgrid[0:hh, 0:ww]
        ij = np.stack([i.ravel(), j.ravel()], -1)
        hit = horizon_slopes(heights, ij).reshape(hh, ww, HORIZON_AZIMUTHS)
        hit = _SLOPES[key] = hit.astype(np.float16).astype(np.float32)
        while len(_SLOPES) > 8:
            _SLOPES.pop(next(iter(_SLOPES)))
    return hit


def occluded(scene: Scene) -> bool:
    """Whether the scene has environment occlusion (pbr, an environment, the flag on)."""
    return scene.shading_model.occludes_environment(scene)


def sky(
    scene: Scene,
    material: Material,
    uv: np.ndarray,
    derivatives: tuple[np.ndarray, np.ndarray, np.ndarray],
    filtering: str = "exact",
) -> np.ndarray | None:
    """(N,) the renderer's visibility at the hits' uv: the alpha of the ORM texture it
    binds (textures/occlusion.py from the twin's slopes), sampled trilinearly at the ORM's
    LOD (`derivatives`: the uv derivatives and the far mask of Sampler.lod); None where the
    scene has no environment occlusion."""
    if not occluded(scene):
        return None
    v = visibility(all_slopes(material), height_scale_of(scene, material))
    s = Sampler(orm_with_sky(material.orm_texture(), v), filtering)
    return s.trilinear(uv, s.lod(*derivatives))[:, 3]


def _cosine_directions(n: int) -> np.ndarray:
    """(n, 3) cosine-weighted directions about +z: a Fibonacci spiral over the disc
    (concentric in radius, golden angle in azimuth), stratified, no randomness."""
    k = np.arange(n) + 0.5
    r = np.sqrt(k / n)
    phi = k * np.pi * (3.0 - np.sqrt(5.0))
    return np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1.0 - r * r)], -1)


def brute_visibility(
    heights: np.ndarray,
    height_scale: float,
    uv: np.ndarray,
    *,
    directions: int = 256,
    reach: float = 1.0,
    step: float = 0.25,
) -> np.ndarray:
    """(N,) the cosine-weighted fraction of the hemisphere above +z that the surface point
    at each uv (N, 2) sees past the relief: `directions` cosine-weighted rays from
    (uv, D h(uv)), each marched in steps of `step` texels (of the longer side) up to
    `reach` (uv units, a whole repeat by default) and counted as hidden where it passes
    below the height field."""
    hh, ww = heights.shape
    size = np.array([ww, hh], np.float64)
    d = _cosine_directions(directions)
    horiz = np.linalg.norm(d[:, :2], axis=-1)
    unit = d[:, :2] / np.maximum(horiz, 1e-12)[:, None]
    rise = d[:, 2] / np.maximum(horiz, 1e-12)  # height per unit of horizontal distance
    q0 = np.asarray(uv, np.float64) * size - 0.5
    z0 = height_scale * bilinear(heights, q0)
    n = len(q0)
    # every (point, direction) pair as one ray; the ones still open are kept compact
    p_idx = np.repeat(np.arange(n), directions)
    r_idx = np.tile(np.arange(directions), n)
    hidden = np.zeros(n * directions, bool)
    live = np.arange(n * directions)
    dt = step / max(ww, hh)
    top = height_scale * heights.max()
    t = dt
    while t <= reach + 1e-12 and live.size:
        p, r = p_idx[live], r_idx[live]
        z = z0[p] + t * rise[r]
        surf = height_scale * bilinear(heights, q0[p] + t * unit[r] * size)
        under = surf > z
        hidden[live[under]] = True
        live = live[~under & (z < top)]
        t += dt
    return 1.0 - hidden.reshape(n, directions).mean(-1)
