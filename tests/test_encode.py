"""The encoders (imageio/encode.py) and the device rules (pair_pixels by device type): the
bytes of one format and level are the same every time, every encoder decodes to the frame's
pixels (lossless ones exactly), the flags reach render, preview and batch."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, features

from vkparallax.batch import load_jobs
from vkparallax.batch.prepare import prepare
from vkparallax.cli import main
from vkparallax.errors import UsageError
from vkparallax.imageio import encode
from vkparallax.render.options import pairs_pixels


def _frame(h: int = 96, w: int = 130) -> np.ndarray:
    y, x = np.mgrid[0:h, 0:w]
    a = np.empty((h, w, 4), np.uint8)
    a[..., 0] = (x * 3 + y) % 256
    a[..., 1] = (y * 5) % 256
    a[..., 2] = np.random.default_rng(7).integers(0, 256, (h, w))
    a[..., 3] = 255
    return a


# -- pair_pixels: the device rule -------------------------------------------------------------
@pytest.mark.parametrize("kind", ["discrete", "integrated", "virtual", "other"])
def test_gpus_shade_one_pixel_per_invocation(kind):
    """A GPU pairs no pixels (an H100's mode 2 dispatch was 16x pom's with pairs)."""
    assert pairs_pixels(kind) is False


def test_lavapipe_still_pairs_pixels(renderer):
    assert pairs_pixels("cpu") is True
    assert renderer.ctx.info.type == "cpu"
    assert renderer.options.pair_pixels and renderer.pixels_per_invocation(0) == 2


# -- encoders -------------------------------------------------------------------------------
@pytest.mark.parametrize("level", ["fast", "0", "1", "6", "9"])
def test_png8_is_lossless_and_deterministic(level):
    a = _frame()
    enc = encode.Encoding(level)
    data = encode.png8(a, enc)
    assert data == encode.png8(a.copy(), enc)
    with Image.open(io.BytesIO(data)) as im:
        assert im.format == "PNG" and im.mode == "RGBA"
        assert np.array_equal(np.asarray(im), a)


def test_fast_png_is_fpng_and_levels_differ():
    import fpng

    a = _frame()
    assert encode.png8(a) == fpng.from_ndarray(a)
    assert encode.png8(a, encode.Encoding("9")) != encode.png8(a)


@pytest.mark.parametrize("level", ["fast", "6"])
def test_png16_round_trips(level, tmp_path):
    from vkparallax.imageio.read import read_image

    a = _frame().astype(np.uint16) * 257 + 3
    p = tmp_path / "x.png"
    p.write_bytes(encode.png16(a, encode.Encoding(level)))
    got = read_image(p)
    assert got.bits == 16 and np.array_equal(got.data, a)


@pytest.mark.parametrize("fmt", ["JPEG", "WEBP", "AVIF"])
def test_lossy_quality_is_deterministic_and_matters(fmt):
    if fmt == "AVIF" and not features.check("avif"):
        pytest.skip("this Pillow has no AVIF")
    a = _frame()
    lo, hi = encode.Encoding(quality=20), encode.Encoding(quality=95)
    small, big = encode.encode(a, fmt, lo), encode.encode(a, fmt, hi)
    assert small == encode.encode(a, fmt, lo) and len(small) < len(big)
    with Image.open(io.BytesIO(big)) as im:
        assert im.format == fmt and im.size == (a.shape[1], a.shape[0])


@pytest.mark.parametrize(
    "level, quality", [("10", None), ("-1", None), ("max", None), ("1", 0), ("1", "x")]
)
def test_bad_values_are_usage_errors(level, quality):
    with pytest.raises(UsageError, match="bad value --"):
        encode.Encoding(level, quality)


# -- the flags reach the outputs ------------------------------------------------------------
def _render(tmp_path: Path, name: str, *flags: str) -> bytes:
    out = tmp_path / name
    argv = ["render", "--size", "64x48", "--mode", "2", "-q", "-o", str(out), *flags]
    assert main(argv) == 0
    return out.read_bytes()


def test_render_files_are_the_same_bytes_each_time(tmp_path):
    a = _render(tmp_path, "a.png")
    assert a == _render(tmp_path, "b.png")
    with Image.open(tmp_path / "a.png") as im:
        assert encode.png8(np.asarray(im)) == a  # the default is fpng
    slow = _render(tmp_path, "c.png", "--png-level", "9")
    assert slow != a and slow == _render(tmp_path, "d.png", "--png-level", "9")
    with Image.open(tmp_path / "a.png") as x, Image.open(tmp_path / "c.png") as y:
        assert np.array_equal(np.asarray(x), np.asarray(y))
    w1 = _render(tmp_path, "a.webp", "--quality", "30")
    assert w1 == _render(tmp_path, "b.webp", "--quality", "30")
    assert w1 != _render(tmp_path, "c.webp", "--quality", "90")


def test_render_rejects_a_bad_level(tmp_path, capsys):
    argv = ["render", "--size", "8x8", "-o", str(tmp_path / "x.png"), "--png-level", "11"]
    assert main(argv) == 2
    assert "bad value --png-level 11" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_preview_takes_the_level(tmp_path):
    out, fast = tmp_path / "p.png", tmp_path / "f.png"
    argv = ["preview", "bricks", "--size", "32x32", "-q", "-o"]
    assert main([*argv, str(out), "--png-level", "0"]) == 0
    assert main([*argv, str(fast)]) == 0
    assert out.stat().st_size > 3 * 32 * 32 * 4 > fast.stat().st_size  # level 0: stored


def test_batch_jobs_carry_level_and_quality(tmp_path):
    p = tmp_path / "jobs.toml"
    p.write_text(
        '[[job]]\noutput = "a.png"\npng_level = 9\n'
        '[[job]]\noutput = "b.webp"\nquality = 40\n[[job]]\noutput = "c.png"\n'
    )
    a, b, c = (prepare(j, tmp_path / "out") for j in load_jobs(p).jobs)
    assert (a.png_level, b.quality, c.png_level, c.quality) == ("9", 40, "fast", None)
    assert len({a.params, b.params, c.params}) == 3
