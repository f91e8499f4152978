"""The shader's parameter block (glsl/params.glsl), described once in Python as a numpy
structured dtype with std140 offsets, and the packing of a Scene into it."""

from __future__ import annotations

import numpy as np

from .scene import Scene, camera, light_dir

F_BUMP = 1
F_PARALLAX = 2
F_SPECULAR = 4
F_PHONG = 8
F_FIXED_STEP = 16
F_AUX = 32
F_SHADOW_HARD = 64
F_SHADOW_SOFT = 128
F_SILHOUETTE = 256
F_SAMPLES_FOOTPRINT = 512

METHOD_IDS = {"pom": 0}
"""--method name -> the shader's method switch value."""

_V3F = ("<f4", (3,))
_V2F = ("<f4", (2,))
# (name, type) in the block's member order; offsets follow std140 (checked by a test).
_MEMBERS = [
    ("eye", _V3F),
    ("tan_half_fov", "<f4"),
    ("cam_forward", _V3F),
    ("aspect", "<f4"),
    ("cam_right", _V3F),
    ("height_scale", "<f4"),
    ("cam_up", _V3F),
    ("tiling", "<f4"),
    ("light", _V3F),
    ("ambient", "<f4"),
    ("background", _V3F),
    ("diffuse", "<f4"),
    ("color_size", _V2F),
    ("normal_size", _V2F),
    ("height_size", _V2F),
    ("specular_strength", "<f4"),
    ("shininess", "<f4"),
    ("step_size", "<f4"),
    ("lod_threshold", "<f4"),
    ("shadow_softening", "<f4"),
    ("max_lod", "<f4"),
    ("width", "<i4"),
    ("height", "<i4"),
    ("flags", "<i4"),
    ("method", "<i4"),
    ("min_samples", "<i4"),
    ("max_samples", "<i4"),
    ("refine_steps", "<i4"),
    ("pad0", "<i4"),
]
PARAMS_DTYPE = np.dtype(_MEMBERS, align=False)
"""Member order and offsets of the GLSL `Params` block (std140, tightly packed here)."""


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
    return f


def pack(
    out: np.ndarray,
    scene: Scene,
    *,
    height_scale: float,
    sizes: dict[str, tuple[int, int]],
    max_lod: float,
    aux: bool = False,
) -> None:
    """Write `scene` into `out`, a PARAMS_DTYPE record (e.g. a view of mapped memory)."""
    cam = camera(scene)
    lw = light_dir(scene)
    out["eye"] = cam.eye
    out["tan_half_fov"] = cam.tan_half_fov
    out["cam_forward"] = cam.forward
    out["aspect"] = cam.aspect
    out["cam_right"] = cam.right
    out["height_scale"] = height_scale
    out["cam_up"] = cam.up
    out["tiling"] = scene.tiling
    out["light"] = (lw[0], lw[2], lw[1])  # tangent space: T = +x, B = +z, N = +y
    out["ambient"] = scene.ambient
    out["background"] = scene.background
    out["diffuse"] = scene.diffuse
    out["color_size"] = sizes["color"]
    out["normal_size"] = sizes["normal"]
    out["height_size"] = sizes["height"]
    out["specular_strength"] = scene.specular_strength
    out["shininess"] = scene.shininess
    out["step_size"] = scene.step_size or 0.0
    out["lod_threshold"] = scene.lod_threshold
    out["shadow_softening"] = scene.shadow_softening
    out["max_lod"] = max_lod
    out["width"] = scene.width
    out["height"] = scene.height
    out["flags"] = flags(scene, aux=aux)
    out["method"] = METHOD_IDS[scene.method]
    out["min_samples"] = scene.min_samples
    out["max_samples"] = scene.max_samples
    out["refine_steps"] = scene.refine_steps
    out["pad0"] = 0
