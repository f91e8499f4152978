"""The Vulkan renderer against the independent numpy reference: pom pixel for pixel on every
built-in material and camera (grazing ones included), pom at fine steps converging on the
exact hit, and the mode/flag table of SPEC §2. A failing comparison writes
[vulkan | reference | diff x8] into tests/_failures/.

On lavapipe the reference emulates its 8-bit fixed-point texture filtering
(filtering="unorm8"), which is what makes pom's per-step decisions agree with the device; on
other devices (measured: an NVIDIA H100) it filters exactly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vkparallax.reference import hit_metrics, image_metrics, render, texture_lod
from vkparallax.reference.metrics import write_diff_image
from vkparallax.scene import Scene
from vkparallax.textures import builtin_names

FAILURES = Path(__file__).parent / "_failures"

# Thresholds, from measurement (the cases below, 400x300; worst case over 4 materials x 7
# cameras; the misses are step decisions at near-ties, where h is within ~1/255 of the ray):
#   lavapipe (Mesa 22.3.6, LLVM 15), filtering="unorm8": PSNR 49.0 dB, 0.082% of pixels with
#   a channel off by > 8, 0.21% with a depth off by > 1% of height_scale, masks identical.
#   NVIDIA H100 (80GB HBM3), filtering="exact": PSNR 44.7 dB, 0.094% over 8, depth 0.25%,
#   masks identical (its filtering is not 8-bit: with "unorm8" it is worse, 38.7 dB / 0.49%).
# Limits: ~4x those shares and ~5-7 dB below those PSNRs, for other drivers and versions.
TOLERANCE = {
    "unorm8": dict(min_psnr=44.0, max_share=0.003, max_depth_share=0.01),
    "exact": dict(min_psnr=38.0, max_share=0.004, max_depth_share=0.012),
}

BASE = Scene(width=400, height=300)
CAMERAS = {
    "default": {},
    "grazing": dict(eye=(0.0, 0.25, 2.8)),
    "very-grazing": dict(eye=(0.3, 0.1, 3.0)),
    "side": dict(eye=(1.5, 0.5, -1.0)),
    "top": dict(eye=(0.2, 2.0, 0.3)),
    "tiled": dict(tiling=3.0, eye=(0.5, 0.8, 1.6)),
    "fixed-step": dict(step_size=1 / 50, eye=(0.0, 0.4, 2.0)),
}


@pytest.fixture(scope="module")
def filtering(renderer):
    return "unorm8" if "llvmpipe" in renderer.device_name.lower() else "exact"


def _compare(got, want, material, name, filtering):
    """Assert the Vulkan hits `got` match the reference hits `want` within TOLERANCE."""
    tol = TOLERANCE[filtering]
    m = image_metrics(got.image, want.image)
    hs_frac = np.abs(got.depth - want.depth)[want.mask] / max(material.height_scale, 1e-9)
    depth_share = float((hs_frac > 0.01).mean()) if want.mask.any() else 0.0
    mask_diff = int((got.mask != want.mask).sum())
    ok = (
        m.psnr >= tol["min_psnr"]
        and m.share_over <= tol["max_share"]
        and depth_share <= tol["max_depth_share"]
        and mask_diff <= 2
    )
    if not ok:
        FAILURES.mkdir(exist_ok=True)
        path = write_diff_image(got.image, want.image, FAILURES / f"{name}.png", 8, panels=True)
        pytest.fail(
            f"{name} ({filtering}): PSNR {m.psnr:.1f} dB (min {tol['min_psnr']}), "
            f"{m.share_over:.3%} pixels over 8 (max {tol['max_share']:.2%}), depth off on "
            f"{depth_share:.3%} (max {tol['max_depth_share']:.2%}), {mask_diff} mask "
            f"pixels differ; diff written to {path}",
            pytrace=False,
        )


@pytest.mark.parametrize("camera", list(CAMERAS))
@pytest.mark.parametrize("name", builtin_names())
def test_vulkan_pom_matches_reference_pom(renderer, materials, filtering, name, camera):
    material = materials[name]
    scene = BASE.replace(**CAMERAS[camera])
    got = renderer.render_hits(scene, material)
    want = render(scene, material, method="pom", filtering=filtering, progress=False)
    _compare(got, want, material, f"vulkan-pom-{name}-{camera}", filtering)


@pytest.mark.parametrize("name", builtin_names())
def test_vulkan_pom_converges_to_the_exact_hit(renderer, materials, name):
    # tiling 0.25 magnifies the 512-texel maps so ~78% of the pixels sample the height map's
    # level 0, the field the exact hit solves; the statistics are over those pixels.
    # Measured (lavapipe): mean uv error 0.1-2 texels at n = 8, 0.03-0.08 at 2048 (a floor set
    # by lavapipe's 8-bit filtering); wrong-layer share 0.2-38% at n = 8, <= 0.12% at 2048.
    material = materials[name]
    scene = BASE.replace(tiling=0.25)
    level0 = texture_lod(scene, material) <= 0
    exact = render(scene, material, method="exact", progress=False)
    runs = {}
    for n in (8, 32, 128, 2048):
        got = renderer.render_hits(scene.replace(step_size=1 / n), material)
        runs[n] = hit_metrics(got, exact, material, where=level0)
    mean = [runs[n].uv_err_mean for n in (8, 32, 128)]
    layer = [runs[n].wrong_layer_share for n in (8, 32, 128, 2048)]
    summary = {n: (round(r.uv_err_mean, 4), round(r.wrong_layer_share, 5)) for n, r in runs.items()}
    assert runs[8].pixels > 0.5 * exact.mask.sum(), summary
    assert np.all(np.diff(mean) < 0), summary
    assert np.all(np.diff(layer) <= 0), summary
    end = runs[2048]
    assert end.uv_err_mean < 0.15 and end.uv_err_p95 < 0.3, summary
    assert end.wrong_layer_share < 0.004, summary
    assert end.psnr > runs[8].psnr, summary


FLAG_CASES = {
    "mode0": dict(mode=0),
    "mode1": dict(mode=1),
    "mode2": dict(mode=2),
    "mode3": dict(mode=3),
    "phong-mode2": dict(mode=2, specular_model="phong"),
    "phong-mode3": dict(mode=3, specular_model="phong"),
    "no-specular": dict(specular=False),
    "surface-normal-mode2": dict(mode=2, shading_normal="surface"),
    "surface-normal-mode3": dict(mode=3, shading_normal="surface"),
    "light-below": dict(light=(0.2, -1.0, 0.3)),
    "weights": dict(ambient=0.1, diffuse=1.2, specular_strength=1.0, shininess=8.0),
    "background": dict(background=(0.2, 0.4, 1.0), eye=(2.0, 0.7, 2.0)),
    "samples-4-64": dict(min_samples=4, max_samples=64),
    "height-scale-0.2": dict(height_scale=0.2),
    "height-scale-0": dict(height_scale=0.0),
}


@pytest.mark.parametrize("case", list(FLAG_CASES))
def test_vulkan_modes_and_flags_match_reference(renderer, materials, filtering, case):
    material = materials["cobbles"]
    scene = BASE.replace(width=200, height=150, **FLAG_CASES[case])
    got = renderer.render_hits(scene, material)
    want = render(scene, material, method="pom", filtering=filtering, progress=False)
    _compare(got, want, material, f"vulkan-flags-{case}", filtering)
    if not scene.parallax or scene.height_scale == 0:
        # no march: the plane uv and zero depth, exactly
        np.testing.assert_allclose(got.uv[got.mask], want.uv[want.mask], atol=2e-5)
        assert np.nanmax(got.depth) == 0
