"""The reproductions of the hardening issue, each as the behaviour it must have now: the API
validates like the CLI, a command's outputs are all checked before any work and committed
together, manifests are strict, OS failures are one clean line, compare sees alpha, a
symlinked output keeps its link."""

from __future__ import annotations

import errno
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from vkparallax import Scene, SceneError
from vkparallax.cli import main
from vkparallax.errors import InputError, UsageError, VkParallaxError

SMALL = ["--size", "48x36"]


def _run(*args: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "vkparallax", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        env={**os.environ, **(env or {})},
        timeout=120,
    )


def _one_line(r: subprocess.CompletedProcess, code: int, *needles: str) -> str:
    assert r.returncode == code, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


# -- 2. the API validates exactly as the CLI does ------------------------------------------------
@pytest.mark.parametrize(
    "fields, needle",
    [
        ({"width": 0, "height": 10}, "width"),
        ({"mode": 7}, "mode"),
        ({"eye": (math.nan, 1.0, 2.0)}, "eye"),
        ({"fov": 0}, "fov"),
        ({"max_samples": 10**6}, "max_samples"),
        ({"tiling": 0}, "tiling"),
        ({"method": "magic"}, "method"),
        ({"mode": 1.5}, "mode"),
        ({"specular": "yes"}, "specular"),
        ({"eye": (1, 2)}, "eye"),
        ({"background": (2, 0, 0)}, "background"),
        ({"min_samples": 40, "max_samples": 8}, "min_samples"),
        ({"eye": (0, 0, 0)}, "eye"),
        ({"light": (0, 0, 0)}, "light"),
    ],
)
def test_a_bad_scene_is_one_documented_exception(fields, needle):
    with pytest.raises(SceneError) as e:
        Scene(**fields)
    msg = str(e.value)
    assert "\n" not in msg and needle in msg and "expected" in msg, msg
    assert isinstance(e.value, ValueError) and isinstance(e.value, UsageError)


def test_replace_validates_too():
    with pytest.raises(SceneError, match="fov"):
        Scene().replace(fov=-1)
    with pytest.raises(SceneError, match="unknown scene field"):
        Scene().replace(colour=1)


def test_the_renderer_never_sees_a_bad_scene(renderer, materials):
    """Scene(width=0) used to reach vkBindImageMemory and segfault."""
    with pytest.raises(SceneError):
        renderer.render(Scene(width=0, height=10), materials["bricks"])
    with pytest.raises(SceneError, match="expected a vkparallax.Scene"):
        renderer.render({"width": 8}, materials["bricks"])


# -- 3. all outputs checked before any work, committed together -----------------------------------
def test_a_bad_depth_out_leaves_no_colour_image(tmp_path):
    assert main(["render", *SMALL, "-o", str(tmp_path / "out.png"),
                 "--depth-out", str(tmp_path / "nodir" / "d.png")]) == 2  # fmt: skip
    assert list(tmp_path.iterdir()) == []


def test_depth_out_equal_to_output_is_refused(tmp_path, capsys):
    out = tmp_path / "out.png"
    assert main(["render", *SMALL, "-o", str(out), "--depth-out", str(out)]) == 2
    assert "same file as --output" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_bake_height_out_equal_to_output_is_refused(tmp_path, capsys):
    Image.new("L", (16, 16), 100).save(tmp_path / "h.png")
    out = tmp_path / "nh.png"
    assert main(["bake", str(tmp_path / "h.png"), "-o", str(out), "--height-out", str(out)]) == 2
    assert "same file as --output" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["h.png"]


def test_outputs_are_committed_together_or_not_at_all(tmp_path):
    from vkparallax.output import Outputs

    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    with pytest.raises(RuntimeError), Outputs() as out:
        out.add(a, "--a")
        out.add(b, "--b")
        out.write(a, lambda p: p.write_text("a"))
        raise RuntimeError("the work failed after one output was written")
    assert list(tmp_path.iterdir()) == []
    with Outputs() as out:
        out.add(a, "--a")
        out.add(b, "--b")
        out.write(a, lambda p: p.write_text("a"))
        out.write(b, lambda p: p.write_text("b"))
        assert [p.name for p in tmp_path.iterdir() if not p.name.startswith(".")] == []
    assert a.read_text() == "a" and b.read_text() == "b"


# -- 5. manifests are strict -----------------------------------------------------------------------
@pytest.fixture
def rocks(tmp_path):
    Image.new("L", (8, 8), 128).save(tmp_path / "height.png")
    return tmp_path


@pytest.mark.parametrize(
    "body, needle",
    [
        ('height = "height.png"\ncolour = "height.png"\ncolor = "height.png"', "colour"),
        ('height = "height.png"\ninvert_height = "false"', "invert_height"),
        ('height = "height.png"\nname = 5', "name"),
        ('height = "height.png"\n[defaults]\ntiling = "x"', "tiling"),
        ('height = "height.png"\n[defaults]\nmode = 9', "mode"),
        ('height = "height.png"\n[defaults]\neye = [1, 2]', "eye"),
        ('height = "height.png"\n[defaults]\nwidth = 100', "width"),
        ('height = "height.png"\nhieght = "x"', "hieght"),
    ],
)
def test_a_bad_manifest_is_a_clean_input_error(rocks, body, needle):
    from vkparallax.textures import load_material

    (rocks / "material.toml").write_text(body + "\n")
    with pytest.raises(InputError) as e:
        load_material(str(rocks))
    assert needle in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_one_broken_manifest_does_not_break_the_listing(tmp_path, monkeypatch, capsys):
    good, bad = tmp_path / "good", tmp_path / "bad"
    for d in (good, bad):
        d.mkdir()
        Image.new("L", (8, 8), 128).save(d / "height.png")
    (good / "material.toml").write_text('height = "height.png"\n')
    (bad / "material.toml").write_text('height = "height.png"\n[defaults]\ntiling = "x"\n')
    monkeypatch.setenv("VKPARALLAX_MATERIAL_PATH", str(tmp_path))
    assert main(["materials"]) == 0
    out = capsys.readouterr().out
    assert "good" in out and "bad" in out and "cannot load" in out and "tiling" in out


# -- 8. OS failures and other "internal errors" are one clean line --------------------------------
def test_output_that_is_a_folder(tmp_path):
    (tmp_path / "out.png").mkdir()
    r = _run("render", *SMALL, "-o", "out.png", cwd=tmp_path)
    _one_line(r, 2, "it is a folder")


@pytest.mark.parametrize(
    "err, words",
    [(errno.ENOSPC, "no space left"), (errno.EACCES, "permission denied")],
)
def test_a_failing_write_is_one_line_and_leaves_nothing(tmp_path, err, words):
    from vkparallax.output import atomic_write

    def fail(tmp: Path) -> None:
        tmp.write_bytes(b"partial")
        raise OSError(err, os.strerror(err))

    with pytest.raises(VkParallaxError, match=words):
        atomic_write(tmp_path / "x.png", fail)
    assert list(tmp_path.iterdir()) == []


def test_a_failing_rename_is_one_line(tmp_path, monkeypatch):
    """E.g. another user's file in a sticky folder: the rename is refused."""
    from vkparallax import output

    def refuse(src, dst):
        raise PermissionError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(output.os, "replace", refuse)
    with pytest.raises(VkParallaxError, match="cannot write .*permission denied"):
        output.atomic_write(tmp_path / "x.png", lambda p: p.write_bytes(b"x"))
    assert list(tmp_path.iterdir()) == []


def test_bench_into_a_closed_pipe_exits_quietly(tmp_path):
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "vkparallax",
            "bench",
            "--sizes",
            "32x24",
            "--steps",
            "4,8",
            "--methods",
            "pom",
            "--modes",
            "3",
            "--views",
            "down",
            "--repeat",
            "1",
            "--warmup",
            "0",
            "--no-peer",
            "--no-reference",
            "--no-quality",
            "--no-targets",
            "--no-progress",
            "--out",
            "bo",
        ],  # fmt: skip
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.readline()  # `| head -1`
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(60) == 141, err
    assert "Traceback" not in err and "Exception ignored" not in err and "Broken" not in err, err


def test_a_malformed_icd_json_says_the_driver_setup_is_broken(tmp_path):
    icd = tmp_path / "broken_icd.json"
    icd.write_text('{"file_format_version": "1.0.0", "ICD": {"library_path": ')
    env = {"VK_DRIVER_FILES": str(icd), "VK_ICD_FILENAMES": str(icd)}
    r = _run("render", *SMALL, "-o", "x.png", cwd=tmp_path, env=env)
    _one_line(r, 1, "driver setup is broken")
    assert list(tmp_path.iterdir()) == [icd]


def test_view_checks_its_screenshot_folder_at_start(tmp_path):
    r = _run("view", "--screenshot-dir", "nodir", cwd=tmp_path, env={"DISPLAY": ""})
    _one_line(r, 2, "--screenshot-dir nodir")


def test_bench_with_a_bad_csv_folder_leaves_no_out_folder(tmp_path):
    r = _run("bench", "--quick", "--csv", "nodir/x.csv", cwd=tmp_path)
    _one_line(r, 2, "nodir")
    assert list(tmp_path.iterdir()) == []


def test_bench_without_a_vulkan_driver_leaves_no_out_folder(tmp_path):
    env = {"VK_DRIVER_FILES": "/nonexistent.json", "VK_ICD_FILENAMES": "/nonexistent.json"}
    r = _run("bench", "--quick", "--no-peer", "--out", "bo", cwd=tmp_path, env=env)
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "bo").exists()


def test_a_huge_tiling_names_the_range(capsys):
    assert main(["render", "-o", "x.png", "--tiling", "1e9"]) == 2
    err = capsys.readouterr().err
    assert "tiling" in err and "<= 10000" in err and "positive number" not in err


def test_no_doubled_prefix(capsys):
    assert main(["nosuch"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("vkparallax: error: ") and err.count("vkparallax:") == 1, err


def test_the_bench_table_says_stopped_not_interrup():
    from vkparallax.bench.report import _short

    assert _short("interrupted") == "stopped"


# -- 9. compare sees alpha; a symlinked output keeps its link -------------------------------------
def test_compare_sees_an_alpha_only_difference(tmp_path, capsys):
    a = np.full((10, 12, 4), 90, np.uint8)
    a[..., 3] = 255
    b = a.copy()
    b[..., 3] = 200
    Image.fromarray(a, "RGBA").save(tmp_path / "a.png")
    Image.fromarray(b, "RGBA").save(tmp_path / "b.png")
    assert main(["compare", str(tmp_path / "a.png"), str(tmp_path / "b.png")]) == 0
    out = capsys.readouterr().out
    assert "PSNR       inf" not in out and "max abs    55" in out, out


def test_a_symlinked_output_is_written_through_its_link(tmp_path):
    target = tmp_path / "real.png"
    target.write_bytes(b"old")
    link = tmp_path / "link.png"
    link.symlink_to(target)
    assert main(["render", *SMALL, "-o", str(link)]) == 0
    assert link.is_symlink() and Image.open(target).size == (48, 36)


# -- a fuzz of the API and of manifests: never a crash, never an undocumented exception -----------
def _random_value(rng: np.random.Generator) -> object:
    pick = rng.integers(0, 12)
    return [
        lambda: int(rng.integers(-(10**7), 10**7)),
        lambda: float(rng.normal() * 10.0 ** int(rng.integers(-5, 8))),
        lambda: math.nan,
        lambda: math.inf,
        lambda: "",
        lambda: "pom",
        lambda: None,
        lambda: True,
        lambda: tuple(float(x) for x in rng.normal(size=int(rng.integers(0, 5)))),
        lambda: [1, "a", None],
        lambda: {"x": 1},
        lambda: b"\x00\xff",
    ][pick]()


def test_fuzz_scene_values_raise_only_scene_error():
    from vkparallax.scene import DEFAULTS, FIELD_NAMES

    rng = np.random.default_rng(2026)
    names = sorted(FIELD_NAMES)
    ok = bad = 0
    for _ in range(3000):
        fields = {
            names[i]: DEFAULTS[names[i]] if rng.random() < 0.5 else _random_value(rng)
            for i in rng.choice(len(names), 3)
        }
        try:
            Scene(**fields)
            ok += 1
        except SceneError as e:
            assert "\n" not in str(e)
            bad += 1
    assert bad > 1000 and ok > 100, (ok, bad)


def test_fuzz_manifests_raise_only_documented_errors(tmp_path):
    from vkparallax.textures import load_material

    Image.new("L", (8, 8), 128).save(tmp_path / "height.png")
    rng = np.random.default_rng(7)
    keys = ["name", "description", "color", "colour", "normal", "height", "normal_convention",
            "invert_height", "defaults", "nonsense"]  # fmt: skip
    dkeys = ["tiling", "mode", "eye", "fov", "height_scale", "max_samples", "specular", "bogus"]
    failures = 0
    for k in range(300):
        data: dict = {"height": "height.png"} if rng.random() < 0.8 else {}
        for key in rng.choice(keys, int(rng.integers(0, 4))):
            data[str(key)] = _random_value(rng)
        if rng.random() < 0.7:
            data["defaults"] = {str(d): _random_value(rng) for d in rng.choice(dkeys, 2)}
        path = tmp_path / f"m{k}.json"
        try:
            path.write_text(__import__("json").dumps(data, default=str))
        except ValueError:
            continue  # nan/inf are not JSON
        try:
            load_material(str(path))
        except VkParallaxError as e:
            assert "\n" not in str(e), str(e)
            failures += 1
    assert failures > 100


@pytest.mark.parametrize(
    "change, needle",
    [
        ({"color": np.zeros((4, 4, 3), np.uint8)}, "color"),
        ({"color": np.zeros((4, 4, 4), np.float32)}, "color"),
        ({"normal": np.zeros((4, 4), np.float32)}, "normal"),
        ({"height": np.full((4, 4), 2.0, np.float32)}, "height values"),
        ({"height": np.full((4, 4), math.nan, np.float32)}, "height values"),
        ({"height_scale": -1.0}, "height_scale"),
        ({"height_bits": 12}, "height_bits"),
        ({"defaults": {"tiling": 0}}, "tiling"),
        ({"defaults": {"width": 10}}, "width"),
    ],
)
def test_a_bad_material_built_by_hand_is_a_scene_error(change, needle):
    from vkparallax.textures import Material

    args = {
        "name": "hand",
        "color": np.zeros((4, 4, 4), np.uint8),
        "normal": np.dstack([np.zeros((4, 4, 2)), np.ones((4, 4))]).astype(np.float32),
        "height": np.ones((4, 4), np.float32),
    }
    Material(**args)  # the good one
    with pytest.raises(SceneError, match=needle) as e:
        Material(**{**args, **change})
    assert "\n" not in str(e.value)
