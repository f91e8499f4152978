"""LOD-band dispatches (docs/performance.md §4): glsl/classify.comp sorts the row segments
into the magnified list, one list per LOD band and the general list; the band dispatches
blend two single-level textures the way lavapipe's trilinear filter blends two mip levels.
Checked here: every segment is in exactly one list, each list holds what its LOD says
(recomputed on the host in float64), a segment straddling an integer LOD is general, and the
image with bands is the image of the general path."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax.camera import homography
from vkparallax.render import Renderer, RenderOptions
from vkparallax.render.abi import CAT_GENERAL, CAT_MAG, MAX_BANDS, SEG_WIDTH
from vkparallax.render.stages import TargetKey
from vkparallax.render.tiles import segments
from vkparallax.scene import Scene
from vkparallax.textures.material import Material

GRAZING = (0.0, 0.35, 2.2)
EPS = 1e-3  # log2 units: float32 (device) against float64 (here) near an integer LOD


@pytest.fixture(scope="module")
def general():
    """A renderer that puts every segment on the general (mipmapped) path."""
    with Renderer(options=RenderOptions(split_magnified=False, split_bands=False)) as r:
        yield r


def _quad_lods(scene: Scene, size: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """(N, SEG_WIDTH / 2) the LOD of each 2x2 quad of each segment, as glsl/camera.glsl's
    quad_differentials and lod.glsl's lod_for give it (the quad's first pixel's forward
    differences; 16, the shader's max_lod, where a ray misses the plane)."""
    m = homography(scene)
    x = (segs[:, :1] + 2 * np.arange(SEG_WIDTH // 2)).astype(np.float64) + 0.5
    y = np.broadcast_to((segs[:, 1:] & ~1) + 0.5, x.shape)

    def uv(px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = [r[0] * px + r[1] * py + r[2] for r in m]
        return np.stack([q[0] / q[2], q[1] / q[2]], -1), q[2] > 0

    with np.errstate(divide="ignore", invalid="ignore"):
        c, ok0 = uv(x, y)
        cx, ok1 = uv(x + 1, y)
        cy, ok2 = uv(x, y + 1)
        a = ((cx - c) * size) ** 2
        b = ((cy - c) * size) ** 2
        lod = 0.5 * np.log2(np.maximum(a.sum(-1), b.sum(-1)))
    return np.where(ok0 & ok1 & ok2, lod, 16.0)


def _lists(r: Renderer, scene: Scene) -> tuple[dict[int, np.ndarray], object]:
    tgt = r._targets[TargetKey(scene.width, scene.height, False, 0)]
    return tgt.lists_of(), tgt


def _rows(a: np.ndarray) -> list[tuple[int, int]]:
    return sorted(map(tuple, a.tolist()))


SCENES = [
    Scene(width=320, height=240, mode=2),
    Scene(width=320, height=240, eye=GRAZING),
    Scene(width=257, height=131, eye=(0.8, 0.6, 1.1), target=(0.1, 0.0, -0.2)),
    Scene(width=320, height=240, eye=(0.0, 0.3, 0.5), target=(0.0, 0.0, 0.2)),  # magnified
    Scene(width=160, height=120, eye=(0.0, 4.0, 5.0), tiling=4.0),  # far: high levels
]


@pytest.mark.parametrize("scene", SCENES, ids=range(len(SCENES)))
def test_every_segment_is_in_one_list_that_its_lod_allows(renderer, materials, scene):
    m = materials["bricks"]
    renderer.render(scene, m)
    lists, tgt = _lists(renderer, scene)
    n = int(tgt.seg_head["n_all"][0])
    want = segments(homography(scene), scene.width, scene.height, scene.tiling, SEG_WIDTH, 1)[:n]
    got = np.concatenate(list(lists.values()))
    assert _rows(got) == _rows(want)  # each segment once, none lost, none made up
    levels = len(m.texture_levels()["color"].levels)
    size = np.array(m.texture_levels()["color"].size, np.float64)
    assert set(lists) <= {*range(min(levels, MAX_BANDS)), CAT_MAG, CAT_GENERAL}
    for cat, segs in lists.items():
        lod = _quad_lods(scene, size, segs)
        clamped = np.clip(lod, 0, levels - 1)
        if cat == CAT_MAG:
            assert (lod <= EPS).all()
        elif cat == CAT_GENERAL:  # not clearly magnified, not clearly inside one band
            lo = np.floor(clamped.min(1) + EPS)
            inside = (clamped.max(1) < lo + 1 - EPS) & (clamped.min(1) >= lo + EPS)
            inside |= clamped.max(1) == clamped.min(1)  # (pinned to the last level)
            assert not ((lod <= -EPS).all(1)).any()
            assert not inside.any()
        else:
            assert (clamped >= cat - EPS).all() and (clamped < cat + 1 + EPS).all(), cat
    # the bands and the magnified list carry most of the frame
    assert sum(len(v) for c, v in lists.items() if c != CAT_GENERAL) > 0.8 * n


def test_a_segment_straddling_an_integer_lod_is_general(renderer, materials):
    """Where the LOD crosses an integer inside a segment (its quads' floors differ), the
    segment needs two level pairs: the general list, never a band."""
    scene = Scene(width=640, height=480, eye=GRAZING)
    m = materials["noise"]
    renderer.render(scene, m)
    lists, _ = _lists(renderer, scene)
    size = np.array(m.texture_levels()["color"].size, np.float64)
    levels = len(m.texture_levels()["color"].levels)
    straddling = 0
    for cat, segs in lists.items():
        clamped = np.clip(_quad_lods(scene, size, segs), 0, levels - 1)
        clear = np.floor(clamped.min(1) + EPS) < np.floor(clamped.max(1) - EPS)
        straddling += int(clear.sum())
        if cat != CAT_GENERAL:
            assert not clear.any(), cat
    assert straddling >= 5  # (the scene has such segments: the test tests something)


CASES = [
    ("bricks", dict(mode=2)),
    ("bricks", dict(mode=2, eye=GRAZING)),
    ("bricks", dict(eye=GRAZING)),
    ("bricks", dict(eye=GRAZING, max_samples=128, method="relief")),
    ("noise", dict()),
    ("noise", dict(mode=0, eye=(0.0, 4.0, 5.0), tiling=4.0)),
    ("noise", dict(mode=1, eye=GRAZING)),
    ("cobbles", dict(eye=GRAZING, shadows="soft")),
    ("shapes", dict(eye=(0.5, 0.8, 1.5), samples_from="footprint", lod_threshold=0.5)),
    ("height16", dict(eye=GRAZING)),
    ("mixed sizes", dict(eye=(0.0, 0.6, 1.2))),
]


@pytest.mark.parametrize("name, kw", CASES, ids=[f"{n}-{i}" for i, (n, _) in enumerate(CASES)])
def test_bands_give_the_general_image(renderer, general, materials, name, kw):
    """Blending two single-level textures as lavapipe's trilinear filter blends two levels
    (8-bit fixed point for 8-bit maps: weight trunc(f * 256), rounded lerp; float for R16)
    gives the general path's image bit for bit: every step decision of the march too."""
    b = materials["bricks"]
    if name == "height16":
        m = Material("height16", b.color, b.normal, b.height, height_bits=16)
    elif name == "mixed sizes":  # band 0 only: every map's LOD < 1 there
        m = Material("mixed", b.color, b.normal, b.height[::2, ::2].copy())
    else:
        m = materials[name]
    scene = Scene(width=240, height=160, **kw)
    got = renderer.render(scene, m)
    lists, _ = _lists(renderer, scene)
    assert any(c < CAT_MAG for c in lists)  # bands were used
    assert np.array_equal(got, general.render(scene, m))


def test_no_bands_on_request(materials):
    """RenderOptions(split_bands=False): no band lists (the magnified one stays), the image
    the renderer with bands draws."""
    scene = Scene(width=200, height=150, eye=GRAZING)
    m = materials["bricks"]
    with Renderer() as r:
        first = r.render(scene, m)
        assert any(c < CAT_MAG for c in _lists(r, scene)[0])
    with Renderer(options=RenderOptions(split_bands=False)) as r:
        plain = r.render(scene, m)
        lists, _ = _lists(r, scene)
        assert set(lists) <= {CAT_MAG, CAT_GENERAL} and CAT_GENERAL in lists
    assert np.array_equal(first, plain)


def test_a_new_lod_threshold_makes_the_lists_again(materials):
    """The magnified list needs lod_threshold >= 1 (classify.comp): with the same view and a
    threshold below 1 the lists are made again, so the image is a fresh renderer's (0.3.1
    kept the old lists: 142,746 pixels of a 1080p frame differed)."""
    m = materials["bricks"]
    near = Scene(width=320, height=240, eye=(0.0, 0.3, 0.5), target=(0.0, 0.0, 0.2))
    low = near.replace(lod_threshold=0.5)
    with Renderer() as r:
        r.render(near, m)
        assert CAT_MAG in _lists(r, near)[0]
        got = r.render(low, m)
        assert CAT_MAG not in _lists(r, low)[0]
    with Renderer() as r:
        want = r.render(low, m)
    assert np.array_equal(got, want)


def test_a_frame_after_another_scene_refills_and_keeps_its_lists(materials):
    """A shape frame on the same target and view: the fill again (the other scene drew on
    the target), not the classification; the image is the one before."""
    m = materials["bricks"]
    quad = Scene(width=320, height=240, eye=GRAZING)
    with Renderer() as r:
        want = r.render(quad, m)
        r.render(quad.replace(shape="sphere", eye=(0.0, 0.6, 3.0), target=(0.0, 0.0, 0.0)), m)
        got = r.render(quad, m)
        frame = next(reversed(r._frames.values()))
        assert frame.fill and not frame.lists
        again = r.render(quad, m)
        assert not frame.fill
    assert np.array_equal(got, want) and np.array_equal(again, want)
