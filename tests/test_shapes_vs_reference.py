"""The Vulkan shader on every closed shape against the numpy reference's exact hit (spec §6):
modes 0 and 2 (no parallax: the base shape) agree image for image; in mode 3 every marching
method is held to the error it really has (PSNR of the image against the exact hit's, share
of the pixels either render hits whose uv lies within half a height-map texel of the exact
hit's), so that a regression in any method on any shape fails. tools/shapes_table.py prints
the same figures as the table of docs/shapes.md.

A failing comparison writes [vulkan | reference | diff x8] into tests/_failures/."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vkparallax import reference
from vkparallax.reference import image_metrics
from vkparallax.reference.metrics import uv_error, write_diff_image
from vkparallax.scene import METHODS, resolve
from vkparallax.shapes import CLOSED

FAILURES = Path(__file__).parent / "_failures"
SIZE = (160, 120)

# Measured on lavapipe (Mesa 22.3), bricks, 160x120, preview camera, mode 3 (the table of
# docs/shapes.md): PSNR dB and % of pixels within 0.5 texel, per method and shape. The limits
# are those figures less 1.5 dB and 5 points.
MEASURED = {
    #           sphere         cube           cylinder       torus
    "pom": ((26.3, 57.9), (30.0, 21.2), (28.4, 34.7), (26.8, 14.8)),
    "offset": ((25.5, 42.9), (32.0, 20.4), (27.5, 30.3), (26.9, 14.4)),
    "steep": ((25.6, 8.2), (29.8, 4.9), (28.0, 8.4), (26.6, 4.2)),
    "relief": ((26.5, 61.1), (30.1, 21.1), (28.4, 35.5), (26.8, 15.0)),
    "secant": ((26.5, 62.7), (30.1, 21.4), (28.4, 35.4), (26.8, 15.0)),
    "cone": ((42.9, 99.5), (49.2, 99.7), (46.4, 99.7), (40.0, 99.0)),
    "exact": ((42.8, 99.5), (48.8, 99.6), (46.5, 99.7), (40.0, 99.0)),
}
EXACT_MIN_PSNR = 40.0
"""exact and cone reach the exact hit: at least this PSNR on every shape (the quad's bar)."""


def limits(method: str, shape: str) -> tuple[float, float]:
    psnr, within = MEASURED[method][CLOSED.index(shape)]
    lo = psnr - 1.5
    if method in ("exact", "cone"):
        lo = max(lo, EXACT_MIN_PSNR)
    return lo, within - 5.0


@pytest.fixture(scope="module")
def exact(materials):
    cache: dict = {}

    def get(shape: str, mode: int = 3):
        key = (shape, mode)
        if key not in cache:
            m = materials["bricks"]
            scene = resolve({"shape": shape, "width": SIZE[0], "height": SIZE[1], "mode": mode}, m)
            cache[key] = scene, reference.render(scene, m, method="exact", progress=False)
        return cache[key]

    return get


def _dump(name: str, got: np.ndarray, want: np.ndarray) -> Path:
    FAILURES.mkdir(exist_ok=True)
    return write_diff_image(got, want, FAILURES / f"{name}.png", panels=True)


@pytest.mark.parametrize("shape", CLOSED)
@pytest.mark.parametrize("mode", [0, 2])
def test_without_parallax_the_base_shape(renderer, materials, exact, shape, mode):
    scene, want = exact(shape, mode)
    got = renderer.render_hits(scene, materials["bricks"])
    m = image_metrics(got.image, want.image)
    outline = int((got.mask != want.mask).sum())
    ok = m.psnr >= 50.0 and outline <= 2
    if not ok:
        _dump(f"shape-{shape}-mode{mode}", got.image, want.image)
    assert ok, f"{shape} mode {mode}: {m.psnr:.1f} dB, {outline} outline pixels differ"


@pytest.mark.parametrize("shape", CLOSED)
@pytest.mark.parametrize("method", METHODS)
def test_method_against_the_exact_hit(renderer, materials, exact, shape, method):
    scene, want = exact(shape)
    mat = materials["bricks"]
    got = renderer.render_hits(scene.replace(method=method), mat)
    psnr = image_metrics(got.image, want.image).psnr
    err = uv_error(got, want, mat, shape=shape)
    with np.errstate(invalid="ignore"):
        close = got.mask & want.mask & (err < 0.5)
    within = 100.0 * close.sum() / max(int((got.mask | want.mask).sum()), 1)
    min_psnr, min_within = limits(method, shape)
    ok = psnr >= min_psnr and within >= min_within
    if not ok:
        _dump(f"shape-{shape}-{method}", got.image, want.image)
    assert ok, (
        f"{method} on {shape}: {psnr:.1f} dB (limit {min_psnr:.1f}), {within:.1f}% within "
        f"0.5 texel (limit {min_within:.1f}%)"
    )
