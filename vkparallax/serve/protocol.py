"""The WebSocket protocol of `vkparallax serve`: what a client may send, checked before
anything happens, and how the server's frames are packed.

Every client message is one JSON object with a `type` and only the fields that type has
(`seq`, an optional client counter echoed back with the frame that shows it, is allowed in
all). Anything else -- text that is not JSON, NaN/Infinity, a field the type does not have, a
value of the wrong type or out of range, a size over MAX_PIXELS, a key `view` does not
know, a material that is not on the list -- is a `ProtocolError`: the session answers with an
error message and changes nothing. Scene values are checked by the Scene's own rules
(`scene.check_field`), the same that check the command line.

    {"type": "key", "key": "LEFT", "shift": false, "repeat": false}
    {"type": "button", "button": "left", "pressed": true, "x": 120, "y": 80, "shift": false}
    {"type": "cursor", "x": 130, "y": 82}
    {"type": "scroll", "dy": 1}
    {"type": "set", "fields": {"mode": 1, "height_scale": 0.04, "width": 640, "height": 480}}
    {"type": "material", "name": "cobbles"}
    {"type": "grid", "on": true}
    {"type": "pass", "name": "normal"}
    {"type": "reset"}
    {"type": "download"}
    {"type": "download", "passes": "all"}

Frames go out as one binary message: a 4-byte big-endian length, that many bytes of JSON
header (kind, format, timings, the scene state it shows), then the encoded image."""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import NoReturn, cast

from ..errors import SceneError, UsageError
from ..passes import PASSES, SHOWN, parse_passes, parse_shown
from ..present.controls import MATERIAL_KEYS
from ..scene import FIELD_NAMES, Scene, check_field

MAX_MESSAGE_BYTES = 8192
"""Longest client message the server reads (a `set` of every scene field is under 2 KB);
longer ones get an error and are not parsed."""
HARD_MESSAGE_BYTES = 1 << 20
"""Longer messages than this make aiohttp close the connection (1009) before buffering more."""
MAX_PIXELS = 2048 * 2048
"""Largest frame a client may ask for (width * height; a grid's four cells together). Why:
memory. A frame of 4 Mpx is 16 MiB of RGBA in each of the storage image, the readback buffer,
the session's last frame and its encoder input, and the renderer keeps a few sizes: four
clients at the cap stay within about half a GiB."""
COORD_MAX = 1e6
"""Pointer coordinates beyond this many pixels are refused (no real pointer gets there)."""
SCROLL_MAX = 100.0
"""Scroll notches per message, at most (a wheel gives about one per event)."""
SEQ_MAX = 2**53 - 1

KEYS = frozenset(
    [
        *"0123",
        *(f"KP_{d}" for d in "0123"),
        "LEFT",
        "RIGHT",
        "UP",
        "DOWN",
        *MATERIAL_KEYS,
        "TAB",
        "S",
        "N",
        "M",
        "J",
        "G",
        "R",
        "P",
        "H",
        "F1",
        *"LKZXCDBF",  # --shading pbr: shading, environment, exposure, roughness, metallic
        "A",  # what is shown: the image or a render pass
    ]
)
"""The key names a client may send: those of `view` (present/controls.py), minus Esc (a page
cannot quit the server)."""


class ProtocolError(ValueError):
    """A client message that is refused; the text goes back to that client as is."""


@dataclass(frozen=True)
class Message:
    """A checked client message: `type` and its fields (normalised), `seq` if given."""

    type: str
    seq: int | None = None
    fields: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> object:
        return self.fields[name]

    # The typed fields: `parse` checked each by its rule (MESSAGES), so the casts hold.
    def text(self, name: str) -> str:
        return cast(str, self.fields[name])

    def number(self, name: str) -> float:
        return cast(float, self.fields[name])

    def flag(self, name: str) -> bool:
        return cast(bool, self.fields[name])


def _bool(v: object) -> bool:
    if not isinstance(v, bool):
        raise ProtocolError("expected true or false")
    return v


def _number(limit: float) -> Callable[[object], float]:
    def check(v: object) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ProtocolError("expected a finite number")
        if abs(v) > limit:  # (before isfinite: a huge int overflows a float)
            raise ProtocolError(f"expected a number between -{limit:g} and {limit:g}")
        if not math.isfinite(v):
            raise ProtocolError("expected a finite number")
        return float(v)

    return check


def _key(v: object) -> str:
    if not isinstance(v, str) or v.upper() not in KEYS:
        shown = v if isinstance(v, str) and len(v) <= 16 else type(v).__name__
        raise ProtocolError(f"unknown key {shown!r}: expected one of {', '.join(sorted(KEYS))}")
    return v.upper()


def _button(v: object) -> str:
    if v not in ("left", "right"):
        raise ProtocolError('expected "left" or "right"')
    return str(v)


def _name(v: object) -> str:
    if not isinstance(v, str) or not 0 < len(v) <= 200:
        raise ProtocolError("expected a material name")
    return v


def _shown(v: object) -> str:
    """A pass to show: `image` or one of vkparallax.passes.PASSES."""
    if not isinstance(v, str):
        raise ProtocolError(f"expected one of {', '.join(SHOWN)}")
    return shown_name(v)


def shown_name(text: str) -> str:
    """parse_shown's check for the server: ProtocolError (one sentence) for another name
    (also the `pass` parameter of the page's and the WebSocket's URL: HTTP 400)."""
    try:
        return parse_shown(text)
    except UsageError:
        raise ProtocolError(
            f"unknown pass {text[:40]!r}: expected one of {', '.join(SHOWN)}"
        ) from None


def _passes(v: object) -> tuple[str, ...]:
    """Passes to download: a comma list of PASSES or `all`, as `render --passes`."""
    if not isinstance(v, str) or len(v) > 200:
        raise ProtocolError(f"expected a comma list of {', '.join(PASSES)} or all")
    try:
        return parse_passes(v)
    except UsageError as e:
        raise ProtocolError(str(e).replace("--passes", "passes", 1)) from None


def _scene_fields(v: object) -> dict:
    """Scene field -> normalised value, each by the Scene's own rule; the session then
    checks the whole scene (min <= max samples, eye != target) and the pixel cap."""
    if not isinstance(v, dict) or not v:
        raise ProtocolError('expected an object of scene fields, e.g. {"mode": 1}')
    out = {}
    for name, value in v.items():
        if name not in FIELD_NAMES:
            raise ProtocolError(
                f"unknown scene field {str(name)[:40]!r}: expected one of "
                + ", ".join(sorted(FIELD_NAMES))
            )
        try:
            out[name] = check_field(name, value)
        except SceneError as e:
            raise ProtocolError(str(e)) from None
    return out


_REQUIRED, _OPTIONAL = True, False
SCHEMA: dict[str, dict[str, tuple[Callable[[object], object], bool]]] = {
    "key": {"key": (_key, _REQUIRED), "shift": (_bool, _OPTIONAL), "repeat": (_bool, _OPTIONAL)},
    "button": {
        "button": (_button, _REQUIRED),
        "pressed": (_bool, _REQUIRED),
        "x": (_number(COORD_MAX), _REQUIRED),
        "y": (_number(COORD_MAX), _REQUIRED),
        "shift": (_bool, _OPTIONAL),
    },
    "cursor": {"x": (_number(COORD_MAX), _REQUIRED), "y": (_number(COORD_MAX), _REQUIRED)},
    "scroll": {"dy": (_number(SCROLL_MAX), _REQUIRED)},
    "set": {"fields": (_scene_fields, _REQUIRED)},
    "material": {"name": (_name, _REQUIRED)},
    "grid": {"on": (_bool, _REQUIRED)},
    "pass": {"name": (_shown, _REQUIRED)},
    "reset": {},
    "download": {"passes": (_passes, _OPTIONAL)},
}
"""type -> field -> (check, required)."""


def _no_constants(name: str) -> NoReturn:
    raise ProtocolError(f"{name} is not a number this server accepts")


def parse(text: str | bytes) -> Message:
    """Check one client message; ProtocolError (a sentence for the client) if it is refused."""
    if isinstance(text, bytes | bytearray):
        raise ProtocolError("binary messages are not accepted: send JSON text")
    if len(text) > MAX_MESSAGE_BYTES or len(text.encode("utf-8", "replace")) > MAX_MESSAGE_BYTES:
        raise ProtocolError(
            f"message of {len(text.encode('utf-8', 'replace'))} bytes refused: at most "
            f"{MAX_MESSAGE_BYTES}"
        )
    try:
        data = json.loads(text, parse_constant=_no_constants)
    except ProtocolError:
        raise
    except (ValueError, RecursionError) as e:  # JSONDecodeError, too deep, too many digits
        raise ProtocolError(f"not JSON: {str(e)[:120]}") from None
    if not isinstance(data, dict):
        raise ProtocolError('expected a JSON object such as {"type": "key", "key": "1"}')
    kind = data.get("type")
    if not isinstance(kind, str) or kind not in SCHEMA:
        shown = repr(kind[:40]) if isinstance(kind, str) else "missing" if kind is None else "?"
        raise ProtocolError(
            f"unknown message type {shown}: expected one of " + ", ".join(sorted(SCHEMA))
        )
    schema = SCHEMA[kind]
    for name in data:
        if name not in schema and name not in ("type", "seq"):
            allowed = ", ".join([*schema, "seq"])
            raise ProtocolError(
                f"unknown field {str(name)[:40]!r} in a {kind} message: expected {allowed}"
            )
    seq = data.get("seq")
    if seq is not None and (
        isinstance(seq, bool) or not isinstance(seq, int) or not 0 <= seq <= SEQ_MAX
    ):
        raise ProtocolError(f"bad seq in a {kind} message: expected an integer 0..2^53-1")
    fields = {}
    for name, (check, required) in schema.items():
        if name not in data:
            if required:
                raise ProtocolError(f"a {kind} message needs {name!r}")
            continue
        try:
            fields[name] = check(data[name])
        except ProtocolError as e:
            raise ProtocolError(f"bad {name} in a {kind} message: {e}") from None
    return Message(kind, seq, fields)


def check_pixels(width: int, height: int) -> None:
    """ProtocolError for a frame over MAX_PIXELS (a grid counts its four cells)."""
    if width * height > MAX_PIXELS:
        raise ProtocolError(
            f"size {width}x{height} refused: at most {MAX_PIXELS} pixels per frame "
            "(e.g. 2048x2048, 2560x1600) -- each frame is held several times in memory"
        )


def frame_cost(scenes: Iterable[Scene]) -> int:
    """Sample-pixels of one frame (what `serve --frame-budget` caps; the time budget is
    `costs.CostModel`'s) (a grid: its four cells together): width x height x the
    march's samples a pixel (the fixed step's count, else max_samples) plus its refine steps,
    doubled when shadows march a second ray toward the light."""
    total = 0
    for s in scenes:
        n = math.ceil(1 / s.step_size - 1e-9) if s.step_size else s.max_samples
        per_pixel = (n + s.refine_steps) * (2 if s.shadows != "off" else 1)
        total += s.width * s.height * per_pixel
    return total


def check_budget(scenes: Iterable[Scene], budget: int) -> None:
    """ProtocolError for a frame of more than `budget` sample-pixels (`frame_cost`)."""
    cost = frame_cost(scenes)
    if cost > budget:
        raise ProtocolError(
            f"frame refused: it costs {cost:,} sample-pixels (width x height x samples, x2 "
            f"with shadows), over this server's cap of {budget:,} per frame; lower the "
            "size, the samples or turn shadows off (serve --frame-budget sets the cap)"
        )


# -- server -> client ------------------------------------------------------------------------
def pack_frame(header: dict, payload: bytes) -> bytes:
    """One binary message: 4-byte big-endian header length, JSON header, image bytes."""
    head = json.dumps(header, separators=(",", ":"), allow_nan=False).encode()
    return struct.pack(">I", len(head)) + head + payload


def unpack_frame(data: bytes) -> tuple[dict, bytes]:
    """The inverse of pack_frame (for tests and tools)."""
    (n,) = struct.unpack(">I", data[:4])
    return json.loads(data[4 : 4 + n]), data[4 + n :]


def error(message: str, *, seq: int | None = None, fatal: bool = False) -> dict:
    """An error message for one client (fatal: the server closes the connection after it)."""
    out: dict = {"type": "error", "message": message}
    if seq is not None:
        out["seq"] = seq
    if fatal:
        out["fatal"] = True
    return out
