"""`--shading pbr` in numpy (spec §7), the same maths as glsl/pbr.glsl: the glTF 2.0
metallic-roughness BRDF for the directional light, the split-sum environment light (the
prefiltered stack and DFG table of vkparallax.environment, sampled as the shader samples
them), AO on the environment term only, the relief's occlusion of it (occlusion.py), and the
display transform of vkparallax.tonemap."""

from __future__ import annotations

import numpy as np

from .. import shading
from ..environment import ENV_LEVELS, environment_stack
from ..environment.dfg import alpha_of, lookup
from ..environment.irradiance import evaluate, world_coefficients
from ..environment.light import uses_sun
from ..environment.prefilter import direction_octa
from ..scene import Scene
from ..textures.material import Material
from ..tonemap import display, shader_srgb_decode
from . import occlusion


def _bilinear_repeat(tex: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(N, C) bilinear lookups of (H, W, C) at texel coordinates (x, y) (texel centres at
    i + 0.5), repeat addressing."""
    h, w = tex.shape[:2]
    x, y = x - 0.5, y - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    i0, j0 = np.mod(x0, w).astype(int), np.mod(y0, h).astype(int)
    i1, j1 = (i0 + 1) % w, (j0 + 1) % h
    top = tex[j0, i0] * (1 - fx) + tex[j0, i1] * fx
    bottom = tex[j1, i0] * (1 - fx) + tex[j1, i1] * fx
    return top * (1 - fy) + bottom * fy


class Environment:
    """An environment's stack and irradiance polynomial as the shader samples them (rotation
    applied to directions, folded into the polynomial; under `--sun auto` the environment
    without its sun)."""

    def __init__(self, scene: Scene) -> None:
        stack = environment_stack(scene.environment, sun=uses_sun(scene))
        assert stack is not None  # (a pbr scene with an environment: the caller's test)
        self.texels = stack.texels[..., :3].astype(np.float64)
        self.mirror, self.rough, self.step = stack.layout.shader_constants()
        self.size = np.array(self.texels.shape[1::-1], np.float64)
        self.cos, self.sin = shading.rotation(scene)
        self.intensity = scene.environment_intensity
        # the shader's float32 coefficients
        poly = world_coefficients(stack.irradiance, self.cos, self.sin)
        self.irradiance = poly.astype(np.float32).astype(np.float64)

    def layer(self, d: np.ndarray, k: np.ndarray | float) -> np.ndarray:
        c, s = self.cos, self.sin
        r = np.stack([c * d[:, 0] + s * d[:, 2], d[:, 1], -s * d[:, 0] + c * d[:, 2]], -1)
        u, v = direction_octa(r)
        p = np.stack([2 * u - 1, 2 * v - 1], -1)
        # the shader's coordinate (prefilter.Layout.shader_constants), in texels
        k = np.broadcast_to(np.asarray(k, np.float64), u.shape)[:, None]
        one = self.rough[2:] + p * self.rough[:2] + np.stack([(k[:, 0] - 1) * self.step, 0 * u], -1)
        zero = self.mirror[2:] + p * self.mirror[:2]
        t = np.where(k < 0.5, zero, one) * self.size
        return _bilinear_repeat(self.texels, t[:, 0], t[:, 1])

    def specular(self, d: np.ndarray, rough: np.ndarray) -> np.ndarray:
        x = rough * (ENV_LEVELS - 1)
        k0 = np.minimum(np.floor(x), ENV_LEVELS - 2)
        f = (x - k0)[:, None]
        return self.layer(d, k0) * (1 - f) + self.layer(d, k0 + 1) * f

    def diffuse(self, n: np.ndarray) -> np.ndarray:
        """Irradiance / pi at unit world normals (environment/irradiance.py)."""
        return evaluate(self.irradiance, n)


def tangent_to_world(v: np.ndarray) -> np.ndarray:
    """The quad's tangent frame: T = +x, B = +z, N = +y."""
    return v[..., [0, 2, 1]]


def brdf_direct(
    base: np.ndarray,
    rough: np.ndarray,
    metal: np.ndarray,
    ns: np.ndarray,
    l_ts: np.ndarray,
    e_ts: np.ndarray,
) -> np.ndarray:
    """(N, 3) f(v, l) * n.l of glTF Appendix B (0 where n.l <= 0), linear base colour."""
    a = alpha_of(rough)
    a2 = a * a
    f0 = 0.04 * (1 - metal[:, None]) + base * metal[:, None]
    cdiff = base * (1 - metal[:, None])
    nv = np.maximum((ns * e_ts).sum(-1), 1e-4)
    nl = ns @ l_ts if l_ts.ndim == 1 else (ns * l_ts).sum(-1)
    h = l_ts + e_ts
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    nh = np.maximum((ns * h).sum(-1), 0)
    vh = np.maximum((e_ts * h).sum(-1), 0)
    fres = f0 + (1 - f0) * ((1 - vh) ** 5)[:, None]
    q = nh * nh * (a2 - 1) + 1
    d = a2 / (np.pi * q * q)
    nlc = np.maximum(nl, 0)
    vis = 0.5 / (nlc * np.sqrt(nv * nv * (1 - a2) + a2) + nv * np.sqrt(nlc * nlc * (1 - a2) + a2))
    f = (1 - fres) * cdiff / np.pi + fres * (d * vis)[:, None]
    return np.where((nl > 0)[:, None], f * nlc[:, None], 0.0)


def shade_pbr(
    scene: Scene,
    material: Material,
    base_srgb: np.ndarray,
    orm: np.ndarray,
    ns: np.ndarray,
    l_ts: np.ndarray,
    e_ts: np.ndarray,
    vis: np.ndarray | float = 1.0,
    tbn: np.ndarray | None = None,
    sky: np.ndarray | None = None,
) -> np.ndarray:
    """(N, 3) outgoing radiance (linear) of N surface points. `tbn`: (N, 3, 3) rows T, B, N
    of each point's tangent frame in world space (a closed shape's region frame), for the
    environment lookups; None: the quad's (tangent_to_world). `sky`: (N,) the relief's
    visibility of the environment (occlusion.py), None: no environment occlusion."""
    base = shader_srgb_decode(base_srgb)
    rf, mf = shading.factors(scene, material)
    rough = np.clip(orm[:, 1] * rf, 0, 1)
    metal = np.clip(orm[:, 2] * mf, 0, 1)
    c = np.zeros_like(base)
    if scene.light_intensity > 0:
        vis = np.broadcast_to(np.asarray(vis, np.float64), rough.shape)[:, None]
        e = scene.light_intensity * np.asarray(scene.light_color)
        c += vis * e * brdf_direct(base, rough, metal, ns, l_ts, e_ts)
    if scene.environment != "none":
        env = Environment(scene)
        f0 = 0.04 * (1 - metal[:, None]) + base * metal[:, None]
        cdiff = base * (1 - metal[:, None])
        nv = np.maximum((ns * e_ts).sum(-1), 1e-4)
        abc = lookup(nv, rough)
        if tbn is None:
            nw, ew = tangent_to_world(ns), tangent_to_world(e_ts)
        else:  # world = ns.x T + ns.y B + ns.z N
            nw, ew = np.einsum("nij,ni->nj", tbn, ns), np.einsum("nij,ni->nj", tbn, e_ts)
        nw = nw / np.linalg.norm(nw, axis=-1, keepdims=True)
        r = 2 * (nw * ew).sum(-1, keepdims=True) * nw - ew
        a = alpha_of(rough)[:, None]
        r = nw + (r - nw) * ((1 - a) * (np.sqrt(1 - a) + a))  # the dominant direction
        r = r / np.linalg.norm(r, axis=-1, keepdims=True)
        spec = env.specular(r, rough) * (f0 * abc[:, :1] + abc[:, 1:2])
        diff = env.diffuse(nw) * cdiff * (1 - f0) * abc[:, 2:3]
        if sky is not None:  # glsl/occlusion.glsl
            spec = spec * occlusion.specular_occlusion(sky, nv, alpha_of(rough))[:, None]
            diff = diff * occlusion.diffuse_occlusion(sky, cdiff)
        c += orm[:, :1] * env.intensity * (spec + diff)
    return c


def to_display8(scene: Scene, radiance: np.ndarray) -> np.ndarray:
    """(N, 3) uint8 of the shader's store: display transform, x255, rounded half up."""
    shown = display(radiance, scene.exposure, scene.tonemap, shader=True)
    return np.floor(np.clip(shown, 0, 1) * 255.0 + 0.5).astype(np.uint8)
