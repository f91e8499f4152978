"""The serve protocol without a server: what parse() accepts and how it normalises it, that
its key names are view's, the frame packing, and the Controls pieces serve adds."""

from __future__ import annotations

import json

import pytest

from vkparallax.errors import SceneError
from vkparallax.present.controls import MATERIAL_KEYS, Controls
from vkparallax.scene import METHODS, Scene
from vkparallax.serve import protocol
from vkparallax.serve.protocol import KEYS, ProtocolError, parse


def test_parse_normalises_valid_messages():
    m = parse('{"type": "key", "key": "left", "shift": true, "seq": 7}')
    assert (m.type, m.seq, m["key"], m["shift"]) == ("key", 7, "LEFT", True)
    m = parse(json.dumps({"type": "set", "fields": {"eye": [0, 1, 2], "width": 640.0}}))
    assert m["fields"] == {"eye": (0.0, 1.0, 2.0), "width": 640}
    assert isinstance(m["fields"]["width"], int)
    m = parse('{"type": "set", "fields": {"step_size": null}}')
    assert m["fields"] == {"step_size": None}
    m = parse('{"type": "button", "button": "right", "pressed": false, "x": 3, "y": -4}')
    assert (m["x"], m["y"]) == (3.0, -4.0)
    assert parse('{"type": "download"}').fields == {}


@pytest.mark.parametrize(
    "text, words",
    [
        ("x" * (protocol.MAX_MESSAGE_BYTES + 1), "at most"),
        ('{"type": "key", "key": "1", "extra": 1}', "unknown field 'extra'"),
        ('{"type": "key"}', "needs 'key'"),
        ('{"key": "1"}', "unknown message type missing"),
        ('{"type": "set", "fields": {"height_scale": -0.1}}', "height_scale"),
        ('{"type": "set", "fields": {"fov": Infinity}}', "Infinity"),
        ('{"type": "scroll", "dy": 1000}', "between"),
        ('{"type": "key", "key": "ESCAPE"}', "unknown key"),
        ('{"type": "material", "name": 3}', "material name"),
        ("[1, 2]", "JSON object"),
    ],
)
def test_parse_refuses_with_a_sentence(text, words):
    with pytest.raises(ProtocolError, match=None) as e:
        parse(text)
    assert words in str(e.value)


def test_parse_refuses_bytes():
    with pytest.raises(ProtocolError, match="binary"):
        parse(b'{"type": "reset"}')


def test_every_key_name_means_something_to_view_controls():
    bases = {i: Scene(height_scale=0.05) for i in range(8)}
    for name in sorted(KEYS):
        start = 1 if name == MATERIAL_KEYS[0] else 0  # a material key picks another one
        c = Controls(bases.__getitem__, [str(i) for i in range(8)], METHODS, material=start)
        assert c.key(name) is not None, name
    assert "ESCAPE" not in KEYS and set(MATERIAL_KEYS) <= KEYS


def test_check_pixels_and_frame_packing():
    protocol.check_pixels(2048, 2048)
    with pytest.raises(ProtocolError, match="pixels"):
        protocol.check_pixels(2049, 2048)
    header = {"kind": "frame", "frame": 3, "state": {"scene": {"eye": [0, 1, 2]}}}
    data = protocol.pack_frame(header, b"\x89PNG...")
    assert protocol.unpack_frame(data) == (header, b"\x89PNG...")


def test_controls_set_and_choose_change_nothing_on_a_bad_value():
    bases = {0: Scene(height_scale=0.06, max_samples=48), 1: Scene(height_scale=0.02)}
    c = Controls(bases.__getitem__, ["a", "b"], METHODS)
    assert c.set(min_samples=40) == "changed" and c.scene.min_samples == 40
    with pytest.raises(SceneError):
        c.set(min_samples=100)  # over max_samples 48
    assert c.scene.min_samples == 40 and c.overrides == {"min_samples": 40}
    with pytest.raises(SceneError):
        c.choose(1)  # material b's max_samples (32) is below the touched min_samples
    assert (c.material, c.scene.height_scale, c.base) == (0, 0.06, bases[0])
    assert c.set(min_samples=8) == "changed" and c.choose(1) == "material"
    assert c.scene == bases[1].replace(min_samples=8)
    assert c.choose(5) is None and c.choose(-1) is None
