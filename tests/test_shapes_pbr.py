"""`--shading pbr` on every closed shape (spec §6, §7): the furnace (a white, rough dielectric
under a uniform environment of radiance 1 reflects nearly 1 on every pixel of the shape,
whatever the normal: the environment is looked up through each region's world frame), a
rough metal under the same environment, and the Vulkan shader against the numpy reference
in linear radiance. Small renders: the reference marches every pixel exactly."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax import reference
from vkparallax.camera import pixel_rays
from vkparallax.environment.background import background_rgba8
from vkparallax.reference.shape_rays import entry
from vkparallax.reference.shapes import frame, locate
from vkparallax.reference.synthetic import make_material
from vkparallax.scene import Scene, resolve, with_shape
from vkparallax.shapes import CLOSED

WHITE = make_material(np.ones((16, 16)), color=(255, 255, 255))
FURNACE = {"width": 40, "height": 32, "mode": 0, "shading": "pbr", "environment": "uniform"}
FURNACE |= {"light_intensity": 0.0}
FACING = 0.85
"""n.v above which the quad's bounds must hold (the quad's test has n.v >= 0.92 everywhere;
no face of the cube's preview reaches 0.92)."""


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    """Prefiltered environments go to a temporary cache, not the user's."""
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))


def _render(renderer, backend: str, scene, material):
    if backend == "vulkan":
        return renderer.render_hits(scene, material, radiance=True)
    return reference.render(scene, material, filtering="unorm8")


def _on_shape(h) -> np.ndarray:
    assert h.mask.sum() > 100  # the shape covers the frame's middle
    return h.radiance[h.mask][:, :3]


def _facing(scene, mask: np.ndarray) -> np.ndarray:
    """n.v per pixel of `mask` on the base shape (modes 0 and 2 hit it)."""
    eye, dirs = pixel_rays(scene)
    d = dirs[mask]
    p = eye + entry(scene.shape, 0.0, eye, d)[:, None] * d
    normal = frame(scene.shape, p, locate(scene.shape, p, scene.tiling).region)[:, 2]
    return -(normal * d).sum(-1)


@pytest.mark.parametrize("backend", ["vulkan", "reference"])
@pytest.mark.parametrize("shape", CLOSED)
def test_furnace_on_every_shape(renderer, backend, shape):
    s = resolve(FURNACE | {"shape": shape, "roughness": 1.0}, WHITE)
    h = _render(renderer, backend, s, WHITE)
    c = _on_shape(h)
    # the quad's bounds (single-scattering GGX loses 2-3 %, docs/pbr.md) where the surface
    # faces the eye as the quad's test does; at grazing n.v on the outline the split-sum
    # table gives up to 1.6 % more than 1 (the quad's reference agrees: the model, not the
    # frame); nothing else may
    facing = _facing(s, h.mask) >= FACING
    assert facing.sum() > 10
    assert 0.97 <= c[facing].min() and c[facing].max() <= 1.0, (shape, c[facing].min())
    assert 0.96 <= c.min() and c.max() <= 1.02, (shape, c.min(), c.max())


@pytest.mark.parametrize("backend", ["vulkan", "reference"])
@pytest.mark.parametrize("shape", CLOSED)
def test_metal_on_every_shape(renderer, backend, shape):
    s = resolve(FURNACE | {"shape": shape, "roughness": 0.5, "metallic": 1.0}, WHITE)
    h = _render(renderer, backend, s, WHITE)
    c = _on_shape(h)
    facing = _facing(s, h.mask) >= FACING  # the quad test's bounds
    assert facing.sum() > 10
    assert 0.9 <= c[facing].min() and c[facing].max() <= 1.0, (shape, c[facing].min())
    # grazing: a rough metal's single scattering loses up to 17 % (E(n.v) of the DFG table)
    assert 0.8 <= c.min() and c.max() <= 1.01, (shape, c.min(), c.max())


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(((a[..., :3].astype(np.float64) - b[..., :3]) ** 2).mean())
    return float("inf") if mse == 0 else 10 * np.log10(1.0 / mse)


@pytest.mark.parametrize("occlusion", ["on", "off"])
@pytest.mark.parametrize("shape", CLOSED)
@pytest.mark.parametrize("mode", [2, 3])
def test_vulkan_matches_the_reference_on_every_shape(renderer, materials, shape, mode, occlusion):
    m = materials["bricks"]
    scene = {"shape": shape, "width": 48, "height": 40, "mode": mode, "method": "exact"}
    scene |= {"environment_occlusion": occlusion}
    s = resolve(scene | {"shading": "pbr", "environment": "sky"}, m)
    got = renderer.render_hits(s, m, radiance=True)
    want = reference.render(s, m, filtering="unorm8")
    both = got.mask & want.mask
    # in mode 3 the two exact marches may disagree on a few outline pixels (hit or miss: the
    # lab comparison's concern, tests/test_shapes_vs_reference.py); the shading is compared
    # where both hit, the whole frame without parallax
    assert (got.mask != want.mask).mean() <= (0.01 if mode == 3 else 0.0)
    where = both if mode == 3 else np.ones_like(both)
    if occlusion == "on" and mode == 3:
        # and, with environment occlusion, where both hits are within a texel: the texel's
        # visibility jumps at a brick's edge, so the few hits the two marches place texels
        # apart (8 % of the torus's pixels, 5-6 texels apart) differ there by up to 0.07
        # (measured: 44.6 dB over every pixel both hit, 65.9 dB over these)
        texels = np.abs(got.uv - want.uv).max(-1) * m.texture_levels()["height"].size[0]
        where = where & (np.nan_to_num(texels, nan=np.inf) < 1.0)
        assert where.sum() >= 0.85 * both.sum(), (where.sum(), both.sum())
    db = _psnr(got.radiance[where], want.radiance[where])
    assert db >= 45.0, (shape, mode, db)
    off = ~got.mask & ~want.mask
    assert np.array_equal(got.radiance[off], want.radiance[off])


def test_lab_on_a_shape_stores_its_clamped_colour_as_radiance(renderer, materials):
    m = materials["bricks"]
    s = resolve({"shape": "sphere", "width": 40, "height": 32, "mode": 2}, m)
    h = renderer.render_hits(s, m, radiance=True)
    shown = np.floor(np.clip(h.radiance[h.mask][:, :3], 0, 1) * 255 + 0.5)
    assert h.mask.any() and np.abs(shown - h.image[h.mask][:, :3]).max() <= 1


@pytest.mark.parametrize("shape", CLOSED)
def test_the_environment_as_background_behind_every_shape(renderer, materials, shape):
    m = materials["bricks"]
    quad = Scene(width=40, height=32, shading="pbr", environment="sky", background_environment=True)
    s = with_shape(quad, shape).replace(method="exact")
    assert (s.shading, s.background_environment) == ("pbr", True)
    got = renderer.render_hits(s, m, radiance=True)
    want = reference.render(s, m, filtering="unorm8")
    bg = background_rgba8(s)
    off = ~got.mask & ~want.mask
    assert off.sum() > 100 and np.array_equal(got.image[off], bg[off])
    assert np.array_equal(want.image[off], bg[off])
    assert np.array_equal(got.radiance[off], want.radiance[off])
    assert (got.mask != want.mask).mean() <= 0.01
    assert _psnr(got.radiance, want.radiance) >= 40.0
    # render() (no aux, no radiance) shows the same frame, and again from another camera
    assert np.array_equal(renderer.render(s, m), got.image)
    moved = s.replace(eye=(s.eye[0], s.eye[1] + 0.5, s.eye[2]))
    assert np.array_equal(renderer.render(moved, m), renderer.render_hits(moved, m).image)
