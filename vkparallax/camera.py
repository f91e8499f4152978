"""Camera maths of spec §1, shared by the Vulkan renderer, the numpy reference and the GL peer
(so they cannot disagree on where a pixel looks): the pinhole basis, the light direction, the
pixel rays, and the pixel -> plane homography the compute shader evaluates."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .errors import SceneError
from .scene import Scene


@dataclass(frozen=True)
class Camera:
    """Pinhole camera of spec §1: world-space basis and the image-plane scale."""

    eye: np.ndarray  # (3,)
    forward: np.ndarray
    right: np.ndarray
    up: np.ndarray
    tan_half_fov: float
    aspect: float


def camera(scene: Scene) -> Camera:
    """The camera basis: forward toward the target, right = forward x up(0,1,0)."""
    eye = np.asarray(scene.eye, dtype=np.float64)
    f = np.asarray(scene.target, dtype=np.float64) - eye
    if np.linalg.norm(f) < 1e-9:
        raise SceneError(
            f"bad value eye {scene.eye} equals target (--eye): expected distinct points"
        )
    f /= np.linalg.norm(f)
    r = np.cross(f, [0.0, 1.0, 0.0])
    if np.linalg.norm(r) < 1e-6:
        # Looking straight up or down: the up (0,1,0) of spec §1.5 fails; use -Z as up instead,
        # so that image rows still run toward +z (texture v) as from the default camera.
        r = np.cross(f, [0.0, 0.0, -1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    return Camera(eye, f, r, u, math.tan(math.radians(scene.fov) / 2), scene.width / scene.height)


def light_dir(scene: Scene) -> np.ndarray:
    """World direction toward the light, normalised (spec §1)."""
    v = np.asarray(scene.light, dtype=np.float64)
    n = np.linalg.norm(v)
    if n < 1e-12:
        raise SceneError(f"bad value light {scene.light} (--light): expected a non-zero direction")
    return v / n


def pixel_rays(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Origins (3,) and unit directions (H, W, 3) of every pixel's ray, spec §1."""
    cam = camera(scene)
    w, h = scene.width, scene.height
    x = (2 * (np.arange(w) + 0.5) / w - 1) * cam.aspect * cam.tan_half_fov
    y = (1 - 2 * (np.arange(h) + 0.5) / h) * cam.tan_half_fov
    d = cam.forward + x[None, :, None] * cam.right + y[:, None, None] * cam.up
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    return cam.eye, d


@functools.lru_cache(maxsize=16)
def homography(scene: Scene) -> np.ndarray:
    """3x3 matrix M with q = M @ (x, y, 1) for pixel-space point (x, y) (pixel centre i+0.5):
    uv = q[:2] / q[2] is where that point's ray meets the plane y = 0, and q[2] > 0 exactly
    when the ray goes down to it (q[2] = -dir.y for the unnormalised ray direction)."""
    cam = camera(scene)
    t, a = cam.tan_half_fov, cam.aspect
    w, h = scene.width, scene.height
    # dir(x, y) = d0 + x * dx + y * dy (unnormalised), spec §1's image-plane point
    dx = cam.right * (2 * a * t / w)
    dy = -cam.up * (2 * t / h)
    d0 = cam.forward - a * t * cam.right + t * cam.up
    rows = np.stack([dx, dy, d0], axis=1)  # rows[k] = (dx[k], dy[k], d0[k])
    e = cam.eye
    hw = -rows[1]
    half = scene.tiling / 2
    hu = half * ((e[0] + 1) * hw + e[1] * rows[0])
    hv = half * ((e[2] + 1) * hw + e[1] * rows[2])
    return np.stack([hu, hv, hw])
