"""Shading extensions of the methods issue on the device, against closed-form answers:
self-shadowing (a light straight down casts nothing; a grazing light behind a block shadows
exactly the strip the block's height and the light's angle predict; soft shadows fade with
distance), the LOD fade to bump mapping (continuous, no seam), --silhouette, and the sample
count rules (view angle, fixed step, screen-space footprint)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vkparallax.reference import render, texture_lod
from vkparallax.reference.geometry import pixel_frame
from vkparallax.reference.march import angle_sample_count
from vkparallax.reference.synthetic import block_heights, make_material
from vkparallax.scene import Scene

N = 64


def _bricks_like() -> np.ndarray:
    y, x = (np.mgrid[0:N, 0:N] + 0.5) / N
    return (0.5 + 0.5 * np.sin(2 * np.pi * 3 * x) * np.sin(2 * np.pi * 2 * y)).astype(np.float32)


@pytest.mark.parametrize("method", ["pom", "relief", "cone", "exact"])
@pytest.mark.parametrize("shadows", ["hard", "soft"])
def test_light_straight_down_casts_no_shadow(renderer, materials, method, shadows):
    scene = Scene(width=160, height=120, light=(0.0, 1.0, 0.0), method=method)
    for m in (materials["bricks"], make_material(block_heights(N), height_scale=0.1)):
        plain = renderer.render(scene, m)
        np.testing.assert_array_equal(renderer.render(scene.replace(shadows=shadows), m), plain)


# A block (texels u 16..31, v 16..47: the plateau's last texel centre is u = 31.5/64, the
# floor starts at u = 32.5/64), height_scale 0.1, lit from -u at elevation 35 degrees, seen
# from straight above with white albedo, no bump, no specular: lit floor 255*(0.3 + 0.7*sin 35)
# = 179, shadowed floor 255*0.3 = 77 (ambient only).
ALPHA = math.radians(35.0)
SHADOW_LEN = 0.1 / math.tan(ALPHA)  # uv the light ray crosses while rising the full depth


def _block_scene() -> tuple[Scene, object]:
    h = np.zeros((N, N), np.float32)
    h[16:48, 16:32] = 1.0
    m = make_material(h, height_scale=0.1, name="half-block")
    scene = Scene(
        width=256,
        height=256,
        eye=(0.0, 3.0, 1e-4),
        fov=40.0,
        mode=1,
        specular=False,
        light=(-math.cos(ALPHA), math.sin(ALPHA), 0.0),
        method="cone",
    )
    return scene, m


def _predicted_shadow(uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(shadowed, uncertain) for floor points: the light ray from floor point u rises by 1
    over SHADOW_LEN of u; along the bilinear ramp h = clamp((32.5/64 - u') * 64, 0, 1) the
    margin h(u - t*L) - t is linear in t, so it is positive for some t in (0, 1) iff
    u < 31.5/64 + L (t = 1): the strip [32.5/64, 31.5/64 + L) across the block's rows,
    whose v-edges ramp over v in [15.5, 16.5]/64 and [47.5, 48.5]/64 (counted at 16 and 48).
    `uncertain`: within 1.5 texels of an edge of that strip."""
    u, v = uv[..., 0], uv[..., 1]
    u0, u1, v0, v1 = 32.5 / N, 31.5 / N + SHADOW_LEN, 16.0 / N, 48.0 / N
    shadowed = (u >= u0) & (u < u1) & (v > v0) & (v < v1)
    near = 1.5 / N
    uncertain = (
        (np.abs(u - u0) < near)
        | (np.abs(u - u1) < near)
        | (np.abs(v - v0) < near)
        | (np.abs(v - v1) < near)
    )
    return shadowed, uncertain


@pytest.mark.parametrize("method", ["cone", "pom"])
def test_grazing_light_behind_a_block_shadows_the_predicted_strip(renderer, method):
    scene, m = _block_scene()
    scene = scene.replace(method=method)
    lit = renderer.render_hits(scene, m)
    hard = renderer.render_hits(scene.replace(shadows="hard"), m)
    floor = lit.mask & (lit.depth > 0.99 * 0.1)
    want, uncertain = _predicted_shadow(lit.uv)
    got = hard.image[..., 0] < 128
    judged = floor & ~uncertain
    assert (want & judged).sum() > 1000
    wrong = int(((got != want) & judged).sum())
    assert wrong <= 5, f"{wrong} floor pixels disagree with the closed-form shadow"
    # shadows take diffuse (and specular) only: a shadowed pixel keeps the ambient term
    assert set(np.unique(hard.image[..., 0][floor & got])) <= {76, 77, 78}
    assert set(np.unique(lit.image[..., 0][floor])) <= {178, 179, 180}


def test_soft_shadow_lies_in_the_hard_one_and_fades_with_distance(renderer):
    scene, m = _block_scene()
    lit = renderer.render_hits(scene, m)
    soft = renderer.render(scene.replace(shadows="soft"), m)[..., 0].astype(float)
    floor = lit.mask & (lit.depth > 0.99 * 0.1)
    want, uncertain = _predicted_shadow(lit.uv)
    vis = (soft - 77.0) / (179.0 - 77.0)  # 1 lit .. 0 fully shadowed
    outside = floor & ~want & ~uncertain
    assert np.abs(vis[outside] - 1.0).max() <= 0.02  # no darkening outside the hard shadow
    u = lit.uv[..., 0]
    core = floor & want & ~uncertain
    start, end = 32.5 / N, 31.5 / N + SHADOW_LEN
    near = core & (u < start + 0.3 * (end - start))
    far = core & (u > start + 0.7 * (end - start))
    assert vis[near].mean() < 0.1  # dark next to the occluder
    assert vis[far].mean() > vis[near].mean() + 0.2  # a penumbra toward the shadow's end
    harder = renderer.render(scene.replace(shadows="soft", shadow_softening=40.0), m)
    assert (harder[..., 0][core] <= soft[core] + 1).all()


@pytest.mark.parametrize("method", ["pom", "secant", "cone"])
def test_lod_fade_is_continuous(renderer, method):
    # Constant height 0.5: the hit depth is d0 = (1 - 128/255) * hs everywhere, so the depth
    # image shows the fade alone: d0 for lod <= T - 1, d0 * (T - lod) across the band, 0
    # beyond T. A hard switch would jump by d0 between two neighbouring pixels.
    hs = 0.1
    m = make_material(np.full((N, N), 0.5), height_scale=hs)
    threshold = 0.5
    scene = Scene(
        width=240, height=180, eye=(0.0, 0.45, 2.2), target=(0.0, 0.0, -0.6), method=method,
        lod_threshold=threshold,
    )  # fmt: skip
    hits = renderer.render_hits(scene, m)
    lod = texture_lod(scene, m)
    d0 = (1.0 - 128 / 255) * hs
    want = d0 * np.clip(threshold - lod, 0.0, 1.0)
    band = hits.mask & (lod > threshold - 1) & (lod < threshold)
    assert band.sum() > 1000 and (hits.mask & (lod > threshold + 0.2)).sum() > 1000
    np.testing.assert_allclose(hits.depth[hits.mask], want[hits.mask], atol=0.02 * d0)
    rows = hits.mask[1:] & hits.mask[:-1]
    step = np.abs(np.diff(hits.depth, axis=0))[rows]
    # no seam: the band spans ~20 pixel rows, and the LOD (per 2x2 quad, as GPUs take it)
    # moves once every two rows, so a step is ~1/10 of d0, far from a jump by d0
    assert step.max() < 0.2 * d0, step.max()


def test_lod_fade_skips_the_march_past_the_threshold(renderer, materials):
    # Past the threshold the frame is bump mapping: same image as mode 2 where lod >= T.
    m = materials["bricks"]
    scene = Scene(width=200, height=150, lod_threshold=-0.5)
    lod = texture_lod(scene, m)
    far = lod >= -0.5
    assert far.sum() > 1000
    a, b = renderer.render(scene, m), renderer.render(scene.replace(mode=2), m)
    np.testing.assert_array_equal(a[far], b[far])


@pytest.mark.parametrize("method", ["pom", "cone"])
def test_silhouette_discards_rays_that_leave_the_texture(renderer, method):
    m = make_material(block_heights(N, 0.0, 0.4), height_scale=0.15)  # block at the corner
    scene = Scene(width=200, height=150, eye=(1.6, 0.7, 1.9), method=method)
    plain = renderer.render_hits(scene, m)
    sil = renderer.render_hits(scene.replace(silhouette=True), m)
    with np.errstate(invalid="ignore"):
        leaves = plain.mask & ((plain.uv < 0) | (plain.uv > 1)).any(-1)
    assert leaves.sum() > 100
    np.testing.assert_array_equal(sil.mask, plain.mask & ~leaves)
    assert (sil.image[leaves][:, :3] == 0).all()  # background
    keep = plain.mask & ~leaves
    np.testing.assert_array_equal(sil.image[keep], plain.image[keep])


def _steep_depth(n: np.ndarray, h: float, hs: float) -> np.ndarray:
    """steep on a constant height h: the first layer k with h >= 1 - k/n (float32)."""
    n32 = n.astype(np.float32)
    k = np.ceil((np.float32(1.0) - np.float32(h)) * n32)
    # float32 decisions at the boundary: step until 1 - k/n <= h, as the shader does
    for _ in range(2):
        k = np.where(np.float32(1.0) - k * (np.float32(1.0) / n32) > np.float32(h), k + 1, k)
    return (k / n32) * hs


@pytest.mark.parametrize(
    "changes",
    [
        {},
        dict(min_samples=3, max_samples=50),
        dict(step_size=1 / 13),
        dict(samples_from="footprint"),
        dict(samples_from="footprint", min_samples=4, max_samples=12),
    ],
    ids=["angle", "angle-3-50", "fixed-step", "footprint", "footprint-clamped"],
)
def test_sample_count_rules(renderer, changes):
    # steep's depth on a constant height is k/n with k fixed by n: it shows n per pixel.
    hs, h = 0.1, 77 / 255
    m = make_material(np.full((N, N), h), height_scale=hs)
    scene = Scene(width=160, height=120, eye=(0.3, 0.6, 2.0), method="steep", **changes)
    hits = renderer.render_hits(scene, m)
    f = pixel_frame(scene)
    if scene.samples_from == "footprint":
        offset = -f.e_ts[:, :2] / f.e_ts[:, 2:3] * hs * N
        lod = texture_lod(scene, m)[f.mask]
        n = np.ceil(np.linalg.norm(offset, axis=1) * np.exp2(-lod))
        n = np.clip(n, scene.min_samples, scene.max_samples).astype(np.int64)
    else:
        n = angle_sample_count(scene, f.e_ts[:, 2])
    want = _steep_depth(n, h, hs)
    got = hits.depth[f.mask]
    if scene.step_size is None:
        assert len(np.unique(n)) > 2  # the rule really varies over the image
    assert (np.abs(got - want) > 1e-5).mean() < 0.01  # lod/rounding ties at integer n only


def test_reference_refuses_what_only_the_shader_does():
    from vkparallax.errors import UsageError

    m = make_material(block_heights(N), height_scale=0.1)
    for changes in (dict(shadows="hard"), dict(samples_from="footprint")):
        with pytest.raises(UsageError):
            render(Scene(width=20, height=15, **changes), m)
