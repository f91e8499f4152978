"""The command line of SPEC §4: outputs, --help, and every bad input giving one line on
stderr, the right exit code, no traceback and no file left behind."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]


def vkp(*args: str, env: dict | None = None, cwd: Path | None = None):
    e = dict(os.environ, PYTHONPATH=str(ROOT))
    e.update(env or {})
    return subprocess.run(
        [sys.executable, "-m", "vkparallax", *args],
        capture_output=True,
        text=True,
        env=e,
        cwd=cwd,
        timeout=120,
    )


def test_render_writes_png(tmp_path):
    out = tmp_path / "a.png"
    r = vkp("render", "-o", str(out), "--size", "64x48")
    assert r.returncode == 0, r.stderr
    img = Image.open(out)
    assert img.size == (64, 48) and img.mode == "RGBA"
    assert list(tmp_path.iterdir()) == [out]  # no temp files left


def test_render_grid(tmp_path):
    out = tmp_path / "g.png"
    r = vkp("render", "--grid", "-o", str(out), "--size", "80x60")
    assert r.returncode == 0, r.stderr
    a = np.asarray(Image.open(out))
    assert a.shape == (120, 160, 4)
    # four different quadrants, each with its white-on-black label in the top-left corner
    quads = [a[:60, :80], a[:60, 80:], a[60:, :80], a[60:, 80:]]
    assert all(not np.array_equal(quads[0], q) for q in quads[1:])


def test_help_lists_flags_with_defaults():
    r = vkp("render", "--help")
    assert r.returncode == 0
    for flag in [
        "--eye",
        "--target",
        "--fov",
        "--light",
        "--background",
        "--mode",
        "--method",
        "--min-samples",
        "--max-samples",
        "--step-size",
        "--height-scale",
        "--tiling",
        "--size",
        "--device",
        "--grid",
        "--material",
        "--color",
        "--normal",
        "--height",
        "--no-specular",
        "--specular-model",
        "--shininess",
        "--ambient",
        "--diffuse",
        "--shading-normal",
        "--normal-convention",
        "--invert-height",
    ]:
        assert flag in r.stdout, flag
    for default in [
        "default: 0,1.2,2.2",
        "default: 0.5,1,0.7",
        "default: 800x600",
        "default: 45",
        "default: pom",
        "default: 32",
        "default: 8",
    ]:
        assert default in " ".join(r.stdout.split()), default


def _assert_clean_error(r, code: int, *needles: str, out: Path | None = None):
    assert r.returncode == code, (r.returncode, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    for n in needles:
        assert n.lower() in lines[0].lower(), (n, lines[0])
    if out is not None:
        assert not out.exists()
        assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]


BAD = [
    (["--size", "0x10"], 2, "--size"),
    (["--size", "-5x10"], 2, "--size"),
    (["--size", "20000x100"], 2, "--size"),
    (["--size", "abc"], 2, "--size"),
    (["--fov", "abc"], 2, "--fov"),
    (["--fov", "inf"], 2, "--fov"),
    (["--height-scale", "nan"], 2, "--height-scale"),
    (["--eye", "1,2"], 2, "--eye"),
    (["--material", "nope"], 2, "nope"),
    (["--min-samples", "64", "--max-samples", "8"], 2, "--min-samples"),
    (["--mode", "7"], 2, "--mode"),
    (["--bogus"], 2, "--bogus"),
    (["--eye", "0,0,0", "--target", "0,0,0"], 2, "--eye"),
]


@pytest.mark.parametrize("args,code,needle", BAD, ids=[" ".join(b[0]) for b in BAD])
def test_bad_flags(tmp_path, args, code, needle):
    out = tmp_path / "x.png"
    _assert_clean_error(vkp("render", "-o", str(out), *args), code, needle, out=out)


def test_missing_texture_file(tmp_path):
    out = tmp_path / "x.png"
    r = vkp(
        "render",
        "-o",
        str(out),
        "--color",
        str(tmp_path / "missing.png"),
        "--normal",
        str(tmp_path / "missing_n.png"),
    )
    _assert_clean_error(r, 1, "missing", out=out)


def test_not_an_image(tmp_path):
    bad = tmp_path / "notes.png"
    bad.write_text("this is not a PNG")
    out = tmp_path / "x.png"
    _assert_clean_error(
        vkp("render", "-o", str(out), "--height", str(bad)), 1, "notes.png", out=out
    )


def test_unreadable_texture(tmp_path):
    if os.geteuid() == 0:
        # root reads anything: use a directory where a file is expected instead
        bad = tmp_path / "dir.png"
        bad.mkdir()
    else:
        bad = tmp_path / "locked.png"
        Image.new("L", (4, 4)).save(bad)
        bad.chmod(0)
    out = tmp_path / "x.png"
    _assert_clean_error(vkp("render", "-o", str(out), "--height", str(bad)), 1, bad.name, out=out)


def test_output_folder_missing(tmp_path):
    out = tmp_path / "no" / "such" / "x.png"
    _assert_clean_error(vkp("render", "-o", str(out)), 2, "does not exist")


def test_no_vulkan_driver(tmp_path):
    fake = tmp_path / "none.json"
    fake.write_text(
        '{"file_format_version": "1.0.0", "ICD": {"library_path": '
        '"/nonexistent/libnothing.so", "api_version": "1.3.0"}}'
    )
    out = tmp_path / "x.png"
    r = vkp(
        "render",
        "-o",
        str(out),
        env={
            "VK_DRIVER_FILES": str(fake),
            "VK_ICD_FILENAMES": str(fake),
            "VKPARALLAX_VALIDATE": "0",
        },
    )
    _assert_clean_error(r, 1, "mesa-vulkan-drivers", out=out)


def test_debug_shows_traceback(tmp_path):
    r = vkp("render", "-o", str(tmp_path / "x.png"), "--material", "nope", "--debug")
    assert r.returncode != 0 and "Traceback" in r.stderr


def test_python_api_matches_cli(tmp_path, renderer, materials):
    from vkparallax import Scene

    out = tmp_path / "a.png"
    assert vkp("render", "-o", str(out), "--size", "96x64", "--mode", "1").returncode == 0
    api = renderer.render(
        Scene(width=96, height=64, mode=1, **materials["bricks"].defaults), materials["bricks"]
    )
    assert np.array_equal(np.asarray(Image.open(out)), api)
