"""Material folders named as ambientCG, Poly Haven and glTF exporters name their maps (spec
§7), read without a manifest; `materials --inspect`; the errors; precision of 16-bit and EXR
data maps; the built-ins' procedural roughness/metal maps; DirectX vs OpenGL normal twins."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from vkparallax import shading
from vkparallax.cli import main
from vkparallax.imageio.exr import exr_writer
from vkparallax.imageio.png import write_png
from vkparallax.scene import Scene
from vkparallax.textures import load_material
from vkparallax.textures.library import inspect_folder

RNG = np.random.default_rng(5)
COLOR = RNG.integers(0, 256, (16, 16, 3), dtype=np.uint8)
GREY = RNG.integers(0, 256, (16, 16), dtype=np.uint8)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    """Prefiltered environments go to a temporary cache, not the user's."""
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))


def _normals_dx() -> np.ndarray:
    n = RNG.normal(size=(16, 16, 3)) * [0.4, 0.4, 0.0] + [0, 0, 1]
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.clip(np.rint((n * 0.5 + 0.5) * 255), 0, 255).astype(np.uint8)


NRM_DX = _normals_dx()
NRM_GL = NRM_DX.copy()
NRM_GL[..., 1] = 255 - NRM_DX[..., 1]  # the OpenGL twin: green flipped


def _save(folder, files: dict[str, np.ndarray]) -> None:
    folder.mkdir(exist_ok=True)
    for name, a in files.items():
        Image.fromarray(a).save(folder / f"{name}.png")


CONVENTIONS = {
    "ambientcg": (
        {
            "Rock030_1K-PNG_Color": COLOR,
            "Rock030_1K-PNG_NormalGL": NRM_GL,
            "Rock030_1K-PNG_NormalDX": NRM_DX,
            "Rock030_1K-PNG_Displacement": GREY,
            "Rock030_1K-PNG_Roughness": GREY,
            "Rock030_1K-PNG_Metalness": GREY,
            "Rock030_1K-PNG_AmbientOcclusion": GREY,
            "Rock030": COLOR,  # the preview: no map name
        },
        {
            "Rock030_1K-PNG_Color": "color",
            "Rock030_1K-PNG_NormalGL": "normal_gl",
            "Rock030_1K-PNG_NormalDX": "normal_dx",
            "Rock030_1K-PNG_Displacement": "height",
            "Rock030_1K-PNG_Roughness": "roughness",
            "Rock030_1K-PNG_Metalness": "metallic",
            "Rock030_1K-PNG_AmbientOcclusion": "occlusion",
            "Rock030": None,
        },
    ),
    "polyhaven": (
        {
            "rock_wall_08_diff_1k": COLOR,
            "rock_wall_08_nor_dx_1k": NRM_DX,
            "rock_wall_08_disp_1k": GREY,
            "rock_wall_08_rough_1k": GREY,
            "rock_wall_08_metal_1k": GREY,
            "rock_wall_08_ao_1k": GREY,
        },
        {
            "rock_wall_08_diff_1k": "color",
            "rock_wall_08_nor_dx_1k": "normal_dx",
            "rock_wall_08_disp_1k": "height",
            "rock_wall_08_rough_1k": "roughness",
            "rock_wall_08_metal_1k": "metallic",
            "rock_wall_08_ao_1k": "occlusion",
        },
    ),
    "polyhaven-arm": (
        {
            "metal_plate_diff_1k": COLOR,
            "metal_plate_nor_gl_1k": NRM_GL,
            "metal_plate_arm_1k": COLOR,
        },
        {
            "metal_plate_diff_1k": "color",
            "metal_plate_nor_gl_1k": "normal_gl",
            "metal_plate_arm_1k": "arm",
        },
    ),  # fmt: skip
    "gltf": (
        {
            "Helmet_baseColor": COLOR,
            "Helmet_normal": NRM_GL,
            "Helmet_metallicRoughness": COLOR,
            "Helmet_occlusion": GREY,
        },
        {
            "Helmet_baseColor": "color",
            "Helmet_normal": "normal_gl",
            "Helmet_metallicRoughness": "metallic_roughness",
            "Helmet_occlusion": "occlusion",
        },
    ),
}


@pytest.mark.parametrize("convention", sorted(CONVENTIONS))
def test_every_naming_convention_is_recognised(tmp_path, convention):
    files, want = CONVENTIONS[convention]
    _save(tmp_path / convention, files)
    ins = inspect_folder(tmp_path / convention)
    assert {p.stem: r for p, r in ins.files.items()} == want
    twin = [p for p in ins.skipped if p.stem.endswith("NormalDX")]  # its OpenGL twin is used
    assert all("NormalGL" in ins.skipped[p] for p in twin)
    m = load_material(str(tmp_path / convention))
    orm = m.orm_texture().levels[0]
    assert np.array_equal(m.color[..., :3], COLOR)  # sRGB colour as stored
    if convention == "polyhaven-arm":
        assert np.array_equal(orm[..., :3], COLOR) and m.orm_maps == (
            "occlusion",
            "roughness",
            "metallic",
        )
    if convention == "gltf":  # G roughness, B metallic; occlusion from its own map
        assert np.array_equal(orm[..., 1:3], COLOR[..., 1:3]) and np.array_equal(orm[..., 0], GREY)


def test_inspect_prints_roles_and_what_is_missing(tmp_path, capsys):
    _save(tmp_path / "m", {"a_diff_1k": COLOR, "a_rough_1k": GREY, "notes": COLOR})
    assert main(["materials", "--inspect", str(tmp_path / "m")]) == 0
    out = capsys.readouterr().out
    assert "a_diff_1k.png" in out and "base colour (sRGB)" in out
    assert "notes.png" in out and "ignored" in out
    assert "missing: normal, height, occlusion, metallic" in out
    assert "--metallic (default 0)" in out


def _one_line_exit_2(capsys, argv, *needles):
    assert main(argv) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "Traceback" not in err[0], err
    for n in needles:
        assert n in err[0], (n, err[0])


def test_a_folder_without_colour_is_one_line(tmp_path, capsys):
    _save(tmp_path / "m", {"a_nor_gl_1k": NRM_GL, "a_rough_1k": GREY})
    out = tmp_path / "x.png"
    _one_line_exit_2(capsys, ["render", "--material", str(tmp_path / "m"), "-o", str(out)],
                     "no base colour map")  # fmt: skip
    assert not out.exists()
    _one_line_exit_2(capsys, ["materials", "--inspect", str(tmp_path / "m")], "no base colour")


def test_two_files_claiming_one_map_is_one_line(tmp_path, capsys):
    # a separate roughness map before the packed one's G (one line on stderr says so)
    _save(tmp_path / "m", {"a_diff_1k": COLOR, "a_rough_1k": GREY, "a_arm_1k": COLOR})
    m = load_material(str(tmp_path / "m"))
    err = capsys.readouterr().err
    assert "roughness from a_rough_1k.png, not a_arm_1k.png" in err, err
    orm = m.orm_texture().levels[0]
    assert np.array_equal(orm[..., 1], GREY) and np.array_equal(orm[..., 0], COLOR[..., 0])
    out = tmp_path / "x.png"
    # a 1K and a 2K colour map: a tie the precedence cannot break (identical files would be one)
    _save(tmp_path / "n", {"a_diff_1k": COLOR, "a_diff_2k": COLOR[::-1].copy(), "a_ao_1k": GREY})
    argv = ["render", "--material", str(tmp_path / "n"), "-o", str(out)]
    _one_line_exit_2(capsys, argv, "a_diff_1k.png", "a_diff_2k.png", "color")
    assert not out.exists()


def test_16_bit_and_exr_data_maps_keep_their_precision(tmp_path):
    folder = tmp_path / "m"
    _save(folder, {"a_diff_1k": COLOR})
    rough16 = RNG.integers(0, 65536, (16, 16), dtype=np.uint16)
    write_png(folder / "a_rough_1k.png", rough16)
    metal = RNG.uniform(0, 1, (16, 16, 3)).astype(np.float32)
    exr_writer(np.dstack([metal, np.ones((16, 16, 1), np.float32)]), "float")(
        folder / "a_metal_1k.exr"
    )
    m = load_material(str(folder))
    t = m.orm_texture()
    assert t.format == "R16G16B16A16_UNORM"
    assert np.array_equal(t.levels[0][..., 1], rough16)
    want = np.rint(metal[..., 0].astype(np.float64) * 65535).astype(np.uint16)
    assert np.array_equal(t.levels[0][..., 2], want)
    assert m.orm_maps == ("roughness", "metallic")


def test_constants_for_maps_a_material_lacks(tmp_path):
    _save(tmp_path / "m", {"a_diff_1k": COLOR, "a_rough_1k": GREY})
    m = load_material(str(tmp_path / "m"))
    s = Scene(shading="pbr")
    assert shading.factors(s, m) == (1.0, 0.0)  # its roughness map as is; no metal map
    assert shading.factors(s.replace(metallic=0.7, roughness=0.5), m) == (0.5, 0.7)


def test_builtins_have_roughness_and_metal_maps_one_of_them_metal():
    metals = []
    for name in ("bricks", "cobbles", "shapes", "noise"):
        m = load_material(name)
        assert set(m.orm_maps) == {"occlusion", "roughness", "metallic"}
        orm = m.orm_texture().levels[0]
        assert orm[..., 1].std() > 0  # a procedural roughness map, not a constant
        metals.append(name) if orm[..., 2].max() == 255 else None
    assert metals == ["shapes"]


def test_directx_normal_map_and_its_opengl_twin_give_the_same_image(tmp_path, renderer):
    _save(tmp_path / "dx", {"a_diff_1k": COLOR, "a_nor_dx_1k": NRM_DX, "a_rough_1k": GREY})
    _save(tmp_path / "gl", {"a_diff_1k": COLOR, "a_nor_gl_1k": NRM_GL, "a_rough_1k": GREY})
    for sh in ("lab", "pbr"):
        s = Scene(width=64, height=48, mode=2, shading=sh, light=(0.3, 1.0, -0.8))
        a = renderer.render(s, load_material(str(tmp_path / "dx")))
        b = renderer.render(s, load_material(str(tmp_path / "gl")))
        assert np.array_equal(a, b), sh
        flat = renderer.render(s.replace(mode=0), load_material(str(tmp_path / "gl")))
        assert not np.array_equal(a, flat)  # the normal map is in use
