"""Environment files as they ship (issue 28.1, 29.5; docs/pbr.md "Environment files"): EXR
in every compression OpenEXR writes, scanline and tiled, RGB / RGBA / Y, half and float;
negative values clamped (a warning only past rounding noise); NaN/Inf an error naming the
count; every reader's declared size checked against the memory budget from its header,
before decoding and reading only what the header says; .hdr CRLF headers, RLE widths."""

from __future__ import annotations

import os
import re
import struct
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from envfiles import COMPRESSIONS, LOSSLESS, hdr_bytes, hdr_header, rgbe, sky, write_exr

from vkparallax.cli import main
from vkparallax.environment import environment_stack, load
from vkparallax.environment.load import read_environment_file, read_exr, read_hdr
from vkparallax.errors import UsageError

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("VKPARALLAX_MEMORY_LIMIT_MB", raising=False)
    monkeypatch.setattr(load, "_MEMORY", {})
    monkeypatch.setattr(load, "_WARNED", set(), raising=False)


def _render(env: Path, *extra: str) -> None:
    """Render a pbr frame under `env` (exit 0, the image written)."""
    out = env.with_suffix(".png")
    argv = ["render", "--shading", "pbr", "--size", "24x16", "-o", str(out), *extra]
    assert main([*argv, "--environment", str(env)]) == 0
    assert out.exists()


def _err(capsys) -> list[str]:
    return [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]


def _warnings(lines: list[str]) -> list[str]:
    return [ln for ln in lines if "warning" in ln]


@pytest.mark.parametrize("tiled", [False, True])
@pytest.mark.parametrize("compression", COMPRESSIONS)
def test_exr_in_every_compression_scanline_and_tiled(tmp_path, compression, tiled):
    src = sky(32).astype(np.float16)
    f = write_exr(tmp_path / "e.exr", src, compression=compression, tiled=tiled)
    got = read_environment_file(f)
    assert got.shape == (32, 64, 3) and got.dtype == np.float32
    if compression in LOSSLESS:
        np.testing.assert_array_equal(got, src.astype(np.float32))
    else:  # lossy: close to the source, negatives (if any) clamped
        assert got.min() >= 0
        assert np.abs(got - src).mean() < 0.02 * src.mean()


def test_rgba_float_and_y_only_half_render(tmp_path, capsys):
    rgba = np.concatenate([sky(16), np.full((16, 32, 1), 0.5, np.float32)], -1)
    a = write_exr(tmp_path / "rgba.exr", rgba, channels="RGBA", compression="PIZ")
    np.testing.assert_array_equal(read_environment_file(a), rgba[..., :3])
    grey = sky(16)[..., 1:2].astype(np.float16)
    y = write_exr(tmp_path / "y.exr", grey, channels="Y", compression="DWAB", tiled=True)
    got = read_environment_file(y)
    assert np.array_equal(got[..., 0], got[..., 1]) and np.array_equal(got[..., 0], got[..., 2])
    for f in (a, y):
        _render(f)
        assert _err(capsys) == [f"wrote {f.with_suffix('.png')}"]


def _dwab_with(tmp_path, name: str, where: tuple, value: float) -> Path:
    img = sky(32).astype(np.float16)
    img[where] = value
    return write_exr(tmp_path / name, img, compression="DWAB")


def test_a_lossy_exr_with_a_few_tiny_negatives_renders_without_a_word(tmp_path, capsys):
    # as Blender's studio.exr (3 pixels, the lowest -3e-6): DWAB's ringing around a bright
    # pixel in a black block leaves a few values of a few 1e-6 below 0 in a half file
    img = sky(32).astype(np.float16)
    img[24:32, 0:8] = 0
    img[27, 4] = 40.0
    f = write_exr(tmp_path / "studio.exr", img, compression="DWAB")
    raw = read_exr(f)
    assert -1e-5 < raw.min() < 0  # the file does hold negatives, tiny ones
    _render(f)
    assert _err(capsys) == [f"wrote {f.with_suffix('.png')}"]
    assert read_environment_file(f).min() == 0.0


def test_a_negative_lobe_is_clamped_with_one_warning_naming_count_and_lowest(tmp_path, capsys):
    f = _dwab_with(tmp_path, "lobe.exr", (slice(20, 24), slice(10, 20)), -0.25)
    raw = read_exr(f)
    count, lowest = int((raw < 0).sum()), float(raw.min())
    assert count >= 40 and lowest < -0.2
    _render(f)
    warn = _warnings(_err(capsys))
    assert len(warn) == 1, warn
    assert f"{count} negative values clamped to 0" in warn[0] and f"{lowest:.3g}" in warn[0]
    # a second process reads the stack from the cache, and still says so; -q silences it
    load._MEMORY.clear()
    load._WARNED.clear()
    _render(f)
    assert len(_warnings(_err(capsys))) == 1
    load._MEMORY.clear()
    load._WARNED.clear()
    _render(f, "-q")
    assert _err(capsys) == []


@pytest.mark.parametrize("kind", ["half", "float"])
def test_nan_and_inf_are_an_error_naming_the_count(tmp_path, capsys, kind):
    img = sky(16).astype(np.float16 if kind == "half" else np.float32)
    img[2, 3, 0], img[5, 6, 1], img[7, 7, 2] = np.nan, np.inf, -np.inf
    f = write_exr(tmp_path / "nan.exr", img, compression="ZIP")
    out = tmp_path / "x.png"
    argv = ["render", "--shading", "pbr", "--size", "24x16", "-o", str(out)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy RuntimeWarning on the way
        assert main([*argv, "--environment", str(f)]) == 2
    err = _err(capsys)
    assert len(err) == 1 and "3 non-finite" in err[0] and "--environment" in err[0], err
    assert not out.exists()


def test_out_of_range_values_are_an_error_without_numpy_warnings(tmp_path):
    q = rgbe(sky(8).astype(np.float64))
    q[1, 2] = [255, 255, 255, 255]  # 1.7e38: RGBE's largest value
    f = tmp_path / "huge.hdr"
    f.write_bytes(hdr_bytes(q, rle=True))
    big = sky(8)
    big[3, 4] = 1e29  # below the limit: prefiltered (no overflow in the float32 sums)
    g = write_exr(tmp_path / "big.exr", big)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(UsageError, match=r"3 values above 1e\+30"):
            read_environment_file(f)
        stack = environment_stack(str(g))
    assert np.isfinite(stack.texels).all() and np.isfinite(stack.irradiance).all()


def _one_line(capsys, env: Path, *, code: int = 2) -> str:
    out = env.parent / "x.png"
    argv = ["render", "--shading", "pbr", "--size", "24x16", "-o", str(out)]
    assert main([*argv, "--environment", str(env)]) == code
    err = _err(capsys)
    assert len(err) == 1 and "internal error" not in err[0], err
    assert not out.exists()
    return err[0]


def test_a_61_byte_header_declaring_a_huge_image_is_refused_naming_size_and_limit(tmp_path, capsys):
    f = tmp_path / "x.hdr"
    f.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000000 +X 200000000\n")
    assert f.stat().st_size == 61
    line = _one_line(capsys, f)
    assert "200000000x100000000" in line and "available" in line, line


def test_an_rle_hdr_that_would_expand_to_gigabytes_is_refused_from_its_header(
    tmp_path, capsys, monkeypatch
):
    w, h = 8192, 4096  # 2.1 MB of runs, 1.9 GB decoded before
    row = bytes([2, 2, w >> 8, w & 255]) + (bytes([255, 7]) * (w // 127) + bytes([128 + 64, 7])) * 4
    f = tmp_path / "bomb.hdr"
    f.write_bytes(hdr_header(w, h) + row * h)
    assert 2e6 < f.stat().st_size < 2.3e6
    monkeypatch.setenv("VKPARALLAX_MEMORY_LIMIT_MB", "1000")
    t0 = time.perf_counter()
    line = _one_line(capsys, f)
    assert time.perf_counter() - t0 < 5
    assert "8192x4096" in line and "1.0 GB available ($VKPARALLAX_MEMORY_LIMIT_MB)" in line


def _patch_data_window(src: Path, dst: Path, w: int, h: int) -> Path:
    b = bytearray(src.read_bytes())
    tag = b"dataWindow\x00box2i\x00"
    i = b.find(tag) + len(tag) + 4
    b[i : i + 16] = struct.pack("<4i", 0, 0, w - 1, h - 1)
    dst.write_bytes(bytes(b))
    return dst


def test_an_exr_data_window_is_checked_before_decoding(tmp_path, capsys, monkeypatch):
    small = write_exr(tmp_path / "s.exr", sky(16).astype(np.float16))
    huge = _patch_data_window(small, tmp_path / "huge.exr", 200000000, 100000000)
    line = _one_line(capsys, huge)
    assert "200000000x100000000" in line and "available" in line, line
    monkeypatch.setenv("VKPARALLAX_MEMORY_LIMIT_MB", "1000")
    mid = _patch_data_window(small, tmp_path / "mid.exr", 8192, 4096)
    line = _one_line(capsys, mid)
    assert "8192x4096" in line and "1.0 GB available" in line, line


def test_an_empty_hdr_is_one_line(tmp_path, capsys):
    f = tmp_path / "empty.hdr"
    f.write_bytes(hdr_header(0, 0))
    assert "empty image (0x0 pixels)" in _one_line(capsys, f)


def test_a_sparse_6_gb_file_is_not_read_before_its_header_is_checked(tmp_path, capsys):
    f = tmp_path / "x.hdr"
    with open(f, "wb") as fp:
        fp.truncate(6 << 30)  # sparse: no disk
    t0 = time.perf_counter()
    assert "not a Radiance" in _one_line(capsys, f)
    assert time.perf_counter() - t0 < 5
    # a valid header and body, then 6 GB: only what the header says is read
    q = rgbe(sky(4).astype(np.float64))
    g = tmp_path / "tail.hdr"
    g.write_bytes(hdr_bytes(q, rle=False))
    with open(g, "r+b") as fp:
        fp.truncate(6 << 30)
    t0 = time.perf_counter()
    assert read_hdr(g).shape == (4, 8, 3)
    key = load._key(str(g), load._extent(g))  # the cache key hashes what the reader reads
    assert time.perf_counter() - t0 < 2
    with open(g, "r+b") as fp:
        fp.truncate(1 << 20)  # other bytes past what the header lets the reader reach
    assert load._key(str(g), load._extent(g)) == key


@pytest.mark.parametrize("rle", [False, True])
def test_crlf_headers_decode_as_lf_ones(tmp_path, rle):
    q = rgbe(sky(8).astype(np.float64))
    lf, crlf = tmp_path / "lf.hdr", tmp_path / "crlf.hdr"
    lf.write_bytes(hdr_bytes(q, rle))
    crlf.write_bytes(hdr_bytes(q, rle, crlf=True))
    np.testing.assert_array_equal(read_hdr(crlf), read_hdr(lf))


def test_an_rle_scanline_of_another_width_is_refused(tmp_path, capsys):
    q = rgbe(sky(8).astype(np.float64))  # 16 pixels wide
    data = bytearray(hdr_bytes(q, rle=True))
    first = len(hdr_header(16, 8))
    assert data[first : first + 4] == bytes([2, 2, 0, 16])
    data[first + 3] = 12  # scanline 0 says 12 pixels wide
    f = tmp_path / "w.hdr"
    f.write_bytes(bytes(data))
    assert "scanline 0 is run-length encoded 12 pixels wide, not 16" in _one_line(capsys, f)


def test_serve_refuses_a_missing_or_broken_environment_at_start(tmp_path):
    broken = tmp_path / "broken.hdr"
    broken.write_bytes(b"#?RADIANCE\n\n-Y 0 +X 0\n")
    env = dict(os.environ, VKPARALLAX_CACHE=str(tmp_path / "cache"), PYTHONPATH=str(ROOT))
    for f, needle in [(tmp_path / "missing.hdr", "no such file"), (broken, "empty image")]:
        argv = [sys.executable, "-m", "vkparallax", "serve", "--port", "0"]
        p = subprocess.run(
            [*argv, "--environment", str(f)], env=env, capture_output=True, text=True, timeout=60
        )
        lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
        assert p.returncode == 2 and len(lines) == 1, (p.returncode, p.stderr)
        assert re.search(rf"bad value --environment {re.escape(str(f))}: .*{needle}", lines[0])
        assert "open http" not in p.stdout


def test_a_corrupt_exr_is_one_line_and_the_library_prints_nothing(tmp_path, capfd):
    # the bindings write a mipmapped tiled file they cannot read back, and print a warning
    # on stdout (where `-o -` writes the image) before they raise
    import OpenEXR

    t = OpenEXR.TileDescription()
    t.xSize, t.ySize, t.mode = 8, 8, OpenEXR.MIPMAP_LEVELS
    img = sky(16).astype(np.float16)
    planes = {c: np.ascontiguousarray(img[..., i]) for i, c in enumerate("RGB")}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.tiledimage, "tiles": t}
    OpenEXR.File(header, planes).write(str(tmp_path / "mip.exr"))
    good = write_exr(tmp_path / "good.exr", img, compression="PIZ").read_bytes()
    (tmp_path / "cut.exr").write_bytes(good[: len(good) * 2 // 3])
    for name in ("mip.exr", "cut.exr"):
        argv = ["render", "--shading", "pbr", "--size", "24x16", "-o", "-"]
        assert main([*argv, "--environment", str(tmp_path / name)]) == 2
        out, err = capfd.readouterr()
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert out == "" and len(lines) == 1 and "cannot read" in lines[0], (out, err)
