"""Shading and output of spec §2, as glsl/shade.glsl: ambient + diffuse + white specular in
tangent space, with the eye direction of the plane point (not of the hit), then clamp,
x255, round half up, alpha 255."""

from __future__ import annotations

import numpy as np

from ..scene import Scene
from .sampling import Sampler


def shading_normal(scene: Scene, normal: Sampler, uv: np.ndarray, lod: np.ndarray) -> np.ndarray:
    """(N, 3) Ns: normalize(2*rgb - 1) of the filtered normal map when bump is on and the
    shading normal is 'bumped'; the surface normal (0, 0, 1) otherwise (spec §2 table)."""
    if not (scene.bump and scene.shading_normal == "bumped"):
        return np.broadcast_to(np.array([0.0, 0.0, 1.0]), (len(uv), 3))
    n = normal.trilinear(uv, lod)[:, :3] * 2.0 - 1.0
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def shade(
    scene: Scene, albedo: np.ndarray, ns: np.ndarray, l_ts: np.ndarray, e_ts: np.ndarray
) -> np.ndarray:
    """(N, 3) unclamped colour: albedo*(ambient + diffuse*max(0, Ns.L)) + specular, the
    specular (white) only where Ns.L > 0: ks*max(0, Ns.H)^p (Blinn, H = normalize(L + E)) or
    ks*max(0, R.E)^p (Phong, R = reflect(-L, Ns)). l_ts is (3,), or (N, 3) on a curved
    shape, whose tangent frame turns from pixel to pixel."""
    nl = ns @ l_ts if l_ts.ndim == 1 else np.einsum("ni,ni->n", ns, l_ts)
    c = albedo * (scene.ambient + scene.diffuse * np.maximum(0.0, nl))[:, None]
    if scene.specular:
        if scene.specular_model == "phong":
            r = 2.0 * nl[:, None] * ns - l_ts  # reflect(-L, N) = -L + 2 (N.L) N
            s = (r * e_ts).sum(-1)
        else:
            hv = l_ts + e_ts
            hv /= np.linalg.norm(hv, axis=-1, keepdims=True)
            s = (ns * hv).sum(-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            spec = scene.specular_strength * np.maximum(0.0, s) ** scene.shininess
        c = c + np.where(nl > 0, spec, 0.0)[:, None]
    return c


def to_unorm8(c: np.ndarray) -> np.ndarray:
    """clamp(c, 0, 1)*255 rounded half up, as uint8 (the UNORM store of the shader)."""
    return np.floor(np.clip(c, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
