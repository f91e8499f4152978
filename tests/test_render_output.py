"""What issue #10 added to the render path: pixels straight into the host-visible buffer
(`render(out=...)`, `render_view`), the background filled only when the view or background
changes, the LOD per 2x2 quad (shader and reference alike), the magnified segments' own
dispatch (the same image), and two pixels per invocation without a march."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vkparallax import reference
from vkparallax.errors import UsageError
from vkparallax.reference.synthetic import make_material
from vkparallax.render import Renderer, RenderOptions
from vkparallax.render.abi import CAT_MAG, N_CATS
from vkparallax.render.stages import TargetKey
from vkparallax.scene import Scene

# Level k of the colour map is one solid colour: the rendered colour names the LOD.
_LEVEL_COLOURS = np.array(
    [[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 0], [0, 255, 255], [255, 0, 255]]
    + [[128, 128, 128]] * 4,
    np.uint8,
)


def _level_coded(size: int = 64) -> object:
    """A flat material (mode 0 shading: albedo * ambient only, no bump) whose colour mip
    level k is solid _LEVEL_COLOURS[k]."""
    m = make_material(np.ones((size, size)), color=(255, 255, 255))
    levels = m.texture_levels()
    col = levels["color"]
    new = []
    for k, lv in enumerate(col.levels):
        a = np.empty_like(lv)
        a[..., :3] = _LEVEL_COLOURS[min(k, len(_LEVEL_COLOURS) - 1)]
        a[..., 3] = 255
        new.append(a)
    levels["color"] = dataclasses.replace(col, levels=new)
    return m


def test_render_into_a_callers_array(renderer, materials):
    s = Scene(width=96, height=64)
    m = materials["bricks"]
    want = renderer.render(s, m)
    out = np.zeros((64, 96, 4), np.uint8)
    got = renderer.render(s, m, out=out)
    assert got is out and np.array_equal(out, want)
    view = renderer.render_view(s, m)
    assert np.array_equal(view, want) and not view.flags.writeable
    for bad in (np.zeros((64, 95, 4), np.uint8), np.zeros((64, 96, 4), np.float32)):
        with pytest.raises(UsageError, match="render\\(out=...\\)"):
            renderer.render(s, m, out=bad)


def test_background_fill_follows_view_and_background_changes(renderer, materials):
    """The shader writes only pixels on the quad; what is off it must never be a stale
    pixel of another view or another background."""
    m = materials["cobbles"]
    a = Scene(width=80, height=60)
    b = a.replace(eye=(0.6, 0.5, 1.4))
    c = b.replace(background=(0.2, 0.4, 0.6))
    with Renderer() as fresh:
        want = {k: fresh.render(s, m) for k, s in {"a": a, "b": b, "c": c}.items()}
    for k, s in (("a", a), ("b", b), ("c", c), ("a", a), ("c", c), ("b", b)):
        assert np.array_equal(renderer.render(s, m), want[k]), k


def test_lod_is_per_2x2_quad_in_shader_and_reference(renderer):
    """With one solid colour per mip level the image shows the LOD: minified, the four
    pixels of each 2x2 quad take the same level (its first pixel's), and the Vulkan image
    equals the reference's, whose LOD rule is the same."""
    m = _level_coded()
    s = Scene(width=96, height=72, mode=0, specular=False, ambient=1.0, diffuse=0.0)
    got = renderer.render(s, m)
    want = reference.render(s, m, method="pom", progress=False).image
    hit = reference.render(s, m, method="pom", progress=False).mask
    assert len(np.unique(got[hit][:, :3], axis=0)) >= 4  # several levels in view
    # every full quad on the quad (all four pixels hit) has one colour
    h, w = hit.shape
    q = hit[: h // 2 * 2 : 2, : w // 2 * 2 : 2] & hit[1::2, : w // 2 * 2 : 2]
    q &= hit[: h // 2 * 2 : 2, 1 : w // 2 * 2 : 2] & hit[1::2, 1 : w // 2 * 2 : 2]
    g = got[: h // 2 * 2, : w // 2 * 2, :3].astype(int)
    for dy, dx in ((0, 1), (1, 0), (1, 1)):
        diff = np.abs(g[dy::2, dx::2] - g[::2, ::2]).max(-1)
        assert (diff[q] <= 1).all(), (dy, dx)
    assert np.abs(got.astype(int) - want.astype(int))[hit].max() <= 2
    # and the reference's LOD is constant over each quad too
    lod = reference.texture_lod(s, m, "color")
    assert np.allclose(
        lod[1::2, ::2][q[: lod.shape[0] // 2]], lod[::2, ::2][q[: lod.shape[0] // 2]]
    )


@pytest.mark.parametrize("mode", [2, 3])
def test_magnified_segments_change_nothing(renderer, materials, mode):
    """Close up most segments are magnified and dispatched with the level-0 views (F_MAG):
    the image is the one the mipmapped path gives, bit for bit."""
    s = Scene(width=320, height=240, eye=(0.0, 0.3, 0.5), target=(0.0, 0.0, 0.2), mode=mode)
    m = materials["bricks"]
    with Renderer(options=RenderOptions(split_magnified=False, split_bands=False)) as plain:
        want = plain.render(s, m)
    got = renderer.render(s, m)
    tgt = renderer._targets[TargetKey(320, 240, False, 0)]
    counts = [tgt.record(c)[2] for c in range(N_CATS)]
    assert counts[CAT_MAG] > 0.3 * sum(counts) and sum(counts) == int(tgt.seg_head["n_all"][0])
    assert np.array_equal(got, want)


@pytest.mark.parametrize("shape", ["sphere", "cube", "torus"])
def test_a_shape_without_the_magnified_split_changes_nothing(renderer, materials, shape):
    """With split_magnified off (what `render` asks for) a shape lists every segment once,
    with the others (F_ONE_LIST), shades them all with the general path and never makes the
    F_MAG pipeline: the image the split gives, bit for bit, where many segments are
    magnified (close up) and where none are."""
    m = materials["bricks"]
    close = Scene(width=160, height=120, shape=shape, eye=(0.0, 0.4, 1.3), mode=3)
    far = Scene(width=160, height=120, shape=shape, mode=3)
    with Renderer(options=RenderOptions(split_magnified=False)) as plain:
        for s in (far, close):  # (close last: the tile counts below are its)
            assert np.array_equal(plain.render(s, m), renderer.render(s, m)), s.eye
        frames = [f for f in plain._frames.values() if getattr(f, "kind", "") != "quad"]
        assert frames and all(f.shade[0] is None for f in frames)
    split = [f for f in renderer._frames.values() if getattr(f, "kind", "") != "quad"]
    heads = [int(np.asarray(f.tiles_head["seg_dispatch"]).reshape(-1, 4)[0, 3]) for f in split]
    assert any(n > 0 for n in heads), heads  # (the split did list magnified segments)


def test_pixel_pairs_change_nothing(materials):
    """Without a march two pixels of a quad share an invocation: the same image."""
    s = Scene(width=150, height=101, mode=2, eye=(0.3, 0.7, 1.6))
    m = materials["noise"]
    with Renderer(options=RenderOptions(pair_pixels=False)) as one, Renderer() as two:
        assert two.pixels_per_invocation(0) == 2 and one.pixels_per_invocation(0) == 1
        assert np.array_equal(one.render(s, m), two.render(s, m))


def test_dispatch_time_is_part_of_the_frame(renderer, materials):
    renderer.render(Scene(width=64, height=48), materials["bricks"])
    t = renderer.last_timing
    if t.gpu_ms is not None:
        assert 0 <= t.dispatch_ms <= t.gpu_ms
