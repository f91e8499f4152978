"""The packing of a Scene into the render and shape kernels' parameter blocks (their layouts:
render/abi.py's PARAMS_DTYPE and SHAPE_PARAMS_DTYPE, from which glsl/abi.glsl declares the
GLSL structs)."""

from __future__ import annotations

import numpy as np

from .. import shading
from ..camera import camera, homography, light_dir
from ..environment.irradiance import N_TERMS, world_coefficients
from ..environment.prefilter import ENV_LEVELS, EnvStack, Layout, mirror_size
from ..scene import Scene
from ..textures.material import Material
from .abi import (
    F_AUX,
    F_BUMP,
    F_FIXED_STEP,
    F_PARALLAX,
    F_PHONG,
    F_SAMPLES_FOOTPRINT,
    F_SHADOW_HARD,
    F_SHADOW_SOFT,
    F_SILHOUETTE,
    F_SPECULAR,
    FLAGS,
    METHOD_IDS,
    SHAPE_PARAMS_DTYPE,
)
from .abi import PARAMS_BINDING as PARAMS_BINDING  # (re-exported: the block's layout is abi's)
from .abi import PARAMS_DTYPE as PARAMS_DTYPE


def flags(scene: Scene, *, aux: bool = False) -> int:
    """The shader's flag bits for a scene."""
    f = 0
    if scene.bump and scene.shading_normal == "bumped":
        f |= F_BUMP
    if scene.parallax:
        f |= F_PARALLAX
    if scene.specular:
        f |= F_SPECULAR
    if scene.specular_model == "phong":
        f |= F_PHONG
    if scene.step_size is not None:
        f |= F_FIXED_STEP
    if aux:
        f |= F_AUX
    if scene.shadows == "hard":
        f |= F_SHADOW_HARD
    if scene.shadows == "soft":
        f |= F_SHADOW_SOFT
    if scene.silhouette:
        f |= F_SILHOUETTE
    if scene.samples_from == "footprint":
        f |= F_SAMPLES_FOOTPRINT
    f |= scene.shading_model.shader_flags(scene, FLAGS)
    return f


def specialization(scene: Scene, *, aux: bool = False) -> tuple[int, int]:
    """(flags, method id): the pipeline variant a scene needs (specialization constants)."""
    return flags(scene, aux=aux), METHOD_IDS[scene.method]


def pack_shared(
    out: np.ndarray, scene: Scene, *, height_scale: float, sizes: dict, light: np.ndarray
) -> None:
    """The members this block shares with the bench's OpenGL peer block (same names, same
    meaning): shading weights, light in tangent space, texture sizes, step, tiling."""
    out["height_scale"] = height_scale
    out["tiling"] = scene.tiling
    out["light"] = (light[0], light[2], light[1])  # tangent space: T = +x, B = +z, N = +y
    out["ambient"] = scene.ambient
    out["diffuse"] = scene.diffuse
    out["specular_strength"] = scene.specular_strength
    out["background"] = scene.background
    out["shininess"] = scene.shininess
    out["color_size"] = sizes["color"]
    out["normal_size"] = sizes["normal"]
    out["height_size"] = sizes["height"]
    out["step_size"] = scene.step_size or 0.0


def pack(
    out: np.ndarray,
    scene: Scene,
    *,
    height_scale: float,
    sizes: dict[str, tuple[int, int]],
    max_lod: float,
    aux: bool = False,
    mip_levels: int = 1,
    material: Material | None = None,
    env: EnvStack | None = None,
) -> None:
    """Write `scene` into `out`, a PARAMS_DTYPE record (e.g. a view of mapped memory).
    mip_levels: max-mip levels of the height map's cells (heightfield.max_pyramid), for `exact`.
    sizes may hold 'orm' (the ORM map's size); env: the environment's prefiltered stack
    (None: none): where its layers are, and its irradiance coefficients in its own frame
    (the rotation is folded in here). `scene` is the one shaded: under `--sun auto` the
    caller passes environment.load.lit(scene)."""
    lw = light_dir(scene)
    m = homography(scene)
    out["eye"] = scene.eye
    out["hom_u"], out["hom_v"], out["hom_w"] = m[0], m[1], m[2]
    pack_shared(out, scene, height_scale=height_scale, sizes=sizes, light=lw)
    out["lod_threshold"] = scene.lod_threshold
    out["shadow_softening"] = scene.shadow_softening
    out["max_lod"] = max_lod
    out["width"] = scene.width
    out["height"] = scene.height
    out["min_samples"] = scene.min_samples
    out["max_samples"] = scene.max_samples
    out["refine_steps"] = scene.refine_steps
    out["flags"] = flags(scene, aux=aux)
    out["mip_levels"] = mip_levels
    rough, metal = shading.factors(scene, material)
    out["light_intensity"] = scene.light_intensity
    out["light_color"] = scene.light_color
    out["roughness"], out["metallic"] = rough, metal
    out["exposure_scale"] = 2.0**scene.exposure
    out["env_intensity"] = scene.environment_intensity
    out["env_cos"], out["env_sin"] = shading.rotation(scene)
    # (no environment: the shader's lookups still divide by it, into a black stand-in)
    out["env_levels"] = ENV_LEVELS
    out["orm_size"] = sizes.get("orm", (1, 1))
    lay = Layout(mirror_size(1, 1)) if env is None else env.layout
    out["env_mirror"], out["env_rough"], out["env_step"] = lay.shader_constants()
    irr = np.zeros((N_TERMS, 4), np.float32)
    if env is not None:
        irr[:, :3] = world_coefficients(env.irradiance, *shading.rotation(scene))
    out["env_irr"] = irr


def ray_rows(scene: Scene) -> np.ndarray:
    """3x3 rows (dx, dy, d0) with the unnormalised world ray direction of pixel-space point
    (x, y) = d0 + x dx + y dy (spec §1's image-plane point; the shape kernel's camera)."""
    cam = camera(scene)
    t, a = cam.tan_half_fov, cam.aspect
    dx = cam.right * (2 * a * t / scene.width)
    dy = -cam.up * (2 * t / scene.height)
    d0 = cam.forward - a * t * cam.right + t * cam.up
    return np.stack([dx, dy, d0])


def pack_shape(out: np.ndarray, scene: Scene) -> None:
    """After `pack`, for a closed shape (glsl/shape.comp): `out` (a PARAMS_DTYPE record) as
    the shape kernel's SHAPE_PARAMS_DTYPE, the same layout with the camera's ray rows
    (`ray_rows`) where the quad has its homography and the world direction to the light (the
    shader turns it into each hit's tangent frame) where it has the tangent-space one."""
    s = out.view(SHAPE_PARAMS_DTYPE)
    rows = ray_rows(scene)
    s["ray_dx"], s["ray_dy"], s["ray_d0"] = rows[0], rows[1], rows[2]
    s["light_world"] = light_dir(scene)
