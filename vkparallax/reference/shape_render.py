"""The reference renderer on a closed shape (spec §6): each pixel's ray meets the base shape
(shape_rays.py); with parallax it goes on to the exact hit in the displaced solid
(shape_exact.py), without it stays on the base shape; colour and normal are looked up at the
hit's uv and shaded as on the quad (spec §2, or §7 with --shading pbr, the environment looked
up through the region's world frame) in the tangent frame of the hit's region.

Texture footprint: the ray differentials of the pixel's neighbours (i+1, j) and (i, j+1),
each meeting the base surface's tangent plane at the pixel's entry point, mapped to uv by the
shape's local uv scale (one unit of u and v in world units, shapes.uv_lengths) -- a first
order footprint of that shape's own mapping, so seams and cube edges cost nothing. A
neighbour ray that does not meet the tangent plane in front of the eye gives the largest LOD.
The eye direction is the ray's (the same from any point along it)."""

from __future__ import annotations

import numpy as np

from ..camera import light_dir, pixel_rays
from ..environment.background import background_rgba8, host_background, with_background
from ..errors import UsageError
from ..hits import Hits
from ..scene import Scene, height_scale_of
from ..shapes import repeat_length, shape_problem
from ..textures.material import Material
from . import occlusion, pbr
from .geometry import grid_dirs
from .passes import image_layers, pass_values
from .sampling import Sampler, samplers
from .shade import shade, shading_normal, to_unorm8
from .shape_exact import exact_hits
from .shape_rays import entry
from .shapes import frame, locate, uv_lengths

GRAZING = 1e-9
"""A neighbour ray with dir . N above -GRAZING does not meet the tangent plane."""


def render_shape(scene: Scene, material: Material, shape: str, *, filtering: str = "exact") -> Hits:
    """Hits (image, uv at the hit, depth below the base surface in units of R, mask) of
    `scene` with `material` on the closed `shape`, with the exact hit when parallax is on."""
    hs = height_scale_of(scene, material)
    problem = shape_problem(
        shape, tiling=scene.tiling, silhouette=scene.silhouette, height_scale=hs
    )
    if problem:
        raise UsageError(problem)
    t = float(scene.tiling)
    big_r = repeat_length(shape, t)
    tex = samplers(material.texture_levels(), filtering)
    eye, dirs_img = pixel_rays(scene)
    h, w = scene.height, scene.width
    dirs = dirs_img.reshape(-1, 3)

    t_base = entry(shape, 0.0, eye, dirs)
    if scene.parallax:
        t_hit = exact_hits(shape, eye, dirs, t_base, tex["height"], t, hs * big_r, big_r)
    else:
        t_hit = t_base
    mask = np.isfinite(t_hit)
    rows = np.flatnonzero(mask)
    d = dirs[rows]
    p_hit = eye + t_hit[rows, None] * d
    loc = locate(shape, p_hit, t)
    depth = loc.depth / big_r if scene.parallax else np.zeros(len(rows))

    duv_dx, duv_dy, far = _footprint(scene, shape, eye, t_base[rows], rows, d)
    uv = loc.uv
    lod_c = tex["color"].lod(duv_dx, duv_dy, far)
    lod_n = tex["normal"].lod(duv_dx, duv_dy, far)
    albedo = tex["color"].trilinear(uv, lod_c)[:, :3]
    ns = shading_normal(scene, tex["normal"], uv, lod_n)
    tbn = frame(shape, p_hit, loc.region)
    l_ts = tbn @ light_dir(scene)
    e_ts = np.einsum("nij,nj->ni", tbn, -d)
    orm = sky = None
    if scene.shading_model.physical:
        orm_tex = material.orm_texture()
        if orm_tex is None:
            orm = np.ones((len(rows), 3))
        else:
            s = Sampler(orm_tex, filtering)
            orm = s.trilinear(uv, s.lod(duv_dx, duv_dy, far))[:, :3]
        sky = occlusion.sky(scene, material, uv, (duv_dx, duv_dy, far), filtering)
        colour = pbr.shade_pbr(scene, material, albedo, orm, ns, l_ts, e_ts, tbn=tbn, sky=sky)
        shown = pbr.to_display8(scene, colour)
    else:
        colour = shade(scene, albedo, ns, l_ts, e_ts)
        shown = to_unorm8(colour)
    values = pass_values(scene, albedo, np.einsum("nij,ni->nj", tbn, ns), orm, sky)

    image = np.empty((h, w, 4), np.uint8)
    image[..., :3] = to_unorm8(np.asarray(scene.background, np.float64))
    image[..., 3] = 255
    if host_background(scene):
        image[...] = background_rgba8(scene)
    image.reshape(-1, 4)[rows, :3] = shown
    image.reshape(-1, 4)[rows, 3] = 255
    radiance = np.zeros((h * w, 4), np.float32)
    radiance[rows, :3] = colour
    radiance[rows, 3] = 1.0
    uv_img = np.full((h * w, 2), np.nan, np.float32)
    uv_img[rows] = uv
    depth_img = np.full(h * w, np.nan, np.float32)
    depth_img[rows] = depth
    layers = image_layers(mask.reshape(h, w), values, depth_img.reshape(h, w))
    return Hits(
        passes=layers,
        image=image,
        uv=uv_img.reshape(h, w, 2),
        depth=depth_img.reshape(h, w),
        mask=mask.reshape(h, w),
        radiance=with_background(radiance.reshape(h, w, 4), scene),
    )


def _footprint(
    scene: Scene,
    shape: str,
    eye: np.ndarray,
    t0: np.ndarray,
    rows: np.ndarray,
    d: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(duv_dx, duv_dy, far) per hit pixel: see the module docstring."""
    w = scene.width
    jj, ii = np.divmod(rows, w)
    t = float(scene.tiling)
    p0 = eye + t0[:, None] * d
    loc = locate(shape, p0, t)
    tbn = frame(shape, p0, loc.region)
    lengths = uv_lengths(shape, p0, loc.region, t)
    normal = tbn[:, 2]
    out = []
    far = np.zeros(len(rows), bool)
    grid = grid_dirs(scene, np.arange(w + 1, dtype=np.float64), np.arange(scene.height + 1.0))
    for di, dj in ((1, 0), (0, 1)):
        dn = grid[jj + dj, ii + di]
        denom = (dn * normal).sum(-1)
        ok = denom < -GRAZING
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(ok, ((p0 - eye) * normal).sum(-1) / np.where(ok, denom, -1.0), 0.0)
        dp = eye + s[:, None] * dn - p0
        du = (dp * tbn[:, 0]).sum(-1) / lengths[:, 0]
        dv = (dp * tbn[:, 1]).sum(-1) / lengths[:, 1]
        far |= ~ok
        out.append(np.where(ok[:, None], np.stack([du, dv], -1), 0.0))
    return out[0], out[1], far
