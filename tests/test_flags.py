"""Every value the user gives wins (SPEC §4): for every scene flag of every command that takes
them, with every built-in material and with a manifest that overrides every overridable
default, passing a value -- SPEC's default, the material's default or another valid one --
yields exactly that value in the scene the command renders (for bench: in every point of
its sweep). And numbers and vectors may start with a minus sign after a space."""

from __future__ import annotations

import argparse
import json

import pytest

from vkparallax.cli import build_parser
from vkparallax.cli.common import SCENE_FLAGS
from vkparallax.scene import DEFAULTS, Scene, command_flags, field_flags, resolve
from vkparallax.textures import builtin_names, load_material

OTHER = {
    "size": (320, 200),
    "eye": (-1.0, 0.5, 2.0),
    "target": (0.1, -0.2, 0.0),
    "fov": 30.0,
    "light": (-1.0, 1.0, 0.0),
    "background": (0.2, 0.4, 0.6),
    "height_scale": 0.07,
    "tiling": 3.0,
    "mode": 1,
    "shading_normal": "surface",
    "specular": False,
    "specular_model": "phong",
    "specular_strength": 0.2,
    "shininess": 20.0,
    "ambient": 0.25,
    "diffuse": 0.6,
    "method": "relief",
    "min_samples": 4,
    "max_samples": 48,
    "step_size": 0.05,
    "refine_steps": 3,
    "samples_from": "footprint",
    "lod_threshold": 5.0,
    "silhouette": True,
    "shape": "sphere",
    "shadows": "hard",
    "shadow_softening": 2.0,
    "shading": "pbr",
    "light_intensity": 2.0,
    "roughness": 0.3,
    "metallic": 1.0,
    "environment": "sky",
    "environment_rotation": 30.0,
    "environment_intensity": 0.5,
    "exposure": 1.0,
    "tonemap": "aces",
    "environment_occlusion": "off",
    "sun": "auto",
    "light_color": (1.0, 0.5, 0.25),
}
"""A valid value of each flag, different from SPEC's default and from the manifest's."""

MANIFEST_DEFAULTS = {
    "eye": (0.5, 1.5, 2.5),
    "target": (0.0, 0.1, 0.0),
    "fov": 50.0,
    "light": (0.2, 1.0, 0.3),
    "background": (0.1, 0.1, 0.1),
    "height_scale": 0.08,
    "tiling": 2.0,
    "mode": 2,
    "shading_normal": "surface",
    "specular": False,
    "specular_model": "phong",
    "specular_strength": 0.3,
    "shininess": 30.0,
    "ambient": 0.2,
    "diffuse": 0.8,
    "method": "cone",
    "min_samples": 12,
    "max_samples": 40,
    "step_size": 0.04,
    "refine_steps": 7,
    "samples_from": "footprint",
    "lod_threshold": 6.0,
    "silhouette": True,
    "shadows": "soft",
    "shadow_softening": 3.0,
}
"""A manifest that overrides every overridable default (all but the size)."""


def _toml(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, tuple):
        return "[" + ", ".join(repr(c) for c in v) + "]"
    return repr(v)


@pytest.fixture(scope="module")
def manifest(tmp_path_factory):
    d = tmp_path_factory.mktemp("everything")
    from PIL import Image

    Image.new("L", (8, 8), 128).save(d / "height.png")
    body = ['name = "everything"', 'height = "height.png"', "[defaults]"]
    body += [f"{k} = {_toml(v)}" for k, v in MANIFEST_DEFAULTS.items()]
    (d / "material.toml").write_text("\n".join(body) + "\n")
    return d


def _materials(manifest) -> dict[str, object]:
    out = {n: n for n in builtin_names()}
    out["manifest"] = str(manifest)
    return out


def _flag_args(field: str, value: object) -> list[str]:
    if field == "size":
        return ["--size", f"{value[0]}x{value[1]}"]
    return field_flags(field, value)


def _expected(field: str, value: object) -> dict[str, object]:
    if field == "size":
        return {"width": value[0], "height": value[1]}
    return {field: value}


def _values(field: str, material: object) -> list[object]:
    """SPEC's default, the material's default and another value (where each exists)."""
    if field == "size":
        return [(DEFAULTS["width"], DEFAULTS["height"]), OTHER["size"]]
    vals = [DEFAULTS[field], material.defaults.get(field), OTHER[field]]
    if field == "height_scale":
        vals[1] = material.height_scale
    return list(dict.fromkeys(v for v in vals if v is not None))


# -- how each command turns its flags into the scene(s) it renders --------------------------------
def _parse(cmd: str, argv: list[str]) -> argparse.Namespace:
    return build_parser().parse_args([cmd, *argv])


def _render_scenes(argv: list[str], monkeypatch) -> list[Scene]:
    """The scenes `vkparallax render` would hand to the renderer (the render itself stubbed)."""
    import numpy as np

    from vkparallax import backends
    from vkparallax.cli import render

    seen: list[Scene] = []

    def fake(scenes, material, **kw):
        seen.extend(scenes)
        return [np.zeros((s.height, s.width, 4), np.uint8) for s in scenes]

    monkeypatch.setattr(backends, "render_scenes", fake)
    args = _parse("render", ["-o", str(monkeypatch.tmp / "x.png"), *argv])
    assert render.run(args) == 0
    return seen


def _view_scenes(argv: list[str], monkeypatch) -> list[Scene]:
    from vkparallax.cli import view
    from vkparallax.present import app

    seen: list[Scene] = []
    monkeypatch.setattr(
        app, "run_view", lambda opts, mats: seen.append(mats.base_scene(mats.start)) or 0
    )
    assert view.run(_parse("view", argv)) == 0
    return seen


def _bench_scenes(argv: list[str], monkeypatch) -> list[Scene]:
    """Every point's scene of the sweep `vkparallax bench --quick` would measure."""
    from vkparallax.bench.config import expand
    from vkparallax.bench.measure import Bench
    from vkparallax.cli import bench

    args = _parse("bench", ["--quick", *argv])
    cfg, mats = bench.build_config(args)
    from vkparallax.cli.common import given_scene

    b = Bench(cfg, given_scene(args), mats, None, None, "off")
    return [p.scene(b.base(mats[p.material])) for p in expand(cfg)]


def _batch_scenes(argv: list[str], monkeypatch) -> list[Scene]:
    """The scenes a batch worker would render for a job with these flags (a jobs file read,
    the job prepared and its material and scenes made by the worker's own functions)."""
    import shlex

    from vkparallax.batch import load_jobs
    from vkparallax.batch.prepare import prepare
    from vkparallax.batch.worker import job_material, job_scenes

    jobs = monkeypatch.tmp / "jobs.toml"
    jobs.write_text(f'[[job]]\noutput = "x.png"\nflags = {json.dumps(shlex.join(argv))}\n')
    item = prepare(load_jobs(jobs).jobs[0], monkeypatch.tmp / "out")
    return job_scenes(item, job_material(item.material))


def _batch_animate_scenes(argv: list[str], monkeypatch) -> list[Scene]:
    """The scenes of a batch animate job with these flags: frame 0 of its clip (an orbit:
    the flags' scene), planned by batch's own functions, as its chunks get them."""
    import shlex

    from vkparallax.batch import load_jobs
    from vkparallax.batch.clips import prepare_clip
    from vkparallax.batch.worker import job_material

    jobs = monkeypatch.tmp / "jobs.toml"
    jobs.write_text(
        f'[[animate]]\noutput = "x/"\nframes = 1\nflags = {json.dumps(shlex.join(argv))}\n'
    )
    clip = prepare_clip(load_jobs(jobs).jobs[0], monkeypatch.tmp / "out", job_material)
    (chunk,) = clip.chunks(30)
    return [chunk.part[k] for k in chunk.frames]


def _serve_scenes(argv: list[str], monkeypatch) -> list[Scene]:
    """The scene a new page of `vkparallax serve` starts from."""
    from vkparallax.cli import serve

    catalog = serve.catalog_from_args(_parse("serve", argv))
    return [catalog.base_scene(catalog.start)]


COMMANDS = {
    "render": _render_scenes,
    "view": _view_scenes,
    "bench": _bench_scenes,
    "batch": _batch_scenes,
    "batch-animate": _batch_animate_scenes,
    "serve": _serve_scenes,
}
"""Command -> (argv, monkeypatch) -> the scenes it would render. New commands that take
scene flags add themselves here."""


@pytest.fixture
def mp(monkeypatch, tmp_path):
    monkeypatch.tmp = tmp_path
    return monkeypatch


@pytest.mark.parametrize("cmd", sorted(COMMANDS))
@pytest.mark.parametrize("field", [f.field for f in SCENE_FLAGS])
def test_a_given_value_always_wins(cmd, field, manifest, mp):
    for label, name in _materials(manifest).items():
        material = load_material(name)
        mat_args = ["--material", name]
        for value in _values(field, material):
            argv = [*mat_args, *_flag_args(field, value)]
            if field == "min_samples" and value > material.defaults.get("max_samples", 32):
                argv += ["--max-samples", str(value)]
            scenes = COMMANDS[cmd](argv, mp)
            assert scenes, (cmd, field, label)
            for s in scenes:
                for k, v in _expected(field, value).items():
                    assert getattr(s, k) == v, (cmd, label, field, value, getattr(s, k))


@pytest.mark.parametrize("cmd", sorted(COMMANDS))
def test_material_defaults_fill_what_was_not_given(cmd, manifest, mp):
    """With no flags, the manifest's defaults are the scene (bench: the base of its points)."""
    scenes = COMMANDS[cmd](["--material", str(manifest)], mp)
    unswept = set(MANIFEST_DEFAULTS) - {"mode", "method", "step_size", "max_samples"}
    if cmd == "bench":
        unswept -= {"eye", "target", "fov"}  # views move the camera unless --eye is given
    for s in scenes:
        for k in unswept:
            assert getattr(s, k) == MANIFEST_DEFAULTS[k], (cmd, k)


def test_bench_singular_flags_sweep_one_value():
    """The three wrong sweeps once found (0.2): `--method pom` sweeps pom only, `--quick --mode 3`
    sweeps mode 3 only, `--mode 2` mode 2 only -- defaults or not."""
    from vkparallax.cli import bench

    def cfg(*argv):
        return bench.build_config(_parse("bench", list(argv)))[0]

    assert cfg("--method", "pom").methods == ["pom"]
    assert cfg("--quick", "--mode", "3").modes == [3]
    assert cfg("--quick", "--mode", "2").modes == [2]
    assert cfg("--size", "800x600").sizes == [(800, 600)]
    assert cfg("--max-samples", "32").steps == [32]
    assert cfg().modes == [0, 1, 2, 3] and len(cfg().methods) == 7  # nothing given: the preset


def test_command_flags_reproduce_a_scene():
    """scene.command_flags writes a scene back as `render` flags that resolve to it."""
    from vkparallax.cli.common import given_scene

    material = load_material("bricks")
    # (a closed shape takes no --silhouette: tests/test_shapes_cli.py round-trips a shape)
    scene = resolve({k: v for k, v in OTHER.items() if k not in ("size", "shape")}, material)
    args = _parse("render", ["-o", "x.png", *command_flags(scene, Scene())])
    assert resolve(given_scene(args), material) == scene


NEGATIVE = [
    ("--eye", "-1,0.5,2", ("eye", (-1.0, 0.5, 2.0))),
    ("--target", "-1,-0.5,-2", ("target", (-1.0, -0.5, -2.0))),
    ("--light", "-1,1,0", ("light", (-1.0, 1.0, 0.0))),
    ("--light", "-1e-3,1,-.5", ("light", (-0.001, 1.0, -0.5))),
    ("--lod-threshold", "-0.5", ("lod_threshold", -0.5)),
    ("--lod-threshold", "-.5", ("lod_threshold", -0.5)),
    ("--lod-threshold", "-1e-3", ("lod_threshold", -0.001)),
]


@pytest.mark.parametrize("cmd", sorted(COMMANDS))
@pytest.mark.parametrize("flag, text, want", NEGATIVE, ids=[f"{f} {t}" for f, t, _ in NEGATIVE])
def test_negative_numbers_after_a_space(cmd, flag, text, want):
    if cmd.startswith("batch"):  # batch's scene flags are its jobs' flags
        from vkparallax.batch.jobflags import parse

        args = parse([flag, text], "animate" if cmd == "batch-animate" else "render")
    else:
        extra = ["-o", "x.png"] if cmd == "render" else []
        args = _parse(cmd, [*extra, flag, text])
    field, value = want
    assert getattr(args, field) == pytest.approx(value)


@pytest.mark.parametrize("flag", ["--fov", "--tiling", "--height-scale", "--min-samples"])
def test_a_negative_out_of_range_value_is_a_range_error_not_a_parse_error(flag, capsys):
    """`--fov -30` is read as a value (and then refused by the Scene's range check)."""
    from vkparallax.cli import main

    assert main(["render", "-o", "x.png", flag, "-3"]) == 2
    err = capsys.readouterr().err
    assert "expected one argument" not in err and "bad value" in err, err
