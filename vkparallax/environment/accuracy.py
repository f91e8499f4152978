"""The measured error of the environment light against brute force (docs/pbr.md, "Image-based
lighting"; tests/test_pbr_shading.py holds the bounds, tools/figures/pbr_ibl_error.py prints the
table): the irradiance polynomial against the exact cosine-weighted sum over the source
texels, and the whole environment term (split sum: prefiltered layers x DFG table, dominant
direction, irradiance polynomial) against the sum of L(l) f(v, l) n.l over every source
texel, at random normals and views."""

from __future__ import annotations

import numpy as np

from ..scene import Scene
from . import irradiance
from .dfg import alpha_of, lookup
from .equirect import uv_direction
from .load import environment_stack, load_environment
from .prefilter import SRC_H, SRC_W, reduce, sample_equirect, texel_directions

BASE = np.array([[0.8, 0.6, 0.4]])


def _normal_and_view(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random upward-leaning unit normal and a unit view direction with n . v > 0.5."""
    n = rng.normal(size=3)
    n[1] = abs(n[1]) + 0.5
    n /= np.linalg.norm(n)
    v = n
    while v @ n <= 0.5 or v is n:
        v = rng.normal(size=3)
        v /= np.linalg.norm(v)
    return n, v


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    d = rng.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def irradiance_error(name: str, n: int = 2000, seed: int = 5) -> dict[str, float]:
    """The polynomial's irradiance / pi against the exact one at n random normals: the
    median and maximum of |error| over the normal's brightest channel (`median`, `max`), and
    the maximum over the environment's brightest irradiance (`max_of_peak`)."""
    src = reduce(load_environment(name)).reshape(-1, 3)
    sd, sw = texel_directions(SRC_W, SRC_H)
    normals = _unit(np.random.default_rng(seed), n)
    exact = irradiance.exact(src, sd, sw, normals)
    stack = environment_stack(name)
    assert stack is not None  # (the stack of a named environment)
    got = irradiance.evaluate(stack.irradiance, normals)
    err = np.abs(got - exact).max(-1)
    rel = err / exact.max(-1)
    return {
        "median": float(np.median(rel)),
        "max": float(rel.max()),
        "max_of_peak": float(err.max() / exact.max()),
    }


def environment_term_errors(
    name: str,
    metal: float,
    roughs: tuple[float, ...] = (0.2, 0.4, 0.6, 0.8, 1.0),
    per: int = 6,
    seed: int = 3,
) -> dict[float, list[float]]:
    """Per roughness, `per` errors of the environment term (base colour BASE) relative to the
    brute force's brightest channel, at random normals (n.y >= 0.5 before normalising) and
    views (n.v > 0.5)."""
    from ..reference.pbr import Environment, brdf_direct

    img = reduce(load_environment(name)).reshape(-1, 3)
    sd, sw = texel_directions(SRC_W, SRC_H)
    env = Environment(Scene(shading="pbr", environment=name))
    rng = np.random.default_rng(seed)
    out: dict[float, list[float]] = {}
    for rough in roughs:
        errs = out.setdefault(rough, [])
        for _ in range(per):
            n, v = _normal_and_view(rng)
            up = sd @ n > 0
            k = int(up.sum())
            f = brdf_direct(
                np.repeat(BASE, k, 0),
                np.full(k, rough),
                np.full(k, metal),
                np.repeat(n[None], k, 0),
                sd[up],
                np.repeat(v[None], k, 0),
            )
            brute = (f * img[up] * sw[up, None]).sum(0)
            f0 = 0.04 * (1 - metal) + BASE * metal
            abc = lookup(np.array([n @ v]), np.array([rough]))
            r = 2 * (n @ v) * n - v
            a = float(alpha_of(rough))
            r = n + (r - n) * (1 - a) * (np.sqrt(1 - a) + a)
            spec = env.specular(r[None], np.array([rough])) * (f0 * abc[:, :1] + abc[:, 1:2])
            diff = env.diffuse(n[None]) * BASE * (1 - metal) * (1 - f0) * abc[:, 2:3]
            errs.append(float(np.abs((spec + diff)[0] - brute).max() / brute.max()))
    return out


def sharp_errors(
    name: str,
    roughs: tuple[float, ...] = (0.0, 0.1, 0.3),
    per: int = 30,
    seed: int = 7,
) -> dict[float, list[float]]:
    """Per roughness, `per` errors of a white metal's specular environment term (split sum:
    the stack's layers x the DFG table) at random normals and views (n.v > 0.5), each over
    the brute force's brightest channel, the brute force at the source's full resolution:
    for roughness 0 (a mirror) the source sampled bilinearly at the reflection direction
    times the DFG table's F0 A + B, else the sum of L(l) f(v, l) n.l over every source texel.
    What `--shading pbr` loses of a sharp environment (docs/pbr.md, "Sharp reflections")."""
    from ..reference.pbr import Environment, brdf_direct

    img = np.asarray(load_environment(name), np.float64)[..., :3]
    sd, sw = texel_directions(img.shape[1], img.shape[0])
    flat = img.reshape(-1, 3)
    env = Environment(Scene(shading="pbr", environment=name))
    rng = np.random.default_rng(seed)
    white = np.ones((1, 3))
    out: dict[float, list[float]] = {}
    for rough in roughs:
        errs = out.setdefault(rough, [])
        for _ in range(per):
            n, v = _normal_and_view(rng)
            abc = lookup(np.array([n @ v]), np.array([rough]))
            r = 2 * (n @ v) * n - v
            a = float(alpha_of(rough))
            rd = n + (r - n) * (1 - a) * (np.sqrt(1 - a) + a)
            rd /= np.linalg.norm(rd)
            got = env.specular(rd[None], np.array([rough]))[0] * (abc[0, 0] + abc[0, 1])
            if rough == 0.0:
                brute = sample_equirect(img, r[None])[0] * (abc[0, 0] + abc[0, 1])
            else:
                up = sd @ n > 0
                k = int(up.sum())
                f = brdf_direct(
                    np.repeat(white, k, 0),
                    np.full(k, rough),
                    np.ones(k),
                    np.repeat(n[None], k, 0),
                    sd[up],
                    np.repeat(v[None], k, 0),
                )
                brute = (f * flat[up] * sw[up, None]).sum(0)
            errs.append(float(np.abs(got - brute).max() / brute.max()))
    return out


def detailed_environment(w: int = 2048, h: int = 1024, seed: int = 11) -> np.ndarray:
    """(h, w, 3) float32 radiance with detail at every scale, for measuring sharp
    reflections: a sky gradient, a skyline of buildings (random widths and heights, lit
    windows a fraction of a degree wide) and a checkered ground of 5-degree squares."""

    rng = np.random.default_rng(seed)
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h) + 0.5) / h
    uu, vv = np.meshgrid(u, v)
    d = uv_direction(uu, vv)
    elev = np.degrees(np.arcsin(np.clip(d[..., 1], -1, 1)))
    azim = uu * 360.0
    img = (0.4 + 0.6 * np.clip(d[..., 1], 0, 1))[..., None] * np.array([0.5, 0.7, 1.0])
    edges = np.cumsum(rng.uniform(2.0, 9.0, 80))
    edges = edges[edges < 360.0]
    tops = rng.uniform(3.0, 25.0, len(edges) + 1)
    b = np.searchsorted(edges, azim)
    inside = (elev >= 0) & (elev < tops[b])
    lit = (np.floor(elev / 0.7) % 2 == 1) & (np.floor(azim / 0.5) % 3 == 0)
    building = np.where(lit, 3.0, 0.25 + 0.1 * (b % 3))[..., None] * np.array([1.0, 0.9, 0.7])
    img = np.where(inside[..., None], building, img)
    ground = (np.floor(azim / 5.0) + np.floor(elev / 5.0)) % 2
    img = np.where((elev < 0)[..., None], (0.1 + 0.4 * ground)[..., None] * np.ones(3), img)
    return img.astype(np.float32)
