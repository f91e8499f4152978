"""--shape on every command: the flag and its one-line errors, the preview camera (a given
camera wins, even one equal to a default), view's J key and orbit drag, serve's shape
selector, animate's presets, batch's shapes axis, bench --shapes and the preview command."""

from __future__ import annotations

import argparse
import csv
import json

import numpy as np
import pytest
from PIL import Image
from serveclient import Client, parts, pixels, run
from test_view import xvfb  # noqa: F401  (the module's Xvfb fixture)

from vkparallax.batch.product import expand as expand_product
from vkparallax.bench.config import PREVIEW_VIEW, SweepConfig, expand
from vkparallax.cli import main
from vkparallax.cli.common import add_scene_arguments, given_scene
from vkparallax.errors import UsageError
from vkparallax.present.controls import Controls
from vkparallax.scene import METHODS, Scene, resolve
from vkparallax.serve import BackgroundServer
from vkparallax.shapes import SHAPES, preview_camera, preview_eye

SMALL = ["--size", "40x30"]


def _scene(*argv: str) -> Scene:
    p = argparse.ArgumentParser()
    add_scene_arguments(p)
    return resolve(given_scene(p.parse_args(list(argv))))


def test_the_preview_camera_and_a_given_camera_winning():
    s = _scene("--shape", "cube")
    assert (s.eye, s.target, s.fov) == (preview_eye("cube"), (0.0, 0.0, 0.0), 45.0)
    np.testing.assert_allclose(np.linalg.norm(s.eye), 3 * np.sqrt(3))
    given = _scene("--shape", "sphere", "--eye", "0,1.2,2.2")  # equal to the spec's default
    assert given.eye == (0.0, 1.2, 2.2) and given.fov == 45.0
    assert _scene("--shape", "torus", "--fov", "30").eye == preview_eye("torus")
    assert _scene().eye == (0.0, 1.2, 2.2) and _scene().shape == "quad"


def test_command_flags_reproduce_a_shape_scene():
    from vkparallax.scene import command_flags

    scene = resolve({"shape": "torus", "tiling": 2, "method": "cone", "fov": 30.0})
    flags = [*command_flags(scene, Scene())]
    assert "--shape" in flags
    assert _scene(*flags) == scene


@pytest.mark.parametrize(
    "flags, needle",
    [
        (["--shape", "blob"], "'torus'"),
        (["--shape", "cube", "--silhouette"], "--silhouette"),
        (["--shape", "sphere", "--tiling", "2.5"], "--tiling"),
        (["--shape", "torus", "--height-scale", "0.4"], "--height-scale"),
        (["--shape", "sphere", "--backend", "reference"], "--backend reference"),
    ],
)
def test_bad_shape_flags_are_one_line_usage_errors(flags, needle, capsys, tmp_path, monkeypatch):
    from vkparallax import reference

    if "--backend" in flags and "sphere" in getattr(reference, "SHAPES", ()):
        return  # (the reference draws the sphere: nothing to refuse)
    monkeypatch.chdir(tmp_path)
    assert main(["render", "-o", "x.png", *SMALL, *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err and needle in err, err
    assert list(tmp_path.iterdir()) == []


def test_render_shape_grid_and_depth_out(tmp_path, capsys):
    out, grid, depth = tmp_path / "s.png", tmp_path / "g.png", tmp_path / "d.npy"
    assert main(["render", "--shape", "cylinder", *SMALL, "-o", str(out), "--depth-out",
                 str(depth)]) == 0  # fmt: skip
    assert main(["render", "--shape", "cylinder", *SMALL, "--grid", "-o", str(grid)]) == 0
    capsys.readouterr()
    img, g, d = np.asarray(Image.open(out)), np.asarray(Image.open(grid)), np.load(depth)
    assert img.shape == (30, 40, 4) and g.shape == (60, 80, 4)
    assert np.isnan(d).any() and (d[np.isfinite(d)] >= -1e-4).all()
    np.testing.assert_array_equal(g[30:, 40:][22:], img[22:])  # mode 3, below the label


def test_view_controls_j_cycles_shapes_and_drag_orbits_the_preview_camera():
    bases = {0: Scene(height_scale=0.05)}

    def shaped(i, shape):
        return resolve({"shape": shape, "height_scale": 0.05})

    c = Controls(bases.__getitem__, ["a"], METHODS, base_for_shape=shaped)
    seen = [c.scene.shape]
    for _ in SHAPES:
        assert c.key("J") == "changed"
        seen.append(c.scene.shape)
    assert seen == [*SHAPES, "quad"]
    c.key("J")
    assert c.scene.shape == "sphere" and c.scene.eye == preview_eye("sphere")
    c.mouse_button("left", True, 10, 10)
    c.cursor(60, 10)
    moved = c.scene.eye
    assert moved != preview_eye("sphere")
    np.testing.assert_allclose(np.linalg.norm(moved), np.linalg.norm(preview_eye("sphere")))
    assert "sphere" in c.title()
    c.key("J")  # the next shape starts from its own preview camera
    assert c.scene.shape == "cube" and c.scene.eye == preview_eye("cube")
    plain = Controls(bases.__getitem__, ["a"], METHODS)  # no base_for_shape: the preview
    plain.set(shape="torus", mode=1)
    assert (plain.scene.shape, plain.scene.mode) == ("torus", 1)
    assert plain.scene.eye == preview_camera("torus")["eye"]


def test_serve_has_a_shape_selector(tmp_path):
    options, catalog = parts("--size", "64x48")

    async def scenario(url):
        async with Client(url) as c:
            first = await c.settled()
            hello = c.hello
            seq = await c.send(type="set", fields={"shape": "sphere"})
            sphere = await c.settled(seq)
            seq = await c.send(type="key", key="J")
            cube = await c.settled(seq)
            return hello, first, sphere, cube

    with BackgroundServer(options, catalog) as bg:
        hello, first, sphere, cube = run(scenario(bg.url))
    assert hello["shapes"] == list(SHAPES)
    s = sphere[1]["state"]["scene"]
    assert s["shape"] == "sphere" and tuple(s["eye"]) == preview_eye("sphere")
    assert cube[1]["state"]["scene"]["shape"] == "cube"
    cmd = sphere[1]["state"]["command"]
    assert "--shape sphere" in cmd
    words = cmd.split()
    out = tmp_path / "cli.png"
    assert main([*words[1:-1], str(out)]) == 0
    np.testing.assert_array_equal(pixels(sphere[2]), pixels(out.read_bytes()))
    assert not np.array_equal(pixels(first[2]), pixels(sphere[2]))


@pytest.mark.parametrize("preset", ["orbit", "modes"])
def test_animate_presets_on_a_shape(tmp_path, capsys, preset):
    out = tmp_path / "clip"
    assert main(["animate", "--shape", "torus", "--preset", preset, "--frames", "4", *SMALL,
                 "--caption", "none", "-o", str(out) + "/"]) == 0  # fmt: skip
    frames = sorted(out.iterdir())
    assert len(frames) == 4
    first = np.asarray(Image.open(frames[0]))
    assert main(["render", "--shape", "torus", *SMALL, "-o", str(tmp_path / "r.png"),
                 *(["--mode", "0"] if preset == "modes" else [])]) == 0  # fmt: skip
    np.testing.assert_array_equal(first, np.asarray(Image.open(tmp_path / "r.png")))


def test_animate_shapes_preset_turns_through_all_five():
    from vkparallax.animate.presets import preset

    tl = preset("shapes", Scene(height_scale=0.05), frames=10)
    assert [s.shape for s in tl][::2] == list(SHAPES)
    assert tl[0] == Scene(height_scale=0.05)  # frame 0: the flags' scene
    assert tl[2].target == (0.0, 0.0, 0.0) and tl[2].fov == 45.0
    assert tl.caption(4, 1.0) == "shape cube"


def test_batch_shapes_axis(tmp_path):
    prod = {"shapes": ["quad", "sphere"], "methods": ["pom", "cone"]}
    jobs, _ = expand_product(prod, [], tmp_path, "product 1")
    assert [(lab["shape"], lab["method"]) for lab, _ in jobs] == [
        ("quad", "pom"), ("quad", "cone"), ("sphere", "pom"), ("sphere", "cone")
    ]  # fmt: skip
    assert "--shape" in jobs[2][1] and "sphere" in jobs[2][1]
    with pytest.raises(UsageError, match="shapes entry 'blob'"):
        expand_product({"shapes": ["blob"]}, [], tmp_path, "product 1")


def test_batch_renders_a_shapes_product(tmp_path, capsys):
    jobs = tmp_path / "jobs.toml"
    jobs.write_text(
        '[[product]]\nshapes = ["sphere", "torus"]\nsize = "40x30"\noutput = "{shape}.png"\n'
    )
    assert main(["batch", str(jobs), "-o", str(tmp_path / "out")]) == 0
    capsys.readouterr()
    got = np.asarray(Image.open(tmp_path / "out" / "torus.png"))
    assert main(["render", "--shape", "torus", *SMALL, "-o", str(tmp_path / "t.png")]) == 0
    np.testing.assert_array_equal(got, np.asarray(Image.open(tmp_path / "t.png")))


def test_bench_shapes_axis_points():
    cfg = SweepConfig(sizes=[(32, 24)], steps=[4, 8], modes=[2, 3], methods=["pom"],
                      materials=["bricks"], views=["default", "grazing"],
                      shapes=["quad", "cube"])  # fmt: skip
    pts = expand(cfg)
    quad = [p for p in pts if p.shape == "quad"]
    cube = [p for p in pts if p.shape == "cube"]
    assert len(quad) == 6 and len(cube) == 3 and {p.view for p in cube} == {PREVIEW_VIEW}
    sc = cube[1].scene(Scene(height_scale=0.05))
    assert sc.shape == "cube" and sc.eye == preview_eye("cube") and sc.step_size == 0.25


def test_bench_shapes_in_the_csv_and_json(tmp_path, capsys):
    flags = ["bench", "--sizes", "32x24", "--steps", "4", "--modes", "3", "--methods", "pom",
             "--views", "default", "--shapes", "quad,sphere", "--repeat", "1", "--warmup", "0",
             "--no-peer", "--no-reference", "--no-quality", "--no-targets",
             "--out", str(tmp_path)]  # fmt: skip
    assert main(flags) == 0
    with open(tmp_path / "bench.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["shape"], r["view"]) for r in rows] == [("quad", "default"), ("sphere", "preview")]
    doc = json.loads((tmp_path / "bench.json").read_text())
    assert [p["point"]["shape"] for p in doc["points"]] == ["quad", "sphere"]
    assert "--shapes quad,sphere" in doc["command"]


def test_preview_command(tmp_path, capsys):
    one = tmp_path / "bricks.png"
    assert main(["preview", "bricks", "--size", "48x48", "-o", str(one)]) == 0
    img = np.asarray(Image.open(one))
    assert img.shape == (48, 144, 4)
    tiles = [img[:, 48 * k : 48 * (k + 1)] for k in range(3)]
    assert all((t[30:, :, :3] == 0).any() for t in tiles[:2])  # shapes on the background
    assert not (tiles[2][30:, :, :3] == 0).all(axis=-1).any()  # the swatch fills its tile
    folder = tmp_path / "thumbs"
    assert main(["preview", "bricks", "cobbles", "--size", "32x32", "-o", str(folder)]) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["bricks.png", "cobbles.png"]
    capsys.readouterr()
    assert main(["preview", "bricks", "--shape", "cube", "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--shape" in err
    assert not (tmp_path / "x.png").exists()


def test_view_first_frame_of_a_shape_equals_render(xvfb, monkeypatch, tmp_path, capsys):  # noqa: F811
    from test_view import load, same

    monkeypatch.setenv("DISPLAY", xvfb)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    flags = ["--size", "64x48", "--shape", "cube", "--method", "cone"]
    shot = tmp_path / "first.png"
    assert main(["view", "--validate", "--screenshot", str(shot), *flags]) == 0
    assert main(["render", "-o", str(tmp_path / "r.png"), *flags]) == 0
    capsys.readouterr()
    same(load(shot), load(tmp_path / "r.png"), "shape-first-frame")
