"""--shading pbr in the commands beyond render: animate's `environment` preset, bench's
--shadings axis (what pbr costs against lab, side by side), batch jobs writing .exr and
16-bit PNG by extension. (The scene flags reaching every command: tests/test_flags.py.)"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from vkparallax.animate.presets import preset
from vkparallax.cli import main
from vkparallax.output import read_exr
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
