"""The methods' command line: --method and the shading flags reach the Scene, --depth-out
writes the hit depth (.npy float32 / 16-bit .png), bad values are one-line usage errors."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
from PIL import Image

from vkparallax.cli import main
from vkparallax.cli.common import add_scene_arguments, given_scene
from vkparallax.imageio.write import DEPTH_PNG_MAX
from vkparallax.scene import METHODS, Scene, resolve


def _scene(*argv: str) -> Scene:
    p = argparse.ArgumentParser()
    add_scene_arguments(p)
    return resolve(given_scene(p.parse_args(list(argv))))


def test_flags_reach_the_scene():
    s = _scene(
        "--method", "secant", "--refine-steps", "7", "--shadows", "soft",
        "--shadow-softening", "2.5", "--lod-threshold", "3", "--samples-from", "footprint",
        "--silhouette",
    )  # fmt: skip
    assert (s.method, s.refine_steps, s.shadows, s.shadow_softening) == ("secant", 7, "soft", 2.5)
    assert (s.lod_threshold, s.samples_from, s.silhouette) == (3.0, "footprint", True)
    d = _scene()
    assert d == Scene() and d.method == "pom"  # SPEC: --method pom (default)
    for m in METHODS:
        assert _scene("--method", m).method == m


@pytest.mark.parametrize(
    "flags, needle",
    [
        (["--method", "nope"], "--method"),
        (["--shadows", "dark"], "--shadows"),
        (["--refine-steps", "99"], "--refine-steps"),
        (["--samples-from", "area"], "--samples-from"),
        (["--shadow-softening", "-1"], "--shadow-softening"),
        (["--lod-threshold", "inf"], "--lod-threshold"),
        (["--depth-out", "d.tif"], "--depth-out"),
        (["--depth-out", "d.npy", "--grid"], "--depth-out"),
    ],
)
def test_bad_values_are_one_line_usage_errors(flags, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["render", "-o", "x.png", "--size", "32x24", *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err and needle in err, err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("method", ["pom", "cone"])
def test_depth_out_npy_and_png(renderer, materials, method, tmp_path, capsys):
    base = ["render", "--size", "96x72", "--method", method, "--material", "bricks"]
    assert main([*base, "-o", str(tmp_path / "a.png"), "--depth-out", str(tmp_path / "d.npy")]) == 0
    assert main([*base, "-o", str(tmp_path / "b.png"), "--depth-out", str(tmp_path / "d.png")]) == 0
    capsys.readouterr()
    hits = renderer.render_hits(Scene(width=96, height=72, method=method), materials["bricks"])
    d = np.load(tmp_path / "d.npy")
    assert d.dtype == np.float32 and d.shape == (72, 96)
    np.testing.assert_array_equal(np.isnan(d), ~hits.mask)
    np.testing.assert_allclose(d[hits.mask], hits.depth[hits.mask], atol=1e-7)
    img = Image.open(tmp_path / "d.png")
    q = np.asarray(img)
    assert q.dtype == np.uint16 and q.shape == (72, 96)
    assert (q[~hits.mask] == 65535).all()
    hs = materials["bricks"].height_scale
    want = np.rint(hits.depth[hits.mask] / hs * DEPTH_PNG_MAX)
    assert np.abs(q[hits.mask] - want).max() <= 1
    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "b.png")), hits.image)


def test_reference_backend_renders_every_method(tmp_path, capsys):
    for m in ("offset", "relief", "exact"):
        out = tmp_path / f"{m}.png"
        argv = ["render", "--backend", "reference", "--method", m, "--size", "32x24"]
        assert main([*argv, "-o", str(out)]) == 0
        assert Image.open(out).size == (32, 24)
    capsys.readouterr()
