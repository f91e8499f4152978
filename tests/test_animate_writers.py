"""The sinks through `vkparallax.animate.write`, no device: each format read back (exact
where the format is lossless, PSNR for H.264/VP9, the GIF palette's error bounded), the exact
frame count with identical consecutive frames, fps and duration, and what an interrupt and a
failure leave behind."""

from __future__ import annotations

import os

import av
import numpy as np
import pytest
from PIL import Image

from vkparallax.animate import write
from vkparallax.animate.writers import kind_of
from vkparallax.errors import UsageError
from vkparallax.signals import Stopped


def frames(n=12, w=64, h=48, repeat=True):
    """Smooth moving colour frames; frames 3-5 identical (merged by Pillow's writers)."""
    yy, xx = np.mgrid[0:h, 0:w]
    out = []
    for k in range(n):
        j = 3 if repeat and 3 <= k <= 5 else k
        r = 128 + 60 * np.sin(xx / 9 + j / 3)
        g = 128 + 60 * np.cos(yy / 7 - j / 4)
        b = 128 + 60 * np.sin((xx + yy) / 11 + j / 5)
        a = np.dstack([r, g, b, np.full_like(r, 255)]).round().astype(np.uint8)
        out.append(a)
    return out


def psnr(a, b):
    d = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return float("inf") if d == 0 else 10 * np.log10(255**2 / d)


def pillow_frames(path):
    im = Image.open(path)
    out, durations = [], []
    for k in range(im.n_frames):
        im.seek(k)
        im.load()
        out.append(np.asarray(im.convert("RGB")))
        durations.append(im.info.get("duration"))
    return out, durations


def video_frames(path):
    with av.open(str(path)) as c:
        s = c.streams.video[0]
        got = [f.to_ndarray(format="rgb24") for f in c.decode(s)]
        info = {"codec": s.codec_context.name, "pix_fmt": s.codec_context.pix_fmt}
        info.update(rate=s.average_rate, seconds=c.duration / 1e6)
        return got, info


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


@pytest.mark.parametrize("name", ["a.webp", "a.png", "a.apng"])
def test_lossless_formats_are_exact_and_keep_every_frame(tmp_path, name):
    src = frames()
    assert write(tmp_path / name, src, 20) == len(src)
    got, durations = pillow_frames(tmp_path / name)
    assert len(got) == len(src)  # the identical frames 3-5 are three frames, not one
    for k, (g, s) in enumerate(zip(got, src, strict=True)):
        assert np.array_equal(g, s[..., :3]), k
    assert sum(durations) == pytest.approx(len(src) / 20 * 1000, abs=1)
    assert Image.open(tmp_path / name).info.get("loop") == 0
    assert leftovers(tmp_path) == []


def test_apng_keeps_alpha_exactly_and_every_frame(tmp_path):
    """Frames with alpha (--background none) stay RGBA, the colour under alpha 0 included
    (a pass's picture has one), and identical frames stay apart; opaque frames beside them
    in the clip are RGBA too."""
    src = frames()
    for k, f in enumerate(src):
        if k != 0:  # (frame 0 opaque: the clip is RGBA once any frame has alpha)
            f[: 10 + k, :20, 3] = 0
            f[30:, 40:, 3] = 128
    src[4], src[5] = src[3].copy(), src[3].copy()  # identical, alpha and all
    assert write(tmp_path / "a.png", src, 20) == len(src)
    im = Image.open(tmp_path / "a.png")
    assert im.n_frames == len(src)
    for k in range(im.n_frames):
        im.seek(k)
        assert np.array_equal(np.asarray(im.convert("RGBA")), src[k]), k


def test_gif_keeps_every_frame_and_the_clip_length(tmp_path):
    src = frames(n=30)
    assert write(tmp_path / "a.gif", src, 30) == 30
    got, durations = pillow_frames(tmp_path / "a.gif")
    assert len(got) == 30
    assert sum(durations) == 1000  # 1/100 s delays, rounded so that the total is exact
    assert set(durations) <= {30, 40}
    for g, s in zip(got, src, strict=True):  # a 256-colour palette per frame
        assert np.abs(g.astype(int) - s[..., :3]).mean() < 6


@pytest.mark.parametrize("name, codec", [("a.mp4", "h264"), ("a.webm", "vp9")])
def test_video_formats_decode_to_every_frame(tmp_path, name, codec):
    src = frames(n=24, w=96, h=64)
    assert write(tmp_path / name, src, 12) == 24
    got, info = video_frames(tmp_path / name)
    assert info["codec"] == codec
    assert len(got) == 24
    assert info["rate"] == 12
    assert info["seconds"] == pytest.approx(2.0, abs=0.1)
    for k, (g, s) in enumerate(zip(got, src, strict=True)):
        assert psnr(g, s[..., :3]) >= 35, k
    if codec == "h264":
        assert info["pix_fmt"] == "yuv420p"
        data = (tmp_path / name).read_bytes()
        assert data.find(b"moov") < data.find(b"mdat")  # +faststart: plays while loading


def test_folder_of_frames_is_exact(tmp_path):
    src = frames(n=5)
    assert write(tmp_path / "out", src, 30) == 5
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert names == [f"frame_{k:05d}.png" for k in range(5)]
    for k, s in enumerate(src):
        assert np.array_equal(np.asarray(Image.open(tmp_path / "out" / names[k])), s)


def test_kind_of_names():
    assert kind_of("x.MP4") == "mp4" and kind_of("frames/") == "folder"
    assert kind_of("frames") == "folder" and kind_of("a.apng") == "apng"
    with pytest.raises(UsageError, match=r"\.mp4, \.webm"):
        kind_of("a.avi")


@pytest.mark.parametrize(
    "name, size, kw, words",
    [
        ("a.mp4", (63, 48), {}, ["--size 63x48", "even", "64x48"]),
        ("a.gif", (64, 48), {"crf": 10}, ["--crf", ".mp4 and .webm"]),
        ("a.mp4", (64, 48), {"quality": 80}, ["--quality", "--crf"]),
        ("a.mp4", (64, 48), {"crf": 60}, ["--crf 60", "0..51"]),
        ("a.webp", (64, 48), {"encoder_preset": "fast"}, ["--encoder-preset"]),
        ("a.mp4", (64, 48), {"encoder_preset": "ludicrous"}, ["ludicrous"]),
        ("missing/a.mp4", (64, 48), {}, ["does not exist"]),
    ],
)
def test_bad_settings_are_one_line_before_any_file(tmp_path, name, size, kw, words):
    w, h = size
    with pytest.raises(UsageError) as e:
        write(tmp_path / name, frames(n=2, w=w, h=h), 30, **kw)
    text = str(e.value)
    assert "\n" not in text
    for word in words:
        assert word in text, (word, text)
    assert list(tmp_path.iterdir()) == []


def test_gif_refuses_frame_rates_browsers_cannot_show(tmp_path):
    with pytest.raises(UsageError, match="at most 50"):
        write(tmp_path / "a.gif", frames(n=2), 60)


def test_frames_of_another_size_fail_and_leave_nothing(tmp_path):
    src = frames(n=4)
    src[2] = src[2][:40]
    with pytest.raises(UsageError, match="frame 2 is 64x40"):
        write(tmp_path / "a.mp4", src, 30)
    assert list(tmp_path.iterdir()) == []


def interrupted_after(n, exc):
    src = frames(n=n + 5)
    yield from src[:n]
    raise exc


@pytest.mark.parametrize("name", ["a.mp4", "a.webp", "a.png", "a.gif", "out"])
@pytest.mark.parametrize("exc", [KeyboardInterrupt(), Stopped(15)], ids=["SIGINT", "SIGTERM"])
def test_an_interrupt_finishes_the_file_with_the_frames_done(tmp_path, name, exc):
    with pytest.raises(KeyboardInterrupt) as e:
        write(tmp_path / name, interrupted_after(50, exc), 30)
    assert e.value is exc and e.value.frames_written == 50
    path = tmp_path / name
    if name == "a.mp4":
        got = video_frames(path)[0]  # the encoder was flushed: none of its ~40 lost
    elif name == "out":
        got = sorted(path.iterdir())
    else:
        got = pillow_frames(path)[0]
    assert len(got) == 50
    assert leftovers(tmp_path) == [] and (name == "out" or leftovers(tmp_path) == [])


@pytest.mark.parametrize("name", ["a.mp4", "a.webp", "a.png", "out"])
def test_a_failure_leaves_nothing(tmp_path, name):
    with pytest.raises(RuntimeError, match="boom"):
        write(tmp_path / name, interrupted_after(10, RuntimeError("boom")), 30)
    assert list(tmp_path.iterdir()) == []


def test_a_folder_keeps_files_it_did_not_write(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(RuntimeError):
        write(out, interrupted_after(3, RuntimeError("boom")), 30)
    assert sorted(os.listdir(out)) == ["notes.txt"]
