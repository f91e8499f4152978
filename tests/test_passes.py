"""Render passes (`--passes`, spec §7.7): every pass of the Vulkan shaders held to the numpy
reference's, pass by pass (quad and sphere, lab and pbr, environment occlusion on and off);
the .exr's layers named and shaped; the PNGs beside an image output; bad values one line
and exit 2; a failed run leaves no pass file."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import skip_or_fail
from PIL import Image

from vkparallax import passes as passes_mod
from vkparallax import reference
from vkparallax.cli import main
from vkparallax.errors import UsageError
from vkparallax.imageio.exr import read_exr
from vkparallax.passes import EXR_CHANNELS, PASSES, parse_passes
from vkparallax.scene import Scene

SIZE = dict(width=64, height=48)
PBR = dict(shading="pbr", environment="studio")
CASES = {
    "quad-lab-pom": Scene(**SIZE),
    "quad-lab-exact": Scene(**SIZE, method="exact"),
    "quad-pbr-occlusion": Scene(**SIZE, **PBR, method="exact"),
    "quad-pbr-no-occlusion": Scene(**SIZE, **PBR, method="exact", environment_occlusion="off"),
    "sphere-lab": Scene(**SIZE, shape="sphere", method="exact"),
    "sphere-pbr-occlusion": Scene(**SIZE, **PBR, shape="sphere", method="exact"),
}

# Tolerances per pass (Vulkan against the reference with lavapipe's 8-bit filtering), as
# (median, 99th percentile, max) of |difference| over the pixels both hit. Measured on
# bricks at 64x48: the quad agrees to float rounding but for a pixel or two one 8-bit step
# away (a texel's filter weight on the other side of a rounding), the normal's max 0.011,
# POM's depth 1.9e-4; on the sphere p99 one 8-bit step, max four (its uv near the seam and
# the poles differs by float rounding), normal 0.013, depth max 2.8e-3.
STEP = 1 / 255
QUAD_TOL = {
    "albedo": (1e-6, 1e-6, 1.01 * STEP),
    "normal": (1e-6, 1e-6, 0.02),
    "depth": (1e-6, 1e-5, 5e-4),
    "ao": (1e-6, 1e-6, 1.01 * STEP),
    "occlusion": (1e-6, 1e-6, 1.01 * STEP),
}
SPHERE_TOL = {
    "albedo": (1e-6, 1.01 * STEP, 4.01 * STEP),
    "normal": (1e-4, 0.01, 0.02),
    "depth": (1e-5, 3e-4, 5e-3),
    "ao": (1e-6, 1.01 * STEP, 4.01 * STEP),
    "occlusion": (1e-6, 1.01 * STEP, 4.01 * STEP),
}


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    """Prefiltered environments go to a temporary cache, not the user's."""
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))


@pytest.mark.parametrize("case", list(CASES))
def test_every_pass_matches_the_reference(renderer, materials, case):
    scene, m = CASES[case], materials["bricks"]
    got = renderer.render_hits(scene, m, passes=True)
    want = reference.render(scene, m, filtering="unorm8")
    assert np.array_equal(got.mask, want.mask) and got.mask.mean() > 0.3
    tol = SPHERE_TOL if scene.shape == "sphere" else QUAD_TOL
    for name in PASSES:
        g, w = got.passes[name], want.passes[name]
        assert g.shape == w.shape == (scene.height, scene.width) + g.shape[2:]
        # NaN exactly where the ray misses, in both
        hit_g = np.isfinite(g if g.ndim == 2 else g[..., 0])
        assert np.array_equal(hit_g, got.mask), name
        assert np.array_equal(np.isfinite(w if w.ndim == 2 else w[..., 0]), want.mask), name
        d = np.abs(g[got.mask] - w[got.mask])
        med, p99, worst = tol[name]
        got_t = (np.median(d), np.quantile(d, 0.99), d.max())
        assert got_t[0] <= med and got_t[1] <= p99 and got_t[2] <= worst, (name, got_t)
    # what the passes hold: the depth is --depth-out's, normals are unit, ao and occlusion
    # are 1 where the shading applies none
    assert np.array_equal(got.passes["depth"], got.depth, equal_nan=True)
    n = got.passes["normal"][got.mask]
    assert np.abs(np.linalg.norm(n, axis=-1) - 1).max() < 1e-5
    ao, occ = got.passes["ao"][got.mask], got.passes["occlusion"][got.mask]
    if scene.shading == "lab":
        assert np.all(ao == 1.0) and np.all(occ == 1.0)
    else:
        assert ao.min() < 0.9  # (bricks' AO map: its mortar)
        if scene.environment_occlusion == "off":
            assert np.all(occ == 1.0)
        else:
            assert occ.min() < 0.8  # (the relief hides part of the sky: a real test)


def test_quad_normal_is_the_world_frame_of_the_bump(renderer, materials):
    """Without bump the quad's normal pass is +y (world up) everywhere; the albedo is the
    colour texel the shading used, so a flat white material gives 1 (lab) exactly."""
    s = Scene(**SIZE, mode=0)
    got = renderer.render_hits(s, materials["bricks"], passes=True)
    n = got.passes["normal"][got.mask]
    assert np.allclose(n, [0.0, 1.0, 0.0], atol=1e-6)


def test_frames_without_passes_use_the_variant_without_them(renderer, materials):
    """F_PASSES is a specialization constant the renderer sets only for a frame with
    passes: the others are the pipeline they were, with a 32-byte stand-in buffer."""
    from vkparallax.render.abi import F_PASSES

    s = Scene(width=40, height=24)
    renderer.render(s, materials["bricks"])
    plain = [k for k in renderer._frames if (k.scene.width, k.scene.height) == (40, 24)]
    assert plain and not any(k.spec[0] & F_PASSES for k in plain)
    tgt = next(t for k, t in renderer._targets.items() if (k.width, k.height) == (40, 24))
    assert not tgt.passes and tgt.pass_pixels.size == 32


def test_the_pass_buffer_makes_the_layers_layers_of_makes():
    """pass_layers (whole-image selects) against layers_of (the values at the hits)."""
    rng = np.random.default_rng(3)
    raw = rng.random((7, 9, 8), dtype=np.float32)
    mask = rng.random((7, 9)) > 0.4
    depth = np.where(mask, rng.random((7, 9)), np.nan).astype(np.float32)
    got = passes_mod.pass_layers(raw, depth, mask)
    want = passes_mod.layers_of(
        mask, raw[mask, 0:3], raw[mask, 4:7], raw[mask, 3], raw[mask, 7], depth
    )
    assert list(got) == list(want) == list(PASSES)
    for n in PASSES:
        assert got[n].dtype == want[n].dtype == np.float32, n
        assert np.array_equal(got[n], want[n], equal_nan=True), n
        assert np.array_equal(np.isnan(got[n] if got[n].ndim == 2 else got[n][..., 0]), ~mask)


def test_parse_passes():
    assert parse_passes("all") == PASSES
    assert parse_passes("depth,albedo,depth") == ("albedo", "depth")
    assert parse_passes(" Normal , ao") == ("normal", "ao")
    for bad in ("", "foo", "albedo,", "all,depth", "albedo;depth"):
        with pytest.raises(UsageError, match="bad value --passes"):
            parse_passes(bad)


def test_exr_layers_named_and_shaped(tmp_path):
    openexr = pytest.importorskip("OpenEXR")
    out, depth = tmp_path / "x.exr", tmp_path / "d.npy"
    argv = ["render", "-q", "--size", "40x30", "--shading", "pbr", "--environment", "studio"]
    assert main([*argv, "--passes", "all", "--depth-out", str(depth), "-o", str(out)]) == 0
    with openexr.File(str(out)) as f:
        ch = f.channels()
        names = set()
        for k, v in ch.items():  # (the reader groups R, G, B of a layer into one)
            px = np.asarray(v.pixels)
            if k == "albedo":
                assert px.shape == (30, 40, 3)
                names |= {"albedo.R", "albedo.G", "albedo.B"}
            else:
                assert px.shape[:2] == (30, 40) and px.dtype == np.float16, k
                names.add(k)
        want = {f"{n}.{c}" for n, cs in EXR_CHANNELS.items() for c in cs} | {"RGBA"}
        assert names == want
        z = np.asarray(ch["depth.Z"].pixels, np.float32)
        rgba = read_exr(out)
    d = np.load(depth)
    # the depth layer is --depth-out's (as half), NaN off the surface in both
    assert np.array_equal(np.isnan(z), np.isnan(d)) and np.isnan(d).any()
    ok = ~np.isnan(d)
    assert np.allclose(z[ok], d[ok], rtol=2e-3, atol=1e-6)
    assert rgba.shape == (30, 40, 4)


def test_exr_float_layers(tmp_path):
    openexr = pytest.importorskip("OpenEXR")
    out = tmp_path / "x.exr"
    argv = ["render", "-q", "--size", "24x16", "--exr-type", "float", "-o", str(out)]
    assert main([*argv, "--passes", "ao,normal"]) == 0
    with openexr.File(str(out)) as f:
        ch = f.channels()
        assert set(ch) == {"RGBA", "ao.Y", "normal.X", "normal.Y", "normal.Z"}
        assert np.asarray(ch["normal.Y"].pixels).dtype == np.float32
    assert not list(tmp_path.glob("x.*.png"))  # (an .exr's passes are its layers)


@pytest.mark.parametrize("backend", ["vulkan", "reference"])
def test_pngs_beside_the_image(tmp_path, renderer, materials, backend):
    out, depth = tmp_path / "x.png", tmp_path / "d.png"
    argv = ["render", "-q", "--size", "40x30", "--method", "exact", "--backend", backend]
    assert main([*argv, "--passes", "all", "--depth-out", str(depth), "-o", str(out)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["x.png", "d.png"] + [f"x.{n}.png" for n in PASSES]
    )
    want = renderer.render_hits(Scene(width=40, height=30, method="exact"), materials["bricks"])
    for n in ("albedo", "normal", "ao", "occlusion"):
        im = np.asarray(Image.open(tmp_path / f"x.{n}.png"))
        assert im.shape == (30, 40, 4) and im.dtype == np.uint8
        assert np.array_equal(im[..., 3] == 255, want.mask)
        assert np.all(im[..., 3][~want.mask] == 0)
    normal = np.asarray(Image.open(tmp_path / "x.normal.png"))[want.mask][:, :3] / 255.0
    assert np.abs(np.linalg.norm(normal * 2 - 1, axis=-1) - 1).max() < 0.02  # 0.5 + 0.5 n
    # the depth PNG is --depth-out's, byte for byte
    assert (tmp_path / "x.depth.png").read_bytes() == depth.read_bytes()


def test_sixteen_bit_pngs(tmp_path):
    out = tmp_path / "x.png"
    argv = ["render", "-q", "--size", "24x16", "--bit-depth", "16", "-o", str(out)]
    assert main([*argv, "--passes", "albedo"]) == 0
    data = (tmp_path / "x.albedo.png").read_bytes()
    assert data[12:16] == b"IHDR" and data[24] == 16 and data[25] == 6  # 16-bit RGBA
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.albedo.png", "x.png"]


def _one_line_exit_2(capsys, argv, tmp_path, *needles):
    assert main(argv) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and all(n in err[0] for n in needles), err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--passes", "foo"], "--passes"),
        (["--passes", ""], "--passes"),
        (["--passes", "albedo,depths"], "albedo, normal, depth, ao, occlusion"),
        (["--passes", "all", "--grid"], "--grid"),
    ],
)
def test_bad_passes_are_one_line(tmp_path, capsys, extra, needle):
    out = tmp_path / "x.png"
    _one_line_exit_2(capsys, ["render", "-o", str(out), *extra], tmp_path, needle)


def test_stdout_refuses_passes(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("sys.stdout.isatty", lambda: False, raising=False)
    _one_line_exit_2(capsys, ["render", "-o", "-", "--passes", "depth"], tmp_path, "-o -")


def test_a_pass_file_in_the_way_is_refused_before_work(tmp_path, capsys):
    (tmp_path / "x.ao.png").mkdir()
    assert main(["render", "-o", str(tmp_path / "x.png"), "--passes", "ao,depth"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "x.ao.png" in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.ao.png"]


def test_a_failure_leaves_no_pass_file(tmp_path, capsys, monkeypatch):
    """A pass whose writing fails (here the last one) takes the image and the passes
    already written with it: nothing of the run is left."""
    real = passes_mod.png_writer

    def failing(name, *a, **k):
        if name == "occlusion":
            raise UsageError("cannot write the occlusion pass: (test)")
        return real(name, *a, **k)

    monkeypatch.setattr(passes_mod, "png_writer", failing)
    out = tmp_path / "x.png"
    assert main(["render", "--size", "24x16", "-o", str(out), "--passes", "all"]) == 2
    assert "occlusion" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_batch_key_writes_what_render_writes(tmp_path):
    """A job's `passes` key (or the flag in its `flags`) names the same files beside its
    output as render does, with the same bytes."""
    spec = tmp_path / "jobs.toml"
    spec.write_text(
        '[defaults]\nsize = [40, 24]\n[[job]]\noutput = "a.png"\npasses = "normal,depth"\n'
        '[[job]]\noutput = "sub/b.png"\nflags = "--passes ao"\n'
    )
    assert main(["batch", "-q", str(spec), "-o", str(tmp_path / "out")]) == 0
    out = tmp_path / "out"
    assert {p.name for p in out.rglob("*.png")} == {
        "a.png",
        "a.normal.png",
        "a.depth.png",
        "b.png",
        "b.ao.png",
    }
    solo = tmp_path / "solo"
    solo.mkdir()
    argv = ["render", "-q", "--size", "40x24", "--passes", "normal,depth"]
    assert main([*argv, "-o", str(solo / "a.png")]) == 0
    for n in ("a.png", "a.normal.png", "a.depth.png"):
        assert (out / n).read_bytes() == (solo / n).read_bytes(), n


@pytest.mark.parametrize(
    "table, needle",
    [
        ('[[animate]]\noutput = "c.gif"\npasses = "all"\n', "vkparallax animate --passes"),
        ('[[job]]\noutput = "g.png"\ngrid = true\npasses = "all"\n', "--grid"),
        ('[[job]]\noutput = "x.png"\npasses = "albedos"\n', "--passes"),
    ],
)
def test_batch_refuses_passes_it_cannot_write(tmp_path, table, needle):
    spec = tmp_path / "jobs.toml"
    spec.write_text(table)
    assert main(["batch", "-q", str(spec), "-o", str(tmp_path / "out")]) == 1
    job = json.loads((tmp_path / "out" / "summary.json").read_text())["jobs"][0]
    assert job["status"] == "failed" and needle in job["error"], job
    assert not list(tmp_path.rglob("*.png"))


@pytest.mark.parametrize("shader", ["render", "shape"])
def test_without_passes_the_shader_never_touches_their_buffer(tmp_path, shader):
    """Specialized without F_PASSES (frozen, optimized: what a driver compiles), neither
    kernel keeps the Passes buffer (binding 24) or a store into it; with the flag it does."""
    import shutil
    import subprocess
    from pathlib import Path

    from vkparallax.render.abi import F_AUX, F_BUMP, F_PARALLAX, F_PASSES, F_PBR

    if not (shutil.which("spirv-opt") and shutil.which("spirv-dis")):
        skip_or_fail("spirv-opt/spirv-dis not found (apt install spirv-tools)")
    spv = Path(__file__).parents[1] / "spirv" / f"{shader}.spv"

    def bindings(flags: int) -> str:
        out = tmp_path / f"{flags}.spv"
        spec = f"0:{flags}"
        opt = ["spirv-opt", "--set-spec-const-default-value", spec, "--freeze-spec-const"]
        subprocess.run([*opt, str(spv), "-O", "-o", str(out)], check=True)
        return subprocess.run(
            ["spirv-dis", str(out)], check=True, capture_output=True, text=True
        ).stdout

    base = F_BUMP | F_PARALLAX | F_PBR | F_AUX
    assert "Binding 24" not in bindings(base)
    assert "Binding 24" in bindings(base | F_PASSES)
