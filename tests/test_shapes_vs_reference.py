"""The Vulkan shader on every closed shape against the numpy reference's exact hit (spec §6):
modes 0 and 2 (no parallax: the base shape) agree image for image; in mode 3 every marching
method is held to the error it really has (PSNR of the image against the exact hit's, share
of the pixels either render hits whose uv lies within half a height-map texel of the exact
hit's), so that a regression in any method on any shape fails. tools/figures/shapes_table.py prints
the same figures as the table of docs/shapes.md.

A failing comparison writes [vulkan | reference | diff x8] into tests/_failures/."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vkparallax import reference
from vkparallax.reference import image_metrics
from vkparallax.reference.metrics import shape_errors, uv_error, write_diff_image
from vkparallax.reference.synthetic import mip_level
from vkparallax.scene import METHODS, resolve
from vkparallax.shapes import CLOSED

FAILURES = Path(__file__).parent / "_failures"
SIZE = (320, 240)
"""With bricks at mip level 2 (128x128) a 320x240 preview samples level 0 over most of each
shape, so the figures are the methods' own errors, not mip smoothing's."""

# Measured on lavapipe (Mesa 22.3), bricks at mip level 2, 320x240, preview camera, mode 3
# (docs/shapes.md's table, tools/figures/shapes_table.py): PSNR dB and % of the pixels within 0.5
# texel, per method and shape. The limits are those figures less 1.5 dB and 5 points, and at
# least EXACT_MIN_PSNR for exact and cone.
MEASURED = {
    #           sphere         cube           cylinder       torus
    "pom": ((34.2, 95.8), (41.6, 98.4), (38.6, 97.3), (42.6, 97.1)),
    "offset": ((24.3, 57.8), (28.4, 49.2), (26.7, 54.9), (29.1, 44.0)),
    "steep": ((28.7, 57.2), (38.6, 72.0), (32.8, 71.9), (36.0, 58.2)),
    "relief": ((36.7, 98.5), (43.2, 99.1), (40.6, 98.8), (43.4, 98.8)),
    "secant": ((36.6, 98.5), (42.1, 99.0), (38.6, 98.2), (43.4, 98.8)),
    "cone": ((43.4, 99.8), (45.1, 99.7), (42.8, 99.6), (51.4, 99.9)),
    "exact": ((43.4, 99.8), (45.1, 99.7), (42.7, 99.6), (51.4, 99.9)),
}
EXACT_MIN_PSNR = 40.0
"""exact and cone reach the exact hit: at least this PSNR on every shape (the quad's bar)."""
EXACT_DEPTH_P99 = 0.01
"""exact and cone: 99% of the pixels whose uv agrees within 0.5 texel have a depth within this
fraction of height_scale of the reference's (measured: at most 0.0024, on the sphere)."""


def limits(method: str, shape: str) -> tuple[float, float]:
    psnr, within = MEASURED[method][CLOSED.index(shape)]
    lo = psnr - 1.5
    if method in ("exact", "cone"):
        lo = max(lo, EXACT_MIN_PSNR)
    return lo, within - 5.0


@pytest.fixture(scope="module")
def bricks(materials):
    return mip_level(materials["bricks"], 2)


@pytest.fixture(scope="module")
def exact(bricks):
    cache: dict = {}

    def get(shape: str, mode: int = 3):
        key = (shape, mode)
        if key not in cache:
            m = bricks
            scene = resolve({"shape": shape, "width": SIZE[0], "height": SIZE[1], "mode": mode}, m)
            cache[key] = scene, reference.render(scene, m, method="exact", progress=False)
        return cache[key]

    return get


def _dump(name: str, got: np.ndarray, want: np.ndarray) -> Path:
    FAILURES.mkdir(exist_ok=True)
    return write_diff_image(got, want, FAILURES / f"{name}.png", panels=True)


@pytest.mark.parametrize("shape", CLOSED)
@pytest.mark.parametrize("mode", [0, 2])
def test_without_parallax_the_base_shape(renderer, bricks, exact, shape, mode):
    scene, want = exact(shape, mode)
    got = renderer.render_hits(scene, bricks)
    m = image_metrics(got.image, want.image)
    outline = int((got.mask != want.mask).sum())
    ok = m.psnr >= 50.0 and outline <= 2
    if not ok:
        _dump(f"shape-{shape}-mode{mode}", got.image, want.image)
    assert ok, f"{shape} mode {mode}: {m.psnr:.1f} dB, {outline} outline pixels differ"


@pytest.mark.parametrize("shape", CLOSED)
@pytest.mark.parametrize("method", METHODS)
def test_method_against_the_exact_hit(renderer, bricks, exact, shape, method):
    scene, want = exact(shape)
    got = renderer.render_hits(scene.replace(method=method), bricks)
    e = shape_errors(got, want, bricks, shape)
    min_psnr, min_within = limits(method, shape)
    ok = e.psnr >= min_psnr and 100 * e.within >= min_within
    if method in ("exact", "cone"):
        err = uv_error(got, want, bricks, shape=shape)
        with np.errstate(invalid="ignore"):
            agree = got.mask & want.mask & (err < 0.5)
        dd = np.abs(got.depth - want.depth)[agree] / bricks.height_scale
        p99 = float(np.percentile(dd, 99))
        assert p99 < EXACT_DEPTH_P99, f"{method} on {shape}: depth p99 {p99:.4f} of height_scale"
    if not ok:
        _dump(f"shape-{shape}-{method}", got.image, want.image)
    assert ok, (
        f"{method} on {shape}: {e.psnr:.1f} dB (limit {min_psnr:.1f}), {100 * e.within:.1f}% "
        f"within 0.5 texel (limit {min_within:.1f}%)"
    )
