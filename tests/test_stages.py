"""The cached stages of a frame (render/stages.py): every Scene field is placed, the keys
are built from the declared inputs, and a change of any input of a stage a frame keeps makes
that stage again -- the image a fresh renderer draws."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vkparallax.render import Renderer
from vkparallax.render.stages import FIELD_STAGES, STAGES, inputs_of, scene_inputs
from vkparallax.scene import Scene


def test_every_scene_field_is_placed_in_the_stage_table():
    """A new Scene field must say which host stages read it (possibly none)."""
    assert set(FIELD_STAGES) == {f.name for f in dataclasses.fields(Scene)}
    assert all(set(st) <= set(STAGES) for st in FIELD_STAGES.values())


def test_a_stage_key_has_exactly_its_declared_inputs():
    s = Scene(width=64, height=32, lod_threshold=2.0)
    lists = scene_inputs("lists", s)
    assert lists._fields == inputs_of("lists")
    assert lists.lod_threshold == 2.0 and lists.eye == s.eye
    assert scene_inputs("lists", s.replace(lod_threshold=3.0)) != lists
    assert scene_inputs("lists", s.replace(light=(0.0, 1.0, 0.0))) == lists
    assert scene_inputs("fill", s) == (s.background,)
    with pytest.raises(ValueError, match="unknown stage"):
        inputs_of("nope")


def test_frames_are_kept_under_named_keys(renderer, materials):
    s = Scene(width=40, height=20)
    renderer.render(s, materials["bricks"])
    key = next(k for k in reversed(renderer._frames) if k.scene.width == 40)
    assert (key.scene.height, key.material) == (20, id(materials["bricks"]))
    assert key.scene.shape == "quad" and key.environment is None


# one change of each field a kept stage reads, from a scene the renderer drew before
CHANGES = {
    "eye": (0.3, 0.9, 1.8),
    "target": (0.1, 0.0, -0.1),
    "fov": 38.0,
    "tiling": 2.0,
    "lod_threshold": 0.5,
    "background": (0.2, 0.4, 0.6),
}


@pytest.mark.parametrize("shape", ["quad", "sphere"])
@pytest.mark.parametrize("field", sorted(CHANGES))
def test_a_changed_stage_input_draws_a_fresh_renderers_image(materials, shape, field):
    m = materials["bricks"]
    base = Scene(width=64, height=48, shape=shape, eye=(0.0, 0.5, 1.2))
    if shape == "sphere":
        base = base.replace(eye=(0.0, 0.6, 3.0))
    changed = base.replace(**{field: CHANGES[field]})
    assert field in {f for st in ("segments", "lists", "fill") for f in inputs_of(st)}
    with Renderer() as r:
        r.render(base, m)
        got = r.render(changed, m)
    with Renderer() as fresh:
        want = fresh.render(changed, m)
    assert np.array_equal(got, want)
