"""Fuzzing the serve protocol over a real WebSocket to a real server: arbitrary JSON messages
(every message type with fields of any JSON value, unknown types and fields, non-objects,
text that is not JSON, bytes that are not UTF-8). Each one is answered with at most one
error (carrying its seq) or frames, the connection stays open, and a valid message sent
after it is answered with a frame showing it."""

from __future__ import annotations

import json

import pytest
from fuzzprofile import fuzz_settings
from hypothesis import given
from hypothesis import strategies as st
from serveclient import Client, parts, run

from vkparallax.scene import DEFAULTS, METHODS
from vkparallax.serve import BackgroundServer
from vkparallax.serve.protocol import KEYS

TYPES = ["key", "button", "cursor", "scroll", "set", "material", "grid", "reset", "download"]
FIELDS = ["key", "shift", "repeat", "button", "pressed", "x", "y", "dy", "fields", "name", "on"]

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**64), 2**64)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=20)
    | st.sampled_from([*KEYS, "left", "right", "middle", "bricks", "cobbles", *METHODS]),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=10,
)
plausible = {  # values near what a page sends, so that many messages are valid
    "key": st.sampled_from(sorted(KEYS)),
    "button": st.sampled_from(["left", "right"]),
    "x": st.floats(-10, 500),
    "y": st.floats(-10, 500),
    "dy": st.floats(-5, 5),
    "fields": st.dictionaries(
        st.sampled_from(sorted(DEFAULTS)),
        st.one_of(st.integers(0, 300), st.floats(0, 3), st.sampled_from(METHODS), json_values),
        max_size=4,
    ),
}
messages = st.one_of(
    st.builds(
        lambda t, f, seq: {"type": t, **f, **({} if seq is None else {"seq": seq})},
        st.one_of(st.sampled_from(TYPES), st.text(max_size=8), json_values),
        st.dictionaries(
            st.sampled_from(FIELDS),
            st.deferred(lambda: json_values),
            max_size=5,
        ).flatmap(
            lambda d: st.fixed_dictionaries(
                {k: st.one_of(plausible.get(k, json_values), st.just(v)) for k, v in d.items()}
            )
        ),
        st.one_of(st.none(), st.integers(-5, 2**60), json_values),
    ),
    json_values,
)
raw = st.one_of(st.text(max_size=200), st.binary(max_size=200))

# Each accepted frame costs little: a small size, and a budget that refuses large frames.
FLAGS = ("--size", "64x48", "--max-clients", "2", "--frame-budget", "2000000", "--settle-ms", "0")


@pytest.fixture(scope="module")
def server():
    options, catalog = parts(*FLAGS)
    with BackgroundServer(options, catalog) as bg:
        yield bg


_probe = iter(range(10**9))


async def _exchange(url: str, payload: str | bytes) -> None:
    async with Client(url) as c:
        await c.until(lambda it: it[0] == "frame")
        c.seq = 1000  # the fuzzed message's own seq, if any, is below this
        await c.send_raw(payload)
        # then a message that changes the scene for sure: a height scale not used before
        hs = round(0.001 + (next(_probe) % 997) * 1e-4, 4)
        seq = await c.send(type="set", fields={"height_scale": hs})
        got = await c.until(lambda it: it[0] == "frame" and it[1]["input"] == seq, timeout=60)
        assert got[1]["state"]["scene"]["height_scale"] == hs
        errors = [e for e in c.errors if e.get("seq") == seq]
        assert not errors, errors
        assert len(c.errors) <= 1, c.errors  # the fuzzed message: one error at most
        for e in c.errors:
            assert "\n" not in e["message"] and not e.get("fatal"), e


@given(messages)
@fuzz_settings(40, 0.1)
def test_any_json_message_is_answered_and_the_session_goes_on(server, msg):
    run(_exchange(server.url, json.dumps(msg)))
    assert server.call(lambda: server.server.renderloop.waiting()) <= 2


@given(raw)
@fuzz_settings(15, 0.05)
def test_any_text_or_bytes_are_answered_and_the_session_goes_on(server, data):
    run(_exchange(server.url, data))
