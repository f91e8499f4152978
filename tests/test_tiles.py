"""The tile list never leaves out a pixel whose ray meets the quad, whatever the camera, and
the homography agrees with plain ray-plane intersection (SPEC §1)."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax.camera import homography, pixel_rays
from vkparallax.render.tiles import tiles
from vkparallax.scene import Scene

CAMERAS = [
    dict(),
    dict(eye=(0.0, 3.0, 0.0), target=(0.0, 0.0, 0.0)),  # straight down
    dict(eye=(0.0, 0.05, 3.0), target=(0.0, 0.0, 0.0)),  # grazing
    dict(eye=(2.5, 0.7, -1.5), target=(-0.3, 0.0, 0.2), fov=70.0),
    dict(eye=(0.2, 0.3, 0.1), target=(0.5, 0.0, -0.4), fov=100.0),  # eye above the quad
    dict(eye=(0.0, 1.0, 2.0), target=(0.0, 2.0, -3.0)),  # looking up: quad at the bottom
    dict(eye=(0.0, 1.0, 2.0), tiling=3.0, width=97, height=61),
]


def _hits(scene):
    eye, d = pixel_rays(scene)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -eye[1] / d[..., 1]
    p = eye + t[..., None] * d
    hit = (d[..., 1] < 0) & (np.abs(p[..., 0]) <= 1) & (np.abs(p[..., 2]) <= 1) & (eye[1] > 0)
    return hit, p


@pytest.mark.parametrize("cam", CAMERAS, ids=[str(i) for i in range(len(CAMERAS))])
@pytest.mark.parametrize("tile", [(16, 4), (8, 8), (64, 1)])
def test_tiles_cover_every_hit(cam, tile):
    s = Scene(**{"width": 160, "height": 120, **cam})
    hit, _ = _hits(s)
    covered = np.zeros_like(hit)
    for x, y in tiles(homography(s), s.width, s.height, s.tiling, tile):
        covered[y : y + tile[1], x : x + tile[0]] = True
    assert not (hit & ~covered).any()
    # and the list is tight: few tiles without any hit
    if hit.any():
        assert covered.sum() <= hit.sum() + 4 * (tile[0] + tile[1]) * (s.height + s.width)


@pytest.mark.parametrize("cam", CAMERAS[:5], ids=[str(i) for i in range(5)])
def test_homography_matches_ray_intersection(cam):
    s = Scene(**{"width": 64, "height": 48, **cam})
    hit, p = _hits(s)
    m = homography(s)
    x, y = np.meshgrid(np.arange(s.width) + 0.5, np.arange(s.height) + 0.5)
    q = np.einsum("ij,hwj->hwi", m, np.stack([x, y, np.ones_like(x)], axis=-1))
    uv = q[..., :2] / q[..., 2:]
    want = (p[..., [0, 2]] + 1) / 2 * s.tiling
    assert np.allclose(uv[hit], want[hit], atol=1e-9)
    assert (q[..., 2][hit] > 0).all()


def test_seen_from_below_is_background(renderer, materials):
    s = Scene(width=64, height=48, eye=(0.0, -1.0, 2.0), background=(1.0, 0.0, 0.0))
    img = renderer.render(s, materials["bricks"])
    assert (img.reshape(-1, 4) == [255, 0, 0, 255]).all()
