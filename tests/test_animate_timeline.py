"""Timelines without a device: frame counts, every preset's documented parameter sequence,
keyframe interpolation against hand-computed values, and keyframe errors (one line naming
the file, the keyframe and the key)."""

from __future__ import annotations

import json
import math

import pytest

from vkparallax.animate import keyframe_timeline, parse_keyframes, preset
from vkparallax.animate.keyframes import load
from vkparallax.animate.presets import PRESETS, STEP_COUNTS, method_order
from vkparallax.animate.timeline import Timeline, check_template, frame_count
from vkparallax.errors import InputError, SceneError, UsageError
from vkparallax.scene import DEFAULTS, METHODS, Scene

BASE = Scene(width=64, height=48, height_scale=0.06)


def one_line(e: pytest.ExceptionInfo) -> str:
    text = str(e.value)
    assert "\n" not in text and text
    return text


def close(a, b, tol=1e-9):
    return all(abs(x - y) <= tol for x, y in zip(a, b, strict=True))


# -- frame counts ------------------------------------------------------------------------------
def test_frame_count_from_frames_duration_or_default():
    assert frame_count(30, frames=7, default=2) == 7
    assert frame_count(30, duration=2.5, default=9) == 75
    assert frame_count(12, default=1.5) == 18
    assert frame_count(30, duration=0.001, default=1) == 1
    with pytest.raises(UsageError, match="not both"):
        frame_count(30, frames=3, duration=1, default=1)
    for bad in (0, -1, float("nan"), 2000):
        with pytest.raises(UsageError, match="--fps"):
            frame_count(bad, default=1)
    with pytest.raises(UsageError, match="--duration"):
        frame_count(30, duration=-2, default=1)


def test_timeline_checks_size_and_captions():
    tl = Timeline.still(BASE, 4, 8.0, "frame {frame} of {frames} at {time:.3f} s, {ms:.1f} ms")
    assert len(tl) == 4 and tl.duration == 0.5 and list(tl) == [BASE] * 4
    assert tl.caption(2, 3.14159) == "frame 2 of 4 at 0.250 s, 3.1 ms"
    assert tl.caption(1) == "frame 1 of 4 at 0.125 s, - ms"  # not measured (yet)
    with pytest.raises(SceneError, match="one size"):
        Timeline((BASE, BASE.replace(width=65)), 30)
    with pytest.raises(UsageError, match=r"unknown field \{nope\}"):
        check_template("x {nope}")
    with pytest.raises(UsageError, match="--caption"):
        check_template("x {mode")
    assert check_template("mode {mode}, {method}, step {step}, {{braces}}")


# -- presets: the documented sequences ---------------------------------------------------------
def test_modes_preset_segments_and_slow_orbit():
    n = 40
    tl = preset("modes", BASE, fps=10, frames=n)
    assert [s.mode for s in tl] == [0] * 10 + [1] * 10 + [2] * 10 + [3] * 10
    assert tl.captions[0] == "mode 0: no bump, no parallax"
    assert tl.captions[25] == "mode 2: bump only" and tl.captions[39] == "mode 3: bump + parallax"
    assert tl[0] == BASE.replace(mode=0)  # frame 0: the flags' scene, mode 0
    for k in (1, 13, 39):
        a = 2 * math.pi * 0.25 * k / n  # a quarter turn over the clip
        assert close(tl[k].eye, (2.2 * math.sin(a), 1.2, 2.2 * math.cos(a)))
    assert preset("modes", BASE).fps == 30 and len(preset("modes", BASE)) == 240  # 8 s default


def test_orbit_turns_about_the_target():
    base = BASE.replace(target=(0.5, 0.0, 0.0), eye=(0.5, 1.2, 2.2))
    tl = preset("orbit", base, fps=8, frames=8)
    assert tl[0].eye == base.eye  # exactly --eye
    assert close(tl[2].eye, (2.7, 1.2, 0.0))  # a quarter turn: +z toward +x
    assert close(tl[4].eye, (0.5, 1.2, -2.2))
    assert close(tl[6].eye, (-1.7, 1.2, 0.0))
    assert tl.captions[2] == "orbit 90\N{DEGREE SIGN}"
    two = preset("orbit", base, fps=8, frames=8, turns=2)
    assert close(two[2].eye, (0.5, 1.2, -2.2))  # two turns: 180 degrees at a quarter
    assert all(s.target == base.target and s.mode == base.mode for s in tl)


def test_light_circles_about_y():
    tl = preset("light", BASE, fps=4, frames=4)
    want = [(0.5, 1.0, 0.7), (0.7, 1.0, -0.5), (-0.5, 1.0, -0.7), (-0.7, 1.0, 0.5)]
    assert tl[0].light == BASE.light
    for s, w in zip(tl, want, strict=True):
        assert close(s.light, w)
        assert s.eye == BASE.eye


def test_height_goes_zero_to_max_and_back():
    tl = preset("height", BASE, fps=8, frames=8)
    want = [0, 0.015, 0.03, 0.045, 0.06, 0.045, 0.03, 0.015]
    assert close([s.height_scale for s in tl], want)
    assert tl.captions[4] == "height scale 0.060"
    twice = preset("height", BASE, fps=8, frames=8, turns=2)
    assert close([s.height_scale for s in twice], [0, 0.03, 0.06, 0.03] * 2)


def test_steps_coarse_to_fine_with_measured_time():
    n = 2 * len(STEP_COUNTS)
    tl = preset("steps", BASE, fps=10, frames=n)
    assert [s.step_size for s in tl] == [1 / c for c in STEP_COUNTS for _ in range(2)]
    assert tl.caption(0, 12.34) == "step 1/2 \N{MIDDLE DOT} 12.3 ms"
    assert tl.caption(n - 1, 3.0) == f"step 1/{STEP_COUNTS[-1]} \N{MIDDLE DOT} 3.0 ms"


def test_methods_each_in_turn_from_the_flags_method():
    tl = preset("methods", BASE, fps=7, frames=len(METHODS))
    assert [s.method for s in tl] == list(METHODS)
    tl = preset("methods", BASE.replace(method="cone"), fps=7, frames=len(METHODS) * 2)
    order = method_order("cone")
    assert order[:3] == ("cone", "exact", "pom") and sorted(order) == sorted(METHODS)
    assert [s.method for s in tl] == [m for m in order for _ in range(2)]
    assert tl.caption(0, 1.0) == "method cone \N{MIDDLE DOT} 1.0 ms"


@pytest.mark.parametrize("name", list(PRESETS))
def test_frame_0_is_the_flags_scene_but_the_swept_field(name):
    base = BASE.replace(mode=2, method="cone", eye=(0.3, 1.0, 1.9), light=(-1.0, 1.0, 0.2))
    tl = preset(name, base, fps=10, frames=9)
    swept = {"modes": {"mode"}, "height": {"height_scale"}, "steps": {"step_size"}}
    swept = swept | {"environment": {"shading"}}  # (the environment lights pbr shading only)
    swept = swept.get(name, set())
    for field in DEFAULTS:
        if field not in swept:
            assert getattr(tl[0], field) == getattr(base, field), (name, field)


def test_preset_errors_are_one_line():
    with pytest.raises(UsageError) as e:
        preset("spin", BASE)
    assert "--preset" in one_line(e) and "orbit" in str(e.value)
    with pytest.raises(UsageError) as e:
        preset("steps", BASE, turns=2)
    assert "--turns" in one_line(e)


# -- keyframes ----------------------------------------------------------------------------------
def kt(doc, **kw):
    kw.setdefault("fps", 4)
    return keyframe_timeline(parse_keyframes(doc, "kf.toml"), BASE, **kw)


def test_linear_and_smoothstep_numbers():
    doc = {"keyframes": [{"time": 0, "fov": 30}, {"time": 2, "fov": 50}]}
    tl = kt(doc)
    assert len(tl) == 9  # up to the last keyframe, included: floor(2 * 4) + 1
    assert close([s.fov for s in tl], [30 + 20 * k / 8 for k in range(9)])
    tl = kt({"interpolation": "smoothstep", **doc})
    u = 0.25  # frame 2 of 8: smoothstep(0.25) = 0.15625
    assert tl[2].fov == pytest.approx(30 + 20 * (u * u * (3 - 2 * u)))
    assert tl[4].fov == pytest.approx(40) and tl[8].fov == 50


def test_vectors_per_component_and_on_a_sphere():
    doc = {"keyframes": [{"time": 0, "eye": [0, 1, 2]}, {"time": 1, "eye": [2, 1, 0]}]}
    tl = kt(doc, fps=2)
    assert tl[1].eye == (1.0, 1.0, 1.0)
    tl = kt({"sphere": ["eye"], **doc}, fps=2)
    # halfway round the target: same distance sqrt(5), elevation asin(1/sqrt(5)), azimuth 45
    assert close(tl[1].eye, (math.sqrt(2), 1.0, math.sqrt(2)), 1e-12)
    assert tl[0].eye == (0.0, 1.0, 2.0) and tl[2].eye == (2.0, 1.0, 0.0)
    # on a sphere about a target that is not the origin (the flags')
    kf = parse_keyframes({"sphere": "eye", **doc})
    mid = keyframe_timeline(kf, BASE.replace(target=(1.0, 0.0, 0.0)), fps=2)[1].eye
    r0, r1 = math.dist((0, 1, 2), (1, 0, 0)), math.dist((2, 1, 0), (1, 0, 0))
    assert math.dist(mid, (1.0, 0.0, 0.0)) == pytest.approx((r0 + r1) / 2)  # distance: linear


def test_stepped_fields_hold_until_the_next_keyframe():
    doc = {
        "keyframes": [
            {"time": 0.5, "mode": 0, "method": "steep", "specular": False, "caption": "a"},
            {"time": 1.0, "mode": 3, "caption": ""},
            {"time": 1.5, "max_samples": 64, "caption": "c {mode}"},
        ]
    }
    tl = kt(doc, fps=4, frames=8)
    assert [s.mode for s in tl] == [0, 0, 0, 0, 3, 3, 3, 3]
    assert all(s.method == "steep" and s.specular is False for s in tl)
    assert [s.max_samples for s in tl] == [64] * 8  # held before its only keyframe
    assert tl.captions == (None, None, "a", "a", None, None, "c {mode}", "c {mode}")
    assert tl.caption(7) == "c 3"


def test_interpolation_belongs_to_the_segment_that_starts_at_a_keyframe():
    doc = {
        "keyframes": [
            {"time": 0, "fov": 10, "interpolation": "smoothstep"},
            {"time": 1, "fov": 20},
            {"time": 2, "fov": 40},
        ]
    }
    tl = kt(doc, fps=4)
    assert tl[1].fov == pytest.approx(10 + 10 * 0.15625)  # smoothstep segment
    assert tl[5].fov == pytest.approx(25)  # linear segment


def test_fields_not_keyed_are_the_flags_and_last_keyframe_is_exact():
    tl = kt({"keyframes": [{"time": 0, "light": [1, 1, 0]}, {"time": 1.3, "light": [0, 1, 1]}]})
    assert len(tl) == 6 and tl[-1].light != (0.0, 1.0, 1.0)  # frame 5 is t=1.25 < 1.3
    tl = kt({"keyframes": [{"time": 0, "light": [1, 1, 0]}, {"time": 1.25, "light": [0, 1, 1]}]})
    assert tl[-1].light == (0.0, 1.0, 1.0)
    assert all(s.eye == BASE.eye and s.height_scale == 0.06 for s in tl)


def test_toml_and_json_files_give_the_same_clip(tmp_path):
    toml = tmp_path / "k.toml"
    toml.write_text(
        'interpolation = "smoothstep"\n[[keyframes]]\ntime = 0\neye = [0, 1.2, 2.2]\nmode = 0\n'
        '[[keyframes]]\ntime = 1\neye = [1, 1, 1]\nmode = 2\ncaption = "two"\n'
    )
    js = tmp_path / "k.json"
    js.write_text(
        json.dumps(
            {
                "interpolation": "smoothstep",
                "keyframes": [
                    {"time": 0, "eye": [0, 1.2, 2.2], "mode": 0},
                    {"time": 1, "eye": [1, 1, 1], "mode": 2, "caption": "two"},
                ],
            }
        )
    )
    a = keyframe_timeline(load(toml), BASE, fps=5)
    b = keyframe_timeline(load(js), BASE, fps=5)
    assert a.scenes == b.scenes and a.captions == b.captions and len(a) == 6


@pytest.mark.parametrize(
    "doc, words",
    [
        ({"keyframes": [{"time": 0, "eyes": [0, 1, 2]}]}, ["keyframe 1", "'eyes'", "'eye'"]),
        ({"keyframes": [{"time": 0}, {"time": 1, "mode": 7}]}, ["keyframe 2", "time 1", "mode"]),
        ({"keyframes": [{"time": 0}, {"time": 0}]}, ["keyframe 2", "after keyframe 1"]),
        ({"keyframes": [{"mode": 1}]}, ["keyframe 1", "missing key 'time'"]),
        ({"keyframes": [{"time": -1}]}, ["keyframe 1", "time"]),
        ({"keyframes": [{"time": 0, "width": 9}]}, ["keyframe 1", "--size"]),
        ({"keyframes": [{"time": 0, "eye": [1, 2]}]}, ["keyframe 1", "eye", "X,Y,Z"]),
        ({"keyframes": [{"time": 0, "interpolation": "cubic"}]}, ["keyframe 1", "cubic"]),
        ({"keyframes": [{"time": 0, "caption": "{nope}"}]}, ["keyframe 1", "{nope}"]),
        ({"sphere": ["target"], "keyframes": [{"time": 0}]}, ["sphere", "eye and light"]),
        ({"keyframe": [{"time": 0}]}, ["unknown key 'keyframe'", "'keyframes'"]),
        ({"keyframes": []}, ["no keyframes"]),
        ([1, 2], ["expected a table"]),
    ],
)
def test_keyframe_errors_name_the_keyframe_and_key(doc, words):
    with pytest.raises(UsageError) as e:
        kt(doc)
    text = one_line(e)
    assert text.startswith("kf.toml")
    for w in words:
        assert w in text, (w, text)


def test_a_bad_frame_between_keyframes_is_named():
    doc = {"keyframes": [{"time": 0, "min_samples": 8}, {"time": 1, "min_samples": 40}]}
    with pytest.raises(UsageError) as e:
        kt(doc, fps=4)
    assert "frame 4 (time 1.000 s)" in one_line(e) and "max_samples" in str(e.value)


def test_unreadable_and_invalid_files(tmp_path):
    with pytest.raises(InputError, match="cannot read keyframes"):
        load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[[keyframes]\ntime = 0\n")
    with pytest.raises(InputError) as e:
        load(bad)
    assert "not valid TOML" in one_line(e)
    other = tmp_path / "k.yaml"
    other.write_text("")
    with pytest.raises(UsageError, match=".toml or .json"):
        load(other)
    with pytest.raises(UsageError, match="end at time 0"):
        kt({"keyframes": [{"time": 0, "mode": 1}]}, fps=30, frames=None)


def test_caption_fields_that_may_be_none_format_as_a_dash():
    tl = Timeline.still(BASE, 2, 30.0, "step {step_size:.3f} h {height_scale:.2f} n {step}")
    assert tl.caption(0) == "step - h 0.06 n auto"
    tl = Timeline.still(BASE.replace(step_size=0.125), 1, 30.0, "{step_size:.3f} 1/{step}")
    assert tl.caption(0) == "0.125 1/8"
    with pytest.raises(UsageError, match="Unknown format code 's'"):
        Timeline.still(BASE, 1, 30.0, "{mode:s}")  # an int with a text format: before frame 0
