"""`vkparallax bench`: the structure of its files on a tiny sweep, its one-line usage errors,
Ctrl-C keeping what was measured, the peer missing, and the pure helpers. No test asserts on a
timing (SPEC §5): timings on a shared CPU are noise; only their presence and shape are checked."""

from __future__ import annotations

import csv
import json
import re
import sys
import tempfile
from pathlib import Path

import pytest
from conftest import skip_or_fail

from vkparallax.bench import config, files, targets
from vkparallax.bench.measure import Bench, exact_scene, quality_scene
from vkparallax.cli import main
from vkparallax.errors import UsageError
from vkparallax.scene import Scene

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--sizes", "64x48", "--steps", "4,8", "--repeat", "2", "--warmup", "1", "--methods", "pom"]
FAST = ["--target-size", "64x48", "--no-progress"]


def _strict_json(path: Path) -> dict:
    def bad(c: str) -> None:
        raise AssertionError(f"non-standard JSON constant {c} in {path}")

    return json.loads(path.read_text(), parse_constant=bad)


def _outputs(tmp_path: Path) -> tuple[list[str], dict[str, Path]]:
    paths = {k: tmp_path / f"b.{e}" for k, e in (("csv", "csv"), ("json", "json"), ("plot", "png"))}
    return [
        "--csv",
        str(paths["csv"]),
        "--json",
        str(paths["json"]),
        "--plot",
        str(paths["plot"]),
    ], paths


def _validation_errors() -> list[str]:
    from vkparallax.vk.context import VALIDATION_LOG

    return [m for s, m in VALIDATION_LOG if s == "error"]


def test_tiny_sweep_writes_csv_json_plot(tmp_path, capsys):
    flags, paths = _outputs(tmp_path)
    before = len(_validation_errors())
    rc = main(["bench", *TINY, "--modes", "2,3", "--views", "default,grazing", *FAST, *flags])
    assert rc == 0
    assert _validation_errors()[before:] == []
    out = capsys.readouterr().out
    assert "gpu ms" in out and "targets:" in out and "each halving" in out

    # 2 views x (mode 2 once + mode 3 at two step sizes)
    with open(paths["csv"], newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0].keys()) == files.CSV_COLUMNS
    assert len(rows) == 6
    assert {r["view"] for r in rows} == {"default", "grazing"}
    assert sorted(r["samples"] for r in rows if r["mode"] == "3") == ["4", "4", "8", "8"]
    assert all(r["samples"] == "" for r in rows if r["mode"] == "2")
    for r in rows:
        assert float(r["vk_wall_min"]) <= float(r["vk_wall_median"]) <= float(r["vk_wall_max"])
        assert r["frames"] == "2"
        assert float(r["quality_uv_err_mean"]) >= 0
        assert r["reference_status"] == "ok" and float(r["reference_wall_median"]) > 0
        assert r["peer_status"] in ("ok", "not installed") or r["peer_status"].startswith("no EGL")

    doc = _strict_json(paths["json"])
    assert doc["schema"] == files.SCHEMA
    assert doc["interrupted"] is False
    assert doc["points_measured"] == doc["points_planned"] == 6
    assert doc["device"]["name"] and doc["device"]["driver_version"]
    m = doc["machine"]
    for key in ("cpu", "threads", "vkparallax_version", "python", "date"):
        assert m[key], key
    sweep = doc["parameters"]["sweep"]
    assert sweep["sizes"] == ["64x48"] and sweep["steps"] == [4, 8] and sweep["repeat"] == 2
    assert doc["parameters"]["base_scene"]["eye"] == list(Scene().eye)
    assert set(doc["parameters"]["views"]) == {"default", "grazing"}
    assert doc["command"].startswith("vkparallax bench --sizes 64x48 --steps 4,8")
    p = doc["points"][0]
    assert set(p) >= {"point", "vk_wall", "vk_gpu", "vk_host", "quality", "peer", "reference"}
    assert set(p["vk_wall"]) == {"median", "min", "max", "n"}
    # host overhead, pom vs bump, the six peer cases, numpy, pixels, samples, threads
    assert len(doc["targets"]) == 12
    assert {t["verdict"] for t in doc["targets"]} <= {"PASS", "MISS", "n/a", "info"}
    peer = [t for t in doc["targets"] if t["name"].startswith("vs OpenGL peer")]
    assert len(peer) == 6 and all("PSNR" in t["measured"] or "not" in t["measured"] for t in peer)

    from PIL import Image

    with Image.open(paths["plot"]) as im:
        assert im.format == "PNG" and im.width > 400


def test_quick_defaults_go_to_out_folder(tmp_path, monkeypatch):
    """--quick chooses small presets; files land in --out (default bench-out/)."""
    monkeypatch.chdir(tmp_path)
    args = ["bench", "--quick", *TINY, "--modes", "3", "--views", "down", *FAST]
    assert main([*args, "--no-reference", "--no-quality", "--no-targets", "--no-peer"]) == 0
    for name in ("bench.csv", "bench.json", "bench.png"):
        assert (tmp_path / "bench-out" / name).stat().st_size > 0
    doc = _strict_json(tmp_path / "bench-out" / "bench.json")
    assert doc["parameters"]["sweep"]["quick"] is True
    assert doc["points"][0]["peer"]["status"] == "off"
    assert doc["targets"] == []


def test_ctrl_c_keeps_and_writes_what_was_measured(tmp_path, monkeypatch, capsys):
    flags, paths = _outputs(tmp_path)
    calls = {"n": 0}
    real = Bench.vk_frame

    def interrupting(self, scene, material):
        calls["n"] += 1
        if calls["n"] > 5:  # 3 points: 3 warm-up frames, then round 1 of 2 partly done
            raise KeyboardInterrupt
        return real(self, scene, material)

    monkeypatch.setattr(Bench, "vk_frame", interrupting)
    rc = main(["bench", *TINY, "--modes", "3", "--steps", "4,8,16", "--views", "default",
               *FAST, "--no-peer", *flags])  # fmt: skip
    assert rc == 130
    assert "interrupted" in capsys.readouterr().err
    doc = _strict_json(paths["json"])
    assert doc["interrupted"] is True
    assert doc["points_planned"] == 3
    assert doc["points_measured"] == 2  # the two points with a timed frame
    assert all(p["vk_wall"]["n"] == 1 for p in doc["points"])
    with open(paths["csv"], newline="") as f:
        assert len(list(csv.DictReader(f))) == 2
    assert paths["plot"].exists()


def test_missing_moderngl_says_not_installed(tmp_path, monkeypatch):
    from vkparallax.bench.peer_gl import open_peer

    monkeypatch.setitem(sys.modules, "moderngl", None)  # import raises ImportError
    assert open_peer() == (None, "not installed")
    flags, paths = _outputs(tmp_path)
    args = [*TINY, "--modes", "3", "--views", "default", *FAST, "--no-reference", "--no-quality"]
    assert main(["bench", *args, *flags]) == 0
    with open(paths["csv"], newline="") as f:
        assert {r["peer_status"] for r in csv.DictReader(f)} == {"not installed"}
    doc = _strict_json(paths["json"])
    peer_target = next(t for t in doc["targets"] if "peer" in t["name"])
    assert peer_target["verdict"] == "n/a" and peer_target["measured"] == "not installed"


def test_peer_draws_the_vulkan_image():
    """The GL peer (the quad as two triangles, implicit derivatives without parallax) renders
    what the compute shader renders: all modes, both step modes, three cameras."""
    import numpy as np

    from vkparallax.bench.peer_gl import open_peer
    from vkparallax.reference import image_metrics
    from vkparallax.render import Renderer
    from vkparallax.textures import load_material

    peer, why = open_peer()
    if peer is None:
        skip_or_fail(f"GL peer unavailable: {why}")
    mat = load_material("bricks")
    try:
        with Renderer() as r:
            for mode in range(4):
                for extra in (
                    {},
                    {"step_size": 1 / 16},
                    {"eye": (0.0, 0.35, 2.2)},  # the bench's grazing peer camera
                    {"max_samples": 128, "eye": (0.7, 0.9, -1.6)},
                ):
                    s = Scene(width=96, height=64, mode=mode, **extra)
                    a, b = r.render(s, mat), peer.render(s, mat)
                    assert image_metrics(a, b).psnr >= 45.0, (mode, extra)
                    out = np.empty_like(b)  # read_into a preallocated array
                    assert peer.render(s, mat, out=out) is out and np.array_equal(out, b)
    finally:
        peer.close()


@pytest.mark.parametrize(
    "flags, needle",
    [
        (["--steps", "0"], "--steps"),
        (["--steps", "4,abc"], "--steps"),
        (["--steps", "1/9000"], "--steps"),
        (["--sizes", "640"], "--sizes"),
        (["--modes", "5"], "--modes"),
        (["--methods", "nope"], "--methods"),
        (["--views", "sideways"], "--views"),
        (["--materials", "no-such-material"], "no-such-material"),
        (["--repeat", "0"], "--repeat"),
        (["--warmup", "-1"], "--warmup"),
        (["--plot", "out.jpg"], "--plot"),
        (["--csv", "/nonexistent-dir/x.csv"], "--csv"),
        (["--target-size", "big"], "--target-size"),
        (["--step-mode", "sometimes"], "--step-mode"),
        (["--passes", "normals"], "--passes"),
        (["--passes", "all", "--no-targets"], "--passes is a target"),
    ],
)
def test_bad_flags_are_one_line_usage_errors(flags, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["bench", *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith("vkparallax: error:") and needle in err


def test_parse_steps_accepts_counts_and_step_sizes():
    assert config.parse_steps("64") == 64
    assert config.parse_steps("1/32") == 32
    assert config.parse_steps("0.25") == 4
    assert config.parse_list("4,8,4", "--steps", config.parse_steps) == [4, 8]
    with pytest.raises(UsageError, match="--steps"):
        config.parse_list("", "--steps", config.parse_steps)


def test_expand_measures_modes_without_parallax_once():
    cfg = config.SweepConfig(
        sizes=[(8, 8), (16, 8)],
        steps=[4, 8, 16],
        modes=[0, 1, 2, 3],
        methods=["pom"],
        materials=["bricks"],
        views=["default", "down"],
    )
    pts = config.expand(cfg)
    assert len(pts) == 2 * 2 * (1 + 3 + 1 + 3)
    assert all(p.samples is None for p in pts if p.mode in (0, 2))
    s = pts[1].scene(Scene())
    assert s.step_size == pytest.approx(1 / 4) and s.mode == 1
    down = next(p for p in pts if p.view == "down").scene(Scene())
    assert down.eye == config.VIEWS["down"]["eye"]
    maxed = config.Point(8, 8, "bricks", "default", 3, "pom", 64, "max").scene(Scene())
    assert maxed.step_size is None and maxed.max_samples == 64


def test_exact_and_quality_scenes():
    s = Scene(width=1920, height=1080, mode=2, step_size=1 / 64)
    e = exact_scene(s)
    assert e.mode == 3 and e.step_size is None
    assert exact_scene(s.replace(step_size=1 / 8)) == e  # one exact render per series
    q = quality_scene(s, 640 * 480)
    assert q.width * q.height <= 640 * 480 * 1.01 and abs(q.width / q.height - 16 / 9) < 0.01
    assert quality_scene(s, 0) is s


def test_loglog_exponent():
    assert targets.loglog_exponent([1, 2, 4, 8], [3, 6, 12, 24]) == pytest.approx(1.0)
    assert targets.loglog_exponent([1, 4], [2, 4]) == pytest.approx(0.5)
    assert targets.loglog_exponent([5, 5], [1, 2]) is None


def test_json_is_strict_about_non_finite_numbers():
    assert files._jsonable({"a": float("inf"), "b": [float("nan"), 1.5]}) == {
        "a": "inf",
        "b": [None, 1.5],
    }


def test_peer_block_and_flags():
    """The peer's own block packs a scene; its flag bits mean what glsl/abi.glsl says."""
    import numpy as np

    from vkparallax.bench import peer_glsl

    src = (ROOT / "glsl" / "abi.glsl").read_text()
    for name in ("F_BUMP", "F_PARALLAX", "F_SPECULAR", "F_PHONG", "F_FIXED_STEP"):
        assert f"#define {name} {getattr(peer_glsl, name)}\n" in src
    names = re.findall(r"\b(?:vec[234]|mat4|float|int)\s+(\w+)\s*;", peer_glsl.uniform_block())
    assert names == list(peer_glsl.PEER_DTYPE.names)
    rec = np.zeros((), peer_glsl.PEER_DTYPE)
    sizes = {"color": (8, 8), "normal": (8, 8), "height": (4, 4)}
    peer_glsl.pack(rec, Scene(width=30, height=20), height_scale=0.05, sizes=sizes)
    assert rec["eye"][1] == pytest.approx(1.2) and rec["min_samples"] == 8
    # the matrix maps SPEC's pixel rays: the quad's centre seen from the default camera lands
    # on the image's centre column (x = 0 in clip space), below the middle row (y_ndc > 0 in
    # the flipped clip space: image rows run down)
    clip = rec["mvp"].T @ np.array([0.0, 0.0, 0.0, 1.0])
    assert abs(clip[0]) < 1e-6 and clip[1] / clip[3] > 0
    assert peer_glsl.flags(Scene(mode=2)) == peer_glsl.F_BUMP | peer_glsl.F_SPECULAR
    assert peer_glsl.unsupported(Scene(shadows="hard"))


def test_reference_for_targets_only(tmp_path):
    flags, paths = _outputs(tmp_path)
    args = [*TINY, "--modes", "3", "--views", "down", *FAST, "--no-peer", "--no-quality"]
    assert main(["bench", *args, "--reference", "targets", *flags]) == 0
    with open(paths["csv"], newline="") as f:
        assert {r["reference_status"] for r in csv.DictReader(f)} == {"off"}
    doc = _strict_json(paths["json"])
    numpy_target = next(t for t in doc["targets"] if "numpy" in t["name"])
    assert numpy_target["verdict"] in ("PASS", "MISS") and numpy_target["value"] > 0
    assert "--reference targets" in doc["command"]


def test_scene_features_the_baselines_lack_are_na_not_errors(tmp_path):
    """--shadows hard: the shader draws it, the peer and the numpy reference say n/a."""
    flags, paths = _outputs(tmp_path)
    args = [*TINY, "--modes", "3", "--views", "down", *FAST, "--shadows", "hard"]
    assert main(["bench", *args, *flags]) == 0
    doc = _strict_json(paths["json"])
    p = doc["points"][0]
    assert p["vk_wall"]["n"] == 2
    assert p["peer"]["status"].startswith("n/a") or p["peer"]["status"] == "not installed"
    assert p["reference"]["status"] == "n/a" and p["quality"]["status"] == "n/a"
    numpy_target = next(t for t in doc["targets"] if "numpy" in t["name"])
    assert numpy_target["verdict"] == "n/a"


def test_passes_measure_the_frame_with_the_pass_buffer_against_without(tmp_path, capsys):
    """--passes: one reported target, the frames with and without the pass buffer (and with
    the passes written) interleaved, their ratios and medians in the JSON; the command line
    repeats it; it asks for the targets as --costs does."""
    flags, paths = _outputs(tmp_path)
    args = [*TINY, "--modes", "3", "--views", "down", "--no-peer"]
    args += ["--no-quality", "--reference", "off", "--threads", "off", "--no-progress"]
    assert main(["bench", *args, "--target-size", "48x32", "--passes", "normal,depth", *flags]) == 0
    assert "--passes normal,depth: frame with the pass buffer vs without" in capsys.readouterr().out
    doc = _strict_json(paths["json"])
    (t,) = [t for t in doc["targets"] if t["name"].startswith("--passes")]
    assert t["verdict"] == "info" and t["value"] > 0 and "(48x32)" in t["name"]
    d = t["detail"]
    assert d["passes"] == ["normal", "depth"] and d["by"] in ("gpu", "wall")
    assert len(d["pairs"]) == 2 and d["wall_ratio"] > 0 and d["written_wall_ratio"] > 0
    assert set(d["medians_ms"]) == {"without", "with", "written"}
    assert all(v > 0 for v in d["medians_ms"].values())
    assert "--passes normal,depth" in doc["command"]
    assert not list(Path(tempfile.gettempdir()).glob("vkparallax-bench-passes-*"))
