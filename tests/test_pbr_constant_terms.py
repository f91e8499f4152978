"""The pbr terms a material cannot reach as specialization constants (shading.constant_terms,
docs/pbr.md "Cost"): which bits a material and scene get, and that an image made with them
is the one made without (they remove work, never change a pixel): the quad and a closed
shape, bit-identical in 8 bits, in linear radiance within float rounding (the constant
folding contracts a multiply-add differently: 1 ulp)."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax import shading
from vkparallax.reference.synthetic import make_material
from vkparallax.render import renderer as renderer_module
from vkparallax.render.abi import F_DIELECTRIC, F_NO_MIRROR, FLAGS
from vkparallax.scene import resolve, with_shape

PBR = {"width": 96, "height": 64, "mode": 3, "shading": "pbr", "environment": "studio"}


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    """Prefiltered environments go to a temporary cache, not the user's."""
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))


def _bits(materials, name: str, **given) -> int:
    m = materials[name]
    return shading.constant_terms(resolve(PBR | given, m), m, FLAGS)


def test_bricks_is_a_rough_dielectric(materials):
    # (its ORM map: metallic 0 at every texel, roughness >= 185/255)
    assert _bits(materials, "bricks") == F_DIELECTRIC | F_NO_MIRROR


def test_a_metal_texel_or_a_smooth_one_keeps_the_terms(materials):
    # bricks' metal channel is 0 at every texel: no factor makes it a metal
    assert _bits(materials, "bricks", metallic=1.0) & F_DIELECTRIC
    assert not _bits(materials, "bricks", roughness=0.2) & F_NO_MIRROR  # (0.145 at the lowest)
    assert _bits(materials, "bricks", roughness=0.4) & F_NO_MIRROR
    # without an ORM map (1 in its place) the factors are the values
    flat = make_material(np.ones((8, 8)))
    assert not shading.constant_terms(resolve(PBR | {"metallic": 1.0}, flat), flat, FLAGS) & (
        F_DIELECTRIC
    )
    assert shading.constant_terms(resolve(PBR | {"metallic": 0.0}, flat), flat, FLAGS) & (
        F_DIELECTRIC
    )
    assert not shading.constant_terms(resolve(PBR | {"roughness": 0.1}, flat), flat, FLAGS) & (
        F_NO_MIRROR
    )


def test_the_bound_is_the_lowest_texel(materials):
    m = materials["bricks"]
    lowest = float(m.orm[..., 1].min()) / 255.0
    edge = (1.0 / 5.0 + shading.MIRROR_MARGIN) / lowest  # (ENV_LEVELS 6: layer 1 at 0.2)
    assert _bits(materials, "bricks", roughness=edge * 1.001) & F_NO_MIRROR
    assert not _bits(materials, "bricks", roughness=edge * 0.999) & F_NO_MIRROR


@pytest.mark.parametrize("shape", ["quad", "sphere"])
def test_the_constants_change_no_pixel(renderer, materials, monkeypatch, shape):
    m = materials["bricks"]
    scene = resolve(PBR, m)
    if shape != "quad":
        scene = with_shape(scene, shape)
    assert renderer_module.constant_terms(scene, m, FLAGS) == F_DIELECTRIC | F_NO_MIRROR
    fast = renderer.render(scene, m)
    fast_lin = renderer.render_hits(scene, m, radiance=True)
    monkeypatch.setattr(renderer_module, "constant_terms", lambda *a: 0)
    slow = renderer.render(scene, m)
    slow_lin = renderer.render_hits(scene, m, radiance=True)
    assert (fast[..., :3] != 0).any()
    np.testing.assert_array_equal(fast, slow)
    np.testing.assert_array_equal(fast_lin.image, slow_lin.image)
    np.testing.assert_allclose(fast_lin.radiance, slow_lin.radiance, rtol=1e-6, atol=1e-7)
