"""The reference renderer against closed-form answers on tiny synthetic materials: no shift
on a flat map, the raised block's wall, exact Lambert brightness of a tilted normal, light
from below, the specular peak at the mirror point, pom converging to the exact hit, the mode
table of SPEC §2, and pom's emulation against a plain per-pixel loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vkparallax.camera import camera, light_dir
from vkparallax.errors import UsageError
from vkparallax.reference import hit_metrics, render, texture_lod
from vkparallax.reference.geometry import pixel_frame
from vkparallax.reference.sampling import Sampler
from vkparallax.reference.synthetic import block_heights, make_material
from vkparallax.scene import Scene

SMALL = Scene(width=96, height=72)


def _checker(n: int = 64) -> np.ndarray:
    i = np.arange(n)
    c = ((i[:, None] // 8 + i[None, :] // 8) % 2).astype(np.uint8)
    return np.dstack([c * 200 + 30, c * 50 + 100, 255 - c * 200, np.full((n, n), 255)])


def _bumps(n: int = 64, k: int = 3) -> np.ndarray:
    y, x = (np.mgrid[0:n, 0:n] + 0.5) / n
    return (0.5 + 0.5 * np.sin(2 * np.pi * k * x) * np.sin(2 * np.pi * k * y)).astype(np.float32)


def _unorm8(x: np.ndarray | float) -> np.ndarray:
    return np.floor(np.clip(x, 0, 1) * 255 + 0.5)


def test_flat_height_map_gives_no_parallax_shift():
    m = make_material(np.ones((64, 64)), color=_checker(), height_scale=0.2)
    flat = render(SMALL.replace(mode=0), m)
    for method in ("pom", "exact"):
        par = render(SMALL.replace(mode=1), m, method=method)
        np.testing.assert_array_equal(par.image, flat.image)
        assert np.nanmax(par.depth) == 0.0
        np.testing.assert_array_equal(par.uv[par.mask], flat.uv[flat.mask])


def test_constant_height_shifts_by_depth_along_the_eye_ray():
    c, hs = 0.3, 0.1
    m = make_material(np.full((32, 32), c), height_scale=hs)
    scene = SMALL.replace(eye=(0.7, 0.6, 1.9))
    f = pixel_frame(scene)
    hits = render(scene, m, method="exact")
    texel = float(m.texture_levels()["height"].as_float(0)[0, 0, 0])  # 8-bit: 76/255
    want_d = (1 - texel) * hs
    np.testing.assert_allclose(hits.depth[f.mask], want_d, rtol=1e-6)
    want_uv = f.uv0 - f.e_ts[:, :2] / f.e_ts[:, 2:3] * want_d
    np.testing.assert_allclose(hits.uv[f.mask], want_uv, atol=1e-6)
    assert np.isnan(hits.uv[~hits.mask]).all() and np.isnan(hits.depth[~hits.mask]).all()


@pytest.mark.parametrize("method,tol", [("exact", 1e-9), ("pom", 0.004)])
def test_raised_block_wall_spans_height_scale_times_tan_view_angle(method, tol):
    # A 64x64 map, height 1 on texel rows/cols 16..47, 0 elsewhere: in texel-centre coords
    # the near wall ramps from h = 1 at row 47 (v = 47.5/64) to 0 at its foot (v = 48.5/64).
    # Seen from +z along the centre column (x = 0, so the ray moves in -v only), a plane point
    # v0 shows the block top for v0 <= 47.5/64, the wall until v0 = foot + hs*tan(theta), and
    # beyond that the floor at depth hs shifted by hs*tan(theta). Rows 0.5 apart in texels.
    hs = 0.1
    m = make_material(block_heights(64), height_scale=hs)
    scene = Scene(width=3, height=600, eye=(0, 1.2, 2.2), step_size=1 / 4096)
    f = pixel_frame(scene)
    hits = render(scene, m, method=method)
    col = hits.mask[:, 1]
    rows = np.flatnonzero(col)
    sel = np.flatnonzero(hits.mask.ravel()) % 3 == 1  # centre column among the hits
    v0, e = f.uv0[sel, 1], f.e_ts[sel]
    assert np.abs(e[:, 0]).max() < 1e-12
    tan = e[:, 1] / e[:, 2]
    d = hits.depth[rows, 1]
    v = hits.uv[rows, 1, 1]
    foot, top = 48.5 / 64, 47.5 / 64
    shift = hs * tan
    on_top = (v0 >= 16.5 / 64) & (v0 <= top)
    wall = (v0 > top + tol) & (v0 < foot + shift - tol)
    # far side: the floor behind the block, unless the ray reaches the wall of the block one
    # texture repeat further on (v0 - shift < foot - 1)
    behind = (v0 < 16.5 / 64 - tol) & (v0 - shift > foot - 1 + tol)
    floor = (v0 > foot + shift + tol) | behind
    assert on_top.sum() > 50 and wall.sum() > 20 and floor.sum() > 50
    np.testing.assert_allclose(d[on_top], 0.0, atol=tol * hs)
    assert (d[wall] > 0).all() and (d[wall] < hs * (1 - 1e-6)).all()
    np.testing.assert_allclose(d[floor], hs, rtol=1e-5)
    np.testing.assert_allclose(v[floor], v0[floor] - shift[floor], atol=tol + 1e-6)
    # the wall's visible extent, measured: the last row short of the floor
    edge = v0[wall].max()
    near = np.argmin(np.abs(v0 - edge))
    assert edge == pytest.approx(foot + shift[near], abs=tol + np.diff(v0).max())


def test_tilted_normal_map_brightness_is_exact_lambert():
    n0 = np.array([0.45, -0.3, 1.0])
    m = make_material(np.ones((16, 16)), normal=n0)
    q = m.texture_levels()["normal"].levels[0][0, 0, :3].astype(np.float64) / 255
    nq = (2 * q - 1) / np.linalg.norm(2 * q - 1)
    for light in [(0.5, 1.0, 0.7), (-1.0, 0.3, 0.4), (0.9, 0.2, -0.3)]:
        scene = SMALL.replace(mode=2, specular=False, light=light)
        lw = light_dir(scene)
        nl = nq @ lw[[0, 2, 1]]
        want = _unorm8(0.3 + 0.7 * max(0.0, nl))
        hits = render(scene, m)
        got = hits.image[hits.mask][:, :3]
        assert np.abs(got - want).max() <= 1
        assert (got == want).mean() > 0.99
    # a light above the surface but behind the tilted normal: ambient only
    scene = SMALL.replace(mode=2, specular=True, light=(-1.0, 0.25, 0.5))
    assert nq @ light_dir(scene)[[0, 2, 1]] < 0
    hits = render(scene, m)
    assert (hits.image[hits.mask][:, :3] == _unorm8(0.3)).all()


def test_light_from_below_gives_ambient_only():
    h = _bumps(64)
    gy, gx = np.gradient(h * 64 * 0.05)  # slopes of the height field, tilt < 45 degrees
    normal = np.dstack([-gx, -gy, np.ones_like(h)])
    albedo = (200, 100, 50)
    m = make_material(h, color=albedo, normal=normal, height_scale=0.05)
    scene = SMALL.replace(light=(0.2, -1.0, 0.3), mode=3, specular=True, shininess=4)
    hits = render(scene, m)
    want = _unorm8(np.array(albedo) / 255 * 0.3)
    assert (hits.image[hits.mask][:, :3] == want).all()


@pytest.mark.parametrize("model", ["blinn", "phong"])
def test_specular_peak_sits_at_the_mirror_point(model):
    # Flat surface, specular only: the peak is where E is L mirrored in N, the point
    # p = eye - eye.y/L.y * (-L.x, L.y, -L.z) of the plane.
    scene = Scene(
        width=201,
        height=151,
        light=(0.2, 1.0, -1.5),
        ambient=0.0,
        diffuse=0.0,
        specular_strength=1.0,
        shininess=5000.0,
        specular_model=model,
        mode=0,
    )
    m = make_material(np.ones((8, 8)))  # mode 0: Ns = (0, 0, 1) exactly, not an 8-bit normal
    img = render(scene, m).image[..., 0].astype(float)
    lw = light_dir(scene)
    eye = np.array(scene.eye)
    p = eye - eye[1] / lw[1] * np.array([-lw[0], lw[1], -lw[2]])
    assert abs(p[0]) < 1 and abs(p[2]) < 1
    cam = camera(scene)
    d = p - cam.eye
    x = d @ cam.right / (d @ cam.forward) / (cam.aspect * cam.tan_half_fov)
    y = d @ cam.up / (d @ cam.forward) / cam.tan_half_fov
    want = np.array([(x + 1) / 2 * scene.width - 0.5, (1 - y) / 2 * scene.height - 0.5])
    j, i = np.unravel_index(np.argmax(img), img.shape)
    assert img.max() >= 250
    assert np.hypot(i - want[0], j - want[1]) <= 1.0


def test_pom_converges_to_the_exact_hit():
    # 32x32 map on a 200x150 image: every pixel's height LOD is < 0, so pom samples level 0,
    # the same field the exact hit solves: only the step size separates them.
    m = make_material(_bumps(32, 2), color=_checker(32), height_scale=0.1)
    scene = Scene(width=200, height=150)
    assert np.nanmax(texture_lod(scene, m)) < 0
    exact = render(scene, m, method="exact")
    errs = []
    for steps in (8, 32, 128, 512):
        pom = render(scene.replace(step_size=1 / steps), m, method="pom")
        errs.append(hit_metrics(pom, exact, m))
    means = [e.uv_err_mean for e in errs]
    assert all(np.diff(means) < 0), means
    assert means[-1] < 1e-3 and errs[-1].uv_err_max < 0.05  # height-map texels
    assert errs[-1].wrong_layer_share == 0.0
    assert errs[-1].psnr > 45


def test_mode_table_of_spec_2():
    h = _bumps(64)
    gy, gx = np.gradient(h * 3)
    m = make_material(
        h, color=_checker(), normal=np.dstack([-gx, -gy, np.ones_like(h)]), height_scale=0.08
    )
    r = {mode: render(SMALL.replace(mode=mode), m) for mode in range(4)}
    # parallax off: the plane uv, depth 0; on: shifted
    for mode in (0, 2):
        np.testing.assert_array_equal(r[mode].uv, r[0].uv)
        assert np.nanmax(r[mode].depth) == 0
    assert np.nanmax(np.abs(r[3].uv - r[0].uv)) > 0.01
    np.testing.assert_array_equal(r[1].uv, r[3].uv)
    # bump off, or on with --shading-normal surface: the normal map is ignored
    np.testing.assert_array_equal(
        render(SMALL.replace(mode=2, shading_normal="surface"), m).image, r[0].image
    )
    np.testing.assert_array_equal(
        render(SMALL.replace(mode=3, shading_normal="surface"), m).image, r[1].image
    )
    assert (r[2].image != r[0].image).any() and (r[3].image != r[1].image).any()
    # specular off removes only highlights: never brighter
    dull = render(SMALL.replace(specular=False), m).image
    assert (dull <= r[3].image).all() and (dull != r[3].image).any()
    # background outside the quad
    bg = render(SMALL.replace(background=(0.2, 0.4, 1.0)), m)
    assert (bg.image[~bg.mask] == [51, 102, 255, 255]).all()


def _pom_scalar(uv0, e, hs, lod, height, n):
    """SPEC §3 pom for one pixel, written as plainly as possible."""
    off = -np.array(e[:2]) / e[2] * hs
    step = 1.0 / n
    prev_r = prev_h = None
    for k in range(n + 1):
        r = 1.0 - k * step
        h = height.trilinear(np.array([uv0 + k * step * off]), np.array([lod]))[0, 0]
        if h >= r:
            if k == 0:
                return 0.0
            t = (prev_r - prev_h) / ((prev_r - prev_h) + (h - r))
            return (k - 1 + t) * step
        prev_r, prev_h = r, h
    return 1.0


def test_pom_emulation_matches_a_plain_loop():
    rng = np.random.default_rng(5)
    m = make_material(rng.uniform(0, 1, (32, 32)), height_scale=0.07)
    scene = Scene(width=40, height=30, eye=(0.6, 0.5, 1.8), min_samples=5, max_samples=23)
    f = pixel_frame(scene)
    hits = render(scene, m, method="pom")
    height = Sampler(m.texture_levels()["height"])
    lod = height.lod(f.duv_dx, f.duv_dy, f.far)
    depth = hits.depth[hits.mask]
    for p in rng.choice(f.count, 60, replace=False):
        e = f.e_ts[p]
        n = math.floor(23 + (5 - 23) * e[2] + 0.5)
        want = _pom_scalar(f.uv0[p], e, 0.07, lod[p], height, n) * 0.07
        assert depth[p] == pytest.approx(want, abs=1e-6)


def test_unknown_method_and_unsupported_features_are_one_line_errors():
    m = make_material(np.ones((4, 4)))
    with pytest.raises(UsageError, match="no method 'no-such-method'"):
        render(SMALL, m, method="no-such-method")
    with pytest.raises(UsageError, match="--shadows hard"):
        render(SMALL.replace(shadows="hard"), m)
