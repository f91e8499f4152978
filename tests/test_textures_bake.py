"""Baking maths: normals from heights (signs, units, exactness on planes) and the round trip
height -> normals -> integrated height."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax.textures import bake
from vkparallax.textures.procedural import fractal_noise


def _plane(h: int, w: int, a: float, b: float, c: float = 0.3) -> np.ndarray:
    """h = c + a*u + b*v with u = (col+0.5)/w, v = (row+0.5)/h (UV units)."""
    v, u = (np.mgrid[0:h, 0:w] + 0.5) / np.array([h, w])[:, None, None]
    return c + a * u + b * v


@pytest.mark.parametrize("kernel", bake.KERNELS)
def test_tilted_plane_gives_its_slope_normal_exactly(kernel):
    # dh/du = 0.4, dh/dv = -0.2 per UV unit; with height_scale 0.05 the surface slopes are
    # dz/du = 0.02, dz/dv = -0.01, so n ∝ (-0.02, 0.01, 1) (DirectX: y along +v, image down).
    h = _plane(24, 40, 0.4, -0.2)
    n = bake.normals_from_height(h, 0.05, kernel=kernel, wrap=False)
    want = np.array([-0.02, 0.01, 1.0]) / np.linalg.norm([-0.02, 0.01, 1.0])
    np.testing.assert_allclose(n, np.broadcast_to(want, n.shape), atol=1e-6)
    # Wrap-around (the default, for tiling maps) is exact away from the seam.
    nw = bake.normals_from_height(h, 0.05, kernel=kernel, wrap=True)
    np.testing.assert_allclose(nw[2:-2, 2:-2], np.broadcast_to(want, (20, 36, 3)), atol=1e-6)


def test_normal_points_away_from_the_rise_directx():
    # Height rising to the right (+u) and downward in the image (+v): the normal leans to -u
    # (R < 0.5) and to -v (G < 0.5), the DirectX convention of SPEC §1.
    n = bake.normals_from_height(_plane(16, 16, 1.0, 1.0), 0.1, wrap=False)
    assert (n[..., 0] < 0).all() and (n[..., 1] < 0).all() and (n[..., 2] > 0).all()


def test_strength_and_scale_multiply_the_slope():
    h = _plane(8, 8, 0.5, 0.0)
    a = bake.normals_from_height(h, 0.1, strength=2.0, wrap=False)
    b = bake.normals_from_height(h, 0.2, wrap=False)
    np.testing.assert_allclose(a, b, atol=1e-7)
    assert a[0, 0, 0] == pytest.approx(-0.1 / np.sqrt(1.01), abs=1e-6)


def test_flat_and_tiny_maps():
    assert np.array_equal(bake.normals_from_height(np.ones((1, 1)), 0.05)[0, 0], [0, 0, 1])
    n = bake.normals_from_height(np.zeros((3, 1)), 0.05)
    assert n.shape == (3, 1, 3) and np.allclose(n[..., 2], 1)
    h, s = bake.height_from_normals(np.dstack([np.zeros((4, 4, 2)), np.ones((4, 4))]))
    assert s == 0.0 and (h == 1).all()


def _round_trip(h0, scale, kernel, quantise):
    n = bake.normals_from_height(h0, scale, kernel=kernel)
    if quantise:  # through an 8-bit normal map file
        n = bake.renormalise(np.rint((n * 0.5 + 0.5) * 255) / 255 * 2 - 1)
    h, s = bake.height_from_normals(n, kernel=kernel)
    z, z0 = h * s, h0 * scale  # depth in UV units
    err = (z - z.mean()) - (z0 - z0.mean())
    return float(np.abs(err).max() / (scale * np.ptp(h0))), s / (scale * np.ptp(h0))


# Measured on 256^2 smooth 1/f^4 noise (max error after removing the constant, relative to
# the depth range): central/scharr 9e-6 (float) and 3.5e-3 (8-bit), sobel 1.4e-3 / 3.1e-3.
@pytest.mark.parametrize(
    "kernel, quantise, bound",
    [
        ("central", False, 1e-4),
        ("scharr", False, 1e-4),
        ("sobel", False, 3e-3),
        ("central", True, 6e-3),
        ("scharr", True, 6e-3),
        ("sobel", True, 6e-3),
    ],
)
def test_round_trip_height_normals_height(kernel, quantise, bound):
    h0 = fractal_noise((256, 256), seed=5, beta=4.0)
    err, scale_ratio = _round_trip(h0, 0.05, kernel, quantise)
    assert err < bound
    assert scale_ratio == pytest.approx(1.0, abs=2 * bound)


def test_round_trip_of_the_builtins_is_close():
    from vkparallax.textures.procedural import BUILTIN

    for name in ("bricks", "shapes", "cobbles"):
        h0 = BUILTIN[name]().height
        err, _ = _round_trip(h0, 0.05, "scharr", False)
        assert err < 1e-3, name


def test_integrated_height_tiles_and_spans_0_1():
    h0 = fractal_noise((64, 96), seed=1, beta=3.0)
    h, s = bake.height_from_normals(bake.normals_from_height(h0, 0.1, kernel="central"))
    assert h.shape == (64, 96) and h.min() == 0 and h.max() == pytest.approx(1)
    assert s == pytest.approx(0.1 * np.ptp(h0), rel=1e-3)


def test_height_from_color_bright_is_high():
    rgb = np.zeros((8, 8, 3))
    rgb[:, 4:] = 1.0
    h = bake.height_from_color(rgb, blur=0)
    assert h[:, :4].max() == 0 and h[:, 4:].min() == 1
    hi = bake.height_from_color(rgb, blur=0, invert=True)
    assert np.array_equal(hi, 1 - h)
    hb = bake.height_from_color(rgb, blur=1.5)
    assert 0 < hb[0, 4] < 1  # blurred edge


def test_unknown_kernel_is_a_usage_error():
    from vkparallax.errors import UsageError

    with pytest.raises(UsageError, match="kernel"):
        bake.normals_from_height(np.ones((4, 4)), kernel="prewitt")
