"""Fuzzing material manifests: arbitrary TOML (the documented keys with values of any TOML
type, unknown keys, [defaults] tables of any content) and arbitrary bytes, beside real image
files. Loading one gives a Material or one InputError/UsageError line, never another
exception, and a Material it gives has valid defaults (a Scene resolves from them)."""

from __future__ import annotations

import datetime
import math
import string
import tempfile
from pathlib import Path

import numpy as np
import pytest
from fuzzprofile import fuzz_settings
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image

from vkparallax.errors import VkParallaxError
from vkparallax.scene import DEFAULTS, resolve
from vkparallax.textures.sets import material_from_manifest

FILES = ["c.png", "n.png", "h.png", "h16.png", "missing.png", "../outside.png", "", "/dev/null"]


@pytest.fixture(scope="module")
def folder():
    with tempfile.TemporaryDirectory(prefix="vkparallax-fuzz-") as d:
        root = Path(d)
        sub = root / "sub"
        sub.mkdir()
        rng = np.random.default_rng(5)
        Image.fromarray(rng.integers(0, 255, (8, 8, 3), dtype=np.uint8)).save(sub / "c.png")
        Image.fromarray(rng.integers(0, 255, (8, 8, 4), dtype=np.uint8)).save(sub / "n.png")
        Image.fromarray(rng.integers(0, 255, (4, 8), dtype=np.uint8)).save(sub / "h.png")
        h16 = rng.integers(0, 65535, (8, 4), dtype=np.uint16)
        Image.fromarray(h16).save(sub / "h16.png")
        Image.fromarray(rng.integers(0, 255, (2, 2), dtype=np.uint8)).save(root / "outside.png")
        yield root / "sub"


def _toml_key(k: str) -> str:
    return k if k and all(c.isascii() and (c.isalnum() or c in "_-") for c in k) else _toml_str(k)


def _toml_str(s: str) -> str:
    out = []
    for ch in s:
        if ch in '"\\' or ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, datetime.date | datetime.datetime):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def toml_text(doc: dict) -> str:
    """A TOML document of `doc` (tables as inline tables, one key a line)."""
    return "".join(f"{_toml_key(k)} = {_toml_value(v)}\n" for k, v in doc.items())


_scalar = st.one_of(
    st.booleans(),
    st.integers(-(2**63), 2**63 - 1),
    st.floats(),
    st.text(max_size=16),
    st.sampled_from(FILES),
    st.dates(),
    st.sampled_from(["directx", "opengl", "pom", "soft", "blinn"]),
)
_value = st.recursive(
    _scalar,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=3)
    ),
    max_leaves=8,
)
_plausible = st.one_of(
    st.floats(0, 100),
    st.integers(0, 100),
    st.sampled_from(["pom", "steep", "soft", "hard", "blinn", "phong", "surface", "angle"]),
    st.sampled_from(["sky", "none", "sky.hdr", "../sky.exr", "/no/such.exr"]),  # environment
    st.lists(st.floats(-5, 5), min_size=3, max_size=3),
)
_defaults = st.dictionaries(
    st.one_of(st.sampled_from(sorted(DEFAULTS)), st.text(max_size=8)),
    st.one_of(_plausible, _value),
    max_size=5,
)
_file = st.one_of(st.sampled_from(FILES[:4]), st.sampled_from(FILES), _value)
documents = st.fixed_dictionaries(
    {},
    optional={
        "color": _file,
        "normal": _file,
        "height": _file,
        "name": st.one_of(st.text(max_size=20), _value),
        "description": st.one_of(st.text(max_size=20), _value),
        "normal_convention": st.one_of(st.sampled_from(["directx", "opengl"]), _value),
        "invert_height": st.one_of(st.booleans(), _value),
        "defaults": st.one_of(_defaults, _value),
        # the --shading pbr maps (issue 28.2): files, a channel order, colour spaces
        "roughness": _file,
        "gloss": _file,
        "metallic": _file,
        "ao": _file,
        "orm": _file,
        "orm_channels": st.one_of(st.sampled_from(["orm", "xrm", "rxm", "oo", "abc"]), _value),
        "opacity": _file,
        "spaces": st.one_of(
            st.dictionaries(
                st.sampled_from(["color", "normal", "height", "roughness", "orm", "bogus"]),
                st.one_of(st.sampled_from(["srgb", "linear"]), _value),
                max_size=3,
            ),
            _value,
        ),
    },
)


def _load(path: Path) -> None:
    try:
        m = material_from_manifest(path)
    except VkParallaxError as e:
        msg = str(e)
        assert msg and "\n" not in msg and "internal error" not in msg, msg
        return
    resolve({}, m)  # its defaults make a valid scene
    assert all(max(wh) >= 1 for wh in m.map_sizes().values())
    try:
        m.orm_texture()  # its roughness/metal/AO maps decode (deferred until asked for)
    except VkParallaxError as e:
        assert "\n" not in str(e) and "internal error" not in str(e), str(e)


@given(documents)
@fuzz_settings(120)
def test_any_toml_manifest_loads_or_is_one_error(folder, doc):
    path = folder / "material.toml"
    path.write_text(toml_text(doc), encoding="utf-8")
    _load(path)


@given(st.one_of(st.binary(max_size=200), st.text(string.printable, max_size=200)))
@fuzz_settings(60, 0.5)
def test_any_bytes_as_a_manifest_are_one_error(folder, data):
    for name in ("m.toml", "m.json"):
        path = folder / name
        path.write_bytes(data if isinstance(data, bytes) else data.encode())
        _load(path)
