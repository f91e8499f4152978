"""`--shading pbr` (spec §7): the furnace, a metal under a uniform environment, the split-sum
table and the environment term against brute-force integration of the same BRDF, AO on the
environment term only, self-shadows on the direct term only, and the Vulkan shader against
the numpy reference (linear radiance, >= 45 dB) for every method, lab and pbr."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax import reference
from vkparallax.environment import accuracy
from vkparallax.environment.dfg import alpha_of, lookup, smith_v
from vkparallax.reference.synthetic import make_material
from vkparallax.scene import METHODS, Scene
from vkparallax.textures.material import Material

WHITE = make_material(np.ones((16, 16)), color=(255, 255, 255))
FURNACE = Scene(
    width=48, height=32, mode=0, shading="pbr", environment="uniform", light_intensity=0.0
)
TOP = FURNACE.replace(eye=(0.0, 2.6, 0.05))  # n.v >= 0.92 on every pixel of the quad


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    """Prefiltered environments go to a temporary cache, not the user's."""
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))


def _on_quad(h) -> np.ndarray:
    return h.radiance[h.mask][:, :3]


@pytest.mark.parametrize("backend", ["vulkan", "reference"])
def test_furnace_white_rough_dielectric_reflects_nearly_one(renderer, backend):
    s = FURNACE.replace(roughness=1.0)
    h = (
        renderer.render_hits(s, WHITE, radiance=True)
        if backend == "vulkan"
        else (reference.render(s, WHITE))
    )
    c = _on_quad(h)
    # single-scattering GGX loses 2.3-2.7 % here (docs/pbr.md), nothing else may
    assert 0.97 <= c.min() and c.max() <= 1.0, (c.min(), c.max())


@pytest.mark.parametrize("backend", ["vulkan", "reference"])
def test_metal_under_uniform_environment(renderer, backend):
    s = TOP.replace(roughness=0.5, metallic=1.0)
    h = (
        renderer.render_hits(s, WHITE, radiance=True)
        if backend == "vulkan"
        else (reference.render(s, WHITE))
    )
    c = _on_quad(h)
    assert 0.9 <= c.min() and c.max() <= 1.0, (c.min(), c.max())


def _brute_dfg(nv: float, rough: float, n: int = 1200) -> np.ndarray:
    """A, B, C of environment/dfg.py by a midpoint rule over the hemisphere."""
    a = float(alpha_of(rough))
    t = (np.arange(n) + 0.5) / n * np.pi / 2
    p = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
    th, ph = np.meshgrid(t, p, indexing="ij")
    li = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    v = np.array([np.sqrt(1 - nv * nv), 0, nv])
    h = li + v
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    nl, nh, vh = li[..., 2], h[..., 2], (h * v).sum(-1)
    d = a * a / (np.pi * (nh * nh * (a * a - 1) + 1) ** 2)
    fc = (1 - vh) ** 5
    dw = np.sin(th) * (np.pi / 2 / n) * (np.pi / n)
    g = d * smith_v(nl, nv, a) * nl * dw
    return np.array([((1 - fc) * g).sum(), (fc * g).sum(), ((1 - fc) * nl / np.pi * dw).sum()])


def test_dfg_table_against_brute_force():
    """The measured error of the table (32x32 cells, 1024 Hammersley samples, bilinear):
    < 0.015 on A, B, C for n.v >= 0.1 and roughness >= 0.2 (docs/pbr.md)."""
    pts = [(0.5, 0.2), (0.2, 0.3), (0.9, 0.5), (0.1, 0.8), (0.7, 1.0), (0.3, 0.5), (1.0, 1.0)]
    for nv, r in pts:
        got = lookup(np.array([nv]), np.array([r]))[0]
        assert np.abs(got - _brute_dfg(nv, r)).max() < 0.015, (nv, r)


@pytest.mark.parametrize("name", ["studio", "sky"])
def test_environment_term_against_brute_force(name):
    """The split sum (prefiltered octahedral layers x DFG table, dominant direction) and the
    irradiance polynomial against the sum of L(l) f(v, l) n.l over every source texel, error
    over the brute force's brightest channel (environment/accuracy.py; docs/pbr.md has the
    measured table): dielectrics, dominated by the L2 irradiance, a median within 3 % and
    no point beyond 6 % (measured 1.8 % / 4.7 % under studio); metals (where the split sum
    is known to err most) a median within 10 % and no point beyond 25 %."""
    for metal in (0.0, 1.0):
        errs = [e for v in accuracy.environment_term_errors(name, metal).values() for e in v]
        if metal == 0.0:
            assert np.median(errs) < 0.03 and max(errs) < 0.06, (np.median(errs), max(errs))
        else:
            assert np.median(errs) < 0.10 and max(errs) < 0.25, (np.median(errs), max(errs))


@pytest.mark.parametrize(
    "name, median, worst, of_peak",
    [("uniform", 1e-9, 1e-9, 1e-9), ("studio", 0.03, 0.13, 0.045), ("sky", 0.01, 0.05, 0.015)],
)
def test_irradiance_polynomial_against_the_exact_sum(name, median, worst, of_peak):
    """The L2 irradiance against the cosine-weighted sum over the source texels at random
    normals (docs/pbr.md: measured studio 2.3 % / 12.3 %, 3.9 % of the brightest irradiance;
    sky 0.7 % / 4.1 %, 1.3 %); a constant environment exactly (the furnace)."""
    e = accuracy.irradiance_error(name)
    assert e["median"] < median and e["max"] < worst and e["max_of_peak"] < of_peak, e


def _orm_material(occlusion: float) -> Material:
    m = make_material(np.ones((16, 16)), color=(200, 150, 100))
    orm = np.empty((16, 16, 3), np.float32)
    orm[..., 0], orm[..., 1], orm[..., 2] = occlusion, 0.6, 0.0
    return Material(
        "orm", m.color, m.normal, m.height, orm=orm, orm_maps=("occlusion", "roughness")
    )


def test_ao_darkens_the_environment_only(renderer):
    s = Scene(width=48, height=32, shading="pbr", environment="studio")
    lit_only = renderer.render_hits(
        s.replace(environment="none"), _orm_material(1.0), radiance=True
    )
    dark = renderer.render_hits(s, _orm_material(0.0), radiance=True)
    np.testing.assert_allclose(_on_quad(dark), _on_quad(lit_only), atol=2e-3)
    full = renderer.render_hits(s, _orm_material(1.0), radiance=True)
    assert (_on_quad(full) - _on_quad(lit_only)).mean() > 0.02  # the environment is there


def test_self_shadows_darken_the_direct_light_only(renderer, materials):
    s = Scene(width=64, height=48, shading="pbr", environment="studio", light=(1.0, 0.3, 0.0))
    m = materials["bricks"]
    env_only = s.replace(light_intensity=0.0)
    a = renderer.render_hits(env_only, m, radiance=True).radiance
    b = renderer.render_hits(env_only.replace(shadows="hard"), m, radiance=True).radiance
    assert np.array_equal(a, b)
    lit = renderer.render_hits(s, m, radiance=True).radiance
    shadowed = renderer.render_hits(s.replace(shadows="hard"), m, radiance=True).radiance
    assert (shadowed < lit - 1e-3).any() and (shadowed <= lit + 1e-4).all()


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(((a[..., :3].astype(np.float64) - b[..., :3]) ** 2).mean())
    return float("inf") if mse == 0 else 10 * np.log10(1.0 / mse)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("shading", ["lab", "pbr"])
def test_vulkan_matches_the_reference_in_linear_radiance(renderer, materials, method, shading):
    s = Scene(width=48, height=32, method=method, shading=shading, environment="sky")
    m = materials["bricks"]
    got = renderer.render_hits(s, m, radiance=True).radiance
    want = reference.render(s, m, filtering="unorm8").radiance
    assert _psnr(got, want) >= 45.0, (method, shading, _psnr(got, want))


def test_the_shader_knows_the_table_size():
    from pathlib import Path

    from vkparallax.environment.dfg import DFG_SIZE

    src = (Path(__file__).parents[1] / "glsl" / "constants.glsl").read_text()
    assert f"const float DFG_N = {DFG_SIZE:.1f};" in src
