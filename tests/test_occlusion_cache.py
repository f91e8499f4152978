"""The ORM texture with the environment visibility, kept on disk (render/occlusion_cache.py):
a read entry is the made texture bit for bit and renders the same image; it follows the
height scale and the ORM map; a bad entry is made again with one warning line; it is off
with its switch and where the horizons are not kept."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax import diskcache
from vkparallax.reference.synthetic import make_material
from vkparallax.render import Renderer
from vkparallax.render import occlusion_cache as oc
from vkparallax.scene import Scene, height_scale_of
from vkparallax.textures import Material

SCENE = Scene(
    width=40, height=28, shading="pbr", environment="uniform", shape="sphere",
    environment_occlusion="on",
)  # fmt: skip


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))
    for env in (oc.ENV, "VKPARALLAX_HORIZON_CACHE"):
        monkeypatch.delenv(env, raising=False)


def _relief(orm: bool = False, n: int = 48):
    x = (np.arange(n) + 0.5) / n
    c = np.cos(2 * np.pi * 3 * x)
    h = (0.5 + 0.25 * (c[None, :] + c[:, None])).astype(np.float32)
    m = make_material(h, color=(160, 150, 140), height_scale=0.1, name="relief")
    if not orm:
        return m
    o = np.full((n, n, 3), 255, np.uint8)  # an ORM map of its own: rough stripes
    o[:, ::4, 1] = 40
    return Material("relief", m.color, m.normal, m.height, 0.1, orm=o, orm_maps=("roughness",))


def _texture(r: Renderer, m, height_scale: float):
    """The cache file of `m`'s texture at this height scale, made through the renderer."""
    gm = r._material(m)
    r._occlusion_orm(gm, height_scale)
    return oc.entry(r.fields.horizon_file(gm.field), height_scale, m.orm_texture())


def _files(tmp_path) -> list:
    return sorted((tmp_path / "cache" / "occlusion").glob("*.orm"))


@pytest.mark.parametrize("orm", [False, True], ids=["no ORM map", "an ORM map"])
def test_a_read_entry_is_the_made_texture_and_renders_the_same(tmp_path, monkeypatch, orm):
    m = _relief(orm)
    monkeypatch.setenv(oc.ENV, "0")
    with Renderer("auto") as r:
        made_img = r.render(SCENE, m)
    assert _files(tmp_path) == []
    monkeypatch.delenv(oc.ENV)
    with Renderer("auto") as r:
        first_img = r.render(SCENE, m)  # makes and writes it
    (file,) = _files(tmp_path)
    with Renderer("auto") as r:
        calls = []
        slopes = r.fields.horizon_slopes
        r.fields.horizon_slopes = lambda f: calls.append(f) or slopes(f)
        cached_img = r.render(SCENE, m)  # a new process: reads it, no horizons needed
        assert calls == []
    assert np.array_equal(made_img, first_img) and np.array_equal(made_img, cached_img)
    from vkparallax.textures.occlusion import orm_with_sky, visibility

    with Renderer("auto") as r:
        gm = r._material(m)
        hs = height_scale_of(SCENE, m)
        made = orm_with_sky(m.orm_texture(), visibility(r.fields.horizon_slopes(gm.field), hs))
        assert oc.entry(r.fields.horizon_file(gm.field), hs, m.orm_texture()) == file
    read = oc.read(file, m.orm_texture(), (48, 48))
    assert read.format == made.format and len(read.levels) == len(made.levels)
    for a, b in zip(read.levels, made.levels, strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def test_the_key_follows_the_height_scale_and_the_orm_map(tmp_path):
    with Renderer("auto") as r:
        a = _texture(r, _relief(), 0.1)
        b = _texture(r, _relief(), 0.2)
        c = _texture(r, _relief(orm=True), 0.1)
    assert len({a, b, c}) == 3 and _files(tmp_path) == sorted([a, b, c])


@pytest.mark.parametrize("kind", ["empty", "truncated", "checksum", "another texture"])
def test_a_bad_entry_is_made_again_with_one_line(tmp_path, kind, capsys):
    m = _relief()
    with Renderer("auto") as r:
        good_img = r.render(SCENE, m)
    (file,) = _files(tmp_path)
    good = file.read_bytes()
    fmt = np.frombuffer(b"R8G8B8A8_UNORM", np.uint8)
    other = diskcache.pack_arrays({"format": fmt, "level0": np.zeros((4, 4, 4), np.uint8)})
    bad = {
        "empty": b"",
        "truncated": good[: len(good) // 2],
        "checksum": good[:-9] + bytes([good[-9] ^ 1]) + good[-8:],
        "another texture": diskcache.seal(oc.MAGIC, other),
    }[kind]
    file.write_bytes(bad)
    capsys.readouterr()
    with Renderer("auto") as r:
        img = r.render(SCENE, m)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("vkparallax: warning: occlusion cache entry")
    assert np.array_equal(img, good_img) and file.read_bytes() == good


def test_no_entry_where_the_horizons_are_not_kept(tmp_path, monkeypatch):
    monkeypatch.setenv("VKPARALLAX_HORIZON_CACHE", "0")
    with Renderer("auto") as r:
        r.render(SCENE, _relief())
    assert _files(tmp_path) == []
