"""The cone map and the device height fields: the numpy twin is sound (brute force over the
bilinear field), the device's map (glsl/cone.comp) equals the twin and is never wider, it is
computed once per height map and shared by content; the numpy emulations of the methods agree
with the device; `cone`'s emulation is the exact hit."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax.reference import hit_metrics, image_metrics, render
from vkparallax.reference.cone import cell_tops, cone_map, max_pyramid
from vkparallax.reference.synthetic import make_material
from vkparallax.render.fields import HeightFields, cell_arrays
from vkparallax.scene import Scene


def _maps() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(3)
    spikes = (rng.uniform(0, 1, (32, 32)) > 0.97).astype(np.float32)
    y, x = (np.mgrid[0:20, 0:28] + 0.5) / np.array([20, 28])[:, None, None]
    smooth = 0.5 + 0.5 * np.sin(2 * np.pi * 2 * x) * np.cos(2 * np.pi * 3 * y)
    return {
        "random-16x12": rng.uniform(0, 1, (12, 16)).astype(np.float32),
        "spikes-32": spikes,
        "smooth-28x20": smooth.astype(np.float32),
        "odd-15x9": rng.uniform(0, 1, (9, 15)).astype(np.float32),  # level 0 only
    }


MAPS = _maps()


def _texture(h: np.ndarray):
    return make_material(h).texture_levels()["height"]


def _bilinear_samples(h: np.ndarray, per: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Points (M, 2) in texel-centre coordinates over one period (per x per in each cell,
    edges included) and the bilinear height there, repeat addressing."""
    th, tw = h.shape
    s = np.linspace(0.0, 1.0, per)
    a, b = np.meshgrid(s, s)
    jj, ii = np.mgrid[0:th, 0:tw]
    x = (ii[..., None, None] + a).ravel()
    y = (jj[..., None, None] + b).ravel()
    i0, j0 = np.floor(x).astype(int) % tw, np.floor(y).astype(int) % th
    fx, fy = x - np.floor(x), y - np.floor(y)
    i1, j1 = (i0 + 1) % tw, (j0 + 1) % th
    v = (h[j0, i0] * (1 - fx) + h[j0, i1] * fx) * (1 - fy) + (
        h[j1, i0] * (1 - fx) + h[j1, i1] * fx
    ) * fy
    return np.stack([x, y], 1), v


def _assert_sound(h: np.ndarray, cmap: np.ndarray) -> None:
    """h(y) <= top_C + dist(C, y) / ratio_C for every cell C and every sampled point y of the
    field and its 8 neighbouring repeats."""
    th, tw = h.shape
    pts, hv = _bilinear_samples(h.astype(np.float64))
    reps = [(dx * tw, dy * th) for dx in (-1, 0, 1) for dy in (-1, 0, 1)]
    pts = np.concatenate([pts + np.array(r) for r in reps])
    hv = np.tile(hv, len(reps))
    for j in range(th):
        for i in range(tw):
            top, ratio = float(cmap[j, i, 0]), float(cmap[j, i, 1])
            gx = np.maximum(0, np.maximum(i - pts[:, 0], pts[:, 0] - (i + 1)))
            gy = np.maximum(0, np.maximum(j - pts[:, 1], pts[:, 1] - (j + 1)))
            bound = top + np.hypot(gx, gy) / ratio
            worst = float((hv - bound).max())
            assert worst <= 1e-6, f"cell ({i}, {j}): field above its cone by {worst}"


@pytest.mark.parametrize("name", list(MAPS))
def test_cone_map_is_sound(name):
    h = _texture(MAPS[name]).as_float(0)[..., 0]
    cmap = cone_map(h)
    assert (cmap[..., 1] > 0).all()
    np.testing.assert_array_equal(cmap[..., 0], cell_tops(h))
    _assert_sound(h, cmap)


def test_cone_map_is_not_trivially_narrow():
    # Far from any taller feature the cone opens: a single spike on a flat floor.
    h = np.zeros((64, 64), np.float32)
    h[32, 32] = 1.0
    ratio = cone_map(h)[..., 1]
    # cell (30, 30) touches the spike's cell (31, 31) at a corner: rise sqrt(2) per texel
    assert ratio[0, 0] > 20 and ratio[30, 30] < 1.0  # texels per unit height


@pytest.mark.parametrize("name", list(MAPS))
def test_device_cone_map_equals_the_twin(renderer, name):
    tex = _texture(MAPS[name])
    fields = HeightFields(renderer.ctx)
    f = fields.acquire(tex)
    try:
        assert f.levels == len(max_pyramid(cell_tops(tex.as_float(0)[..., 0])))
        fields.ensure_cones(f)
        dev = fields.cone_map(f)
        ref = cone_map(tex.as_float(0)[..., 0])
        np.testing.assert_array_equal(dev[..., 0], ref[..., 0])
        # float32 vs float64 may flip an early exit: the device is then narrower, never wider
        assert (dev[..., 1] <= ref[..., 1] * (1 + 1e-6)).all()
        close = np.isclose(dev[..., 1], ref[..., 1], rtol=1e-5)
        assert close.mean() > 0.999
        _assert_sound(tex.as_float(0)[..., 0], dev)
    finally:
        fields.release(f)


def test_cells_layout():
    h = np.array([[0, 255], [128, 64]], np.uint8)
    tex = make_material(h / 255.0).texture_levels()["height"]
    cells, nodes, levels = cell_arrays(tex)
    assert levels == 2 and nodes[0] == 1.0
    c = cells[0]  # cell (0, 0): corners (0,0)=0, (1,0)=255, (0,1)=128, (1,1)=64
    assert c[0] == (0 | (255 * 257) << 16) and c[1] == (128 * 257 | (64 * 257) << 16)
    assert c[3].view(np.float32) == np.float32(1.0)
    c = cells[3]  # cell (1, 1) wraps: corners (1,1), (0,1), (1,0), (0,0)
    assert c[0] == (64 * 257 | (128 * 257) << 16) and c[1] == (255 * 257 | 0 << 16)


def test_cone_map_is_computed_once_and_shared_by_content(renderer, monkeypatch):
    import vkparallax.render.fields as cone_mod
    from vkparallax.vk.resources import DeviceBuffer

    calls = []
    real_submit, real_write = cone_mod.submit_once, DeviceBuffer.write

    def counted_submit(ctx, rec, **kw):
        calls.append("cone dispatch")
        return real_submit(ctx, rec, **kw)

    def counted_write(self, data):
        calls.append("upload")
        return real_write(self, data)

    monkeypatch.setattr(cone_mod, "submit_once", counted_submit)
    monkeypatch.setattr(DeviceBuffer, "write", counted_write)
    rng = np.random.default_rng(11)
    h = rng.uniform(0, 1, (32, 32))
    a, b = make_material(h, name="a"), make_material(h.copy(), name="b")  # same heights
    scene = Scene(width=64, height=48, method="cone")
    renderer.render(scene, a)
    assert len(calls) == 3  # cells and max-mip uploads, then the cone dispatch
    renderer.render(scene, a)
    renderer.render(scene, b)  # same heights: the same field, nothing uploaded or computed
    renderer.render(scene.replace(method="exact"), b)
    assert len(calls) == 3
    fa = renderer._materials[id(a)].field
    fb = renderer._materials[id(b)].field
    assert fa is fb and fa.cones_ready


@pytest.mark.parametrize("view", ["default", "grazing"])
@pytest.mark.parametrize("method", ["offset", "steep", "relief", "secant"])
def test_device_matches_the_reference_emulation(renderer, materials, method, view):
    # As tests/test_reference_vulkan.py does for pom: the numpy twin takes the same decisions
    # (lavapipe's 8-bit filtering emulated) up to near-ties.
    filtering = "unorm8" if "llvmpipe" in renderer.device_name.lower() else "exact"
    scene = Scene(width=200, height=150, method=method)
    if view == "grazing":
        scene = scene.replace(eye=(0.0, 0.25, 2.8))
    for name in ("bricks", "shapes"):
        m = materials[name]
        got = renderer.render_hits(scene, m)
        want = render(scene, m, progress=False, filtering=filtering)
        im = image_metrics(got.image, want.image)
        depth_off = np.abs(got.depth - want.depth)[want.mask] > 0.01 * m.height_scale
        assert im.psnr >= 38.0 and im.share_over <= 0.005, (name, im)
        assert depth_off.mean() <= 0.015, (name, depth_off.mean())
        np.testing.assert_array_equal(got.mask, want.mask)


def test_cone_emulation_is_the_exact_hit():
    rng = np.random.default_rng(2)
    m = make_material(rng.uniform(0, 1, (24, 24)), height_scale=0.08)
    scene = Scene(width=80, height=60, eye=(0.7, 0.5, 1.6))
    exact = render(scene, m, method="exact")
    cone = render(scene, m, method="cone")
    hm = hit_metrics(cone, exact, m)
    assert hm.uv_err_max < 1e-6 and hm.wrong_layer_share == 0


@pytest.mark.parametrize("shape", [(23, 37), (48, 16), (9, 15)])
@pytest.mark.parametrize("method", ["cone", "exact"])
def test_cone_and_exact_on_odd_and_non_square_maps(renderer, method, shape):
    # max-mip levels stop at the first odd side (37x23: level 0 only; 16x48: 5 levels)
    rng = np.random.default_rng(sum(shape))
    m = make_material(rng.uniform(0, 1, shape), height_scale=0.08)
    scene = Scene(width=120, height=90, eye=(0.9, 0.7, 1.5), method=method, tiling=2.0)
    exact = render(scene, m, method="exact")
    hits = renderer.render_hits(scene, m)
    hm = hit_metrics(hits, exact, m)
    assert hm.pixels > 5000
    assert hm.uv_err_max < 0.02 and hm.wrong_layer_share == 0.0, hm
