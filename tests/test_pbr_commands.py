"""--shading pbr in the commands beyond render: animate's `environment` preset, bench's
--shadings axis (what pbr costs against lab, side by side), batch jobs writing .exr and
16-bit PNG by extension. (The scene flags reaching every command: tests/test_flags.py.)"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from vkparallax.animate.presets import preset
from vkparallax.cli import main
from vkparallax.imageio.exr import read_exr
from vkparallax.scene import Scene


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))


def test_environment_preset_turns_the_environment():
    base = Scene(environment="sky", environment_rotation=10.0)
    tl = preset("environment", base, fps=4, frames=4, turns=1.0)
    assert [s.environment_rotation for s in tl] == [10.0, 100.0, 190.0, 280.0]
    assert {s.shading for s in tl} == {"pbr"} and tl.caption(1, 1.0).startswith("environment 100")


def test_animate_environment_clip_frames_differ(tmp_path):
    out = tmp_path / "frames"
    argv = ["animate", "--preset", "environment", "--frames", "3", "--size", "32x24"]
    assert main([*argv, "--caption", "none", "--quiet", "-o", f"{out}/"]) == 0
    frames = sorted(out.glob("*.png"))
    assert len(frames) == 3
    from PIL import Image

    a, b = (np.asarray(Image.open(f)) for f in frames[:2])
    assert not np.array_equal(a, b)


def test_bench_shadings_axis(tmp_path):
    argv = ["bench", "--sizes", "32x24", "--steps", "8", "--modes", "3", "--methods", "pom"]
    argv += ["--views", "default", "--repeat", "1", "--warmup", "0", "--no-peer"]
    argv += ["--no-targets", "--reference", "off", "--no-quality", "--shadings", "lab,pbr"]
    assert main([*argv, "--out", str(tmp_path / "b")]) == 0
    rows = list(csv.DictReader(open(tmp_path / "b" / "bench.csv")))
    assert sorted(r["shading"] for r in rows) == ["lab", "pbr"]
    assert main([*argv[:-2], "--shadings", "lab,phong", "--out", str(tmp_path / "c")]) == 2


def test_batch_writes_exr_and_16_bit_png_by_extension(tmp_path):
    from batchkit import no_temps, run, write

    jobs = write(
        tmp_path / "jobs.toml",
        '[defaults]\nsize = "40x30"\nshading = "pbr"\nenvironment = "sky"\n'
        '[[job]]\noutput = "lin.exr"\nexr_type = "float"\n'
        '[[job]]\noutput = "deep.png"\nbit_depth = 16\ntonemap = "neutral"\n'
        '[[job]]\noutput = "plain.png"\n',
    )
    res = run(jobs, tmp_path / "out", workers=1)
    assert res.exit_code == 0, [r.error for r in res.records if r.error]
    out = tmp_path / "out"
    argv = ["render", "--size", "40x30", "--shading", "pbr", "--environment", "sky"]
    assert main([*argv, "--exr-type", "float", "-o", str(tmp_path / "lin.exr")]) == 0
    got, want = read_exr(out / "lin.exr"), read_exr(tmp_path / "lin.exr")
    assert got.dtype == np.float32 and np.array_equal(got, want)
    deep = ["--bit-depth", "16", "--tonemap", "neutral", "-o", str(tmp_path / "deep.png")]
    assert main([*argv, *deep]) == 0
    assert (out / "deep.png").read_bytes() == (tmp_path / "deep.png").read_bytes()
    assert main([*argv, "-o", str(tmp_path / "plain.png")]) == 0
    assert (out / "plain.png").read_bytes() == (tmp_path / "plain.png").read_bytes()
    no_temps(out)


def _controls(base: Scene | None = None):
    from vkparallax.present.controls import Controls
    from vkparallax.scene import METHODS

    base = base or Scene(height_scale=0.05)
    return Controls(lambda i: base, ["bricks"], METHODS)


def test_view_keys_switch_shading_environment_exposure_roughness_metal():
    """L shading, K environment, Z/X exposure, C/D roughness, B/F metallic."""
    c = _controls(Scene(height_scale=0.05, environment="/data/hall.hdr"))
    assert c.key("L") == "changed" and c.scene.shading == "pbr"
    assert "pbr /data/hall.hdr +0 EV" in c.title()
    seen = [c.scene.environment]
    for _ in range(len(c.environments())):
        c.key("K")
        seen.append(c.scene.environment)
    assert seen[1:4] == ["studio", "sky", "uniform"] and seen[-1] == "/data/hall.hdr"
    c.key("X"), c.key("X"), c.key("Z")
    assert c.scene.exposure == 0.5
    c.key("D")  # from the constant's 0.5
    assert c.scene.roughness == 0.6
    for _ in range(12):
        c.key("F")
    assert c.scene.metallic == 1.0  # clamped
    c.key("C")
    assert "rough 0.5 metal 1" in c.title()
    assert c.key("L") == "changed" and c.scene.shading == "lab"


def test_serve_page_keys_and_environment_choices():
    from vkparallax.errors import SceneError
    from vkparallax.serve import protocol
    from vkparallax.serve.session import Session

    assert set("LKZXCDBF") <= protocol.KEYS
    s = object.__new__(Session)  # only the field checks of a "set" message, no server
    s.controls, s.size = _controls(), (64, 48)
    assert s._set({"environment": "sky", "exposure": 1.0}) == "changed"
    assert s.controls.scene.environment == "sky" and s.controls.scene.exposure == 1.0
    with pytest.raises(SceneError, match="environment"):
        s._set({"environment": "/etc/secret.hdr"})  # a page may not name server files
    assert s.controls.scene.environment == "sky"
