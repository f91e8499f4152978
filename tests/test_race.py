"""The race and the tap ceiling (vkparallax/bench/race.py, ceiling.py): the GL peer's relief
variant and hit output agree with the Vulkan renderer, the per-pixel tap counts are what each
method's definition implies, the ceiling kernel runs validation-clean, and `bench --race
--ceiling` reports their targets. No timing is asserted (spec §5)."""

from __future__ import annotations

import json

import numpy as np
from conftest import skip_or_fail

from vkparallax.bench import race
from vkparallax.bench.ceiling import TapCeiling, march_rate
from vkparallax.cli import main
from vkparallax.reference import hit_metrics, image_metrics
from vkparallax.scene import Scene


def _peer():
    from vkparallax.bench.peer_gl import open_peer

    peer, why = open_peer()
    if peer is None:
        skip_or_fail(f"GL peer unavailable: {why}")
    return peer


def test_peer_relief_and_hits_match_vulkan(renderer, materials):
    mat = materials["bricks"]
    peer = _peer()
    try:
        for method in ("pom", "relief"):
            s = Scene(width=96, height=64, method=method, max_samples=48, refine_steps=4)
            vk, gl = renderer.render_hits(s, mat), peer.render_hits(s, mat)
            assert image_metrics(vk.image, gl.image).psnr >= 45.0, method
            assert np.array_equal(vk.mask, gl.mask), method
            m = hit_metrics(gl, vk, mat)
            assert m.uv_err_mean < 0.02 and m.uv_err_p95 < 0.1, (method, m)
        assert peer.render_hits(Scene(width=8, height=8, eye=(0, -1, 2)), mat).mask.sum() == 0
    finally:
        peer.close()


def test_taps_counted_per_pixel(renderer, materials):
    """pom at a fixed step: 1 tap at the plane point plus one per layer down to the hit, so
    between 1 and n + 1; without parallax none; relief adds exactly its bisections."""
    mat = materials["bricks"]
    n = 16
    s = Scene(width=64, height=48, step_size=1 / n)
    pom = renderer.render_hits(s, mat)
    t = pom.taps[pom.mask]
    assert t.min() >= 1 and t.max() <= n + 1
    depth_layer = np.ceil(pom.depth[pom.mask] / mat.height_scale * n - 1e-3)
    assert np.all(t >= depth_layer)  # a hit at layer k took at least k taps
    bump = renderer.render_hits(s.replace(mode=2), mat)
    assert bump.taps[bump.mask].max() == 0
    rel = renderer.render_hits(s.replace(method="relief", refine_steps=3), mat)
    refined = (rel.taps - pom.taps)[rel.mask & (pom.taps > 1)]
    assert set(np.unique(refined)) <= {0, 3}  # 3 bisections wherever the search bracketed
    assert march_rate(np.array([[10, 20]]), 1.0) == 30_000.0


def test_ceiling_kernel_runs(renderer, materials):
    c = TapCeiling(renderer, materials["bricks"]).measure(64, 32, repeat=1)
    assert c.level0 > 0 and c.mipmapped > 0 and c.as_dict()["size"] == "64x32"


def test_within_share(materials):
    from vkparallax.hits import Hits

    mat = materials["bricks"]
    wh = mat.texture_levels()["height"].size[0]
    uv = np.zeros((1, 4, 2), np.float32)
    off = uv.copy()
    off[0, :, 0] = np.array([0.1, 0.4, 0.6, 2.0]) / wh  # texels off
    mask = np.ones((1, 4), bool)
    img = np.zeros((1, 4, 4), np.uint8)
    d = np.zeros((1, 4), np.float32)
    share = race.within(Hits(img, off, d, mask), Hits(img, uv, d, mask), mat)
    assert share == 0.5


def test_bench_race_and_ceiling_targets(tmp_path):
    peer = _peer()
    peer.close()
    out = tmp_path / "b.json"
    argv = ["bench", "--sizes", "32x24", "--steps", "8", "--modes", "3", "--methods", "pom"]
    argv += ["--views", "default", "--repeat", "1", "--warmup", "0", "--no-quality"]
    argv += ["--reference", "off", "--threads", "off", "--target-size", "96x64", "--no-progress"]
    argv += ["--race", "--ceiling", "--json", str(out), "--out", str(tmp_path)]
    assert main(argv) == 0
    doc = json.loads(out.read_text())
    names = [t["name"] for t in doc["targets"]]
    assert sum(n.startswith("race ") for n in names) == 6  # 2 views x 3 levels
    assert sum(n.startswith("tap ceiling ") for n in names) == len(race.CEILING_METHODS)
    first = next(t for t in doc["targets"] if t["name"].startswith("race spec camera"))
    sides = {c["side"] for c in first["detail"]["candidates"]}
    assert sides == {"vulkan", "peer"}
    pom = next(t for t in doc["targets"] if t["name"].startswith("tap ceiling pom"))
    assert pom["verdict"] in ("PASS", "MISS") and pom["detail"]["taps"] > 0


def test_bench_costs_targets(tmp_path):
    """--costs: each closed shape against the quad per surface pixel (judged for the
    sphere), pbr against lab; --costs asks for the targets, --no-targets refuses it."""
    out = tmp_path / "b.json"
    argv = ["bench", "--sizes", "32x24", "--steps", "8", "--modes", "3", "--methods", "pom"]
    argv += ["--views", "default", "--repeat", "1", "--warmup", "0", "--no-quality", "--no-peer"]
    argv += ["--reference", "off", "--threads", "off", "--costs", "--no-progress"]
    argv += ["--json", str(out), "--out", str(tmp_path)]
    assert main([*argv, "--target-size", "64x48"]) == 0
    doc = json.loads(out.read_text())
    shapes = [t for t in doc["targets"] if " vs quad per surface pixel, pom" in t["name"]]
    by = {t["name"].split(" vs ")[0]: t for t in shapes}
    assert set(by) == {"sphere", "cube", "cylinder", "torus"}
    assert by["sphere"]["verdict"] in ("PASS", "MISS") and by["torus"]["verdict"] == "info"
    assert all(t["detail"]["pixels"] > 0 and t["value"] > 0 for t in by.values())
    # what a new view costs (the lists made again every frame): reported beside it
    moving = [t for t in doc["targets"] if t["name"].endswith("a new view every frame (64x48)")]
    assert len(moving) == 1 and moving[0]["verdict"] == "info" and moving[0]["value"] > 0
    pbr = [t for t in doc["targets"] if t["name"].startswith("pbr (studio environment)")]
    assert len(pbr) == 1 and pbr[0]["value"] > 0
    assert main([*argv, "--no-targets"]) == 2


def test_bench_costs_options(tmp_path, capsys):
    """--costs-steady, --costs-methods and --costs-steps (what tools/shapes_speed.py and
    tools/pbr_cost.py measured): each asks for --costs, and each adds its reported targets;
    a bad method or step is one usage error."""
    out = tmp_path / "b.json"
    argv = ["bench", "--sizes", "32x24", "--steps", "8", "--modes", "3", "--methods", "pom"]
    argv += ["--views", "default", "--repeat", "2", "--warmup", "0", "--no-quality", "--no-peer"]
    argv += ["--reference", "off", "--threads", "off", "--no-progress"]
    argv += ["--json", str(out), "--out", str(tmp_path), "--target-size", "48x32"]
    extra = ["--costs-steady", "--costs-methods", "pom,exact", "--costs-steps", "8,16"]
    assert main([*argv, *extra]) == 0
    doc = json.loads(out.read_text())
    names = [t["name"] for t in doc["targets"]]
    assert any(n.startswith("sphere vs quad per surface pixel, pom") for n in names)  # --costs
    steady = [t for t in doc["targets"] if "second frame in a row" in t["name"]]
    assert {t["name"].split(" vs ")[0] for t in steady} == {"sphere", "cube", "cylinder", "torus"}
    assert all(t["verdict"] == "info" and t["value"] > 0 for t in steady)
    methods = [t for t in doc["targets"] if t["name"].startswith("methods vs exact on ")]
    assert len(methods) == 4
    for t in methods:
        assert set(t["detail"]) == {"pom", "exact"}
        assert t["detail"]["exact"]["depth_error"] == 0.0 and t["detail"]["exact"]["miss"] == 0
        assert t["detail"]["pom"]["wall_ms"] > 0
    steps = [t for t in doc["targets"] if ", pom step 1/" in t["name"]]
    assert [t["name"].split("1/")[1].split()[0] for t in steps] == ["8", "16"]
    assert all(t["value"] > 0 and len(t["detail"]["pairs"]) == 2 for t in steps)
    assert "--costs-methods pom,exact --costs-steps 8,16" in doc["command"]
    capsys.readouterr()
    assert main([*argv, "--costs-methods", "nope"]) == 2
    assert "bad value --costs-methods 'nope'" in capsys.readouterr().err
