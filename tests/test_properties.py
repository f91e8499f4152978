"""Properties that must hold whatever the implementation (issue 2)."""

from __future__ import annotations

import numpy as np
import pytest
from imagecheck import assert_close
from synthetic import material, raised_block

from vkparallax.scene import Scene

SMALL = dict(width=160, height=120)


@pytest.mark.parametrize("name", ["bricks", "cobbles", "shapes"])
def test_height_scale_zero_removes_parallax(renderer, materials, name):
    m = materials[name]
    s = Scene(**SMALL, height_scale=0.0)
    img = {k: renderer.render(s.replace(mode=k), m) for k in range(4)}
    assert np.array_equal(img[1], img[0])
    assert np.array_equal(img[3], img[2])


def test_flat_normal_map_bump_equals_no_bump(renderer):
    rng = np.random.default_rng(1)
    color = rng.integers(0, 256, (32, 32, 4), dtype=np.uint8)
    m = material(np.ones((32, 32)), color)
    s = Scene(**SMALL)
    a, b = renderer.render(s.replace(mode=2), m), renderer.render(s.replace(mode=0), m)
    # (0,0,1) encodes as RGB (128,128,255) and decodes to (1/255, 1/255, 1): one LSB at most.
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 1


def test_parallax_changes_the_image(renderer, materials):
    s = Scene(**SMALL)
    a = renderer.render(s.replace(mode=1), materials["bricks"])
    b = renderer.render(s.replace(mode=0), materials["bricks"])
    assert (np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > 16).mean() > 0.05


@pytest.mark.parametrize(
    "eye,axis", [((0.0, 1.2, 1.6), 1), ((1.6, 1.2, 0.0), 0)], ids=["from+z", "from+x"]
)
def test_raised_block_shifts_toward_the_viewer(renderer, eye, axis):
    """Block of height 1 on a floor at depth hs. A ray entering the polygon in front of the
    block descends away from the viewer (SPEC §1: uv(d) = uv(p) - (ex, ey)/ez * d) and meets
    the block's wall unless it reaches the floor first, so the region whose hit is not on the
    floor reaches toward the viewer to c1 + hs * e_axis / e_z, where c1 is the foot of the
    block's bilinear edge (texel centre 40.5/64, where the height reaches 0)."""
    hs, n, hi = 0.1, 64, 40
    m = raised_block(n=n, hi=hi, height_scale=hs)
    s = Scene(
        width=240,
        height=240,
        eye=eye,
        fov=40.0,
        mode=1,
        max_samples=512,
        min_samples=512,
        specular=False,
    )
    par = renderer.render_hits(s, m)
    plane = renderer.render_hits(s.replace(mode=0), m).uv  # where each pixel meets the polygon
    cut = np.abs(plane[..., 1 - axis] - 0.5) < 0.05  # a strip through the block's middle
    not_floor = cut & par.mask & (par.depth < 0.98 * hs)
    coord = np.where(not_floor, plane[..., axis], np.nan)
    row, col = np.unravel_index(np.nanargmax(coord), coord.shape)
    edge = coord[row, col]
    # the predicted shift at that pixel, from the eye direction there
    p = np.zeros(3)
    p[0 if axis == 0 else 2] = plane[row, col, axis] * 2 - 1
    p[2 if axis == 0 else 0] = plane[row, col, 1 - axis] * 2 - 1
    e = np.asarray(eye) - p
    e /= np.linalg.norm(e)
    predicted = hs * (e[0] if axis == 0 else e[2]) / e[1]
    c1 = (hi + 0.5) / n
    # 0.98 * hs instead of hs: the boundary sits 2% of the shift short of the foot.
    assert edge - c1 == pytest.approx(0.98 * predicted, abs=0.5 / n), (edge, c1, predicted)


def test_render_is_deterministic(renderer, materials):
    s = Scene(**SMALL)
    assert np.array_equal(
        renderer.render(s, materials["bricks"]), renderer.render(s, materials["bricks"])
    )


def test_background_for_rays_that_miss(renderer, materials):
    s = Scene(**SMALL, background=(0.2, 0.4, 0.6))
    img = renderer.render(s, materials["bricks"])
    assert tuple(img[0, 0]) == (51, 102, 153, 255)  # top row looks over the quad


def test_golden_like_sanity_of_modes(renderer, materials):
    # all four modes differ from each other on the default material
    s = Scene(**SMALL)
    imgs = [renderer.render(s.replace(mode=k), materials["bricks"]) for k in range(4)]
    for i in range(4):
        for j in range(i + 1, 4):
            assert not np.array_equal(imgs[i], imgs[j]), (i, j)
    assert_close(imgs[0], imgs[0], "self")
