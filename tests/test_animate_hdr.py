"""animate's frame folders as `render` writes HDR and 16-bit images: `--frame-format exr`
(linear radiance, half or float) and `--bit-depth 16` PNG frames equal `render -o x.exr` /
`render --bit-depth 16` of each frame's scene exactly; bad combinations are one line, exit 2,
nothing written; --resume knows the format; a stop signal keeps the finished frames."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from vkparallax.cli import build_parser, main
from vkparallax.imageio.exr import read_exr
from vkparallax.imageio.read import read_image
from vkparallax.scene import command_flags

SIZE = ["--size", "32x24"]


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    """Prefiltered environments go to a temporary cache, not the user's."""
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))


def timeline_of(argv: list[str]) -> object:
    from vkparallax.cli.animate import build_timeline
    from vkparallax.cli.common import material_from_args

    args = build_parser().parse_args(["animate", "-o", "x/", *argv])
    return build_timeline(args, material_from_args(args))


def frames_of(folder: Path, suffix: str) -> list[Path]:
    return sorted(folder.glob(f"frame_*{suffix}"))


@pytest.mark.parametrize(
    "clip,exr_type",
    [
        (["--preset", "environment", "--shading", "pbr"], "half"),
        (["--preset", "orbit", "--shading", "pbr", "--tonemap", "aces"], "float"),
        (["--preset", "light"], "half"),  # lab: its unclamped colour
    ],
)
def test_exr_frames_equal_render_exr(tmp_path, clip, exr_type):
    argv = [*clip, "--frames", "3", *SIZE]
    out = tmp_path / "frames"
    flags = ["--frame-format", "exr", "--exr-type", exr_type]
    assert main(["animate", "-o", f"{out}/", *argv, *flags]) == 0
    got = frames_of(out, ".exr")
    assert [p.name for p in got] == [f"frame_{k:05d}.exr" for k in range(3)]
    scenes = list(timeline_of(argv))
    assert len({s for s in scenes}) == 3  # the clip moves
    for k, scene in enumerate(scenes):
        ref = tmp_path / f"render-{k}.exr"
        assert main(["render", "-o", str(ref), "--exr-type", exr_type, *command_flags(scene)]) == 0
        a, b = read_exr(got[k]), read_exr(ref)
        assert a.dtype == b.dtype == (np.float16 if exr_type == "half" else np.float32)
        assert np.array_equal(a, b), k


@pytest.mark.parametrize("clip", [["--preset", "environment", "--shading", "pbr"], []])
def test_16_bit_png_frames_equal_render_bit_depth_16(tmp_path, clip):
    argv = [*clip, "--frames", "3", *SIZE]
    out = tmp_path / "frames"
    assert main(["animate", "-o", str(out), *argv, "--bit-depth", "16"]) == 0
    got = frames_of(out, ".png")
    assert len(got) == 3
    for k, scene in enumerate(timeline_of(argv)):
        ref = tmp_path / f"render-{k}.png"
        assert main(["render", "-o", str(ref), "--bit-depth", "16", *command_flags(scene)]) == 0
        a, b = read_image(got[k]).data, read_image(ref).data
        assert a.dtype == np.uint16 and np.array_equal(a, b), k


def test_reference_backend_writes_exr_frames(tmp_path):
    out = tmp_path / "r"
    argv = ["--backend", "reference", "--frames", "2", "--size", "16x12", "--shading", "pbr"]
    assert main(["animate", "-o", str(out), *argv, "--frame-format", "exr"]) == 0
    for k, scene in enumerate(timeline_of(argv)):
        ref = tmp_path / f"ref-{k}.exr"
        flags = ["--backend", "reference", *command_flags(scene)]
        assert main(["render", "-o", str(ref), *flags]) == 0
        assert np.array_equal(read_exr(out / f"frame_{k:05d}.exr"), read_exr(ref))


@pytest.mark.parametrize(
    "argv,words",
    [
        (["-o", "{tmp}/a.mp4", "--bit-depth", "16"], ["--bit-depth 16", "folder"]),
        (["-o", "{tmp}/a.gif", "--frame-format", "exr"], ["--frame-format exr", "folder"]),
        (["-o", "{tmp}/f/", "--exr-type", "float"], ["--exr-type", "--frame-format exr"]),
        (["-o", "{tmp}/f/", "--frame-format", "exr", "--bit-depth", "16"], ["--bit-depth"]),
        (["-o", "{tmp}/f/", "--bit-depth", "16", "--caption", "{frame}"], ["--caption"]),
        (["-o", "{tmp}/f/", "--frame-format", "tiff"], ["--frame-format"]),
        (["-o", "{tmp}/f/", "--bit-depth", "12"], ["--bit-depth"]),
    ],
)
def test_bad_combinations_are_one_line_and_leave_nothing(tmp_path, capsys, argv, words):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    before = sorted(tmp_path.iterdir())
    assert main(["animate", *SIZE, "--frames", "2", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, (w, err)
    assert sorted(tmp_path.iterdir()) == before


def test_exr_frames_without_the_bindings_name_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "OpenEXR", None)  # import OpenEXR -> ImportError
    before = sorted(tmp_path.iterdir())
    assert main(["animate", "-o", str(tmp_path / "f"), "--frame-format", "exr", *SIZE]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "vkparallax[exr]" in err, err
    assert sorted(tmp_path.iterdir()) == before


def test_resume_knows_the_frame_format(tmp_path, capsys):
    out = tmp_path / "f"
    argv = ["animate", "-o", str(out), "--preset", "light", "--frames", "4", *SIZE]
    exr = [*argv, "--frame-format", "exr"]
    assert main(exr) == 0
    first = {p.name: read_exr(p) for p in out.iterdir()}
    (out / "frame_00001.exr").unlink()
    mtime = (out / "frame_00000.exr").stat().st_mtime_ns
    capsys.readouterr()
    assert main([*exr, "--resume"]) == 0
    assert "4 frames (3 kept, 1 new)" in capsys.readouterr().err
    assert (out / "frame_00000.exr").stat().st_mtime_ns == mtime
    for name, a in first.items():
        assert np.array_equal(read_exr(out / name), a), name
    # 8-bit PNG frames are not 16-bit ones: resuming at 16 bits renders every frame again
    png = tmp_path / "p"
    assert main(["animate", "-o", str(png), *argv[3:]]) == 0
    capsys.readouterr()
    assert main(["animate", "-o", str(png), *argv[3:], "--bit-depth", "16", "--resume"]) == 0
    assert "4 frames, " in capsys.readouterr().err
    assert all(read_image(p).data.dtype == np.uint16 for p in frames_of(png, ".png"))


def test_sigterm_keeps_the_finished_exr_frames(tmp_path):
    folder = tmp_path / "f"
    argv = [sys.executable, "-m", "vkparallax", "animate", "-o", str(folder), "--frame-format"]
    argv += ["exr", "--preset", "orbit", "--frames", "5000", "--size", "64x48"]
    env = {k: v for k, v in os.environ.items() if k != "VKPARALLAX_VALIDATE"}
    proc = subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 60
    while not (folder.is_dir() and len(frames_of(folder, ".exr")) >= 3):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"animate ended or stalled before 3 frames: {proc.stderr.read()}")
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].endswith("--resume continues)"), err
    names = sorted(p.name for p in folder.iterdir())
    n = len(names)
    assert names == [f"frame_{k:05d}.exr" for k in range(n)]  # whole frames, no temp file
    for p in folder.iterdir():
        assert read_exr(p).shape == (48, 64, 4)
