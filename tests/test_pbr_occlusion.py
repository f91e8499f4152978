"""Environment occlusion from the height field (spec §7.4, docs/pbr.md): the device's
horizons against their numpy twin, the model's visibility against a brute-force march of 256
cosine-weighted directions per point, a deep relief under a uniform environment darkened by
what the brute force says, the furnace (no relief) exactly as before, and
`--environment-occlusion off` giving the image without it, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax import reference
from vkparallax.reference import occlusion
from vkparallax.reference.synthetic import make_material
from vkparallax.scene import Scene, height_scale_of
from vkparallax.textures.occlusion import visibility

N = 64


def egg_crate(n: int = N, k: int = 4) -> np.ndarray:
    """(n, n) heights 0.5 + 0.25 (cos 2 pi k u + cos 2 pi k v): k x k cups a repeat."""
    x = (np.arange(n) + 0.5) / n
    c = np.cos(2 * np.pi * k * x)
    return (0.5 + 0.25 * (c[None, :] + c[:, None])).astype(np.float32)


DEEP = make_material(egg_crate(), color=(128, 128, 128), height_scale=0.1, name="egg-crate")
FLAT = make_material(np.ones((16, 16)), color=(255, 255, 255))
# a uniform environment (radiance 1), no direct light, seen from above (n.v >= 0.92)
UNIFORM = Scene(
    width=48,
    height=32,
    shading="pbr",
    environment="uniform",
    light_intensity=0.0,
    roughness=1.0,
    eye=(0.0, 2.6, 0.05),
)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    """Prefiltered environments go to a temporary cache, not the user's."""
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))


def _device_slopes(renderer, material) -> np.ndarray:
    renderer.render_hits(UNIFORM.replace(width=8, height=8), material)  # (uploads it)
    field = renderer._materials[id(material)].field
    return renderer.fields.horizon_slopes(field)


def _all_texels(n: int) -> np.ndarray:
    j, i = np.mgrid[0:n, 0:n]
    return np.stack([i.ravel(), j.ravel()], -1)


def test_device_horizons_match_the_numpy_twin(renderer):
    got = _device_slopes(renderer, DEEP)
    want = occlusion.horizon_slopes(occlusion.height_texels(DEEP), _all_texels(N))
    want = want.reshape(N, N, 8)
    # the device stores halves: within one half-float step (2^-10 relative) of the twin
    assert np.all(np.abs(got - want) <= 2.0**-10 * want + 1e-4)
    assert want.max() > 5.0  # (the cups' walls are steep: a real test)


@pytest.mark.parametrize(
    "depth, median, worst", [(0.05, 0.006, 0.025), (0.1, 0.01, 0.04), (0.2, 0.015, 0.07)]
)
def test_visibility_against_the_brute_force(renderer, depth, median, worst):
    """The model (8 azimuths, 32 geometric distances to half a repeat) against 256 rays a
    point marched over the whole repeat, at 300 texel centres of the egg-crate, from the
    device's horizons. Measured: D 0.05: median 0.28 %, max 1.2 %; D 0.1: 0.56 % / 2.1 %;
    D 0.2: 0.85 % / 4.9 % (docs/pbr.md)."""
    slopes = _device_slopes(renderer, DEEP)
    ij = np.random.default_rng(1).integers(0, N, (300, 2))
    model = visibility(slopes[ij[:, 1], ij[:, 0]], depth)
    brute = occlusion.brute_visibility(occlusion.height_texels(DEEP), depth, (ij + 0.5) / N)
    err = np.abs(model - brute)
    assert np.median(err) <= median and err.max() <= worst, (np.median(err), err.max())
    assert brute.min() < 1.0 - 2 * worst  # (the relief really hides part of the sky)


def test_brute_force_is_exact_on_a_known_case():
    """The bottom of an endless straight slot: heights 0 on texel columns 31 and 32, 1 on
    every other, so from the slot's middle (uv 0.5) the bilinear wall rises to 1 at 1.5
    texels across. At D = 1.5 texels the horizon across azimuth phi stands at tan = |cos
    phi|, and the cosine-weighted visibility is the mean of 1 / (1 + cos^2 phi): 1/sqrt 2."""
    h = np.ones((64, 64))
    h[:, 31:33] = 0.0
    v = occlusion.brute_visibility(h, 1.5 / 64, np.array([[0.5, 0.5]]), directions=4096)
    assert abs(v[0] - 0.5**0.5) < 0.01, v[0]


def _brute_sky(scene, material, uv, derivatives, filtering="exact"):
    if scene.environment_occlusion != "on":
        return None
    h = occlusion.height_texels(material)
    return occlusion.brute_visibility(h, height_scale_of(scene, material), uv)


def test_deep_relief_darkens_as_the_brute_force_says(renderer, monkeypatch):
    """Grey (sRGB 128), rough, dielectric under radiance 1: with occlusion on the renderer
    agrees with the reference shading each hit by the brute force's visibility (measured:
    median 0.7 %, max 3.6 % of the radiance), darkens the cups' bottoms by up to 18 %, and
    without it reads as before (the reference without occlusion, >= 45 dB)."""
    on = renderer.render_hits(UNIFORM, DEEP, radiance=True)
    off = renderer.render_hits(UNIFORM.replace(environment_occlusion="off"), DEEP, radiance=True)
    assert np.array_equal(on.mask, off.mask) and on.mask.mean() > 0.5
    ratio = on.radiance[on.mask][:, 0] / off.radiance[off.mask][:, 0]
    assert ratio.max() <= 1.0 and ratio.min() < 0.85, (ratio.min(), ratio.max())
    monkeypatch.setattr(occlusion, "sky", _brute_sky)
    want = reference.render(UNIFORM, DEEP, filtering="unorm8")
    both = on.mask & want.mask
    rel = np.abs(on.radiance[both][:, :3] / want.radiance[both][:, :3] - 1.0)
    assert np.median(rel) <= 0.015 and rel.max() <= 0.06, (np.median(rel), rel.max())
    before = reference.render(UNIFORM.replace(environment_occlusion="off"), DEEP)
    mse = ((off.radiance[both][:, :3] - before.radiance[both][:, :3]) ** 2).mean()
    assert 10 * np.log10(1 / mse) >= 45.0


@pytest.mark.parametrize("shape", ["quad", "sphere"])
def test_furnace_without_relief_reads_exactly_as_before(renderer, shape):
    """A flat height map, and a deep one at height scale 0, see the whole sky: V = 1 gives
    factors of exactly 1, so the image with occlusion is the one without it, bit for bit."""
    s = UNIFORM.replace(shape=shape, width=40, height=32)
    for material, scene in ((FLAT, s), (DEEP, s.replace(height_scale=0.0))):
        on = renderer.render_hits(scene, material, radiance=True)
        off = renderer.render_hits(
            scene.replace(environment_occlusion="off"), material, radiance=True
        )
        assert np.array_equal(on.radiance, off.radiance) and np.array_equal(on.image, off.image)
    c = renderer.render_hits(s, FLAT, radiance=True)
    c = c.radiance[c.mask][:, :3]
    assert 0.96 <= c.min() and c.max() <= 1.02  # (test_pbr_shading's furnace bounds)


def test_occlusion_multiplies_with_the_ao_map(renderer):
    """The AO map scales the environment term as before, the relief's occlusion on top."""
    orm = np.empty((N, N, 3), np.float32)
    orm[..., 0], orm[..., 1], orm[..., 2] = 0.5, 1.0, 0.0
    half = make_material(egg_crate(), color=(128, 128, 128), height_scale=0.1)
    from vkparallax.textures.material import Material

    ao = Material(
        "ao",
        half.color,
        half.normal,
        half.height,
        height_scale=0.1,
        orm=orm,
        orm_maps=("occlusion", "roughness"),
    )
    a = renderer.render_hits(UNIFORM, ao, radiance=True)
    b = renderer.render_hits(UNIFORM, DEEP, radiance=True)
    r = a.radiance[a.mask][:, :3] / b.radiance[b.mask][:, :3]
    assert np.allclose(r, 0.5, atol=0.01), (r.min(), r.max())


def test_lab_and_no_environment_are_untouched(renderer):
    for s in (
        UNIFORM.replace(shading="lab"),
        UNIFORM.replace(environment="none", light_intensity=3.0),
    ):
        on = renderer.render_hits(s, DEEP)
        off = renderer.render_hits(s.replace(environment_occlusion="off"), DEEP)
        assert np.array_equal(on.image, off.image)


def test_the_flag_and_its_bad_value(tmp_path, capsys):
    from vkparallax.cli import main

    out = tmp_path / "a.png"
    argv = ["render", "--material", "bricks", "--shading", "pbr", "--size", "32x24", "-o", str(out)]
    assert main([*argv, "--environment-occlusion", "off"]) == 0 and out.exists()
    assert main([*argv, "--environment-occlusion", "maybe"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("vkparallax: error:") and "environment-occlusion" in err[-1], err
    assert not any("Traceback" in line for line in err)
