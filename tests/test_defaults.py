"""Defaults without artefacts (docs/cli.md, spec §4): a material that does not tile -- user
files, a folder without a manifest, a manifest saying `tiles = false` -- renders with the
silhouette by default, so the quad's edges show no strip of the opposite edge wrapped round;
a tiling material keeps repeat, bit for bit; a given --silhouette/--no-silhouette wins, and
the material's default is never "given"."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
from PIL import Image

from vkparallax.cli import main
from vkparallax.errors import InputError
from vkparallax.flags import ArgumentParser, add_scene_arguments, given_scene, material_from_args
from vkparallax.scene import Scene, resolve
from vkparallax.textures import load_material, material_from_files

SIZE = ["--size", "160x120", "--no-specular"]


@pytest.fixture(scope="module")
def photo(tmp_path_factory):
    """A non-tiling picture: red grows left to right, green top to bottom; and a height map
    deep everywhere (height 0), so parallax shifts every ray far from where it met the quad."""
    d = tmp_path_factory.mktemp("photo")
    n = 128
    u = np.linspace(0, 1, n)[None, :].repeat(n, 0)
    v = np.linspace(0, 1, n)[:, None].repeat(n, 1)
    rgb = np.stack([u * 255, v * 255, np.full_like(u, 40)], -1).astype(np.uint8)
    Image.fromarray(rgb).save(d / "grad.png")
    Image.fromarray(np.zeros((n, n), np.uint8)).save(d / "deep.png")
    return d


def _render(tmp_path, name: str, *flags: str) -> np.ndarray:
    out = tmp_path / f"{name}.png"
    assert main(["render", "-q", "-o", str(out), *SIZE, *flags]) == 0
    return np.asarray(Image.open(out).convert("RGB")).astype(int)


def _files(photo) -> list[str]:
    return ["--color", str(photo / "grad.png"), "--height", str(photo / "deep.png")]


def _left_third_red(img: np.ndarray) -> int:
    """The reddest pixel in the image's left third: a strip of the right edge (red ~ 255)
    wrapped round to the left edge shows here; the left of the gradient itself is dark."""
    return int(img[:, : img.shape[1] // 3, 0].max())


def test_user_files_show_no_wrapped_strip_by_default(tmp_path, photo):
    default = _render(tmp_path, "default", *_files(photo))
    wrapped = _render(tmp_path, "wrapped", *_files(photo), "--no-silhouette")
    assert _left_third_red(wrapped) > 180  # the artefact the old default showed
    assert _left_third_red(default) < 120
    # the quad's left and right edge columns: no pixel of the far side's colour
    rows = np.nonzero(default.sum(-1).max(1) > 0)[0]
    for y in rows:
        xs = np.nonzero(default[y].sum(-1) > 0)[0]
        if len(xs) > 8:
            assert default[y, xs[0], 0] < 120 and default[y, xs[-1], 0] > 60, y


def test_the_default_for_user_files_is_the_silhouette(tmp_path, photo):
    default = _render(tmp_path, "d", *_files(photo))
    given = _render(tmp_path, "g", *_files(photo), "--silhouette")
    np.testing.assert_array_equal(default, given)


def test_a_tiling_material_keeps_repeat_bit_for_bit(tmp_path):
    for name in ("bricks", "cobbles", "shapes", "noise"):
        m = load_material(name)
        assert m.tiles and resolve({}, m).silhouette is False
    default = _render(tmp_path, "b", "--material", "bricks")
    off = _render(tmp_path, "b-off", "--material", "bricks", "--no-silhouette")
    on = _render(tmp_path, "b-on", "--material", "bricks", "--silhouette")
    np.testing.assert_array_equal(default, off)
    assert not np.array_equal(default, on)


def _args(*argv: str) -> argparse.Namespace:
    p = ArgumentParser(prog="t")
    add_scene_arguments(p)
    return p.parse_args(list(argv))


def test_the_material_default_is_not_given(photo):
    args = _args(*_files(photo))
    m = material_from_args(args)
    assert m.tiles is False
    given = given_scene(args)
    assert "silhouette" not in given  # a check on given flags does not see the default
    assert resolve(given, m).silhouette is True
    assert resolve(given_scene(_args("--no-silhouette")), m).silhouette is False


def _manifest(d, text: str):
    d.mkdir()
    Image.fromarray(np.zeros((8, 8), np.uint8)).save(d / "h.png")
    (d / "material.toml").write_text('height = "h.png"\n' + text)
    return load_material(str(d))


def test_a_manifest_says_whether_it_tiles(tmp_path):
    assert _manifest(tmp_path / "a", "").tiles is True
    assert _manifest(tmp_path / "b", "tiles = true\n").tiles is True
    no = _manifest(tmp_path / "c", "tiles = false\n")
    assert no.tiles is False and resolve({}, no).silhouette is True
    # the manifest's own [defaults] say more than its tiling
    own = _manifest(tmp_path / "d", "tiles = false\n[defaults]\nsilhouette = false\n")
    assert resolve({}, own).silhouette is False
    with pytest.raises(InputError, match="tiles = 'no': expected true or false"):
        _manifest(tmp_path / "e", 'tiles = "no"\n')


def test_a_folder_of_files_does_not_tile(tmp_path):
    d = tmp_path / "scan"
    d.mkdir()
    Image.fromarray(np.zeros((8, 8), np.uint8)).save(d / "scan_height.png")
    assert load_material(str(d)).tiles is False


def test_the_reference_renders_the_silhouette_as_the_shader_does(photo):
    from vkparallax import reference

    m = material_from_files(color=photo / "grad.png", height=photo / "deep.png")
    scene = resolve({"width": 48, "height": 36, "method": "pom"}, m)
    assert scene.silhouette
    sil = reference.render(scene, m, progress=False)
    plain = reference.render(scene.replace(silhouette=False), m, progress=False)
    with np.errstate(invalid="ignore"):
        leaves = plain.mask & ((plain.uv < 0) | (plain.uv > 1)).any(-1)
    assert leaves.sum() > 20
    np.testing.assert_array_equal(sil.mask, plain.mask & ~leaves)
    assert (sil.image[leaves][:, :3] == 0).all()
    keep = sil.mask
    np.testing.assert_array_equal(sil.image[keep], plain.image[keep])


def test_the_reference_backend_takes_the_default(tmp_path, photo, capsys):
    out = tmp_path / "r.png"
    argv = ["render", "-o", str(out), "--size", "32x24", "--backend", "reference"]
    assert main([*argv, *_files(photo)]) == 0, capsys.readouterr().err
    assert Scene().silhouette is False  # the spec's own default is unchanged
