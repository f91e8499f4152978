"""`--sun auto` (spec §7.4, docs/pbr.md "Light from the HDRI"): on a synthetic HDRI with a
known sun (a small bright disc on a dim sky) the extracted direction is within a fraction of a
degree, the energy is conserved (the environment without the sun plus the sun's irradiance
on a plane is the original's), and the render equals an explicit light of that direction,
irradiance and colour under the environment without the sun (so the self-shadows fall where
the sun says), Vulkan and reference alike. Under a file environment the default light is off."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax import reference
from vkparallax.cli import main
from vkparallax.environment import light, load
from vkparallax.environment.equirect import texel_directions
from vkparallax.environment.light import lit, world_direction
from vkparallax.environment.sun import extract
from vkparallax.imageio.exr import exr_writer
from vkparallax.scene import Scene, resolve

W, H = 512, 256
SUN = np.array([0.7, 0.3, -0.62])
SUN = SUN / np.linalg.norm(SUN)
RADIUS = np.radians(1.5)
SUN_RGB = np.array([3000.0, 2600.0, 2000.0])


def synthetic_hdri() -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) float32: a blue-grey sky over a grey ground and an anti-aliased disc of
    RADIUS around SUN (4 x 4 samples a pixel); and the disc's RGB irradiance above the sky."""
    d, sw = texel_directions(W, H)
    sky = np.where(d[:, 1:2] > 0, 0.3 + 0.5 * d[:, 1:2], 0.15) * np.array([0.6, 0.8, 1.0])
    cover = np.zeros(W * H)
    for i in range(4):
        for j in range(4):
            u = (np.arange(W) + (i + 0.5) / 4) / W
            v = (np.arange(H) + (j + 0.5) / 4) / H
            phi, theta = np.meshgrid((u - 0.5) * 2 * np.pi, v * np.pi)
            s = np.sin(theta)
            dd = np.stack([s * np.sin(phi), np.cos(theta), -s * np.cos(phi)], -1).reshape(-1, 3)
            cover += (dd @ SUN > np.cos(RADIUS)) / 16
    img = sky * (1 - cover[:, None]) + SUN_RGB * cover[:, None]
    excess = ((cover * sw)[:, None] * (SUN_RGB - sky)).sum(0)
    return img.reshape(H, W, 3).astype(np.float32), excess


def plane_irradiance(img: np.ndarray, normals: np.ndarray) -> np.ndarray:
    d, sw = texel_directions(img.shape[1], img.shape[0])
    return (np.maximum(normals @ d.T, 0) * sw) @ img.reshape(-1, 3).astype(np.float64)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(load, "_MEMORY", {})


@pytest.fixture
def hdri(tmp_path):
    img, _ = synthetic_hdri()
    path = tmp_path / "sun.exr"
    exr_writer(np.dstack([img, np.ones((H, W), np.float32)]), "float")(path)
    return path


def test_the_synthetic_sun_is_found_where_it_is():
    img, disc = synthetic_hdri()
    sun, rest = extract(img)
    assert sun is not None
    angle = np.degrees(np.arccos(np.clip(np.dot(sun.direction, SUN), -1, 1)))
    assert angle <= 0.2, angle  # (a few degrees are asked for; measured 0.02)
    # its irradiance is the disc's less the sky it covered, to 1 %
    np.testing.assert_allclose(sun.irradiance, disc, rtol=0.01)
    assert rest.max() < 0.81 and sun.solid_angle < 0.01  # the disc is gone, the sky is not


def test_energy_is_conserved_on_every_plane():
    img, _ = synthetic_hdri()
    sun, rest = extract(img)
    n = np.random.default_rng(2).normal(size=(300, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    before = plane_irradiance(img, n)
    after = plane_irradiance(rest, n) + np.maximum(n @ sun.direction, 0)[:, None] * sun.irradiance
    err = np.abs(after - before).max(-1) / before.max()
    assert err.max() < 0.005 and np.median(err) < 5e-4, err.max()  # (measured 0.40 %: planes
    # grazing the disc, part of it below their horizon; median 0.01 %)


def test_no_compact_bright_region_no_sun(tmp_path, capsys, renderer, materials):
    flat = np.ones((32, 64, 4), np.float32)
    assert extract(flat[..., :3])[0] is None
    exr_writer(flat, "float")(tmp_path / "flat.exr")
    s = Scene(width=16, height=12, shading="pbr", environment=str(tmp_path / "flat.exr"))
    assert lit(s.replace(sun="auto")).light_intensity == 0.0
    assert "no compact bright region" in capsys.readouterr().err


def test_sun_auto_is_the_explicit_light_under_the_environment_without_it(
    tmp_path, hdri, renderer, materials
):
    img, _ = synthetic_hdri()
    sun, rest = extract(img)
    exr_writer(np.dstack([rest, np.ones((H, W), np.float32)]), "float")(tmp_path / "rest.exr")
    m = materials["bricks"]
    base = Scene(
        width=64, height=48, shading="pbr", shadows="hard", environment_rotation=30.0,
        environment_intensity=0.5, height_scale=0.1,
    )  # fmt: skip
    auto = base.replace(environment=str(hdri), sun="auto")
    d = world_direction(base, sun.direction)
    e = sun.intensity
    explicit = base.replace(
        environment=str(tmp_path / "rest.exr"), light=d, light_intensity=0.5 * e,
        light_color=tuple(c / e for c in sun.irradiance),
    )  # fmt: skip
    mirrored = explicit.replace(light=(-d[0], d[1], -d[2]))
    a = renderer.render_hits(auto, m, radiance=True).radiance[..., :3]
    b = renderer.render_hits(explicit, m, radiance=True).radiance[..., :3]
    c = renderer.render_hits(mirrored, m, radiance=True).radiance[..., :3]
    np.testing.assert_allclose(a, b, atol=1e-5 * a.max())
    assert np.abs(a - c).mean() > 0.02 * a.mean(), (np.abs(a - c).mean(), a.mean())

    # the shadows fall where the sun says: the pixels the self-shadow darkens (against the
    # same scene without shadows) are the explicit light's, not the mirrored light's
    def shadowed(scene: Scene, lit_: np.ndarray) -> np.ndarray:
        free = renderer.render_hits(scene.replace(shadows="off"), m, radiance=True).radiance
        drop = (free[..., :3] - lit_) @ [0.2126, 0.7152, 0.0722]
        return drop > 0.05 * np.median(free[..., :3] @ [0.2126, 0.7152, 0.0722])

    sa, sc = shadowed(auto, a), shadowed(mirrored, c)
    assert sa.sum() > 20 and sc.sum() > 20
    assert (sa & sc).sum() < 0.5 * min(sa.sum(), sc.sum())
    # the reference draws the same light (it has no self-shadows: compared without them)
    ref = reference.render(auto.replace(shadows="off"), m, filtering="unorm8")
    got = renderer.render_hits(auto.replace(shadows="off"), m)
    diff = np.abs(ref.image[..., :3].astype(int) - got.image[..., :3].astype(int))
    assert np.mean(diff) < 0.5 and np.percentile(diff, 99) <= 3


def test_a_file_environment_turns_the_default_light_off(tmp_path, hdri):
    f = str(hdri)
    assert resolve({"environment": f}).light_intensity == 0.0
    assert resolve({"environment": f, "light": (1.0, 1.0, 0.0)}).light_intensity == np.pi
    assert resolve({"environment": f, "light_intensity": 2.0}).light_intensity == 2.0
    assert resolve({"environment": "studio"}).light_intensity == np.pi  # (the built-ins keep it)
    assert resolve({}).light_intensity == np.pi


def test_sun_auto_decides_the_light(tmp_path, hdri, capsys):
    s = Scene(width=16, height=12, shading="pbr", environment=str(hdri), sun="auto")
    given = s.replace(light=(-1.0, 0.2, 0.0), light_intensity=9.0, light_color=(1, 0, 0))

    def light(x: Scene) -> tuple:
        return x.light, x.light_intensity, x.light_color

    assert light(lit(given)) == light(lit(s)) != light(s)
    assert lit(s.replace(shading="lab")) == s.replace(shading="lab")  # (pbr only)
    out = tmp_path / "x.png"
    argv = ["render", "--shading", "pbr", "--size", "16x12", "--environment", str(hdri)]
    assert main([*argv, "--sun", "auto", "-o", str(out)]) == 0 and out.exists()


@pytest.mark.parametrize("command", ["render", "view", "serve", "animate", "preview", "bench"])
def test_every_command_takes_the_flag(command, capsys):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = capsys.readouterr().out
    assert "--sun" in text and "--light-color" in text


def test_a_jobs_file_takes_the_flag(tmp_path):
    from vkparallax.batch import load_jobs
    from vkparallax.batch.jobflags import parse

    p = tmp_path / "jobs.toml"
    p.write_text('[[job]]\noutput = "a.png"\nsun = "auto"\nlight-color = [1, 0.5, 0.25]\n')
    (job,) = load_jobs(p).jobs
    args = parse(job.argv)
    assert args.sun == "auto" and args.light_color == (1.0, 0.5, 0.25)


def test_no_sun_notice_is_a_status_line_dropped_by_quiet(tmp_path, capfd):
    """The "no compact bright region" line is status: -q drops it (it was printed to
    stderr whatever the level), as the negative-values warning is dropped."""
    exr_writer(np.ones((32, 64, 4), np.float32), "float")(tmp_path / "flat-q.exr")
    argv = ["render", "--size", "16x12", "--shading", "pbr", "--sun", "auto"]
    argv += ["--environment", str(tmp_path / "flat-q.exr"), "-o", str(tmp_path / "x.png")]
    assert main([*argv, "-q"]) == 0
    assert capfd.readouterr().err == ""
    load._MEMORY.clear()
    light._TOLD.clear()
    assert main(argv) == 0
    assert "no compact bright region" in capfd.readouterr().err
