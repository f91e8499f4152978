"""The reference renderer: spec §1-3 in numpy, one frame -> `Hits`, independent of Vulkan.

Pipeline: pixel geometry (geometry.py) -> march (the method's module, via march.py's
registry) -> colour/normal lookups at the final uv with their own LODs (sampling.py) ->
shading and 8-bit output (shade.py)."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator

import numpy as np

from ..environment.background import background_rgba8, host_background, with_background
from ..environment.light import lit
from ..errors import UsageError
from ..hits import Hits
from ..scene import Scene, height_scale_of
from ..textures.material import Material
from . import occlusion, pbr
from .geometry import PixelFrame, pixel_frame
from .march import MarchInput, get_method
from .passes import image_layers, pass_values
from .sampling import Sampler, samplers
from .shade import shade, shading_normal, to_unorm8

PROGRESS_DELAY_S = 1.5
"""An automatic progress bar appears only once a render has run this long."""


def render(
    scene: Scene,
    material: Material,
    *,
    method: str | None = None,
    progress: bool | None = None,
    filtering: str = "exact",
) -> Hits:
    """Render `scene` with `material` on the CPU: image, final uv, depth and mask per pixel.

    method: 'exact' (the exact hit of spec §1) or an emulated marching method ('pom', ...);
        default `scene.method`. Passed separately because Scene only lists the shader's methods.
    progress: True always shows a tqdm bar (pixels resolved), False never, None (default)
        shows one on a terminal once the render has run PROGRESS_DELAY_S seconds.
    filtering: 'exact' (float64, the maths of spec §1.7) or 'unorm8' (lavapipe's 8-bit fixed-point
        filtering of 8-bit textures, for step-for-step comparisons with that device); the
        exact hit always uses exact bilinear filtering of level 0.
    """
    method = scene.method if method is None else method
    march = get_method(method)
    _check_supported(scene)
    scene = lit(scene)  # (--sun auto: the light is the environment's sun)
    if scene.shape != "quad":
        return _render_shape(scene, material, method, filtering)
    tex = samplers(material.texture_levels(), filtering)
    frame = pixel_frame(scene)
    hs = height_scale_of(scene, material)

    uv, depth = frame.uv0, np.zeros(frame.count)
    if scene.parallax and frame.count:
        with _progress_bar(frame.count, f"reference {method}", progress) as advance:
            res = march(
                MarchInput(
                    uv0=frame.uv0,
                    e_ts=frame.e_ts,
                    height=tex["height"],
                    height_lod=tex["height"].lod(frame.duv_dx, frame.duv_dy, frame.far),
                    height_scale=hs,
                    scene=scene,
                    advance=advance,
                )
            )
        uv, depth = res.uv, res.depth

    lod_c = tex["color"].lod(frame.duv_dx, frame.duv_dy, frame.far)
    lod_n = tex["normal"].lod(frame.duv_dx, frame.duv_dy, frame.far)
    albedo = tex["color"].trilinear(uv, lod_c)[:, :3]
    ns = shading_normal(scene, tex["normal"], uv, lod_n)
    orm = sky = None
    if scene.shading_model.physical:
        colour, orm, sky = _shade_pbr(scene, material, tex, frame, albedo, ns, uv, filtering)
    else:
        colour = shade(scene, albedo, ns, frame.l_ts, frame.e_ts)
    values = pass_values(scene, albedo, pbr.tangent_to_world(ns), orm, sky)

    mask = frame.mask
    if scene.silhouette and scene.parallax:
        # A ray that leaves the quad's texture range before its hit is a miss (the shader's
        # rule): those pixels show the background.
        inside = np.all((uv >= 0.0) & (uv <= scene.tiling), axis=1)
        mask = frame.mask.copy()
        mask[frame.mask] = inside
        uv, depth, colour = uv[inside], depth[inside], colour[inside]
        albedo_v, normal_v, ao_v, occ_v = (v[inside] for v in values)
        values = albedo_v, normal_v, ao_v, occ_v

    h, w = scene.height, scene.width
    image = np.empty((h, w, 4), np.uint8)
    image[..., :3] = to_unorm8(np.asarray(scene.background, np.float64))
    image[..., 3] = 255
    if host_background(scene):
        image[...] = background_rgba8(scene)
    image[mask, :3] = scene.shading_model.display8(scene, colour)
    image[mask, 3] = 255
    radiance = np.zeros((h, w, 4), np.float32)
    radiance[mask, :3] = colour
    radiance[mask, 3] = 1.0
    uv_img = np.full((h, w, 2), np.nan, np.float32)
    uv_img[mask] = uv
    depth_img = np.full((h, w), np.nan, np.float32)
    depth_img[mask] = depth
    radiance = with_background(radiance, scene)
    layers = image_layers(mask, values, depth_img)
    return Hits(
        image=image, uv=uv_img, depth=depth_img, mask=mask, radiance=radiance, passes=layers
    )


def _shade_pbr(
    scene: Scene,
    material: Material,
    tex: dict[str, Sampler],
    frame: PixelFrame,
    albedo: np.ndarray,
    ns: np.ndarray,
    uv: np.ndarray,
    filtering: str,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(N, 3) linear radiance of spec §7 (reference/pbr.py), the ORM map sampled at the
    hit with its own LOD (a 1x1 white stand-in without one); with the (N, 3) ORM texels and
    the (N,) visibility of the environment (None without environment occlusion)."""
    orm_tex = material.orm_texture()
    if orm_tex is None:
        orm = np.ones((len(uv), 3))
    else:
        s = Sampler(orm_tex, filtering)
        orm = s.trilinear(uv, s.lod(frame.duv_dx, frame.duv_dy, frame.far))[:, :3]
    derivatives = (frame.duv_dx, frame.duv_dy, frame.far)
    sky = occlusion.sky(scene, material, uv, derivatives, filtering)
    colour = pbr.shade_pbr(scene, material, albedo, orm, ns, frame.l_ts, frame.e_ts, sky=sky)
    return colour, orm, sky


def _render_shape(scene: Scene, material: Material, method: str, filtering: str) -> Hits:
    """A closed shape: the exact hit only (the marching methods are emulated on the quad)."""
    from .shape_render import render_shape

    if scene.parallax and method != "exact":
        raise UsageError(
            f"the reference renderer has no method {method!r} on shape {scene.shape}: "
            "expected exact (the marching methods are emulated on the quad only)"
        )
    return render_shape(scene, material, scene.shape, filtering=filtering)


def texture_lod(scene: Scene, material: Material, texture: str = "height") -> np.ndarray:
    """(H, W) the LOD at which `texture` ('color', 'normal', 'height') is sampled per pixel
    (unclamped log2 of the footprint in texels; NaN where the ray misses). Pixels with a height
    LOD <= 0 sample level 0, the level the exact hit uses: `hit_metrics(where=lod <= 0)`
    compares a method with the exact hit free of mip smoothing."""
    frame = pixel_frame(scene)
    tex = material.texture_levels()[texture]
    lod = Sampler(tex).lod(frame.duv_dx, frame.duv_dy, frame.far)
    out = np.full(frame.mask.shape, np.nan)
    out[frame.mask] = lod
    return out


def _check_supported(scene: Scene) -> None:
    """Refuse, in one line, scene features the reference does not model yet."""
    unsupported = []
    if scene.shadows != "off":
        unsupported.append(f"--shadows {scene.shadows}")
    if scene.samples_from != "angle":
        unsupported.append(f"--samples-from {scene.samples_from}")
    if unsupported:
        raise UsageError(
            "the reference renderer does not implement "
            + ", ".join(unsupported)
            + " yet: expected the defaults (--shadows off, --samples-from angle)"
        )


@contextlib.contextmanager
def _progress_bar(total: int, desc: str, progress: bool | None) -> Iterator:
    """Yield advance(n); a tqdm bar over `total` pixels when `progress` asks for one."""
    if progress is False or (progress is None and not sys.stderr.isatty()):
        yield lambda n: None
        return
    from tqdm import tqdm

    delay = 0.0 if progress else PROGRESS_DELAY_S
    with tqdm(
        total=total,
        desc=desc,
        unit="px",
        unit_scale=True,
        delay=delay,
        leave=False,
        file=sys.stderr,
    ) as bar:
        yield bar.update
