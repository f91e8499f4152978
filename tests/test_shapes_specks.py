"""Specks on the closed shapes (docs/shapes.md, "Specks"): a hit pixel none of whose 8
neighbours is hit, where the LOD fade drew the undisplaced shape past the displaced outline
(a rim ray faded whole: above the sphere's pole before the fade went by the footprint with
its anisotropy limited, above the cylinder's cap until rim rays faded by LOD 0). Every
method on every shape under the camera looking down at the pole, and the sphere under the
preview camera, at 300x300 (where the cylinder showed 2-3 in every method but offset).
tools/figures/specks.py counts them at 600x600 against the reference, with the other specks."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax.reference.metrics import lone_hits, speck_mask
from vkparallax.scene import METHODS, resolve
from vkparallax.shapes import CLOSED, pole_camera

SIZE = 300
ALLOWED = {("cylinder", m): 1 for m in ("pom", "steep", "relief", "secant")}
"""Lone hits allowed (else 0): the layered methods on the cylinder keep one at 300x300 (a
sample inside a cobble's top that a rim ray grazes, with or without the fade; exact's half-
texel steps pass it). Measured before the fix: pom, steep, relief, secant 3, cone, exact 2."""


@pytest.mark.parametrize(
    ("shape", "camera"), [(s, "pole") for s in CLOSED] + [("sphere", "preview")]
)
def test_no_lone_pixels_past_the_outline(renderer, materials, shape, camera):
    m = materials["cobbles"]
    given = {"shape": shape, "width": SIZE, "height": SIZE, "mode": 3}
    if camera == "pole":
        given |= pole_camera(shape)
    scene = resolve(given, m)
    counts = {}
    for method in METHODS:
        got = renderer.render_hits(scene.replace(method=method), m)
        counts[method] = int(lone_hits(got.mask).sum())
    over = {k: n for k, n in counts.items() if n > ALLOWED.get((shape, k), 0)}
    assert not over, f"{shape}, {camera} camera: lone hit pixels {counts}"


def test_lone_hits_and_specks_are_isolated_pixels():
    mask = np.zeros((8, 8), bool)
    mask[1, 1] = True  # alone
    mask[5:7, 5] = True  # two side by side: neither alone
    assert np.argwhere(lone_hits(mask)).tolist() == [[1, 1]]
    want = np.full((8, 8, 4), 100, np.uint8)
    got = want.copy()
    got[2, 2, :3] = 250  # far from the reference and from every neighbour
    got[5:7, 5, :3] = 250  # a blob of two: each has a neighbour like it
    got[0, 7, :3] = 130  # within the threshold
    want_detail = want.copy()
    want_detail[2, 2, :3] = 250
    assert np.argwhere(speck_mask(got, want)).tolist() == [[2, 2]]
    assert not speck_mask(got, want_detail).any()  # the reference's own lone pixel: detail
