"""The closed shapes on the Vulkan path (glsl/shape.comp): every method on every shape renders
validation-clean, the displaced outline (bricks stand proud of the rim in mode 3, the base
circle in mode 2), the shell's floor at exactly height_scale * R, cone against the exact
march, and the closed-shape rules of the Scene and the renderer."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic import material

from vkparallax.camera import pixel_rays
from vkparallax.errors import SceneError
from vkparallax.reference.synthetic import mip_level
from vkparallax.scene import METHODS, Scene, resolve
from vkparallax.shapes import CLOSED, repeat_length

W, H = 48, 36


def _sphere_mask(scene: Scene, radius: float) -> np.ndarray:
    """Pixels whose ray meets the sphere of `radius` about the origin (numpy, float64)."""
    eye, d = pixel_rays(scene)
    b = d @ eye
    c = eye @ eye - radius * radius
    return b * b - c >= 0


@pytest.mark.parametrize("shape", CLOSED)
@pytest.mark.parametrize("method", METHODS)
def test_every_method_renders_every_shape(renderer, materials, shape, method):
    m = materials["bricks"]
    scene = resolve({"shape": shape, "method": method, "width": W, "height": H}, m)
    hits = renderer.render_hits(scene, m)
    assert hits.image.shape == (H, W, 4)
    n = int(hits.mask.sum())
    assert 0.1 * W * H < n < 0.9 * W * H, (shape, method, n)  # the shape, and background
    assert (hits.image[~hits.mask][:, :3] == 0).all()  # the default background, black
    assert np.isfinite(hits.uv[hits.mask]).all() and (hits.depth[hits.mask] >= -1e-4).all()
    flat = renderer.render(scene.replace(mode=2), m)
    assert not np.array_equal(flat, hits.image)  # parallax moved something


@pytest.mark.parametrize("shadows", ["hard", "soft"])
def test_self_shadows_darken_a_shape(renderer, materials, shadows):
    m = materials["bricks"]
    scene = resolve({"shape": "sphere", "width": W, "height": H, "light": (-1.0, 0.3, 0.2)}, m)
    lit = renderer.render(scene, m).astype(int)
    dark = renderer.render(scene.replace(shadows=shadows), m).astype(int)
    assert (dark <= lit + 1).all() and (dark < lit - 2).any()


def test_outline_is_displaced_in_mode_3_and_the_circle_in_mode_2(renderer, materials):
    m = materials["bricks"]
    scene = resolve({"shape": "sphere", "width": 96, "height": 72, "height_scale": 0.08}, m)
    mode2 = renderer.render_hits(scene.replace(mode=2), m).mask
    mode3 = renderer.render_hits(scene.replace(mode=3, method="exact"), m).mask
    circle = _sphere_mask(scene, 1.0)
    assert (mode2 != circle).sum() <= 2  # (pixels whose ray grazes the circle)
    assert not (mode3 & ~mode2).any()  # nothing outside the base shape
    rim = mode2 & ~mode3  # background shows through between the bricks at the rim
    assert rim.sum() > 10


def test_height_0_shrinks_the_sphere_by_height_scale_times_r(renderer):
    m = material(np.zeros((32, 32), np.float32), height_scale=0.05)
    scene = resolve({"shape": "sphere", "width": 96, "height": 72, "mode": 1}, m)
    inset = 1.0 - 0.05 * repeat_length("sphere", 1.0)
    mask = renderer.render_hits(scene, m).mask
    want = _sphere_mask(scene, inset)
    assert (mask != want).sum() <= 2
    assert mask.sum() < _sphere_mask(scene, 1.0).sum() - 50


def test_height_1_is_the_base_shape(renderer):
    m = material(np.ones((32, 32), np.float32), height_scale=0.05)
    for shape in CLOSED:
        scene = resolve({"shape": shape, "width": W, "height": H}, m)
        par = renderer.render_hits(scene, m)
        base = renderer.render_hits(scene.replace(mode=2), m)
        np.testing.assert_array_equal(par.mask, base.mask)
        diff = np.abs(par.image.astype(int) - base.image.astype(int))
        assert diff.max() <= 2, shape


@pytest.mark.parametrize("shape", CLOSED)
def test_cone_finds_the_exact_march_hits(renderer, materials, shape):
    m = materials["bricks"]
    scene = resolve({"shape": shape, "width": 80, "height": 60, "method": "exact"}, m)
    ex = renderer.render_hits(scene, m)
    cone = renderer.render_hits(scene.replace(method="cone"), m)
    assert (ex.mask != cone.mask).sum() <= 2
    both = ex.mask & cone.mask
    far = np.abs(ex.depth[both] - cone.depth[both]) > 1e-3
    assert far.sum() <= 3


def test_the_quad_is_untouched_by_the_shape_field(renderer, materials):
    m = materials["bricks"]
    a = renderer.render(Scene(width=W, height=H), m)
    b = renderer.render(Scene(width=W, height=H, shape="quad"), m)
    np.testing.assert_array_equal(a, b)


def test_a_quad_after_a_shape_on_the_same_target_is_the_quad(renderer, materials):
    m = materials["bricks"]
    quad = Scene(width=W, height=H)
    first = renderer.render(quad, m)
    renderer.render(resolve({"shape": "sphere", "width": W, "height": H}, m), m)
    np.testing.assert_array_equal(renderer.render(quad, m), first)
    hits = renderer.render_hits(quad, m)
    renderer.render_hits(resolve({"shape": "cube", "width": W, "height": H}, m), m)
    np.testing.assert_array_equal(renderer.render_hits(quad, m).mask, hits.mask)


def test_closed_shape_rules():
    with pytest.raises(SceneError, match="silhouette"):
        Scene(shape="cube", silhouette=True)
    with pytest.raises(SceneError, match="tiling"):
        Scene(shape="sphere", tiling=1.5)
    with pytest.raises(SceneError, match="half thickness"):
        Scene(shape="torus", height_scale=0.32)
    with pytest.raises(SceneError, match="quad, sphere, cube, cylinder, torus"):
        Scene(shape="blob")
    assert Scene(shape="torus", height_scale=0.31).shape == "torus"
    Scene(shape="quad", tiling=1.5, silhouette=True)  # the quad keeps its rules


def test_the_renderer_checks_the_materials_height_scale(renderer):
    deep = material(np.zeros((8, 8), np.float32), height_scale=0.5)  # 0.5 * pi > 1
    with pytest.raises(SceneError, match="half thickness"):
        renderer.render(Scene(shape="sphere", width=8, height=8), deep)


def test_depth_is_in_units_of_r(renderer):
    m = material(np.zeros((32, 32), np.float32), height_scale=0.05)
    scene = resolve({"shape": "cube", "width": W, "height": H, "mode": 1}, m)
    hits = renderer.render_hits(scene, m)
    np.testing.assert_allclose(hits.depth[hits.mask], 0.05, atol=1e-4)  # the floor


@pytest.mark.parametrize("threshold", [-5.0, 0.5])
def test_the_lod_fade_holds_in_magnified_segments(renderer, materials, threshold):
    # the shading pass skips the LOD of a magnified segment: classification must send every
    # segment whose LOD fade is not 0 to the general pass. At a threshold of -5 every pixel
    # is past it (the fade is 1: mode 3 is the bump-mapped base shape, mode 2's image); at
    # 0.5 the magnified pixels (LOD <= 0) fade by 0.5 - so neither may march in full
    m = mip_level(materials["bricks"], 2)  # (128 x 128: most of the sphere is magnified)
    scene = resolve({"shape": "sphere", "width": 320, "height": 240}, m)
    full = renderer.render(scene.replace(mode=3), m).astype(int)
    faded = renderer.render(scene.replace(mode=3, lod_threshold=threshold), m).astype(int)
    bump = renderer.render(scene.replace(mode=2), m).astype(int)
    if threshold < 0:
        assert np.abs(faded - bump).max() <= 1
    else:
        moved = np.abs(faded - full).max(axis=-1) > 2
        # the fade reaches past the magnified pixels: measured 2.5 % of the image (6.6 % when
        # the fade went by the footprint's longer axis alone and faded rim rays whole: most
        # of those were the undisplaced shape past the displaced outline, docs/shapes.md)
        assert moved.mean() > 0.015
        assert np.abs(faded - bump).max(axis=-1).mean() < np.abs(full - bump).max(axis=-1).mean()


@pytest.mark.parametrize("background", ["colour", "environment"])
def test_a_frame_that_reuses_the_fill_and_lists_equals_a_fresh_one(renderer, materials, background):
    # with the view unchanged a shape frame skips the background fill and the classification
    # (as the quad's does): a pixel the previous frame hit at the rim but this one's rays pass
    # through the shell must still show the background, its aux "no hit"
    m = materials["bricks"]
    base = {"shape": "sphere", "width": 96, "height": 72, "method": "exact", "mode": 3}
    if background == "environment":
        extra = {"shading": "pbr", "environment": "studio", "background_environment": True}
    else:
        extra = {"background": (0.2, 0.3, 0.4)}
    scene = resolve({**base, **extra, "height_scale": 0.08}, m)
    thin = renderer.render_hits(scene.replace(height_scale=0.02), m)
    reused = renderer.render_hits(scene, m)  # the same view: no fill, no classification
    renderer.render(scene.replace(eye=(0.0, 0.5, 3.0)), m)  # another view: the next one refills
    fresh = renderer.render_hits(scene, m)
    assert (thin.mask & ~fresh.mask).sum() > 10  # rim pixels that the deeper shell lets pass
    assert np.array_equal(reused.mask, fresh.mask)
    assert np.array_equal(reused.image, fresh.image)


def test_a_shape_frame_after_another_scene_refills_and_keeps_its_lists(renderer, materials):
    # the quad drew on the target: the sphere's next frame fills it again but keeps its
    # segment lists (the same view), and shows what it showed before
    m = materials["bricks"]
    sphere = resolve({"shape": "sphere", "width": 96, "height": 72, "method": "pom"}, m)
    want = renderer.render(sphere, m).copy()
    renderer.render(sphere.replace(shape="quad", eye=(0.0, 1.0, 1.5)), m)
    got = renderer.render(sphere, m)
    frame = next(reversed(renderer._frames.values()))
    assert frame.fill and not frame.lists
    assert np.array_equal(got, want)
    renderer.render(sphere.replace(eye=(0.4, 0.5, 3.0)), m)  # another view: new lists
    assert frame.lists
    assert np.array_equal(renderer.render(sphere, m), want)
