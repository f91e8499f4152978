"""`vkparallax animate --passes` (spec §7.7): each frame's passes are what `vkparallax render
--passes` writes for that frame's scene -- PNGs beside each folder frame, layers of each EXR
frame, one clip of the same kind per pass beside a clip file -- and bad input is one line,
a failure leaves nothing, a stop finishes every clip with the frames done, --resume renders a
frame again whose pass file is missing."""

from __future__ import annotations

from pathlib import Path

import av
import numpy as np
import pytest
from PIL import Image

from vkparallax.cli import build_parser, main
from vkparallax.errors import VkParallaxError
from vkparallax.passes import PASSES
from vkparallax.scene import command_flags
from vkparallax.tonemap import quantise

FLAGS = ["--preset", "orbit", "--frames", "3", "--caption", "none", "--size", "64x48"]
PBR = ["--shading", "pbr", "--environment", "studio"]


def load(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im)


def timeline_of(argv: list[str]):
    from vkparallax.cli.animate import build_timeline
    from vkparallax.cli.common import material_from_args

    args = build_parser().parse_args(["animate", "-o", "x.mp4", *argv])
    return build_timeline(args, material_from_args(args))


def render_passes(tmp: Path, scene, name: str, ext: str = ".png") -> Path:
    """`vkparallax render --passes all` of a scene, through its command-line flags."""
    out = tmp / f"render-{name}{ext}"
    assert main(["render", "-q", "--passes", "all", "-o", str(out), *command_flags(scene)]) == 0
    return out


def frames_of(path: Path) -> list[np.ndarray]:
    """Every frame of an APNG or video, as RGB."""
    if path.suffix == ".mp4":
        with av.open(str(path)) as c:
            return [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    out = []
    with Image.open(path) as im:
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB")))
    return out


def test_folder_frames_carry_what_render_writes(tmp_path):
    argv = [*FLAGS, *PBR]
    out = tmp_path / "f"
    assert main(["animate", "-q", "-o", str(out), "--passes", "all", *argv]) == 0
    want = {f"frame_{k:05d}{s}.png" for k in range(3) for s in ["", *(f".{n}" for n in PASSES)]}
    assert {p.name for p in out.iterdir()} == want
    tl = timeline_of(argv)
    for k in (0, 2):
        ref = render_passes(tmp_path, tl[k], str(k))
        assert np.array_equal(load(out / f"frame_{k:05d}.png"), load(ref))
        for n in PASSES:
            got, exp = load(out / f"frame_{k:05d}.{n}.png"), load(ref.with_suffix(f".{n}.png"))
            assert got.dtype == exp.dtype and np.array_equal(got, exp), (k, n)
        assert load(out / f"frame_{k:05d}.normal.png")[..., 3].min() == 0  # (misses: alpha 0)


def png_pixels(path: Path) -> tuple[bytes, bytes]:
    """A PNG's IHDR and its decompressed scanlines (Pillow reads 16-bit RGBA as 8 bits)."""
    import struct
    import zlib

    data, pos, ihdr, idat = path.read_bytes(), 8, b"", b""
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        ihdr, idat = (body, idat) if kind == b"IHDR" else (ihdr, idat + body * (kind == b"IDAT"))
        pos += 12 + n
    return ihdr, zlib.decompress(idat)


def test_sixteen_bit_frames_have_sixteen_bit_passes(tmp_path):
    out = tmp_path / "f"
    argv = [*FLAGS, "--bit-depth", "16"]
    assert main(["animate", "-q", "-o", str(out), "--passes", "albedo", *argv]) == 0
    ref = tmp_path / "r.png"
    flags = ["--bit-depth", "16", "--passes", "albedo", *command_flags(timeline_of(FLAGS)[1])]
    assert main(["render", "-q", "-o", str(ref), *flags]) == 0
    got = png_pixels(out / "frame_00001.albedo.png")
    assert got[0][8:10] == bytes([16, 6])  # 16-bit RGBA
    assert got == png_pixels(tmp_path / "r.albedo.png")
    assert png_pixels(out / "frame_00001.png") == png_pixels(ref)


def test_exr_frames_carry_the_layers_render_writes(tmp_path):
    openexr = pytest.importorskip("OpenEXR")
    out = tmp_path / "e"
    argv = [*FLAGS, *PBR]
    args = ["animate", "-q", "-o", str(out), "--frame-format", "exr", "--passes", "all", *argv]
    assert main(args) == 0
    assert sorted(p.name for p in out.iterdir()) == [f"frame_{k:05d}.exr" for k in range(3)]
    ref = render_passes(tmp_path, timeline_of(argv)[1], "1", ".exr")
    with openexr.File(str(out / "frame_00001.exr")) as f, openexr.File(str(ref)) as g:
        got, exp = f.channels(), g.channels()
        assert set(got) == set(exp) and len(got) > 1
        for name, ch in exp.items():
            a, b = np.asarray(got[name].pixels), np.asarray(ch.pixels)
            assert np.array_equal(a, b, equal_nan=True), name


def _pass8(ref: Path, name: str) -> np.ndarray:
    """A render's pass PNG as animate's 8-bit pass picture holds it (RGB; depth: its 16-bit
    grey brought to 8 bits, 255 where the 16-bit PNG says 65535 = off the surface)."""
    im = load(ref.with_suffix(f".{name}.png"))
    if name != "depth":
        return im[..., :3]
    d = im.astype(np.float64)
    g = np.where(d == 65535, 255, quantise(d / 65534.0, 8))
    return np.repeat(g[..., None], 3, -1).astype(np.uint8)


def test_a_clip_file_gets_one_clip_per_pass(tmp_path):
    """Lossless (APNG): pass frame k is render's pass PNG of frame k's scene, as 8 bits."""
    argv = [*FLAGS, *PBR]
    out = tmp_path / "clip.png"
    assert main(["animate", "-q", "-o", str(out), "--passes", "normal,depth,ao", *argv]) == 0
    names = {"clip.png", "clip.normal.png", "clip.depth.png", "clip.ao.png"}
    assert {p.name for p in tmp_path.iterdir()} == names
    tl = timeline_of(argv)
    clips = {n: frames_of(tmp_path / f"clip.{n}.png") for n in ("normal", "depth", "ao")}
    for k in (0, 2):
        ref = render_passes(tmp_path, tl[k], str(k))
        for n, frames in clips.items():
            assert len(frames) == 3
            diff = np.abs(frames[k].astype(int) - _pass8(ref, n).astype(int))
            assert diff.max() <= (1 if n == "depth" else 0), (k, n, diff.max())


def test_background_none_keeps_the_clips_alpha_and_the_pass_clips_are_opaque(tmp_path):
    """A sphere on --background none into an APNG: the clip's frames are render's RGBA
    exactly (alpha 0 where rays miss); the pass clips are opaque pictures, off the surface
    the colour the pass PNG has under alpha 0 (normal grey, depth white)."""
    argv = [*FLAGS, "--shape", "sphere", "--background", "none"]
    out = tmp_path / "c.png"
    assert main(["animate", "-q", "-o", str(out), "--passes", "normal,depth", *argv]) == 0
    ref = render_passes(tmp_path, timeline_of(argv)[1], "1")
    with Image.open(out) as im:
        im.seek(1)
        assert im.mode == "RGBA" and np.array_equal(np.asarray(im), load(ref))
    miss = load(ref)[..., 3] == 0
    assert miss.any()
    for n, off in (("normal", 128), ("depth", 255)):
        with Image.open(tmp_path / f"c.{n}.png") as im:
            im.seek(1)
            assert im.mode == "RGB"
            got = np.asarray(im)
        assert np.all(got[miss] == off), n
        assert np.abs(got.astype(int) - _pass8(ref, n)).max() <= (1 if n == "depth" else 0)


def test_mp4_passes_are_mp4s_of_the_same_frames(tmp_path):
    argv = [*FLAGS, *PBR]
    out = tmp_path / "clip.mp4"
    assert main(["animate", "-q", "-o", str(out), "--passes", "albedo", *argv]) == 0
    assert {p.name for p in tmp_path.iterdir()} == {"clip.mp4", "clip.albedo.mp4"}
    frames = frames_of(tmp_path / "clip.albedo.mp4")
    assert len(frames) == len(frames_of(out)) == 3
    ref = render_passes(tmp_path, timeline_of(argv)[1], "1")
    d = np.mean((frames[1].astype(float) - _pass8(ref, "albedo").astype(float)) ** 2)
    assert 10 * np.log10(255**2 / max(d, 1e-9)) > 30  # (H.264 yuv420p: lossy)


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--passes", "albedos"], ["--passes", "albedo, normal"]),
        (["--passes", ""], ["--passes"]),
        (["--passes", "all", "--resume"], ["--resume"]),
    ],
)
def test_bad_passes_are_one_line_and_leave_nothing(tmp_path, capsys, extra, words):
    argv = ["animate", "-o", str(tmp_path / "c.mp4"), *FLAGS, *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and all(w in err for w in words), err
    assert not list(tmp_path.iterdir())


def test_a_pass_clip_in_the_way_is_refused_before_work(tmp_path, capsys):
    (tmp_path / "c.depth.mp4").mkdir()
    assert main(["animate", "-o", str(tmp_path / "c.mp4"), *FLAGS, "--passes", "ao,depth"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "c.depth.mp4" in err, err
    assert [p.name for p in tmp_path.iterdir()] == ["c.depth.mp4"]


def _fail_on_second(monkeypatch, name: str) -> None:
    import vkparallax.animate.passes as mod

    real, calls = getattr(mod, name), []

    def failing(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise VkParallaxError("cannot write a pass: (test)")
        return real(*a, **k)

    monkeypatch.setattr(mod, name, failing)


@pytest.mark.parametrize("output, where", [("c.mp4", "pass_rgba8"), ("f", "png_writer")])
def test_a_failure_leaves_nothing(tmp_path, capsys, monkeypatch, output, where):
    """A pass failing on frame 1: the clip, every pass clip (or the folder and every frame
    and pass file) are gone, no temp file either."""
    _fail_on_second(monkeypatch, where)
    assert main(["animate", "-o", str(tmp_path / output), *FLAGS, "--passes", "normal"]) == 1
    assert "cannot write a pass" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_a_stop_finishes_every_clip_with_the_frames_done(tmp_path, capsys, monkeypatch):
    from vkparallax.render.renderer import Renderer

    real, calls = Renderer.render_hits, []

    def stopping(self, *a, **k):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(self, *a, **k)

    monkeypatch.setattr(Renderer, "render_hits", stopping)
    out = tmp_path / "c.mp4"
    assert main(["animate", "-o", str(out), *FLAGS, "--passes", "normal,ao"]) == 130
    assert "2 of 3 frames" in capsys.readouterr().err
    assert {p.name for p in tmp_path.iterdir()} == {"c.mp4", "c.normal.mp4", "c.ao.mp4"}
    for p in tmp_path.iterdir():
        assert len(frames_of(p)) == 2, p


def test_resume_renders_a_frame_whose_pass_is_missing(tmp_path, capsys):
    out = tmp_path / "f"
    argv = ["animate", "-o", str(out), *FLAGS, "--passes", "normal"]
    assert main(argv) == 0
    before = {p.name: load(p) for p in out.iterdir()}
    (out / "frame_00001.normal.png").unlink()
    capsys.readouterr()
    assert main([*argv, "--resume"]) == 0
    assert "3 frames (2 kept, 1 new)" in capsys.readouterr().err
    assert {p.name for p in out.iterdir()} == set(before)
    for name, img in before.items():
        assert np.array_equal(load(out / name), img), name


def test_batch_clips_refuse_passes_in_one_line(tmp_path):
    import json

    spec = tmp_path / "jobs.toml"
    spec.write_text('[[animate]]\noutput = "c.gif"\npasses = "all"\n')
    assert main(["batch", "-q", str(spec), "-o", str(tmp_path / "out")]) == 1
    job = json.loads((tmp_path / "out" / "summary.json").read_text())["jobs"][0]
    assert job["status"] == "failed" and "vkparallax animate --passes" in job["error"], job
