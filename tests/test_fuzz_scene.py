"""Fuzzing the Scene constructor: any value for any field is either a Scene or one SceneError
line naming the field (never another exception); a Scene that exists survives `replace` with
its own values, packs into the shader's parameter block, and comes back unchanged through the
command line it prints (`command_flags` -> the `render` parser -> `resolve`)."""

from __future__ import annotations

import math

import numpy as np
from fuzzprofile import fuzz_settings
from hypothesis import example, given
from hypothesis import strategies as st

from vkparallax.cli import build_parser
from vkparallax.errors import SceneError
from vkparallax.flags import given_scene
from vkparallax.render.params import PARAMS_DTYPE, pack, specialization
from vkparallax.scene import DEFAULTS, METHODS, SHADOWS, Scene, command_flags, resolve

_any = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.floats(allow_nan=True), max_size=4).map(tuple),
    st.lists(st.integers(-5, 5), max_size=4),
    st.sampled_from(METHODS + SHADOWS + ("blinn", "phong", "angle", "footprint", "bumped")),
)
_plausible = {  # values near the valid ranges, so that most scenes exist
    "width": st.integers(-2, 20000),
    "height": st.integers(-2, 20000),
    "mode": st.integers(-1, 4),
    "method": st.sampled_from(METHODS),
    "min_samples": st.integers(0, 5000),
    "max_samples": st.integers(0, 5000),
    "fov": st.floats(-10, 200),
    "tiling": st.floats(-1, 2e4),
    "eye": st.tuples(st.floats(-100, 100), st.floats(-100, 100), st.floats(-100, 100)),
    "step_size": st.one_of(st.none(), st.floats(0, 2)),
    "shadows": st.sampled_from(SHADOWS),
}
fields = st.fixed_dictionaries(
    {}, optional={k: st.one_of(_plausible.get(k, _any), _any) for k in sorted(DEFAULTS)}
)


@given(fields)
@fuzz_settings(80)
@example({"eye": (0.0, 0.0, 3.4028235677973366e38)})  # finite, but infinite as float32
@example({"eye": (0.0, 0.0, 3.229667542691013e-268)})  # not the target, but no direction
@example({"light": (1e-300, 0.0, 0.0)})
def test_any_fields_make_a_scene_or_one_scene_error(values):
    try:
        scene = Scene(**values)
    except SceneError as e:
        msg = str(e)
        assert msg and "\n" not in msg and "expected" in msg, msg
        return
    assert scene.replace(**{k: getattr(scene, k) for k in values}) == scene
    block = np.zeros((), PARAMS_DTYPE)
    sizes = {"color": (8, 8), "normal": (8, 8), "height": (8, 8)}
    pack(block, scene, height_scale=0.05, sizes=sizes, max_lod=16.0, mip_levels=4)
    for name in PARAMS_DTYPE.names:
        assert np.all(np.isfinite(block[name].astype(np.float64))), name
    specialization(scene)
    for name in DEFAULTS:
        got = getattr(scene, name)
        if isinstance(got, float):
            assert math.isfinite(got), name


@given(fields)
@fuzz_settings(40, 0.5)
def test_a_scene_comes_back_through_its_command_line(values):
    try:
        scene = Scene(**values)
    except SceneError:
        return
    args = build_parser().parse_args(["render", *command_flags(scene), "-o", "x.png"])
    assert resolve(given_scene(args)) == scene
