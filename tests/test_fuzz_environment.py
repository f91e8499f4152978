"""Fuzzing the environment readers and the cache entries (issue 29; docs/hardening.md round
4): random bytes, generated .hdr headers and mutated valid files (.hdr flat and run-length,
LF and CRLF; .exr of several compressions, scanline and tiled, RGB / RGBA / Y, half and
float) either read as a valid image -- (H, 2H, 3) float32, finite, >= 0 -- or give one
VkParallaxError line, never another exception, never a numpy warning, and never allocate
more than the memory limit the test sets; any bytes as a cache entry decode to a finite entry
or are refused (cache.Bad), and an environment whose entry is any bytes still gives a finite
stack."""

from __future__ import annotations

import os
import sys
import tempfile
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from envfiles import hdr_bytes, rgbe, sky, write_exr
from fuzzprofile import fuzz_settings
from hypothesis import given
from hypothesis import strategies as st

from vkparallax.environment import cache, environment_stack, load, rgb9e5
from vkparallax.environment.irradiance import N_TERMS
from vkparallax.errors import VkParallaxError

LIMIT_MB = "400"
"""The memory limit while fuzzing: a header may declare anything, the readers must refuse
what does not fit before they allocate it."""


@contextmanager
def _bounded():
    """The memory limit set, numpy warnings turned into errors (none may leak)."""
    old = os.environ.get("VKPARALLAX_MEMORY_LIMIT_MB")
    os.environ["VKPARALLAX_MEMORY_LIMIT_MB"] = LIMIT_MB
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            yield
    finally:
        if old is None:
            del os.environ["VKPARALLAX_MEMORY_LIMIT_MB"]
        else:
            os.environ["VKPARALLAX_MEMORY_LIMIT_MB"] = old


def _seeds(root: Path) -> dict[str, bytes]:
    """Valid files to mutate, by name."""
    q = rgbe(sky(8).astype(np.float64))
    out = {
        "flat.hdr": hdr_bytes(q, rle=False),
        "rle.hdr": hdr_bytes(q, rle=True),
        "crlf.hdr": hdr_bytes(q, rle=True, crlf=True),
    }
    img = sky(8)
    for name, kw, pix in [
        ("zip.exr", {"compression": "ZIP"}, img.astype(np.float16)),
        ("piz.exr", {"compression": "PIZ"}, img),
        ("dwab.exr", {"compression": "DWAB", "tiled": True}, img.astype(np.float16)),
        ("rle.exr", {"compression": "RLE", "channels": "Y"}, img[..., :1].astype(np.float16)),
        (
            "b44.exr",
            {"compression": "B44", "channels": "RGBA"},
            np.concatenate([img, img[..., :1]], -1).astype(np.float16),
        ),
    ]:
        out[name] = write_exr(root / name, pix, **kw).read_bytes()
    return out


@pytest.fixture(scope="module")
def files():
    with tempfile.TemporaryDirectory(prefix="vkparallax-fuzz-env-") as d:
        root = Path(d)
        yield root, _seeds(root)


@contextmanager
def _printed(out: list[str]):
    """What is written on file descriptors 1 and 2 meanwhile (a library printing there)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile("w+") as sink:
        for fd in (1, 2):
            os.dup2(sink.fileno(), fd)
        try:
            yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            for fd, old in zip((1, 2), saved, strict=True):
                os.dup2(old, fd)
                os.close(old)
            sink.seek(0)
            out.append(sink.read())


def _read(path: Path) -> None:
    printed: list[str] = []
    with _bounded(), _printed(printed):
        try:
            img = load.read_environment_file(path)
        except VkParallaxError as e:
            img, msg = None, str(e)
            assert msg and "\n" not in msg and "internal error" not in msg, msg
    lines = printed[0].splitlines()
    assert lines == [] or (len(lines) == 1 and lines[0].startswith("vkparallax: warning: ")), lines
    if img is None:
        return
    h, w, c = img.shape
    assert c == 3 and w == 2 * h and h >= 1 and img.dtype == np.float32
    assert np.isfinite(img).all() and img.min() >= 0


_edits = st.lists(st.tuples(st.integers(0, 1 << 20), st.integers(0, 255)), max_size=8)


def _mutate(data: bytes, edits: list, cut: int | None, insert: bytes) -> bytes:
    b = bytearray(data)
    for pos, value in edits:
        b[pos % len(b)] = value
    if insert:
        at = (edits[0][0] if edits else 0) % (len(b) + 1)
        b[at:at] = insert
    if cut is not None:
        del b[cut % (len(b) + 1) :]
    return bytes(b)


@given(
    st.sampled_from(["flat.hdr", "rle.hdr", "crlf.hdr", "zip.exr", "piz.exr", "dwab.exr"])
    | st.sampled_from(["rle.exr", "b44.exr"]),
    _edits,
    st.none() | st.integers(0, 1 << 16),
    st.binary(max_size=16),
)
@fuzz_settings(150)
def test_mutated_environment_files_read_or_are_one_error(files, name, edits, cut, insert):
    root, seeds = files
    path = root / f"m{Path(name).suffix}"
    path.write_bytes(_mutate(seeds[name], edits, cut, insert))
    _read(path)


_side = st.integers(0, 40) | st.integers(0, 10**12)


@given(
    _side,
    _side,
    st.sampled_from(["32-bit_rle_rgbe", "32-bit_rle_xyze", "", "junk"]),
    st.sampled_from(["\n", "\r\n"]),
    st.sampled_from(["#?RADIANCE", "#?RGBE", "#?", ""]),
    st.binary(max_size=600),
)
@fuzz_settings(100)
def test_generated_hdr_headers_and_bodies_read_or_are_one_error(files, h, w, fmt, nl, magic, body):
    root, _ = files
    text = f"{magic}{nl}" + (f"FORMAT={fmt}{nl}" if fmt else "") + f"{nl}-Y {h} +X {w}{nl}"
    path = root / "g.hdr"
    path.write_bytes(text.encode() + body)
    _read(path)


@given(st.binary(max_size=300), st.sampled_from([".hdr", ".exr"]))
@fuzz_settings(60, 0.5)
def test_any_bytes_as_an_environment_are_one_error(files, data, suffix):
    root, _ = files
    path = root / f"b{suffix}"
    path.write_bytes(data)
    _read(path)


def _fake_prefilter(img: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    texels = np.ones(cache.TEXELS, np.float32)
    texels[..., :3] = rgb9e5.round_trip(np.full(3, img.mean()))
    return texels, np.full((N_TERMS, 3), float(img.mean()))


@pytest.fixture(scope="module")
def good_entry():
    texels, irr = _fake_prefilter(np.ones((4, 8, 3)))
    return cache.encode(cache.Entry(texels, irr, 3, -0.5))


@given(
    st.binary(max_size=64) | st.just(b""),
    _edits,
    st.none() | st.integers(0, cache.SIZE + 8),
    st.binary(max_size=8),
    st.booleans(),
)
@fuzz_settings(80)
def test_any_cache_entry_decodes_finite_or_is_refused(good_entry, raw, edits, cut, insert, mut):
    data = _mutate(good_entry, edits, cut, insert) if mut else raw
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        try:
            e = cache.decode(data)
        except cache.Bad as bad:
            assert str(bad) and "\n" not in str(bad)
            return
    assert e.texels.shape == cache.TEXELS and np.isfinite(e.texels).all()
    assert np.isfinite(e.irradiance).all() and e.negatives >= 0


@given(_edits, st.none() | st.integers(0, cache.SIZE + 8), st.binary(max_size=8))
@fuzz_settings(30, 0.2)
def test_an_environment_with_any_cache_entry_gives_a_finite_stack(good_entry, edits, cut, insert):
    with tempfile.TemporaryDirectory(prefix="vkparallax-fuzz-cache-") as d:
        old = dict(os.environ), load.prefilter, dict(load._MEMORY)
        os.environ["VKPARALLAX_CACHE"] = d
        load.prefilter = _fake_prefilter
        load._MEMORY.clear()
        try:
            file = cache.entry_path(load._key("uniform"))
            file.parent.mkdir(parents=True)
            file.write_bytes(_mutate(good_entry, edits, cut, insert))
            stack = environment_stack("uniform")
            assert np.isfinite(stack.texels).all() and np.isfinite(stack.irradiance).all()
            assert len(file.read_bytes()) == cache.SIZE  # a bad entry was rebuilt
        finally:
            os.environ.clear()
            os.environ.update(old[0])
            load.prefilter = old[1]
            load._MEMORY.clear()
            load._MEMORY.update(old[2])
