"""The numpy reference's closed shapes on their own: the inverse mappings obey the shape
conventions of spec §6 (tangent frames orthonormal with B = T x N, T and B along increasing u
and v, N outward, the uv scale the footprint uses, seamless joins), the torus entry agrees
with the quartic, and the exact hit is the first entry into the displaced solid (checked by a
march 16 times finer than the reference's own)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vkparallax import reference
from vkparallax.errors import UsageError
from vkparallax.reference.sampling import Sampler
from vkparallax.reference.shape_exact import _bilinear, exact_hits
from vkparallax.reference.shape_rays import entry
from vkparallax.reference.shapes import frame, locate, uv_lengths
from vkparallax.reference.synthetic import make_material
from vkparallax.scene import Scene, resolve
from vkparallax.shapes import CLOSED, repeat_length

RNG = np.random.default_rng(7)


def surface_points(shape: str, n: int = 400) -> np.ndarray:
    """Random points on the base surface of `shape` (away from edges and poles)."""
    if shape == "sphere":
        p = RNG.normal(size=(n, 3))
        p /= np.linalg.norm(p, axis=-1, keepdims=True)
        return p[np.abs(p[:, 1]) < 0.95]
    if shape == "cube":
        p = RNG.uniform(-0.95, 0.95, size=(n, 3))
        axis = RNG.integers(0, 3, n)
        p[np.arange(n), axis] = RNG.choice([-1.0, 1.0], n)
        return p
    if shape == "cylinder":
        phi = RNG.uniform(-np.pi, np.pi, n)
        y = RNG.uniform(-0.95, 0.95, n)
        side = np.stack([np.sin(phi), y, np.cos(phi)], -1)
        r = np.sqrt(RNG.uniform(0, 0.9, n))
        cap = np.stack([r * np.sin(phi), RNG.choice([-1.0, 1.0], n), r * np.cos(phi)], -1)
        return np.where((np.arange(n) % 2 == 0)[:, None], side, cap)
    phi = RNG.uniform(-np.pi, np.pi, n)
    psi = RNG.uniform(-np.pi, np.pi, n)
    rho = 1 + 0.4 * np.cos(psi)
    return np.stack([rho * np.sin(phi), 0.4 * np.sin(psi), rho * np.cos(phi)], -1)


@pytest.mark.parametrize("shape", CLOSED)
def test_frames_follow_the_conventions(shape):
    t = 2.0
    p = surface_points(shape)
    loc = locate(shape, p, t)
    assert np.abs(loc.depth).max() < 1e-12
    tbn = frame(shape, p, loc.region)
    tt, bb, nn = tbn[:, 0], tbn[:, 1], tbn[:, 2]
    gram = np.einsum("nij,nkj->nik", tbn, tbn)
    assert np.abs(gram - np.eye(3)).max() < 1e-12
    assert np.abs(np.cross(tt, nn) - bb).max() < 1e-12
    eps = 1e-6
    # N outward: depth decreases along N
    assert (locate(shape, p + eps * nn, t).depth < 0).all()
    # T, B: directions of increasing u and v, at the rate uv_lengths gives
    lengths = uv_lengths(shape, p, loc.region, t)
    for k, axis in ((0, tt), (1, bb)):
        moved = locate(shape, p + eps * axis, t)
        duv = moved.uv - loc.uv
        ok = np.abs(duv[:, k]) < 0.5  # leave out the few points that stepped over a seam
        rate = duv[ok, k] / eps
        assert np.allclose(rate, 1.0 / lengths[ok, k], rtol=1e-4)
        assert np.abs(duv[ok, 1 - k]).max() < 1e-4 * np.abs(duv[ok, k]).max()
    # one repeat along u on the reference line is R
    want = {"sphere": math.pi, "cube": 2, "cylinder": 2 * math.pi / 3, "torus": 0.4 * math.pi}
    assert repeat_length(shape, t) == pytest.approx(want[shape] / t)


@pytest.mark.parametrize("shape", CLOSED)
def test_seams_jump_by_whole_repeats(shape):
    """Crossing a seam of the mapping (the sphere's, cylinder's and torus' u seam at -z, the
    torus' v seam on top, the cube's edges between side faces and between +y and +z) changes
    uv by whole numbers of repeats: a tiling texture sees no seam."""
    t = 3.0
    eps = 1e-9
    if shape == "sphere":
        a = np.array([[eps, 0.3, -1.0]])
        b = np.array([[-eps, 0.3, -1.0]])
    elif shape == "cylinder":
        a, b = np.array([[eps, 0.2, -1.0]]), np.array([[-eps, 0.2, -1.0]])
    elif shape == "torus":
        a, b = np.array([[eps, 0.1, -1.3]]), np.array([[-eps, 0.1, -1.3]])
        top = np.array([[0.0, 0.4, 1.0 + eps], [0.0, 0.4, 1.0 - eps]])  # the v seam
        uv = locate(shape, top, t).uv
        d = uv[0] - uv[1]
        assert np.abs(d - np.round(d)).max() < 1e-6 and abs(d[1]) > 1
    else:
        # side faces around y, and +y onto +z
        pairs = [
            ((1.0, 0.3, 1 - eps), (1 - eps, 0.3, 1.0)),  # +x | +z
            ((-1.0, 0.3, 1 - eps), (-1 + eps, 0.3, 1.0)),  # -x | +z
            ((1.0, 0.3, -1 + eps), (1 - eps, 0.3, -1.0)),  # +x | -z
            ((-1.0, 0.3, -1 + eps), (-1 + eps, 0.3, -1.0)),  # -x | -z
            ((0.3, 1.0, 1 - eps), (0.3, 1 - eps, 1.0)),  # +y | +z
        ]
        a = np.array([p for p, _ in pairs])
        b = np.array([q for _, q in pairs])
        d = locate(shape, a, t).uv - locate(shape, b, t).uv
        assert np.abs(d - np.round(d)).max() < 1e-6
        return
    d = locate(shape, a, t).uv - locate(shape, b, t).uv
    assert np.abs(d - np.round(d)).max() < 1e-6
    assert np.abs(d).max() > 1  # it is a seam


def test_torus_entry_matches_the_quartic():
    eye = np.array([0.3, 1.5, 3.0])
    target = RNG.uniform(-1.3, 1.3, size=(300, 3)) * [1, 0.3, 1]
    d = target - eye
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    got = entry("torus", 0.0, eye, d)
    want = np.full(len(d), np.nan)
    k = eye @ eye + 1 - 0.16
    for i, dv in enumerate(d):
        de = dv @ eye
        r = np.roots(
            [
                1.0,
                4 * de,
                2 * k + 4 * de * de - 4 * (dv[0] ** 2 + dv[2] ** 2),
                4 * k * de - 8 * (eye[0] * dv[0] + eye[2] * dv[2]),
                k * k - 4 * (eye[0] ** 2 + eye[2] ** 2),
            ]
        )
        r = r.real[(np.abs(r.imag) < 1e-7) & (r.real > 0)]
        if len(r):
            want[i] = r.min()
    assert (np.isfinite(got) == np.isfinite(want)).all()
    assert np.nanmax(np.abs(got - want)) < 1e-7


@pytest.mark.parametrize("shape", CLOSED)
def test_exact_hit_is_the_first_entry(shape, materials):
    mat = materials["bricks"]
    t, hs = 1.0, 0.08
    big_r = repeat_length(shape, t)
    scene = resolve({"shape": shape, "width": 40, "height": 30}, mat)
    from vkparallax.camera import pixel_rays

    eye, dirs = pixel_rays(scene)
    d = dirs.reshape(-1, 3)
    height = Sampler(mat.texture_levels()["height"])
    t0 = entry(shape, 0.0, eye, d)
    shell = hs * big_r
    hit = exact_hits(shape, eye, d, t0, height, t, shell, big_r)
    h0 = np.asarray(height.level0[..., 0], np.float64)

    def f(tt: np.ndarray, rows: np.ndarray) -> np.ndarray:
        p = eye + tt[..., None] * d[rows][:, None]
        loc = locate(shape, p.reshape(-1, 3), t)
        return (loc.depth - (1 - _bilinear(h0, loc.uv)) * shell).reshape(tt.shape)

    rows = np.flatnonzero(np.isfinite(hit))
    assert len(rows) > 100
    assert (f(hit[rows][:, None], rows) >= -1e-9).all()
    # 16x finer than the reference's steps (1/64 texel), from the base entry to the hit
    texel = big_r / max(height.size)
    n = int(np.ceil(np.nanmax(hit[rows] - t0[rows]) / (texel / 64))) + 1
    frac = np.linspace(0, 1, n, endpoint=False)[1:]
    before = t0[rows][:, None] + frac * (hit[rows] - t0[rows])[:, None]
    early = (f(before, rows) >= 1e-9) & (hit[rows][:, None] - before > 1e-6)
    # what the finer march finds earlier are slivers where the ray grazes a brick's top
    # (measured: at most 0.06 texel long), never a feature a texel wide
    sliver = early.sum(-1) * (hit[rows] - t0[rows]) / (n - 1) / texel
    assert sliver.max() < 0.25, sliver.max()
    assert early.any(-1).mean() < 0.02


def test_reference_refuses_what_it_cannot_do(materials):
    mat = materials["bricks"]
    scene = Scene(width=16, height=12, shape="sphere")
    with pytest.raises(UsageError, match="method 'pom' on shape sphere"):
        reference.render(scene, mat, method="pom")
    # without parallax any method is the base shape
    reference.render(scene.replace(mode=2), mat, method="pom")
    deep = make_material(np.zeros((8, 8)), height_scale=0.5)  # 0.5 * pi > the radius 1
    with pytest.raises(UsageError, match="height_scale"):
        reference.render(scene, deep, method="exact")


def test_uv_errors_wrap_at_seams_on_a_shape():
    from vkparallax.hits import Hits
    from vkparallax.reference.metrics import hit_metrics, shape_errors

    mat = make_material(np.zeros((8, 8)))
    mask = np.ones((1, 2), bool)
    img = np.zeros((1, 2, 4), np.uint8)
    depth = np.zeros((1, 2), np.float32)
    a = Hits(img, np.array([[[0.01, 0.5], [0.3, 0.5]]], np.float32), depth, mask)
    b = Hits(img, np.array([[[1.99, 0.5], [0.3, 0.5]]], np.float32), depth, mask)
    quad = hit_metrics(a, b, mat)
    sphere = hit_metrics(a, b, mat, shape="sphere")
    assert quad.uv_err_max == pytest.approx(1.98 * 8, rel=1e-5)
    assert sphere.uv_err_max == pytest.approx(0.02 * 8, rel=1e-4)
    assert math.isnan(sphere.wrong_layer_share)
    e = shape_errors(a, b, mat, "sphere")
    assert e.within == 1.0 and e.outline == 0
    e = shape_errors(a, b, mat, "sphere", tolerance=0.1)
    assert e.within == 0.5
