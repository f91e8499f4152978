"""The reference's building blocks against closed forms: texture filtering and LOD, pixel
geometry, and the exact walker (quadratic roots, first crossing, thin features)."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax.camera import pixel_rays
from vkparallax.reference.exact import _first_root, first_crossing
from vkparallax.reference.geometry import grid_dirs, pixel_frame
from vkparallax.reference.sampling import Sampler
from vkparallax.reference.synthetic import make_material
from vkparallax.scene import Scene
from vkparallax.textures.material import TextureData


def _texture(levels: list[np.ndarray]) -> TextureData:
    return TextureData("R8_UNORM", [np.asarray(lv, np.uint8)[..., None] for lv in levels])


def _ramp_texture() -> TextureData:
    """4x4 level 0 with distinct texels, 2x2 and 1x1 levels below it."""
    lv0 = np.arange(16).reshape(4, 4) * 16
    return _texture([lv0, [[10, 50], [90, 130]], [[70]]])


def test_bilinear_texel_centres_midpoints_and_repeat():
    s = Sampler(_ramp_texture())
    t = s.level0[..., 0].astype(np.float64)
    centres = np.array([[(i + 0.5) / 4, (j + 0.5) / 4] for j in range(4) for i in range(4)])
    np.testing.assert_allclose(s.bilinear(centres)[:, 0], t.ravel(), atol=1e-12)
    # halfway between texel (1, 2) and (2, 2) horizontally
    np.testing.assert_allclose(
        s.bilinear(np.array([[0.5, 2.5 / 4]]))[0, 0], (t[2, 1] + t[2, 2]) / 2, atol=1e-12
    )
    # u = 0 lies halfway between the last and the first column (repeat), also at u = 3 tiles
    for u in (0.0, 1.0, 3.0, -2.0):
        np.testing.assert_allclose(
            s.bilinear(np.array([[u, 0.5 / 4]]))[0, 0], (t[0, 3] + t[0, 0]) / 2, atol=1e-12
        )


def test_trilinear_levels_and_clamping():
    s = Sampler(_ramp_texture())
    uv = np.array([[0.3, 0.6]] * 5)
    b0 = s.bilinear(uv[:1], 0)[0, 0]
    b1 = s.bilinear(uv[:1], 1)[0, 0]
    got = s.trilinear(uv, np.array([-3.0, 0.0, 0.25, 1.0, 7.0]))[:, 0]
    np.testing.assert_allclose(got, [b0, b0, 0.75 * b0 + 0.25 * b1, b1, 70 / 255], atol=1e-12)
    assert s.trilinear(uv[:1], np.array([-np.inf]))[0, 0] == pytest.approx(b0)


def test_unorm8_filtering_matches_exact_at_centres_and_within_one_step():
    tex = TextureData(
        "R8_UNORM", [np.random.default_rng(0).integers(0, 256, (8, 8, 1), dtype=np.uint8)]
    )
    exact, fixed = Sampler(tex), Sampler(tex, "unorm8")
    centres = np.array([[(i + 0.5) / 8, (j + 0.5) / 8] for j in range(8) for i in range(8)])
    np.testing.assert_allclose(fixed.bilinear(centres), exact.bilinear(centres), atol=1e-7)
    uv = np.random.default_rng(1).uniform(-1, 2, (2000, 2))
    assert np.abs(fixed.bilinear(uv) - exact.bilinear(uv)).max() <= 1.5 / 255


def test_lod_is_log2_of_the_footprint_in_texels():
    s = Sampler(_texture([np.zeros((64, 32))]))  # W = 32, H = 64
    dx = np.array([[1 / 32, 0.0], [0.0, 0.0], [4 / 32, 0.0], [0.0, 0.0]])
    dy = np.array([[0.0, 1 / 64], [0.0, 2 / 64], [0.0, 0.0], [0.0, 0.0]])
    far = np.array([False, False, False, True])
    np.testing.assert_allclose(s.lod(dx, dy, far), [0.0, 1.0, 2.0, s.nlevels - 1])


def test_grid_dirs_is_the_scene_camera():
    scene = Scene(width=13, height=7, eye=(0.3, 1.1, 1.7), fov=60)
    eye, dirs = pixel_rays(scene)
    got = grid_dirs(scene, np.arange(13.0), np.arange(7.0))
    np.testing.assert_allclose(got, dirs, atol=1e-15)


def test_top_down_camera_footprint_and_eye_direction():
    # Looking straight down from y = 1 with fov 90 on a 64x64 image: the image is the quad,
    # the plane is parallel to it, one pixel spans 2/64 world = 1/64 UV = 2 texels of 128.
    scene = Scene(width=64, height=64, eye=(0, 1, 0), fov=90)
    f = pixel_frame(scene)
    s = Sampler(make_material(np.ones((128, 128))).texture_levels()["height"])
    np.testing.assert_allclose(s.lod(f.duv_dx, f.duv_dy, f.far), 1.0, atol=1e-9)
    centre = np.argmin(np.abs(f.uv0 - 0.5).sum(-1))
    np.testing.assert_allclose(f.e_ts[centre], [0, 0, 1], atol=0.02)
    assert f.mask.all()


def test_first_root_against_brute_force():
    rng = np.random.default_rng(2)
    n = 2000
    a, b = rng.normal(size=n), rng.normal(size=n)
    c = -np.abs(rng.normal(size=n))
    a[:300] = 0.0  # linear cases
    length = rng.uniform(0.0, 3.0, n)
    tau = _first_root(a, b, c, length)
    x = np.linspace(0, 1, 10001)[None, :] * length[:, None]
    f = a[:, None] * x**2 + b[:, None] * x + c[:, None]
    pos = f >= 0
    has = pos.any(1)
    brute = np.where(has, x[np.arange(n), pos.argmax(1)], np.nan)
    # roots the grid cannot see (touching within one grid cell) are allowed to be found
    assert np.isfinite(tau[has]).all()
    spacing = length / 10000
    assert (np.abs(tau[has] - brute[has]) <= spacing[has] + 1e-12).all()
    ok = np.isfinite(tau)
    ft = a[ok] * tau[ok] ** 2 + b[ok] * tau[ok] + c[ok]
    assert np.abs(ft).max() < 1e-9


def test_first_crossing_is_the_first_solid_point_of_a_random_field():
    rng = np.random.default_rng(3)
    heights = rng.uniform(0, 1, (16, 16))
    hs = 0.1
    n = 200
    uv0 = rng.uniform(-1, 2, (n, 2))
    ang = rng.uniform(0, 2 * np.pi, n)
    slope = rng.uniform(0.0, 8.0, n)  # uv per unit depth, up to ~grazing
    step = np.stack([np.cos(ang), np.sin(ang)], -1) * slope[:, None]
    d, found = first_crossing(heights, uv0, step, np.zeros(n), np.full(n, hs), hs)
    assert found.all()
    s = Sampler(TextureData("R8_UNORM", [np.zeros((16, 16, 1), np.uint8)]))
    s.texels = heights.reshape(-1, 1)  # filter the float field itself
    m = 10000
    dd = np.linspace(0, hs, m + 1)
    uv = uv0[:, None, :] + dd[None, :, None] * step[:, None, :]
    h = s.bilinear(uv.reshape(-1, 2), 0)[:, 0].reshape(n, m + 1)
    g = dd[None, :] - (1 - h) * hs
    brute = dd[(g >= 0).argmax(1)]
    assert (d <= brute + 1e-12).all()  # never later than a dense search
    assert (brute - d <= hs / m + 1e-12).all()  # and not earlier than its resolution
    hit_uv = uv0 + d[:, None] * step
    g_hit = d - (1 - s.bilinear(hit_uv, 0)[:, 0]) * hs
    assert (np.abs(g_hit[d > 0]) < 1e-12).all()  # on the surface to float precision


def test_a_one_texel_spike_is_never_skipped():
    # Height 0 everywhere but one texel at 1: a bilinear tent two texels wide. A ray that
    # passes over it at a depth where the tent reaches above the ray must stop on it.
    heights = np.zeros((64, 64))
    heights[32, 40] = 1.0
    hs = 0.2
    uv0 = np.array([[0.1, 32.5 / 64]])  # on the spike's row, far to its left
    step = np.array([[4.0, 0.0]])  # moving +u: reaches the spike (u = 40.5/64) at d ~ 0.133
    d, found = first_crossing(heights, uv0, step, np.zeros(1), np.full(1, hs), hs)
    assert found[0]
    u = uv0[0, 0] + d[0] * 4.0
    assert 39.5 / 64 < u < 40.5 / 64  # on the spike's near flank
    h = 1 - abs(u * 64 - 40.5)
    assert d[0] == pytest.approx((1 - h) * hs, abs=1e-12)
