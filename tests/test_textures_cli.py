"""`vkparallax bake` and `vkparallax materials` through the CLI entry point."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from vkparallax.cli import main
from vkparallax.imageio.png import encode_png
from vkparallax.imageio.read import read_image
from vkparallax.textures import material_from_files
from vkparallax.textures.bake import normals_from_height
from vkparallax.textures.procedural import fractal_noise


@pytest.fixture
def height16(tmp_path):
    h = fractal_noise((48, 64), seed=3, beta=3.0)
    path = tmp_path / "h.png"
    path.write_bytes(encode_png(np.rint(h * 65535).astype(np.uint16)))
    return path, h


def _files(d):
    return sorted(p.name for p in d.iterdir())


def test_bake_height_writes_16_bit_normal_height_png(tmp_path, height16, capsys):
    src, h = height16
    out = tmp_path / "nh.png"
    assert main(["bake", str(src), "-o", str(out), "--kernel", "scharr"]) == 0
    said = capsys.readouterr().err
    assert "height map" in said and "RGBA normal+height" in said and str(out) in said
    img = read_image(out)
    assert img.mode == "RGBA" and img.bits == 16
    np.testing.assert_allclose(img.pixels[..., 3], h, atol=1e-5)
    n = img.pixels[..., :3] * 2 - 1
    np.testing.assert_allclose(n, normals_from_height(h, 0.05, kernel="scharr"), atol=1e-4)
    # and the renderer-side loader takes it as is, height at 16 bits
    m = material_from_files(normal=out)
    assert m.height_bits == 16


def test_bake_opengl_flips_green_and_strength(tmp_path, height16):
    src, h = height16
    assert (
        main(
            [
                "bake",
                str(src),
                "-o",
                str(tmp_path / "gl.png"),
                "--normal-convention",
                "opengl",
                "--strength",
                "2",
                "--bits",
                "8",
            ]
        )
        == 0
    )
    img = read_image(tmp_path / "gl.png")
    assert img.bits == 8
    want = normals_from_height(h, 0.05, strength=2.0)
    want[..., 1] *= -1
    assert np.abs(img.pixels[..., :3] * 2 - 1 - want).max() < 2.5 / 255 * 2


def test_bake_from_color_then_height_out(tmp_path):
    rgb = np.rint(fractal_noise((32, 32), seed=4)[..., None] * [200, 120, 60]).astype(np.uint8)
    Image.fromarray(rgb).save(tmp_path / "c.jpg", quality=95)
    assert (
        main(
            [
                "bake",
                str(tmp_path / "c.jpg"),
                "-o",
                str(tmp_path / "c.tga"),
                "--height-out",
                str(tmp_path / "ch.png"),
                "--blur",
                "2",
            ]
        )
        == 0
    )
    assert read_image(tmp_path / "c.tga").mode == "RGBA"
    hh = read_image(tmp_path / "ch.png")
    assert hh.mode == "L" and hh.pixels.min() == 0 and hh.pixels.max() == 1


def test_bake_from_normal_integrates_a_seamless_height(tmp_path, height16, capsys):
    src, h = height16
    assert main(["bake", str(src), "-o", str(tmp_path / "nh.png"), "--kernel", "central"]) == 0
    capsys.readouterr()
    assert (
        main(
            [
                "bake",
                str(tmp_path / "nh.png"),
                "-o",
                str(tmp_path / "back.png"),
                "--kernel",
                "central",
            ]
        )
        == 0
    )
    said = capsys.readouterr().err
    assert "as a normal map" in said and "--height-scale" in said
    back = read_image(tmp_path / "back.png").pixels[..., 3]
    z0 = (h - h.mean()) / np.ptp(h)
    z1 = (back - back.mean()) / np.ptp(back)
    assert np.abs(z1 - z0).max() < 1e-3


def test_bake_dds_bc3(tmp_path, height16):
    src, _ = height16
    assert main(["bake", str(src), "-o", str(tmp_path / "nh.dds"), "--dds-format", "bc3"]) == 0
    assert read_image(tmp_path / "nh.dds").mode == "RGBA"


@pytest.mark.parametrize(
    "argv, code",
    [
        (["bake", "{d}/missing.png", "-o", "{d}/out.png"], 1),
        (["bake", "{d}/bad.png", "-o", "{d}/out.png"], 1),
        (["bake", "{h}", "-o", "{d}/out.gif"], 2),
        (["bake", "{h}", "-o", "{d}/out.png", "--strength", "0"], 2),
        (["bake", "{h}", "-o", "{d}/out.png", "--kernel", "prewitt"], 2),
        (["bake", "{h}", "-o", "{d}/out.png", "--dds-format", "bc3"], 2),
        (["bake", "{h}", "-o", "{d}/nofolder/out.png"], 2),
        (["bake", "{h}", "--from", "normal", "-o", "{d}/out.png"], 1),
    ],
)
def test_bake_bad_input_exits_nonzero_and_leaves_no_file(tmp_path, height16, capsys, argv, code):
    (tmp_path / "bad.png").write_bytes(b"not a png")
    before = _files(tmp_path)
    args = [a.format(d=tmp_path, h=height16[0]) for a in argv]
    assert main(args) == code
    err = capsys.readouterr().err
    assert err.startswith("vkparallax: error:") and err.count("\n") == 1
    assert _files(tmp_path) == before


def test_bake_write_failure_leaves_no_temp_file(tmp_path, height16, monkeypatch):
    import vkparallax.cli.bake as cli_bake

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(cli_bake, "write_image", boom)
    before = _files(tmp_path)
    assert main(["bake", str(height16[0]), "-o", str(tmp_path / "x.png")]) == 1
    assert _files(tmp_path) == before


def test_materials_lists_builtins_with_height_scale(capsys):
    assert main(["materials"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:2] == ["NAME", "HEIGHT"]
    assert out[1].startswith("bricks") and "(default)" in out[1] and "0.06" in out[1]
    assert [line.split()[0] for line in out[1:5]] == ["bricks", "cobbles", "shapes", "noise"]


def test_materials_json_and_path(tmp_path, capsys):
    import json

    d = tmp_path / "m"
    d.mkdir()
    (d / "mine").mkdir()
    Image.fromarray(np.zeros((4, 4), np.uint8)).save(d / "mine" / "mine_height.png")
    assert main(["materials", "--json", "--path", str(d)]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows[0]["name"] == "bricks" and rows[0]["default"]
    assert rows[-1]["name"] == "mine" and rows[-1]["height_scale"] == 0.05
