"""Environments of spec §7: Radiance .hdr (flat and run-length encoded) and OpenEXR files,
the 2:1 rule, the built-ins, the prefiltered stack cached in memory and on disk by content,
rotation and intensity, and the errors (one line, exit 2, nothing written)."""

from __future__ import annotations

import numpy as np
import pytest
from envfiles import decode_rgbe, rgbe, write_hdr

from vkparallax.cli import main
from vkparallax.environment import ENV_B, ENV_LEVELS, environment_stack, irradiance, load
from vkparallax.environment.load import read_environment_file, read_hdr
from vkparallax.environment.prefilter import (
    ENV_N,
    direction_octa,
    direction_uv,
    octa_direction,
    octa_texel_directions,
    uv_direction,
    with_border,
)
from vkparallax.imageio.exr import exr_writer
from vkparallax.scene import Scene


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(load, "_MEMORY", {})


@pytest.mark.parametrize("rle", [False, True])
def test_hdr_files_decode_exactly(tmp_path, rle):
    rng = np.random.default_rng(7)
    rgb = rng.uniform(0, 50, (16, 32, 3)) * (rng.uniform(0, 1, (16, 32, 1)) > 0.3)
    rgb[:, 5:20] = [3.0, 2.0, 1.0]  # long runs for the encoder
    q = rgbe(rgb)
    write_hdr(tmp_path / "e.hdr", q, rle)
    got = read_hdr(tmp_path / "e.hdr")
    np.testing.assert_array_equal(got, decode_rgbe(q).astype(np.float32))
    assert (np.abs(got - rgb) <= rgb.max(-1, keepdims=True) / 128 + 1e-6).all()  # RGBE's step


def test_exr_environment_and_the_2_to_1_rule(tmp_path, capsys):
    rad = np.ones((8, 16, 4), np.float32) * [2.0, 1.0, 0.5, 1.0]
    exr_writer(rad, "float")(tmp_path / "e.exr")
    assert np.array_equal(read_environment_file(tmp_path / "e.exr"), rad[..., :3])
    exr_writer(np.ones((8, 8, 4), np.float32), "half")(tmp_path / "square.exr")
    out = tmp_path / "x.png"
    for env, needle in [
        ("square.exr", "twice as wide"),
        ("missing.hdr", "no such file"),
        ("junk.hdr", "not a Radiance"),
    ]:
        (tmp_path / "junk.hdr").write_bytes(b"not an image")
        argv = ["render", "--shading", "pbr", "--size", "32x24", "-o", str(out)]
        assert main([*argv, "--environment", str(tmp_path / env)]) == 2
        err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
        assert len(err) == 1 and needle in err[0] and "--environment" in err[0], err
        assert not out.exists() and not list(tmp_path.glob(".x-*"))
    assert main(["render", "--environment", "x.png", "-o", str(out)]) == 2
    assert "--environment" in capsys.readouterr().err


def test_uniform_environment_is_uniform_in_every_layer():
    stack = environment_stack("uniform")
    for k in range(ENV_LEVELS):
        t = stack.layer(k)
        side = ENV_B if k else stack.layout.b0
        assert t.shape == (side, side, 4) and np.allclose(t, 1.0, atol=1e-6), k
    # the irradiance polynomial of a constant is that constant, exactly (the furnace)
    n = np.random.default_rng(4).normal(size=(500, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    for cs in ((1.0, 0.0), (np.cos(1.0), np.sin(1.0))):
        got = irradiance.evaluate(irradiance.world_coefficients(stack.irradiance, *cs), n)
        np.testing.assert_allclose(got, 1.0, atol=1e-12)


def test_octahedral_mapping_round_trips_and_its_border_continues_the_sphere():
    d = np.random.default_rng(6).normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    u, v = direction_octa(d)
    assert u.min() >= 0 and u.max() <= 1 and v.min() >= 0 and v.max() <= 1
    np.testing.assert_allclose(octa_direction(u, v), d, atol=1e-12)
    assert np.allclose(direction_octa(np.array([0.0, 1.0, 0.0])), 0.5)  # +Y: the centre
    # every border texel stands for a direction next to its interior neighbour: closer
    # than interior neighbours are to each other (at most 4.4 degrees at ENV_N 64)
    dirs = with_border(octa_texel_directions().reshape(ENV_N, ENV_N, 3))
    step = np.degrees(np.arccos(np.clip((dirs[1:-1, 1:-2] * dirs[1:-1, 2:-1]).sum(-1), -1, 1)))

    def angle(a, b):
        return np.degrees(np.arccos(np.clip((a * b).sum(-1), -1, 1))).max()

    for edge in (
        angle(dirs[0], dirs[1]),
        angle(dirs[-1], dirs[-2]),
        angle(dirs[:, 0], dirs[:, 1]),
        angle(dirs[:, -1], dirs[:, -2]),
    ):
        assert edge < step.max(), (edge, step.max())


def test_irradiance_polynomial_rotates_with_the_environment():
    """--environment-rotation is folded into the polynomial: the world-frame polynomial at n
    is the environment-frame one at the turned direction."""
    coef = environment_stack("studio").irradiance
    c, s = np.cos(0.7), np.sin(0.7)
    n = np.random.default_rng(8).normal(size=(300, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    r = np.stack([c * n[:, 0] + s * n[:, 2], n[:, 1], -s * n[:, 0] + c * n[:, 2]], -1)
    np.testing.assert_allclose(
        irradiance.evaluate(irradiance.world_coefficients(coef, c, s), n),
        irradiance.evaluate(coef, r),
        atol=1e-9,
    )


def test_builtins_have_a_bright_sun_and_soft_boxes():
    sky = load.load_environment("sky")
    u, v = direction_uv(np.array([0.4, 0.55, -0.7]) / np.linalg.norm([0.4, 0.55, -0.7]))
    h, w = sky.shape[:2]
    assert sky[int(v * h), int(u * w)].min() > 20 * np.median(sky)  # the sun
    studio = load.load_environment("studio")
    assert studio.max() > 5 and studio.min() > 0.02


def test_directions_round_trip():
    d = uv_direction(np.array([0.1, 0.5, 0.9]), np.array([0.3, 0.5, 0.8]))
    u, v = direction_uv(d)
    np.testing.assert_allclose(u, [0.1, 0.5, 0.9]) and np.testing.assert_allclose(
        v, [0.3, 0.5, 0.8]
    )
    assert np.allclose(uv_direction(np.array(0.5), np.array(0.5)), [0, 0, -1])


def test_prefiltered_once_and_cached_on_disk_by_content(tmp_path, monkeypatch):
    rad = np.random.default_rng(1).uniform(0, 4, (32, 64, 4)).astype(np.float32)
    exr_writer(rad, "float")(tmp_path / "a.exr")
    calls = []
    real = load.prefilter
    monkeypatch.setattr(load, "prefilter", lambda img: calls.append(1) or real(img))
    first = environment_stack(str(tmp_path / "a.exr"))
    assert environment_stack(str(tmp_path / "a.exr")) is first and len(calls) == 1  # memory
    monkeypatch.setattr(load, "_MEMORY", {})
    again = environment_stack(str(tmp_path / "a.exr"))  # a new process: from the disk cache
    assert len(calls) == 1 and np.array_equal(again.texels, first.texels)
    assert np.array_equal(again.irradiance, first.irradiance)
    assert list((tmp_path / "cache" / "environments").glob("*.env"))
    exr_writer(rad * 2, "float")(tmp_path / "a.exr")  # new content: a new key, a new prefilter
    assert environment_stack(str(tmp_path / "a.exr")).key != first.key and len(calls) == 2


def test_rotation_and_intensity(renderer, materials):
    s = Scene(width=48, height=32, shading="pbr", environment="sky", light_intensity=0.0)
    m = materials["bricks"]
    base = renderer.render_hits(s, m, radiance=True)
    twice = renderer.render_hits(s.replace(environment_intensity=2.0), m, radiance=True)
    on = base.mask
    np.testing.assert_allclose(twice.radiance[on, :3], 2 * base.radiance[on, :3], rtol=1e-5)
    turned = renderer.render_hits(s.replace(environment_rotation=120.0), m, radiance=True)
    assert np.abs(turned.radiance - base.radiance).max() > 0.01
    full = renderer.render_hits(s.replace(environment_rotation=360.0), m, radiance=True)
    np.testing.assert_allclose(full.radiance, base.radiance, atol=1e-4)


def test_silhouette_misses_show_the_environment_background(renderer, materials):
    # a ray that leaves the quad's texture range under --silhouette is a miss: with
    # --background environment it shows the environment (the host's pixel), not the flat
    # --background colour, and stays so when only the height scale changes
    from vkparallax.environment.background import background_radiance, background_rgba8

    s = Scene(
        width=96, height=72, shading="pbr", environment="studio", background_environment=True,
        silhouette=True, eye=(0.0, 0.6, 2.2), height_scale=0.15, background=(1.0, 0.0, 0.0),
    )  # fmt: skip
    m = materials["bricks"]
    bg = background_rgba8(s)
    plain = renderer.render_hits(s.replace(silhouette=False), m)
    for scene in (s.replace(height_scale=0.02), s):  # the second reuses the first's fill
        h = renderer.render_hits(scene, m, radiance=True)
        lost = plain.mask & ~h.mask  # on the quad, lost by the silhouette
        if scene is s:
            assert lost.sum() > 50
        assert np.array_equal(h.image[~h.mask], bg[~h.mask])
        off = ~h.mask
        np.testing.assert_array_equal(h.radiance[off, :3], background_radiance(scene)[off])


def test_background_environment(renderer, materials, tmp_path):
    from vkparallax import reference
    from vkparallax.environment.background import background_radiance, background_rgba8
    from vkparallax.scene import command_flags

    s = Scene(
        width=48, height=40, shading="pbr", environment="sky", environment_rotation=40.0,
        eye=(0.0, 0.6, 2.4), tonemap="aces", background_environment=True,
    )  # fmt: skip
    m = materials["bricks"]
    h = renderer.render_hits(s, m, radiance=True)
    off = ~h.mask
    assert off.sum() > 100
    bg = background_rgba8(s)
    assert np.array_equal(h.image[off], bg[off])  # the host's background, as shown
    np.testing.assert_array_equal(h.radiance[off, :3], background_radiance(s)[off])
    assert h.image[off][:, :3].std() > 5  # a sky, not one colour
    ref = reference.render(s, m, filtering="unorm8")
    assert np.array_equal(ref.image[off], bg[off])
    # a colour background again afterwards: the GPU fill comes back
    plain = renderer.render(s.replace(background_environment=False, background=(1, 0, 0)), m)
    assert (plain[off] == [255, 0, 0, 255]).all()
    # the flag: `--background environment`, and back to it from a scene
    flags = command_flags(s)
    assert flags[flags.index("--background") + 1] == "environment"
    out = tmp_path / "e.png"
    argv = ["render", "--size", "48x40", "--shading", "pbr", "--environment", "sky"]
    argv += ["--environment-rotation", "40", "--eye", "0,0.6,2.4", "--tonemap", "aces"]
    assert main([*argv, "--background", "environment", "-o", str(out)]) == 0
    from PIL import Image

    assert np.array_equal(np.asarray(Image.open(out))[off], bg[off])


def test_the_stack_is_rgb9e5_exactly():
    """The stack is rounded to the texture's shared-exponent format when made: packing it
    loses nothing (the shader and the reference filter the same values); the rounding is at
    most half a mantissa step of a texel's brightest channel."""
    from vkparallax.environment import rgb9e5

    t = environment_stack("sky").texels[..., :3]
    np.testing.assert_array_equal(rgb9e5.unpack(rgb9e5.pack(t)), t)
    x = np.random.default_rng(9).uniform(0, 50, (4000, 3)) ** np.array([1.0, 0.5, 2.0])
    err = np.abs(rgb9e5.round_trip(x) - x).max(-1) / x.max(-1)
    assert err.max() <= 2.0**-9 + 1e-7, err.max()
