"""`--background environment` (spec §7): the environment itself behind the surface, for pbr
scenes -- the radiance seen along each pixel's ray, computed on the host (numpy) for the
pixels whose rays miss the surface, identically for both renderers. The environment is kept
at up to BG_W x BG_H (box-filtered from the file; the built-ins drawn at that size), sampled
bilinearly with repeat addressing across the seam, the rotation applied as in the shader."""

from __future__ import annotations

import functools

import numpy as np

from ..camera import pixel_rays
from ..scene import Scene
from ..tonemap import display, quantise
from .equirect import bilinear
from .load import read_environment_file
from .prefilter import direction_uv, reduce
from .procedural import BUILTIN

BG_W, BG_H = 1024, 512


def host_background(scene: Scene) -> bool:
    """Whether the host draws the pixels off the surface (the environment, or `--background
    none`'s transparent black) before the shader draws the surface over them."""
    return scene.transparent or shows_environment(scene)


def shows_environment(scene: Scene) -> bool:
    """Whether the scene's background is its environment (pbr, an environment, the flag)."""
    return scene.background_environment and scene.shading_model.lights_with_environment(scene)


@functools.lru_cache(maxsize=4)
def _image(name: str) -> np.ndarray:
    if name in BUILTIN:
        return BUILTIN[name](BG_W, BG_H).astype(np.float32)
    img = read_environment_file(name)
    h = img.shape[0]
    if h > BG_H:
        img = reduce(img, BG_W, BG_H) if h % BG_H == 0 else img
    return np.asarray(img[..., :3], np.float32)


def background_radiance(scene: Scene) -> np.ndarray:
    """(H, W, 3) float32: the environment's radiance along every pixel's ray (times
    --environment-intensity; before exposure and tone curve)."""
    _, d = pixel_rays(scene)
    a = np.radians(scene.environment_rotation)
    c, s = np.cos(a), np.sin(a)
    r = np.stack([c * d[..., 0] + s * d[..., 2], d[..., 1], -s * d[..., 0] + c * d[..., 2]], -1)
    u, v = direction_uv(r)
    rad = bilinear(_image(scene.environment), u, v) * scene.environment_intensity
    return rad.astype(np.float32)


def background_rgba8(scene: Scene, radiance: np.ndarray | None = None) -> np.ndarray:
    """(H, W, 4) uint8: the background as shown (the display transform of spec §7);
    `--background none`: (0, 0, 0, 0)."""
    if scene.transparent:
        return np.zeros((scene.height, scene.width, 4), np.uint8)
    rad = background_radiance(scene) if radiance is None else radiance
    out = np.full(rad.shape[:2] + (4,), 255, np.uint8)
    out[..., :3] = quantise(display(rad, scene.exposure, scene.tonemap))
    return out


def colour_radiance(scene: Scene) -> np.ndarray:
    """(3,) the radiance of the background colour: `--background` is a display colour, so
    pbr's is its sRGB decoding (it shows as given), lab's the colour itself."""
    bg = np.asarray(scene.background, np.float64)
    return scene.shading_model.decode(bg)


def with_background(radiance: np.ndarray, scene: Scene) -> np.ndarray:
    """(H, W, 4) float32 radiance of a render: pixels with alpha 0 (off the surface) get the
    background's radiance (the environment's with `--background environment`); alpha 1
    everywhere -- but with `--background none` they stay (0, 0, 0, 0), for compositing."""
    off = radiance[..., 3] <= 0
    if scene.transparent:
        radiance[off] = 0.0
        radiance[~off, 3] = 1.0
        return radiance
    if shows_environment(scene):
        radiance[off, :3] = background_radiance(scene)[off]
    else:
        radiance[off, :3] = colour_radiance(scene).astype(np.float32)
    radiance[..., 3] = 1.0
    return radiance
