"""Per-pixel geometry of spec §1 for the pixels whose ray lands on the quad: the plane
texture coordinate uv0, the tangent-space eye direction there, and the ray differentials that
choose each texture's mip level. Camera maths comes from `vkparallax.scene` (shared with the
Vulkan host), so the two renderers cannot disagree on where a pixel looks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..camera import camera, light_dir, pixel_rays
from ..scene import Scene

DOWN_EPS = 1e-6
"""A ray reaches the plane only if dir.y < -DOWN_EPS (the shader's test)."""


@dataclass
class PixelFrame:
    """Geometry of the N pixels that hit the quad, flattened in row-major pixel order.

    mask:   (H, W) bool, the pixels that hit (spec §1.5: from above, inside |x|,|z| <= 1).
    uv0:    (N, 2) texture coordinates where the ray meets the plane (unwrapped).
    e_ts:   (N, 3) unit direction from the plane point toward the eye, tangent space
            (x = +u, y = +v, z = N), so e_ts[:, 2] > 0.
    duv_dx, duv_dy: (N, 2) the ray differentials per 2x2 pixel quad, as GPUs take
            derivatives: with (qi, qj) = (i & ~1, j & ~1) the quad's first pixel,
            uv_plane(qi+1, qj) - uv_plane(qi, qj) and uv_plane(qi, qj+1) - uv_plane(qi, qj).
    far:    (N,) bool, one of those rays does not go down to the plane: LOD is the maximum.
    l_ts:   (3,) unit direction toward the light, tangent space.
    """

    mask: np.ndarray
    uv0: np.ndarray
    e_ts: np.ndarray
    duv_dx: np.ndarray
    duv_dy: np.ndarray
    far: np.ndarray
    l_ts: np.ndarray

    @property
    def count(self) -> int:
        return len(self.uv0)


def to_tangent(v: np.ndarray) -> np.ndarray:
    """World (x, y, z) -> tangent space (x, z, y): T = +x, B = +z, N = +y."""
    return v[..., [0, 2, 1]]


def grid_dirs(scene: Scene, cols: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Unit ray directions (len(rows), len(cols), 3) for pixel indices that may lie outside
    the image (the neighbours i = W or j = H that the ray differentials need). Same formula as
    `camera.pixel_rays`, which a test checks."""
    cam = camera(scene)
    x = (2 * (cols + 0.5) / scene.width - 1) * cam.aspect * cam.tan_half_fov
    y = (1 - 2 * (rows + 0.5) / scene.height) * cam.tan_half_fov
    d = cam.forward + x[None, :, None] * cam.right + y[:, None, None] * cam.up
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def plane_uv(
    scene: Scene, eye: np.ndarray, dirs: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(uv (..., 2), point (..., 3), ok (...)): where rays from `eye` meet y = 0; ok is False
    where the ray does not go down to it (uv/point are then NaN)."""
    ok = (eye[1] > 0) & (dirs[..., 1] < -DOWN_EPS)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(ok, -eye[1] / np.where(ok, dirs[..., 1], -1.0), np.nan)
    p = eye + s[..., None] * dirs
    uv = (p[..., [0, 2]] + 1.0) * 0.5 * scene.tiling
    return uv, p, ok


def pixel_frame(scene: Scene) -> PixelFrame:
    """The geometry of every pixel that hits the quad."""
    eye, dirs = pixel_rays(scene)
    w, h = scene.width, scene.height
    uv, p, ok = plane_uv(scene, eye, dirs)
    with np.errstate(invalid="ignore"):
        mask = ok & (np.abs(p[..., 0]) <= 1.0) & (np.abs(p[..., 2]) <= 1.0)
    jj, ii = np.nonzero(mask)

    # Ray differentials per 2x2 quad: the quad's first pixel (qi, qj) and its neighbours
    # (qi+1, qj), (qi, qj+1) -- the image's own rays, plus one extra column/row for odd sizes.
    extra_col = grid_dirs(scene, np.array([float(w)]), np.arange(h, dtype=np.float64))
    extra_row = grid_dirs(scene, np.arange(w, dtype=np.float64), np.array([float(h)]))
    dirs_x = np.concatenate([dirs[:, 1:], extra_col], axis=1)
    dirs_y = np.concatenate([dirs[1:], extra_row], axis=0)
    qj, qi = jj & ~1, ii & ~1
    uvq, _, okq = plane_uv(scene, eye, dirs[qj, qi])
    uvx, _, okx = plane_uv(scene, eye, dirs_x[qj, qi])
    uvy, _, oky = plane_uv(scene, eye, dirs_y[qj, qi])

    uv0 = uv[jj, ii]
    pts = p[jj, ii]
    ew = eye - pts
    ew /= np.linalg.norm(ew, axis=-1, keepdims=True)
    far = ~(okq & okx & oky)
    return PixelFrame(
        mask=mask,
        uv0=uv0,
        e_ts=to_tangent(ew),
        duv_dx=np.where(far[:, None], 0.0, uvx - uvq),
        duv_dy=np.where(far[:, None], 0.0, uvy - uvq),
        far=far,
        l_ts=to_tangent(light_dir(scene)),
    )
