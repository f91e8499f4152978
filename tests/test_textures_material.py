"""Materials from files, folders and manifests; the built-in procedural sets."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from PIL import Image

from vkparallax.errors import InputError, UsageError
from vkparallax.imageio.png import encode_png
from vkparallax.textures import (
    builtin_names,
    list_materials,
    load_material,
    material_from_files,
)
from vkparallax.textures.bake import normals_from_height
from vkparallax.textures.procedural import BUILTIN


def _normal_png(path, n, alpha=None):
    rgb = np.rint((n * 0.5 + 0.5) * 255).astype(np.uint8)
    if alpha is not None:
        rgb = np.dstack([rgb, alpha])
    Image.fromarray(rgb).save(path)


def _bump(h=20, w=30):
    v, u = (np.mgrid[0:h, 0:w] + 0.5) / np.array([h, w])[:, None, None]
    return 0.5 + 0.4 * np.sin(2 * np.pi * u) * np.cos(2 * np.pi * v)


def test_normal_alpha_is_the_height_and_normals_are_renormalised(tmp_path):
    h = _bump()
    n = normals_from_height(h, 0.05)
    alpha = np.rint(h * 255).astype(np.uint8)
    _normal_png(tmp_path / "n.png", n, alpha)
    m = material_from_files(normal=tmp_path / "n.png")
    assert m.height_bits == 8 and m.height_scale == 0.05
    np.testing.assert_array_equal(np.rint(m.height * 255), alpha)
    np.testing.assert_allclose(np.linalg.norm(m.normal, axis=-1), 1, atol=1e-6)
    assert np.abs(m.normal - n).max() < 0.01
    assert m.color.shape == (1, 1, 4) and m.color[0, 0, 0] == m.color[0, 0, 2]  # neutral grey


def test_opaque_or_missing_alpha_means_flat_height_1(tmp_path):
    n = normals_from_height(_bump(), 0.05)
    _normal_png(tmp_path / "a.png", n, np.full((20, 30), 255, np.uint8))
    _normal_png(tmp_path / "b.png", n)
    for f in ("a.png", "b.png"):
        assert (material_from_files(normal=tmp_path / f).height == 1).all()


def test_opengl_convention_flips_green(tmp_path):
    n = normals_from_height(_bump(), 0.05)
    _normal_png(tmp_path / "n.png", n)
    dx = material_from_files(normal=tmp_path / "n.png").normal
    gl = material_from_files(normal=tmp_path / "n.png", normal_convention="opengl").normal
    np.testing.assert_allclose(gl[..., 1], -dx[..., 1], atol=1e-6)
    np.testing.assert_allclose(gl[..., [0, 2]], dx[..., [0, 2]], atol=1e-6)


def test_height_alone_derives_normals_at_0_05(tmp_path):
    h = _bump()
    (tmp_path / "h.png").write_bytes(encode_png(np.rint(h * 65535).astype(np.uint16)))
    m = material_from_files(height=tmp_path / "h.png")
    assert m.height_bits == 16 and m.height_scale == 0.05
    np.testing.assert_allclose(m.height, h, atol=1e-5)
    np.testing.assert_allclose(m.normal, normals_from_height(m.height, 0.05), atol=1e-6)
    inv = material_from_files(height=tmp_path / "h.png", invert_height=True)
    np.testing.assert_allclose(inv.height, 1 - m.height, atol=1e-6)


def test_maps_of_different_sizes_and_height_overrides_alpha(tmp_path):
    Image.fromarray(np.full((7, 11, 3), 90, np.uint8)).save(tmp_path / "c.bmp")
    _normal_png(
        tmp_path / "n.tga", normals_from_height(_bump(), 0.05), np.zeros((20, 30), np.uint8)
    )
    Image.fromarray(np.full((5, 3), 128, np.uint8)).save(tmp_path / "h.png")
    m = material_from_files(
        color=tmp_path / "c.bmp", normal=tmp_path / "n.tga", height=tmp_path / "h.png"
    )
    assert m.color.shape == (7, 11, 4) and m.normal.shape == (20, 30, 3)
    assert m.height.shape == (5, 3) and np.allclose(m.height, 128 / 255)
    levels = m.texture_levels()
    assert [lv.shape[:2] for lv in levels["height"].levels] == [(5, 3), (2, 1), (1, 1)]


def test_grey_normal_map_and_no_files_are_errors(tmp_path):
    Image.fromarray(np.zeros((4, 4), np.uint8)).save(tmp_path / "g.png")
    with pytest.raises(InputError, match="greyscale"):
        material_from_files(normal=tmp_path / "g.png")
    with pytest.raises(UsageError):
        material_from_files()


def _folder(tmp_path):
    d = tmp_path / "rocks"
    d.mkdir()
    Image.fromarray(np.full((8, 8, 3), 150, np.uint8)).save(d / "rocks_colormap.png")
    _normal_png(
        d / "rocks_normalmap.png",
        normals_from_height(_bump(8, 8), 0.05),
        np.full((8, 8), 100, np.uint8),
    )
    return d


def test_folder_with_seed_style_names(tmp_path):
    m = load_material(_folder(tmp_path))
    assert m.name == "rocks" and m.color.shape == (8, 8, 4)
    assert np.allclose(m.height, 100 / 255)


@pytest.mark.parametrize("kind", ["toml", "json"])
def test_manifest_sets_files_and_defaults(tmp_path, kind):
    d = _folder(tmp_path)
    data = {
        "name": "old-rocks",
        "description": "rocks for a test",
        "color": "rocks_colormap.png",
        "normal": "rocks_normalmap.png",
        "invert_height": True,
        "defaults": {
            "height_scale": 0.08,
            "tiling": 2,
            "max_samples": 48,
            "specular_strength": 0.2,
            "shininess": 20,
        },
    }
    if kind == "json":
        (d / "material.json").write_text(json.dumps(data))
    else:
        toml = "\n".join(f"{k} = {json.dumps(v)}" for k, v in data.items() if k != "defaults")
        toml += "\n[defaults]\n" + "\n".join(f"{k} = {v}" for k, v in data["defaults"].items())
        (d / "material.toml").write_text(toml)
    m = load_material(str(d))
    assert m.name == "old-rocks" and m.description == "rocks for a test"
    assert m.height_scale == 0.08 and m.defaults["tiling"] == 2
    assert m.defaults["max_samples"] == 48 and m.defaults["shininess"] == 20
    assert np.allclose(m.height, 1 - 100 / 255)
    assert load_material(d / f"material.{kind}").name == "old-rocks"


@pytest.mark.parametrize(
    "text, message",
    [
        ("color = 3", "expected a string"),
        ("colr = 'x.png'", "unknown key"),
        ("[[[", "not valid TOML"),
        ("color = 'missing.png'", "no such file"),
        ("color = 'rocks_colormap.png'\n[defaults]\nfoo = 1", "unknown default"),
    ],
)
def test_bad_manifests(tmp_path, text, message):
    d = _folder(tmp_path)
    (d / "m.toml").write_text(text)
    with pytest.raises(InputError, match=message):
        load_material(d / "m.toml")


def test_unknown_material_names_the_choices():
    with pytest.raises(UsageError, match="bricks"):
        load_material("no-such-material")


def test_material_path_env_lists_user_materials(tmp_path, monkeypatch):
    _folder(tmp_path)
    monkeypatch.setenv("VKPARALLAX_MATERIAL_PATH", str(tmp_path))
    names = [n for n, _ in list_materials()]
    assert names[: len(BUILTIN)] == list(BUILTIN) and "rocks" in names
    assert load_material("rocks").color.shape == (8, 8, 4)


# --- built-ins ---------------------------------------------------------------------------


def test_builtin_order_default_first():
    assert builtin_names()[:4] == ["bricks", "cobbles", "shapes", "noise"]


@pytest.mark.parametrize("name", list(BUILTIN))
def test_builtin_is_well_formed_and_consistent(name):
    m = load_material(name)
    assert m.name == name and m.description and 0 < m.height_scale <= 0.2
    assert m.color.shape == (512, 512, 4) and m.color.dtype == np.uint8
    assert m.height.shape == (512, 512) and m.height.dtype == np.float32
    assert 0 <= m.height.min() and m.height.max() <= 1 and m.height.max() > 0.95
    np.testing.assert_allclose(np.linalg.norm(m.normal, axis=-1), 1, atol=1e-5)
    # The normals are those of the height at the material's own height scale.
    np.testing.assert_allclose(m.normal, normals_from_height(m.height, m.height_scale), atol=1e-6)
    assert load_material(name) is m  # cached


@pytest.mark.parametrize("name", list(BUILTIN))
def test_builtin_is_deterministic(name):
    m = BUILTIN[name]()
    again = BUILTIN[name].__wrapped__()
    assert np.array_equal(m.color, again.color) and np.array_equal(m.height, again.height)


def test_builtins_are_fast_enough():
    # Not a timing assertion on shared machines: a generous sanity bound only.
    t = time.perf_counter()
    for f in BUILTIN.values():
        f.__wrapped__()
    assert time.perf_counter() - t < 20


def test_bricks_mortar_is_deep_and_grey():
    m = load_material("bricks")
    low = m.height < 0.3
    assert 0.05 < low.mean() < 0.4  # joints are a real share of the area (measured 0.30)
    c = m.color[m.height < np.quantile(m.height, 0.1)][:, :3].astype(float)  # joint floor
    assert np.abs(c[:, 0] - c[:, 2]).mean() < 20  # grey
    hi = m.color[m.height > 0.9][:, :3].astype(float)
    assert (hi[:, 0] > hi[:, 1] + 40).mean() > 0.95  # red bricks


def test_shapes_geometry():
    h = load_material("shapes").height
    assert h[256, 256] == pytest.approx(0.5)  # the plane
    assert h[128, 128] == pytest.approx(1.0, abs=0.01)  # dome top
    assert h[128, 384] == pytest.approx(1.0, abs=0.02)  # pyramid apex
    assert h[384, 128] == pytest.approx(0.0, abs=0.01)  # hole bottom
    assert h[384, 384] == pytest.approx(0.5)  # ring centre: the plane


def test_two_channel_normal_map_rebuilds_z(tmp_path):
    n = normals_from_height(_bump(), 0.1)
    rg = np.rint((n[..., :2] * 0.5 + 0.5) * 255).astype(np.uint8)
    Image.fromarray(np.dstack([rg, np.zeros((20, 30), np.uint8)])).save(tmp_path / "bc5.png")
    m = material_from_files(normal=tmp_path / "bc5.png")
    assert np.abs(m.normal - n).max() < 0.02
