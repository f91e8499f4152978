"""Mip chains: Vulkan's level sizes, means preserved for any size, plain box on even sizes."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax.textures.mips import mip_chain


def _vulkan_sizes(h, w):
    sizes = [(h, w)]
    while sizes[-1] != (1, 1):
        h, w = max(1, h // 2), max(1, w // 2)
        sizes.append((h, w))
    return sizes


@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (7, 1), (5, 7), (37, 53), (64, 48), (3, 2)])
def test_sizes_and_mean_preserved(shape):
    rng = np.random.default_rng(0)
    a = rng.random(shape + (3,)).astype(np.float32)
    levels = mip_chain(a)
    assert [lv.shape[:2] for lv in levels] == _vulkan_sizes(*shape)
    assert all(lv.dtype == np.float32 and lv.shape[2] == 3 for lv in levels)
    mean = a.astype(np.float64).mean((0, 1))
    for lv in levels:
        np.testing.assert_allclose(lv.astype(np.float64).mean((0, 1)), mean, atol=1e-6)


def test_even_sizes_are_the_2x2_box():
    a = np.arange(4 * 6, dtype=np.float32).reshape(4, 6, 1)
    want = a.reshape(2, 2, 3, 2, 1).mean((1, 3))
    np.testing.assert_allclose(mip_chain(a)[1], want)


def test_odd_size_weights():
    # 5 -> 2: each output covers 2.5 inputs: weights (1, 1, 0.5)/2.5 and (0.5, 1, 1)/2.5.
    a = np.array([1, 2, 3, 4, 5], np.float32).reshape(1, 5, 1)
    np.testing.assert_allclose(
        mip_chain(a)[1][0, :, 0], [(1 + 2 + 1.5) / 2.5, (1.5 + 4 + 5) / 2.5], rtol=1e-6
    )


def test_constant_and_range_kept():
    a = np.full((13, 29, 2), 0.25, np.float32)
    for lv in mip_chain(a):
        np.testing.assert_allclose(lv, 0.25, atol=1e-7)
    rng = np.random.default_rng(1)
    b = rng.random((31, 17, 1)).astype(np.float32)
    for lv in mip_chain(b):
        assert lv.min() >= b.min() - 1e-6 and lv.max() <= b.max() + 1e-6


def test_texture_levels_follow_the_chain():
    from vkparallax.textures import load_material

    t = load_material("noise").texture_levels()
    assert t["height"].format == "R8_UNORM" and len(t["height"].levels) == 10
    assert t["color"].levels[-1].shape == (1, 1, 4)
