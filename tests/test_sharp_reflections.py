"""Sharp reflections (docs/pbr.md "Sharp reflections"): the roughness-0 layer of the
specular stack is sized from the source HDRI, so a mirror shows the environment at its
resolution (held against the brute force, and against the old 64-texel layer, which fails),
and a mirror sphere renders the same in Vulkan and in the reference."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax import reference
from vkparallax.environment import accuracy, load, prefilter
from vkparallax.environment.prefilter import ENV_B, MIRROR_MAX, Layout, mirror_size
from vkparallax.imageio.exr import exr_writer
from vkparallax.reference.synthetic import make_material
from vkparallax.scene import Scene

MIRROR = make_material(np.zeros((16, 16)), color=(255, 255, 255))


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(load, "_MEMORY", {})


@pytest.fixture
def detailed(tmp_path):
    img = accuracy.detailed_environment(512, 256)
    path = tmp_path / "detailed.exr"
    exr_writer(np.dstack([img, np.ones(img.shape[:2], np.float32)]), "float")(path)
    return str(path)


def test_the_mirror_layer_is_sized_from_the_source():
    assert mirror_size(16, 8) == 64 and mirror_size(128, 64) == 91
    assert mirror_size(2048, 1024) == 1449 and mirror_size(8192, 4096) == MIRROR_MAX
    lay = Layout(1449)
    assert lay.shape == (1451 + ENV_B, 1451) and lay.origin(3) == (2 * ENV_B, 1451)
    assert Layout(64).shape == (ENV_B + ENV_B, 5 * ENV_B)
    with pytest.raises(ValueError):
        Layout.of(np.zeros((100, 100, 4), np.float32))


def test_a_mirror_shows_the_environment_at_its_resolution(detailed, monkeypatch):
    stack = load.environment_stack(detailed)
    assert stack.layout.mirror == 363
    errs = accuracy.sharp_errors(detailed, roughs=(0.0,), per=40)[0.0]
    # measured: median 0.06 %, 90th percentile 2.0 %, max 39 % (a window's edge: one texel
    # of the source resampled twice, bilinearly); the old layer: 33 % and 220 %
    assert np.percentile(errs, 90) < 0.05 and max(errs) < 0.6, (np.percentile(errs, 90), max(errs))
    monkeypatch.setattr(load, "_MEMORY", {})
    monkeypatch.setattr(prefilter, "MIRROR_MAX", 64)  # the former 64-texel layer
    monkeypatch.setattr(load, "VERSION", load.VERSION + "-64")
    old = accuracy.sharp_errors(detailed, roughs=(0.0,), per=40)[0.0]
    assert np.percentile(old, 90) > 0.2 and max(old) > 1.0, (np.percentile(old, 90), max(old))


def test_a_mirror_sphere_matches_the_reference(renderer, detailed):
    s = Scene(
        shape="sphere", width=48, height=40, mode=0, shading="pbr", environment=detailed,
        roughness=0.0, metallic=1.0, light_intensity=0.0, eye=(0.0, 0.0, 2.6), fov=40.0,
    )  # fmt: skip
    got = renderer.render_hits(s, MIRROR, radiance=True)
    want = reference.render(s, MIRROR, filtering="unorm8")
    on = got.mask & want.mask
    assert on.sum() > 500
    a, b = got.radiance[on][:, :3], want.radiance[on][:, :3]
    assert np.abs(a - b).max() < 0.02 * b.max() and np.abs(a - b).mean() < 1e-3 * b.max()
    # sharper than the rough layers could be: the windows' contrast survives
    assert a.max() > 2.0
