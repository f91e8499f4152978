"""`vkparallax animate` end to end on lavapipe: frame k of every format against `vkparallax
render` of that frame's scene (exact for the lossless formats, PSNR for H.264), frame 0 of
every preset, counts and rates, captions, errors (one line, nothing left), --resume, the
validation layer with frames in flight, and Ctrl-C / SIGTERM / SIGHUP on a real process."""

from __future__ import annotations

import io
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import av
import numpy as np
import pytest
from PIL import Image

from vkparallax.cli import build_parser, main
from vkparallax.scene import command_flags
from vkparallax.vk.context import VALIDATION_LOG

SIZE = ["--size", "96x72"]
FLAGS = ["--preset", "modes", "--frames", "8", "--caption", "none", *SIZE]


def load(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGBA"))


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    d = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return float("inf") if d == 0 else float(10 * np.log10(255**2 / d))


def timeline_of(argv: list[str]) -> object:
    """The Timeline `vkparallax animate ARGV` renders (the command's own parsing)."""
    from vkparallax.cli.animate import build_timeline
    from vkparallax.cli.common import material_from_args

    args = build_parser().parse_args(["animate", "-o", "x.mp4", *argv])
    return build_timeline(args, material_from_args(args))


def render_scene(tmp: Path, scene: object, name: str) -> np.ndarray:
    """`vkparallax render` of a scene, through its command-line flags."""
    out = tmp / f"render-{name}.png"
    assert main(["render", "-o", str(out), *command_flags(scene)]) == 0
    return load(out)


def decoded(path: Path) -> list[np.ndarray]:
    """Every frame of a video or animated image, as RGB."""
    if path.is_dir():
        return [load(p)[..., :3] for p in sorted(path.glob("frame_*.png"))]
    if path.suffix in (".mp4", ".webm"):
        with av.open(str(path)) as c:
            return [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    im = Image.open(path)
    out = []
    for k in range(getattr(im, "n_frames", 1)):
        im.seek(k)
        im.load()
        out.append(np.asarray(im.convert("RGB")))
    return out


@pytest.fixture(scope="module")
def modes_clip(tmp_path_factory):
    """The modes preset's frames as `render` draws them, one render per frame."""
    tmp = tmp_path_factory.mktemp("renders")
    tl = timeline_of(FLAGS)
    assert [s.mode for s in tl] == [0, 0, 1, 1, 2, 2, 3, 3]
    return tl, [render_scene(tmp, s, str(k))[..., :3] for k, s in enumerate(tl)]


@pytest.mark.parametrize("name", ["frames/", "clip.png", "clip.webp", "clip.gif"])
def test_frame_k_of_every_format_equals_render(tmp_path, modes_clip, name, capsys):
    tl, want = modes_clip
    out = tmp_path / name
    assert main(["animate", "-o", str(out) + ("/" if name.endswith("/") else ""), *FLAGS]) == 0
    said = capsys.readouterr().err
    assert re.match(rf"wrote .*{name.rstrip('/')}/?: 8 frames, 0\.27 s at 30 fps, 96x72", said)
    got = decoded(out)
    assert len(got) == len(want) == 8
    for k, (g, w) in enumerate(zip(got, want, strict=True)):
        if name.endswith(".gif"):
            assert np.abs(g.astype(int) - w).mean() < 3, k  # 256 colours per frame
        else:
            assert np.array_equal(g, w), k  # PNG frames, APNG, lossless WebP: exact
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_mp4_frames_are_within_35_db_of_render(tmp_path):
    """At the default size and settings (yuv420p alone costs ~2-4 dB on these textures; at
    tiny sizes the chroma subsampling of pixel-sized detail is below 35 dB by itself)."""
    flags = ["--preset", "modes", "--frames", "4", "--turns", "0.05", "--caption", "none"]
    out = tmp_path / "clip.mp4"
    assert main(["animate", "-o", str(out), *flags]) == 0
    got = decoded(out)
    tl = timeline_of(flags)
    assert len(got) == len(tl) == 4 and [s.mode for s in tl] == [0, 1, 2, 3]
    for k, scene in enumerate(tl):
        want = render_scene(tmp_path, scene, str(k))[..., :3]
        assert psnr(got[k], want) >= 35, (k, psnr(got[k], want))


@pytest.mark.parametrize(
    "preset, start",
    [
        ("modes", ["--mode", "0"]),
        ("orbit", []),
        ("light", []),
        ("height", ["--height-scale", "0"]),
        ("steps", ["--step-size", "0.5"]),
        ("methods", []),
    ],
)
def test_frame_0_of_every_preset_is_render_with_the_same_flags(tmp_path, preset, start):
    flags = ["--material", "cobbles", "--method", "relief", "--eye", "0.4,1,1.8", "--size", "64x48"]
    out = tmp_path / "f"
    argv = ["animate", "-o", str(out), "--preset", preset, "--frames", "2", "--caption", "none"]
    assert main([*argv, *flags]) == 0
    r = tmp_path / "r.png"
    assert main(["render", "-o", str(r), *flags, *start]) == 0
    assert np.array_equal(load(out / "frame_00000.png"), load(r))


def test_keyframes_frame_k_is_the_interpolated_scene(tmp_path):
    kf = tmp_path / "k.toml"
    kf.write_text(
        "[[keyframes]]\ntime = 0\nfov = 30\nmode = 1\n[[keyframes]]\ntime = 1\nfov = 50\n"
        "mode = 2\nlight = [-0.5, 1, 0.3]\n"
    )
    out = tmp_path / "k"
    assert (
        main(["animate", "-o", str(out), "--keyframes", str(kf), "--fps", "4", "--size", "64x48"])
        == 0
    )
    frames = sorted(out.glob("frame_*.png"))
    assert len(frames) == 5  # 0, 0.25, ..., 1 s
    r = tmp_path / "r.png"
    light = ["--light", "-0.5,1,0.3"]  # keyed once: held from the start
    assert (
        main(["render", "-o", str(r), "--size", "64x48", "--fov", "35", "--mode", "1", *light]) == 0
    )
    assert np.array_equal(load(frames[1]), load(r))  # t = 0.25: fov 35, mode still 1
    assert main(["render", "-o", str(r), "--size", "64x48", "--fov", "50", "--mode", "2",
                 "--light", "-0.5,1,0.3"]) == 0  # fmt: skip
    assert np.array_equal(load(frames[4]), load(r))


def test_count_duration_and_fps_as_asked(tmp_path):
    out = tmp_path / "a.mp4"
    argv = ["animate", "-o", str(out), "--preset", "orbit", "--fps", "12", "--duration", "1.5"]
    assert main([*argv, "--size", "64x48", "--quiet"]) == 0
    with av.open(str(out)) as c:
        s = c.streams.video[0]
        assert s.average_rate == 12 and c.duration / 1e6 == pytest.approx(1.5, abs=0.05)
        assert sum(1 for _ in c.decode(s)) == 18
    assert main(["animate", "-o", str(tmp_path / "b"), "--frames", "5", "--size", "32x24"]) == 0
    assert len(list((tmp_path / "b").iterdir())) == 5


def test_captions_cover_only_their_box(tmp_path, capsys):
    base = ["--preset", "steps", "--frames", "7", "--size", "160x120"]
    assert main(["animate", "-o", str(tmp_path / "n"), *base, "--caption", "none"]) == 0
    assert main(["animate", "-o", str(tmp_path / "a"), *base]) == 0
    assert main(["animate", "-o", str(tmp_path / "t"), *base, "--caption", "m{mode} {frame}"]) == 0
    none, auto, text = (load(tmp_path / d / "frame_00003.png") for d in "nat")
    for img in (auto, text):
        diff = np.any(img != none, axis=-1)
        ys, xs = np.nonzero(diff)
        assert len(ys) > 20  # something was drawn ...
        assert ys.min() > 120 * 0.75 and xs.min() < 10  # ... in the bottom-left box only
    assert not np.array_equal(auto, text)
    capsys.readouterr()
    assert main(["animate", "-o", str(tmp_path / "x"), *base, "--caption", "{nope}"]) == 2
    assert "unknown field {nope}" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    "argv, code, words",
    [
        (["--keyframes", "{kf}"], 2, ["keyframe 2", "'mdoe'", "did you mean 'mode'"]),
        (["--keyframes", "{missing}"], 1, ["cannot read keyframes"]),
        (["--preset", "spin"], 2, ["--preset", "invalid choice"]),
        (["-o", "{tmp}/no/such/dir/a.mp4"], 2, ["does not exist"]),
        (["-o", "{tmp}/a.avi"], 2, [".mp4, .webm"]),
        (["--size", "65x48"], 2, ["--size 65x48", "even", "66x48"]),
        (["--resume"], 2, ["--resume", "folder"]),
        (["--keyframes", "{kf}", "--preset", "orbit"], 2, ["not both"]),
        (["--frames", "3", "--duration", "1"], 2, ["not both"]),
        (["--mode", "7"], 2, ["--mode"]),
        (["--turns", "2", "--preset", "methods"], 2, ["--turns"]),
    ],
)
def test_bad_input_is_one_line_and_leaves_nothing(tmp_path, capsys, argv, code, words):
    kf = tmp_path / "bad.toml"
    kf.write_text("[[keyframes]]\ntime = 0\n[[keyframes]]\ntime = 1\nmdoe = 2\n")
    subs = {"{kf}": str(kf), "{missing}": str(tmp_path / "nope.toml"), "{tmp}": str(tmp_path)}
    argv = [subs.get(a, a).replace("{tmp}", str(tmp_path)) for a in argv]
    if "-o" not in argv:
        argv = ["-o", str(tmp_path / "a.mp4"), *argv]
    before = sorted(tmp_path.iterdir())
    assert (
        main(["animate", "--size", "64x48", *argv] if "--size" not in argv else ["animate", *argv])
        == code
    )
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, (w, err)
    assert sorted(tmp_path.iterdir()) == before


def test_resume_renders_only_the_missing_frames(tmp_path, capsys):
    out = tmp_path / "f"
    argv = ["animate", "-o", str(out), "--preset", "light", "--frames", "6", "--size", "64x48"]
    assert main(argv) == 0
    first = {p.name: load(p) for p in out.iterdir()}
    (out / "frame_00002.png").unlink()
    (out / "frame_00004.png").unlink()
    mtime = (out / "frame_00000.png").stat().st_mtime_ns
    capsys.readouterr()
    assert main([*argv, "--resume"]) == 0
    assert "6 frames (4 kept, 2 new)" in capsys.readouterr().err
    assert (out / "frame_00000.png").stat().st_mtime_ns == mtime  # kept, not rewritten
    assert {p.name: load(p) for p in out.iterdir()}.keys() == first.keys()
    for name, img in first.items():
        assert np.array_equal(load(out / name), img), name


def test_reference_backend(tmp_path):
    out = tmp_path / "r"
    argv = ["animate", "-o", str(out), "--backend", "reference", "--frames", "2"]
    assert main([*argv, "--size", "32x24", "--preset", "orbit", "--caption", "none"]) == 0
    r = tmp_path / "r.png"
    assert main(["render", "-o", str(r), "--backend", "reference", "--size", "32x24"]) == 0
    assert np.array_equal(load(out / "frame_00000.png"), load(r))


def test_validation_is_clean_with_frames_in_flight(tmp_path, monkeypatch):
    from vkparallax.render import Renderer

    in_flight = []
    real = Renderer.prepare

    def prepare(self, scene, material, *, aux=False, slot=0):
        in_flight.append(sum(s is not None and s.pending for s in self._slots))
        return real(self, scene, material, aux=aux, slot=slot)

    monkeypatch.setattr(Renderer, "prepare", prepare)
    start = len(VALIDATION_LOG)
    out = tmp_path / "v.mp4"
    assert main(["animate", "--validate", "-o", str(out), "--frames", "12", *SIZE]) == 0
    assert [m for s, m in VALIDATION_LOG[start:] if s == "error"] == []
    assert max(in_flight) == 1 and in_flight.count(1) >= 10  # the other slot was rendering
    assert len(decoded(out)) == 12


def test_progress_bar_on_a_terminal_only(tmp_path, monkeypatch, capsys):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty = Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    assert main(["animate", "-o", str(tmp_path / "a"), "--frames", "4", "--size", "32x24"]) == 0
    bar = tty.getvalue()
    assert "4/4" in bar and "frame/s" in bar
    tty.truncate(0)
    capsys.readouterr()
    assert main(["animate", "-o", str(tmp_path / "b"), "--frames", "4", "--size", "32x24",
                 "--quiet"]) == 0  # fmt: skip
    assert tty.getvalue() == "" and capsys.readouterr().out == ""


# -- signals on a real process ---------------------------------------------------------------------
def start(tmp_path: Path, out: str, *extra: str) -> subprocess.Popen:
    argv = [sys.executable, "-m", "vkparallax", "animate", "-o", str(tmp_path / out)]
    argv += ["--preset", "orbit", "--frames", "5000", "--size", "64x48", *extra]
    # validation off here: the in-process tests check it; this is about the process and files
    env = {k: v for k, v in os.environ.items() if k != "VKPARALLAX_VALIDATE"}
    return subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        # SIGINT may be inherited as ignored (a background job in CI): give the child the default
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def wait_for(cond, proc: subprocess.Popen, what: str, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if proc.poll() is not None:
            pytest.fail(f"animate ended ({proc.returncode}) before {what}: {proc.stderr.read()}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.05)


def stopped_message(err: str, what: str) -> int:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    m = re.match(rf"vkparallax: {what}: (?:wrote )?(\d+) of 5000 frames", lines[0])
    assert m, lines[0]
    return int(m[1])


def test_ctrl_c_finishes_a_playable_mp4(tmp_path):
    proc = start(tmp_path, "a.mp4", "--caption", "none")
    temps = lambda: [p for p in tmp_path.iterdir() if p.name.startswith(".a-")]  # noqa: E731
    wait_for(lambda: any(p.stat().st_size > 0 for p in temps()), proc, "the first packets")
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    n = stopped_message(err, "interrupted")
    assert n > 0 and len(decoded(tmp_path / "a.mp4")) == n
    assert temps() == [] and out == ""  # no progress bar either: stderr is not a terminal


def test_sigterm_keeps_the_frames_done_and_resume_continues(tmp_path, capsys):
    proc = start(tmp_path, "f", "--caption", "none")
    folder = tmp_path / "f"
    wait_for(lambda: folder.is_dir() and len(list(folder.iterdir())) >= 3, proc, "3 frames")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    n = stopped_message(err, "stopped by SIGTERM")
    names = sorted(p.name for p in folder.iterdir())
    assert names == [f"frame_{k:05d}.png" for k in range(n)]  # every one whole, no temp file
    assert err.strip().endswith("--resume continues)")
    argv = ["animate", "-o", str(folder), "--resume", "--preset", "orbit", "--frames", str(n + 2)]
    assert main([*argv, "--size", "64x48", "--caption", "none"]) == 0
    assert f"{n + 2} frames ({n} kept, 2 new)" in capsys.readouterr().err


def test_sighup_finishes_an_animated_webp(tmp_path):
    proc = start(tmp_path, "a.webp", "--quality", "50")
    temps = lambda: [p for p in tmp_path.iterdir() if p.name.startswith(".a-")]  # noqa: E731
    wait_for(lambda: bool(temps()), proc, "the temp file")
    time.sleep(1.0)
    proc.send_signal(signal.SIGHUP)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 129, err
    n = stopped_message(err, "stopped by SIGHUP")
    assert len(decoded(tmp_path / "a.webp")) == n and temps() == []


def test_animate_takes_every_scene_and_device_flag_of_render():
    import argparse

    from vkparallax.cli.common import add_device_arguments, add_scene_arguments

    shared = argparse.ArgumentParser(add_help=False)
    add_scene_arguments(shared)
    add_device_arguments(shared)
    sub = build_parser()._subparsers._group_actions[0].choices
    render = {a.dest: a for a in sub["render"]._actions}
    animate = {a.dest: a for a in sub["animate"]._actions}
    for a in [*shared._actions, render["backend"]]:
        assert a.dest in animate, a.dest
        assert animate[a.dest].option_strings == a.option_strings, a.dest
        assert animate[a.dest].default == a.default, a.dest
    assert os.environ.get("VKPARALLAX_NO_SUCH") is None
