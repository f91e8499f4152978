"""The view's key/mouse state (no window, no Vulkan): what each key does to the scene."""

from __future__ import annotations

import math

import pytest

from vkparallax.present.controls import (
    HEIGHT_STEP,
    KEY_HELP,
    MATERIAL_KEYS,
    STEP_COUNTS,
    Controls,
    help_text,
)
from vkparallax.scene import METHODS, Scene

BASES = {
    0: Scene(height_scale=0.06),
    1: Scene(height_scale=0.08, max_samples=48),
    2: Scene(height_scale=0.03),
}


def make(**kw) -> Controls:
    return Controls(BASES.__getitem__, ["a", "b", "c"], ("pom", "cone"), **kw)


def test_no_input_is_the_base_scene():
    c = make()
    assert c.scene == BASES[0]
    assert c.scenes(320, 240) == [BASES[0].replace(width=320, height=240)]


def test_mode_keys_and_keypad():
    c = make()
    for k in "0123":
        assert c.key(k) == "changed" and c.scene.mode == int(k)
    c.key("KP_1")
    assert c.scene.mode == 1
    assert c.key("1", repeat=True) is None  # held keys repeat only for the arrows


def test_step_size_walks_one_over_n():
    c = make()
    assert c.scene.step_size is None and "auto" in c.step_label()
    c.key("RIGHT")  # from auto: the next n above max_samples (32)
    assert c.scene.step_size == 1 / 48 and c.step_label() == "step 1/48"
    c.key("LEFT")
    c.key("LEFT")
    assert c.scene.step_size == 1 / 24
    for _ in range(len(STEP_COUNTS) + 2):
        c.key("LEFT", repeat=True)
    assert c.scene.step_size == 1.0  # n = 1 at most
    for _ in range(len(STEP_COUNTS) + 2):
        c.key("RIGHT")
    assert c.scene.step_size == 1 / STEP_COUNTS[-1]


def test_height_goes_down_to_exactly_zero_and_back():
    c = make()
    c.key("UP")
    assert c.scene.height_scale == 0.07  # the same float as parsing "0.07"
    for _ in range(20):
        c.key("DOWN", repeat=True)
    assert c.scene.height_scale == 0.0
    c.key("UP", shift=True)
    assert c.scene.height_scale == pytest.approx(HEIGHT_STEP / 10)


def test_material_keys_keep_touched_fields_and_take_the_rest_from_the_new_base():
    c = make()
    c.key("2")
    assert c.key(MATERIAL_KEYS[1]) == "material"
    assert c.material == 1 and c.material_name == "b"
    assert c.scene.mode == 2  # touched: kept
    assert c.scene.height_scale == 0.08 and c.scene.max_samples == 48  # from material b
    c.key("UP")
    c.key("E")
    assert c.scene.height_scale == 0.09  # touched now: kept across materials
    assert c.key("T") is None  # only three sets here
    assert c.key("Q") == "material" and c.material == 0
    c.key("TAB", shift=True)
    assert c.material == 2


def test_toggles_method_grid_reset_and_actions():
    c = make()
    c.key("S")
    c.key("N")
    assert not c.scene.specular and c.scene.shading_normal == "surface"
    c.key("M")
    assert c.scene.method == "cone"
    c.key("M")
    assert c.scene.method == "pom"
    c.key("G")
    cells = c.scenes(401, 301)
    assert [s.mode for s in cells] == [0, 1, 2, 3]
    assert {(s.width, s.height) for s in cells} == {(200, 150)}
    assert not any(s.specular for s in cells)
    assert c.key("P") == "screenshot"
    assert c.key("H") == "help" and c.key("F1") == "help"
    assert c.key("ESCAPE") == "quit"
    c.key("W")
    assert c.key("R") == "material"
    assert c.scene == BASES[0] and not c.grid and c.material == 0


def test_starting_state_from_flags():
    c = make(material=2, grid=True)
    assert c.grid and c.scene == BASES[2]
    c.key("Q")
    c.key("R")
    assert c.grid and c.material == 2


def test_orbit_keeps_distance_and_target_zoom_changes_it():
    c = make()
    s0 = c.scene
    r0 = math.dist(s0.eye, s0.target)
    assert c.mouse_button("left", True, 100, 100) is None
    assert c.cursor(140, 90) == "changed"
    assert c.cursor(140, 90) is None  # no movement
    c.mouse_button("left", False, 140, 90)
    assert c.cursor(200, 200) is None  # not dragging
    assert c.scene.eye != s0.eye and c.scene.target == s0.target
    assert math.dist(c.scene.eye, s0.target) == pytest.approx(r0)
    assert c.scene.eye[1] > 0  # pitch is clamped above the quad
    for _ in range(200):
        c.mouse_button("left", True, 0, 0)
        c.cursor(0, -50)
    assert c.scene.eye[1] > 0
    c.scroll(3)
    assert math.dist(c.scene.eye, s0.target) == pytest.approx(r0 * 0.9**3)
    c.scroll(-1000)
    assert math.dist(c.scene.eye, s0.target) == pytest.approx(50.0)


def test_light_drag_right_button_or_shift():
    c = make()
    l0 = c.scene.light
    c.mouse_button("right", True, 10, 10)
    c.cursor(30, 10)
    assert c.scene.light != l0 and c.scene.eye == BASES[0].eye
    assert math.hypot(*c.scene.light) == pytest.approx(math.hypot(*l0))
    c.mouse_button("right", False, 30, 10)
    l1 = c.scene.light
    c.mouse_button("left", True, 0, 0, shift=True)
    c.cursor(0, 500)  # elevation clamps at the horizon, never below
    assert c.scene.light != l1 and c.scene.light[1] >= -1e-12
    assert c.scene.eye == BASES[0].eye


def test_title_names_mode_method_step_height_material_and_times():
    c = make()
    t = c.title(12.34, 20.0)
    for part in ("mode 3", "pom", "step auto", "height 0.060", "a", "GPU 12.3 ms", "20.0 ms"):
        assert part in t
    c.key("G")
    c.key("RIGHT")
    assert "grid" in c.title() and "1/48" in c.title()
    assert "GPU - ms" in c.title(None, 5.0)


def test_help_lists_every_key_of_the_issue():
    text = help_text()
    for k in ("0 1 2 3", "Left / Right", "Up / Down", "Q W E", "S", "N", "M", "G", "P", "R"):
        assert k in text
    assert "F1" in text and "Esc" in text and len(KEY_HELP) >= 15
    assert "pom" in METHODS


def test_v_asks_to_record_and_the_title_shows_rec():
    c = make()
    scene = c.scene
    assert c.key("V") == "record" and c.key("v") == "record"
    assert c.scene == scene  # recording changes nothing that is shown
    assert c.key("V", repeat=True) is None  # held down: one toggle, not many
    assert c.title(recording=True).startswith("vkparallax view | REC | mode 3")
    assert "REC" not in c.title()
    assert "V" in help_text() and "MP4" in help_text()


def test_a_cycles_what_is_shown_and_a_pass_leaves_the_grid():
    from vkparallax.passes import SHOWN

    c = make(shown="depth")
    assert c.shown == "depth" and "pass depth" in c.title()
    seen = [c.shown]
    for _ in SHOWN:
        assert c.key("A") == "changed"
        seen.append(c.shown)
    assert seen == ["depth", "ao", "occlusion", "image", "albedo", "normal", "depth"]
    assert c.key("A", shift=True) == "changed" and c.shown == "normal"
    assert c.key("G") == "changed" and c.grid and c.shown == "image"  # the grid: the image
    assert "pass" not in c.title()
    assert c.show("albedo") == "changed" and not c.grid  # a pass: one render's
    assert c.show("albedo") is None
    c.key("R")
    assert c.shown == "depth"  # reset: back to --pass
    with pytest.raises(ValueError):
        c.show("albedos")
    assert make(grid=True, shown="ao").grid is False  # (the CLI refuses the pair)
