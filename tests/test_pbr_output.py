"""Output of spec §7: exposure, the tone curves against their published formulas (numpy and
the shader's), linear OpenEXR (half and float, exact round trip), 16-bit PNG, and the clean
errors (one line, exit 2, nothing written)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from vkparallax import tonemap
from vkparallax.cli import main
from vkparallax.imageio.exr import exr_writer, read_exr
from vkparallax.imageio.read import read_image
from vkparallax.output import display16
from vkparallax.scene import Scene


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    """Prefiltered environments go to a temporary cache, not the user's."""
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))


def _aces_published(x: float) -> float:
    """Narkowicz 2015, 'ACES Filmic Tone Mapping Curve' (x pre-exposed by 0.6)."""
    x *= 0.6
    a, b, c, d, e = 2.51, 0.03, 2.43, 0.59, 0.14
    return min(1.0, max(0.0, (x * (a * x + b)) / (x * (c * x + d) + e)))


def _neutral_published(rgb: tuple[float, float, float]) -> list[float]:
    """Khronos PBR Neutral, the reference GLSL transcribed line by line."""
    start, desat = 0.8 - 0.04, 0.15
    x = min(rgb)
    offset = x - 6.25 * x * x if x < 0.08 else 0.04
    c = [v - offset for v in rgb]
    peak = max(c)
    if peak < start:
        return c
    d = 1.0 - start
    new_peak = 1.0 - d * d / (peak + d - start)
    c = [v * new_peak / peak for v in c]
    g = 1.0 - 1.0 / (desat * (peak - new_peak) + 1.0)
    return [v * (1 - g) + new_peak * g for v in c]


def test_tone_curves_follow_their_published_formulas():
    rng = np.random.default_rng(1)
    xs = np.concatenate([rng.uniform(0, 1, 200), rng.uniform(1, 50, 200)])
    np.testing.assert_allclose(tonemap.aces(xs), [_aces_published(x) for x in xs], atol=1e-12)
    cols = rng.uniform(0, 8, (400, 3)) * rng.uniform(0, 1, (400, 1))
    want = np.array([_neutral_published(tuple(c)) for c in cols])
    np.testing.assert_allclose(tonemap.neutral(cols), want, atol=1e-12)
    # anchors: Neutral leaves mid greys alone (less its 0.04 offset) and compresses white to
    # 1 - 0.24^2 / 0.44 (peak 0.96 after the offset)
    assert tonemap.neutral(np.array([0.5, 0.5, 0.5])) == pytest.approx([0.46] * 3)
    assert tonemap.neutral(np.array([1.0, 1.0, 1.0])) == pytest.approx([1 - 0.24**2 / 0.44] * 3)
    assert tonemap.srgb_encode(np.array([0.0031308, 1.0])) == pytest.approx([0.04044994, 1.0])
    # exposure: one stop doubles the radiance before the curve
    assert tonemap.display(np.array([0.25, 0.25, 0.25]), 1.0) == pytest.approx(
        tonemap.srgb_encode(np.array([0.5] * 3))
    )


@pytest.mark.parametrize("curve", ["none", "aces", "neutral"])
def test_the_shaders_display_transform_is_the_published_one(renderer, materials, curve):
    s = Scene(width=64, height=48, shading="pbr", tonemap=curve, exposure=1.5)
    h = renderer.render_hits(s, materials["bricks"], radiance=True)
    want = tonemap.quantise(tonemap.display(h.radiance[..., :3], 1.5, curve))
    diff = np.abs(h.image[..., :3].astype(int) - want)[h.mask]
    assert diff.max() <= 1, curve


@pytest.mark.parametrize("kind,dtype", [("half", np.float16), ("float", np.float32)])
def test_exr_round_trip_is_exact(tmp_path, kind, dtype):
    rng = np.random.default_rng(2)
    a = (rng.standard_normal((7, 11, 4)) * 100).astype(dtype)
    exr_writer(a, kind)(tmp_path / "a.exr")
    back = read_exr(tmp_path / "a.exr")
    assert back.dtype == dtype and np.array_equal(back, a)


@pytest.mark.parametrize("kind", ["half", "float"])
def test_render_writes_the_linear_radiance_as_exr(tmp_path, renderer, materials, kind):
    out = tmp_path / "r.exr"
    argv = ["render", "--size", "48x32", "--shading", "pbr", "--exposure", "3", "-o", str(out)]
    assert main([*argv, "--tonemap", "aces", "--exr-type", kind]) == 0
    s = Scene(width=48, height=32, shading="pbr", exposure=3.0, tonemap="aces")
    want = renderer.render_hits(s, materials["bricks"], radiance=True).radiance
    dtype = np.float16 if kind == "half" else np.float32
    assert np.array_equal(read_exr(out), want.astype(dtype))  # before exposure and curve


def test_render_writes_16_bit_png(tmp_path, renderer, materials):
    out = tmp_path / "r.png"
    argv = ["render", "--size", "48x32", "--shading", "pbr", "--tonemap", "neutral"]
    assert main([*argv, "--bit-depth", "16", "-o", str(out)]) == 0
    s = Scene(width=48, height=32, shading="pbr", tonemap="neutral")
    h = renderer.render_hits(s, materials["bricks"], radiance=True)
    got = read_image(out).data
    assert got.dtype == np.uint16 and np.array_equal(got, display16(h.radiance, s))
    # the 8-bit image is the same picture to within 8-bit rounding
    assert np.abs(got[..., :3] / 257.0 - h.image[..., :3]).max() <= 1.0


def _one_line_exit_2(capsys, argv, out, *needles):
    assert main(argv) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "Traceback" not in err[0], err
    for n in needles:
        assert n in err[0], (n, err[0])
    assert not out.exists() and not list(out.parent.glob(".*"))


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_exposure_not_finite_is_one_line(tmp_path, capsys, value):
    out = tmp_path / "x.png"
    _one_line_exit_2(capsys, ["render", "--exposure", value, "-o", str(out)], out, "--exposure")


def test_exr_without_the_bindings_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "OpenEXR", None)  # import OpenEXR -> ImportError
    out = tmp_path / "x.exr"
    _one_line_exit_2(capsys, ["render", "-o", str(out)], out, "vkparallax[exr]")


def test_bad_output_combinations(tmp_path, capsys):
    out = tmp_path / "x.jpg"
    _one_line_exit_2(capsys, ["render", "--bit-depth", "16", "-o", str(out)], out, ".png")
    out = tmp_path / "x.exr"
    _one_line_exit_2(capsys, ["render", "--grid", "-o", str(out)], out, "--grid")


def test_the_shaders_srgb_fits_are_within_their_stated_error():
    """glsl/pbr.glsl's polynomial sRGB curves (tonemap.shader_srgb_*): the encoding within
    3.5e-5 of the standard one, the decoding within 3.7e-4 relative (docs/pbr.md)."""
    x = np.linspace(0.0, 1.0, 200001)
    assert np.abs(tonemap.shader_srgb_encode(x) - tonemap.srgb_encode(x)).max() < 3.5e-5
    want = tonemap.srgb_decode(x)
    rel = np.abs(tonemap.shader_srgb_decode(x) - want) / np.maximum(want, 1e-12)
    assert rel.max() < 3.7e-4
