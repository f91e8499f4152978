"""16-bit colour maps keep their precision: a 16-bit PNG colour file is uploaded as RGBA16
(sRGB still decoded in the shader, as for 8 bits), so a gentle 16-bit gradient renders with
far more than 256 levels in a 16-bit output, where its 8-bit twin cannot exceed 256; the
Vulkan image still matches the numpy reference. 8-bit maps are untouched (test_golden.py)."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax.cli import main
from vkparallax.imageio.png import encode_png
from vkparallax.imageio.read import read_image
from vkparallax.textures import material_from_files

FLAGS = ["--mode", "0", "--ambient", "1", "--diffuse", "0", "--no-specular"]
FLAGS += ["--size", "160x120", "--eye", "0,2.2,0.01"]


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))


def _gradient(tmp_path, bits: int):
    """A horizontal grey ramp over a quarter of the range (64 8-bit levels)."""
    ramp = np.linspace(0.25, 0.5, 1024)
    a = np.empty((8, 1024, 3), np.float64)
    a[...] = ramp[None, :, None]
    top = 65535 if bits == 16 else 255
    path = tmp_path / f"c{bits}.png"
    path.write_bytes(encode_png(np.rint(a * top).astype(np.uint16 if bits == 16 else np.uint8)))
    return path


def _levels(tmp_path, bits: int, shading: str) -> int:
    out = tmp_path / f"out{bits}{shading}.png"
    argv = ["render", "-o", str(out), "--color", str(_gradient(tmp_path, bits)), *FLAGS]
    assert main([*argv, "--shading", shading, "--bit-depth", "16"]) == 0
    img = read_image(out).data
    assert img.dtype == np.uint16
    return len(np.unique(img[..., 0]))


def test_a_16_bit_gradient_keeps_more_than_256_levels(tmp_path):
    # lab with ambient 1 only: the image is the colour map itself, filtered (pbr's lighting
    # varies per pixel, so any map gives many levels there: the reference test covers it)
    n16, n8 = _levels(tmp_path, 16, "lab"), _levels(tmp_path, 8, "lab")
    assert n8 <= 256 < n16, (n8, n16)


def test_16_bit_colour_is_uploaded_as_rgba16(tmp_path):
    m = material_from_files(color=_gradient(tmp_path, 16))
    t = m.texture_levels()["color"]
    assert m.color.dtype == np.uint16 and t.format == "R16G16B16A16_UNORM"
    assert t.levels[0].dtype == np.uint16 and int(t.levels[0][..., 3].min()) == 65535
    m8 = material_from_files(color=_gradient(tmp_path, 8))
    assert m8.color.dtype == np.uint8 and m8.texture_levels()["color"].format == "R8G8B8A8_UNORM"


@pytest.mark.parametrize("shading", ["lab", "pbr"])
def test_16_bit_colour_vulkan_matches_the_reference(tmp_path, renderer, shading):
    from vkparallax import reference
    from vkparallax.scene import Scene

    m = material_from_files(color=_gradient(tmp_path, 16))
    s = Scene(width=48, height=32, shading=shading, environment="uniform")
    got = renderer.render_hits(s, m, radiance=True)
    ref = reference.render(s, m, method="pom", progress=False)
    mask = got.mask & ref.mask
    diff = np.abs(got.radiance[mask, :3] - ref.radiance[mask, :3])
    psnr = 10 * np.log10(1.0 / max(float(np.mean(diff**2)), 1e-30))
    assert psnr >= 45, psnr
