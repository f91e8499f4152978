"""Every marching method on the device against the exact hit of SPEC §1 (the numpy
reference), on the known-answer cases of the reference: a raised block, thin walls one texel
wide, steep one-texel spikes, a flat map; seen from above at an angle, grazing and from the
side. Statistics are over the pixels whose height LOD is <= 0, where every method samples
level 0, the field the exact hit is defined on (elsewhere mip smoothing, not the method,
decides the error).

"Above the surface": the hit is shallower than the exact one by more than the wrong-layer
tolerance (0.005 * height_scale): such a point of the eye ray lies in the air before its first
crossing. "Skipped a wall": `wrong_layer` (the hit is deeper and the ray was in the air in
between: it tunnelled through something the exact hit sees)."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax.reference import hit_metrics, render, texture_lod
from vkparallax.reference.metrics import LAYER_TOLERANCE
from vkparallax.reference.synthetic import block_heights, make_material
from vkparallax.scene import METHODS, Scene

N = 64
BASE = Scene(width=240, height=180)
VIEWS = {
    "default": BASE,
    "grazing": BASE.replace(eye=(0.4, 0.35, 2.0), target=(0.0, 0.0, -0.3)),
    "side": BASE.replace(eye=(1.8, 0.6, 0.4)),
}


def _checker(n: int = N) -> np.ndarray:
    i = np.arange(n)
    c = ((i[:, None] // 4 + i[None, :] // 4) % 2).astype(np.uint8)
    return np.dstack([c * 200 + 30, c * 50 + 100, 255 - c * 200, np.full((n, n), 255)])


def _cases() -> dict:
    walls = np.zeros((N, N), np.float32)
    walls[:, 4::8] = 1.0  # one texel wide, every 8 texels, both ways
    walls[4::8, :] = 1.0
    spikes = np.zeros((N, N), np.float32)
    spikes[6::12, 6::12] = 1.0  # single texels
    mk = make_material
    return {
        "block": mk(block_heights(N), color=_checker(), height_scale=0.1, name="block"),
        "walls": mk(walls, color=_checker(), height_scale=0.1, name="walls"),
        "spikes": mk(spikes, color=_checker(), height_scale=0.15, name="spikes"),
        "flat": mk(np.ones((N, N)), color=_checker(), height_scale=0.1, name="flat"),
    }


CASES = _cases()

# Upper bounds per method over all cases and views (measured on lavapipe, Mesa 22.3, at the
# default 8..32 samples and 5 refine steps, then widened ~1.5-2x for other drivers):
#   above: share of pixels above the surface; worst measured: pom 0.049 (its final linear
#     intersection cuts the corner of a wall's edge), steep 0.0007, relief 0.0007, secant
#     0.0026 (a secant point on a steep flank), offset 0.98 (it is no march: nearly every
#     hit is in front of the surface);
#   skip: share of pixels that tunnel through a wall; worst measured (walls, grazing):
#     0.548 for every layer method -- 32 layers cannot see a one-texel wall at grazing
#     angles -- and offset 0.66;
#   p95: 95th-percentile uv error in height-map texels on the raised block (no thin
#     features: only the refinement decides); measured pom 0.25, steep 0.83, relief 0.026,
#     secant 0.003, offset 21.5.
# cone and exact are the methods that cannot skip: zero pixels above, zero skipped, and
# float32-exact (measured max uv error 0.001 texel).
BOUNDS = {
    "pom": dict(above=0.08, skip=0.7, p95=0.4),
    "offset": dict(above=1.0, skip=0.8, p95=30.0),
    "steep": dict(above=0.003, skip=0.7, p95=1.2),
    "relief": dict(above=0.003, skip=0.7, p95=0.05),
    "secant": dict(above=0.006, skip=0.7, p95=0.01),
    "cone": dict(above=0.0, skip=0.0, p95=0.005),
    "exact": dict(above=0.0, skip=0.0, p95=0.005),
}
EXACT_MAX_TEXELS = 0.02
"""cone and exact: largest uv error anywhere (float32 against the reference's float64)."""


@pytest.fixture(scope="module")
def exact_hits():
    cache = {}

    def get(case: str, view: str):
        if (case, view) not in cache:
            m, scene = CASES[case], VIEWS[view]
            cache[case, view] = (
                render(scene, m, method="exact", progress=False),
                texture_lod(scene, m) <= 0,
            )
        return cache[case, view]

    return get


def _measure(renderer, exact_hits, case: str, view: str, method: str):
    m = CASES[case]
    exact, where = exact_hits(case, view)
    hits = renderer.render_hits(VIEWS[view].replace(method=method), m)
    metrics = hit_metrics(hits, exact, m, where=where)
    both = where & hits.mask & exact.mask
    tol = LAYER_TOLERANCE * m.height_scale
    above = float((hits.depth[both] < exact.depth[both] - tol).mean())
    return hits, metrics, above


def test_views_sample_level_0_mostly(exact_hits):
    for view in VIEWS:
        exact, where = exact_hits("block", view)
        assert where[exact.mask].mean() > 0.45, view  # enough pixels to judge by


@pytest.mark.parametrize("view", list(VIEWS))
@pytest.mark.parametrize("case", [c for c in CASES if c != "flat"])
@pytest.mark.parametrize("method", METHODS)
def test_method_against_the_exact_hit(renderer, exact_hits, method, case, view):
    _, m, above = _measure(renderer, exact_hits, case, view, method)
    b = BOUNDS[method]
    assert m.pixels > 3000
    assert above <= b["above"], f"{method}: {above:.4f} of pixels above the surface"
    assert m.wrong_layer_share <= b["skip"], f"{method}: skipped walls on {m.wrong_layer_share}"
    if case == "block":
        assert m.uv_err_p95 <= b["p95"], f"{method}: p95 uv error {m.uv_err_p95:.4f} texels"
    if method in ("cone", "exact"):
        assert m.uv_err_max <= EXACT_MAX_TEXELS, m


@pytest.mark.parametrize("view", list(VIEWS))
@pytest.mark.parametrize("method", METHODS)
def test_flat_map_gives_no_shift(renderer, method, view):
    m = CASES["flat"]
    scene = VIEWS[view].replace(method=method)
    hits = renderer.render_hits(scene, m)
    plane = renderer.render_hits(scene.replace(mode=2), m)  # bump only: the plane point
    assert hits.mask.any()
    assert np.nanmax(hits.depth) == 0.0
    np.testing.assert_array_equal(hits.uv[hits.mask], plane.uv[plane.mask])


def test_refinement_beats_pom_where_nothing_is_skipped(renderer, exact_hits):
    # On the block every layer method brackets the right crossing; the refinement then decides.
    for view in VIEWS:
        p95 = {
            meth: _measure(renderer, exact_hits, "block", view, meth)[1].uv_err_p95
            for meth in ("steep", "pom", "relief", "secant")
        }
        assert p95["secant"] <= p95["relief"] <= p95["pom"] <= p95["steep"], (view, p95)


def test_more_layers_see_more_walls(renderer, exact_hits):
    # The walls' skip share falls as the sample count grows (measured 0.66, 0.25, 0.061,
    # 0.016 at 16, 64, 256, 1024 layers): rays that graze a wall's top clip a sliver that
    # only very fine layers catch. The cone and exact methods need no layers and never skip.
    skips = []
    for n in (16, 64, 256, 1024):
        scene = VIEWS["grazing"].replace(method="relief", min_samples=n, max_samples=n)
        exact, where = exact_hits("walls", "grazing")
        hits = renderer.render_hits(scene, CASES["walls"])
        skips.append(hit_metrics(hits, exact, CASES["walls"], where=where).wrong_layer_share)
    assert all(b < 0.6 * a for a, b in zip(skips, skips[1:], strict=False)), skips
    assert skips[0] > 0.3 and skips[-1] < 0.03, skips
