"""Material folders shaped like real downloads (issue 28.2, 28.3, 28.7, 28.8; 29 material
items): Substance, Megascans and game-engine names; the precedence of two files claiming one
map; EXR, TIFF and WebP maps; manifests naming every map and resolving their paths from
their own folder; `materials --inspect` on a library root; the exact flat normal; the pbr
default under an environment."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import OpenEXR
import pytest
import tifffile
from PIL import Image

from vkparallax.cli import main
from vkparallax.errors import SceneError, VkParallaxError
from vkparallax.imageio.png import write_png
from vkparallax.scene import Scene, resolve
from vkparallax.textures import load_material, material_from_files
from vkparallax.textures.library import inspect_folder
from vkparallax.textures.naming import NAMES, match

RNG = np.random.default_rng(28)
COLOR = RNG.integers(0, 256, (16, 16, 3), dtype=np.uint8)
GREY = RNG.integers(0, 256, (16, 16), dtype=np.uint8)
NRM = np.dstack([GREY, GREY[::-1], np.full((16, 16), 230, np.uint8)])


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))


def _save(folder, files: dict[str, np.ndarray]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name, a in files.items():
        path = folder / (name if "." in name else f"{name}.png")
        if path.suffix == ".exr":
            _exr(path, a)
        elif path.suffix in (".tif", ".tiff"):
            tifffile.imwrite(path, a, photometric="rgb" if a.ndim == 3 else "minisblack")
        elif a.dtype == np.uint16:
            write_png(path, a)
        else:
            Image.fromarray(a).save(path)


def _exr(path, a: np.ndarray) -> None:
    hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    chans = {"Y": a} if a.ndim == 2 else {"RGB"[: a.shape[2]] if a.shape[2] == 3 else "RGBA": a}
    OpenEXR.File(hdr, chans).write(str(path))


def _roles(folder) -> dict[str, str]:
    return {r: p.name for r, p in inspect_folder(folder).roles.items()}


# --- 1. names as libraries ship them -----------------------------------------------------


def test_substance_export_with_a_packed_map(tmp_path, capsys):
    f = tmp_path / "Bricks_Substance"
    _save(f, {"Bricks_BaseColor": COLOR, "Bricks_Normal": NRM, "Bricks_Height": GREY,
              "Bricks_OcclusionRoughnessMetallic": COLOR, "Bricks_Mixed_AO": GREY})  # fmt: skip
    assert _roles(f) == {
        "color": "Bricks_BaseColor.png",
        "normal_gl": "Bricks_Normal.png",  # Substance's (and glTF's) convention: OpenGL
        "height": "Bricks_Height.png",
        "arm": "Bricks_OcclusionRoughnessMetallic.png",
        "occlusion": "Bricks_Mixed_AO.png",
    }
    m = load_material(str(f))
    orm = m.orm_texture().levels[0]
    assert np.array_equal(orm[..., 0], GREY)  # the separate AO map before the packed R
    assert np.array_equal(orm[..., 1:3], COLOR[..., 1:])
    assert "occlusion from Bricks_Mixed_AO.png, not Bricks_OcclusionRoughnessMetallic.png" in (
        capsys.readouterr().err
    )


def test_megascans_gloss_becomes_roughness_cavity_and_specular_are_listed(tmp_path, capsys):
    f = tmp_path / "rock_vdlmdct"
    height = RNG.uniform(0.2, 0.9, (16, 16)).astype(np.float32)
    _save(f, {"vdlmdct_4K_Albedo": COLOR, "vdlmdct_4K_Normal_LOD0": NRM,
              "vdlmdct_4K_Displacement.exr": height, "vdlmdct_4K_Gloss": GREY,
              "vdlmdct_4K_AO": GREY, "vdlmdct_4K_Cavity": GREY,
              "vdlmdct_4K_Specular": GREY})  # fmt: skip
    ins = inspect_folder(f)
    assert set(ins.roles) == {"color", "normal", "height", "gloss", "occlusion"}
    skipped = {p.name: why for p, why in ins.skipped.items()}
    assert "not used" in skipped["vdlmdct_4K_Cavity.png"]
    assert "not used" in skipped["vdlmdct_4K_Specular.png"]
    m = load_material(str(f))
    orm = m.orm_texture().levels[0]
    assert np.array_equal(orm[..., 1], 255 - GREY)  # roughness = 1 - gloss
    assert m.orm_maps == ("occlusion", "roughness")
    assert m.height_bits == 16  # the EXR height keeps its precision
    lv = m.texture_levels()["height"].levels[0][..., 0]
    assert np.array_equal(lv, np.rint(height.astype(np.float64) * 65535).astype(np.uint16))
    assert main(["materials", "--inspect", str(f)]) == 0
    out = capsys.readouterr().out
    assert "vdlmdct_4K_Cavity.png" in out and "cavity map: not used" in out


@pytest.mark.parametrize(
    "names",
    [
        {"rock_cc": "color", "rock_nm": "normal", "rock_hm": "height", "rock_sc": "specular"},
        {
            "rock_diff": "color",
            "rock_nrm": "normal",
            "rock_disp": "height",
            "rock_spec": "specular",
        },
        {"rock_d": "color", "rock_n": "normal", "rock_h": "height", "rock_s": "specular"},
        {"rock_col": "color", "rock_gloss": "gloss", "rock_rough": "roughness"},
        {"rock_diffuse": "color", "rock_metal": "metallic", "rock_ao": "occlusion"},
    ],
)
def test_game_engine_suffixes(tmp_path, names):
    f = tmp_path / "m"
    arrays = {"color": COLOR, "normal": NRM}
    _save(f, {n: arrays.get(role, GREY) for n, role in names.items()})
    ins = inspect_folder(f)
    assert {p.stem: r for p, r in ins.files.items()} == names
    load_material(str(f))  # every one loads


def test_one_letter_names_only_as_a_suffix():
    assert match("rock_n").role == "normal" and match("rock_n_2k").role == "normal"
    assert match("n_rock") is None and match("d_rock_s").role == "specular"
    assert match("Rock030_1K-PNG_NormalGL").role == "normal_gl"
    assert match("bricks_colormap").role == "color"  # the older folder rule (inside a word)


def test_the_naming_table_is_documented():
    doc = (os.path.dirname(__file__) + "/../docs/textures.md").replace("tests/../", "")
    text = open(doc, encoding="utf-8").read()
    for n in NAMES:
        assert f"`{n.word}`" in text, n.word


# --- precedence ------------------------------------------------------------------------


def test_basecolor_over_albedo_over_diffuse_said_on_stderr(tmp_path, capsys):
    f = tmp_path / "m"
    _save(f, {"a_diffuse": COLOR[::-1].copy(), "a_albedo": COLOR[:, ::-1].copy(),
              "a_basecolor": COLOR, "a_normal": NRM})  # fmt: skip
    m = load_material(str(f))
    assert np.array_equal(m.color[..., :3], COLOR)
    err = capsys.readouterr().err
    assert "color map a_basecolor.png, not a_albedo.png" in err
    assert "color map a_basecolor.png, not a_diffuse.png" in err
    _save(tmp_path / "n", {"a_diffuse": COLOR[::-1].copy(), "a_albedo": COLOR})
    assert np.array_equal(load_material(str(tmp_path / "n")).color[..., :3], COLOR)


def test_identical_files_are_not_a_conflict(tmp_path, capsys):
    f = tmp_path / "m"
    _save(f, {"a_basecolor": COLOR, "a_diffuse": COLOR, "a_color": COLOR, "a_nor_gl": NRM})
    m = load_material(str(f))
    assert np.array_equal(m.color[..., :3], COLOR)
    assert capsys.readouterr().err == ""  # no message


def test_a_16_bit_height_over_an_8_bit_one(tmp_path, capsys):
    f = tmp_path / "m"
    h16 = RNG.integers(0, 65536, (16, 16), dtype=np.uint16)
    _save(f, {"a_color": COLOR, "a_height": GREY, "a_disp": h16})
    m = load_material(str(f))
    assert m.height_bits == 16
    assert "height map a_disp.png, not a_height.png (more bits" in capsys.readouterr().err


# --- 3. formats ------------------------------------------------------------------------


def test_exr_normal_and_height_half_and_float(tmp_path, renderer):
    n = RNG.normal(size=(16, 16, 3)) * [0.3, 0.3, 0] + [0, 0, 1]
    n = (n / np.linalg.norm(n, axis=-1, keepdims=True)).astype(np.float32)  # signed
    h = RNG.uniform(0, 1, (16, 16)).astype(np.float16)
    f = tmp_path / "m"
    _save(f, {"a_color": COLOR, "a_normal.exr": n, "a_height.exr": h})
    m = load_material(str(f))
    assert np.allclose(m.normal, n * [1, 1, 1], atol=1e-5)  # signed vectors, DirectX
    got = m.texture_levels()["height"].levels[0][..., 0]
    assert np.array_equal(got, np.rint(h.astype(np.float64) * 65535).astype(np.uint16))
    renderer.render(Scene(width=32, height=24), m)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32])
def test_tiff_maps_8_16_32_bit(tmp_path, dtype):
    top = {np.uint8: 255, np.uint16: 65535, np.float32: 1.0}[dtype]
    col = (COLOR.astype(np.float64) / 255 * top).astype(dtype)
    hgt = (GREY.astype(np.float64) / 255 * top).astype(dtype)
    f = tmp_path / "m"
    _save(f, {"a_color.tif": col, "a_height.tiff": hgt})
    m = load_material(str(f))
    if dtype == np.uint16:  # a 16-bit RGB TIFF at 16 bits (Pillow would give 8)
        assert m.color.dtype == np.uint16 and np.array_equal(m.color[..., :3], col)
    assert m.height_bits == (8 if dtype == np.uint8 else 16)
    want = GREY.astype(np.float64) / 255
    lv = m.texture_levels()["height"].as_float(0)[..., 0]
    assert np.allclose(lv, want, atol=1 / 255 if dtype == np.uint8 else 2e-5)


def test_a_tif_is_never_skipped_silently(tmp_path, capsys):
    f = tmp_path / "m"
    f.mkdir()
    (f / "a_color.tif").write_bytes(b"II*\x00garbage")
    with pytest.raises(VkParallaxError, match="a_color.tif"):
        load_material(str(f))
    assert main(["materials", "--inspect", str(f)]) == 2
    out = capsys.readouterr().out
    assert "a_color.tif" in out and "cannot be read" in out


def test_webp_and_lzw_tiff_colour(tmp_path):
    f = tmp_path / "m"
    f.mkdir()
    Image.fromarray(COLOR).save(f / "a_color.webp", lossless=True)
    Image.fromarray(GREY).save(f / "a_height.tif", compression="tiff_lzw")  # via Pillow
    m = load_material(str(f))
    assert np.array_equal(m.color[..., :3], COLOR)
    assert np.array_equal(m.texture_levels()["height"].levels[0][..., 0], GREY)


def test_nan_in_an_exr_roughness_map_is_one_line(tmp_path, capsys):
    f = tmp_path / "m"
    rough = RNG.uniform(0, 1, (16, 16)).astype(np.float32)
    rough[3, 4] = np.nan
    rough[5, 6] = np.inf
    _save(f, {"a_diff": COLOR, "a_rough.exr": rough})
    out = tmp_path / "x.png"
    rc = main(["render", "--material", str(f), "--shading", "pbr", "-o", str(out)])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc != 0 and len(err) == 1, err
    assert "roughness map" in err[0] and "a_rough.exr" in err[0] and "2 texel values" in err[0]
    assert not out.exists()


def test_y_only_exr_roughness_renders_and_is_listed_fine(tmp_path, capsys):
    f = tmp_path / "m"
    rough = RNG.uniform(0, 1, (16, 16)).astype(np.float16)
    _save(f, {"a_diff": COLOR, "a_rough.exr": rough})
    assert main(["materials", "--inspect", str(f)]) == 0
    assert "a_rough.exr" in capsys.readouterr().out
    out = tmp_path / "x.png"
    assert main(["render", "--material", str(f), "--shading", "pbr", "-o", str(out)]) == 0
    orm = load_material(str(f)).orm_texture().levels[0]
    assert np.array_equal(orm[..., 1], np.rint(rough.astype(np.float64) * 65535))


# --- 2. manifests ----------------------------------------------------------------------


def test_manifest_names_every_map(tmp_path, capsys):
    f = tmp_path / "m"
    packed = np.dstack([GREY, GREY[::-1], GREY.T]).copy()  # x, roughness, metallic (glTF)
    _save(f, {"c": COLOR, "n": NRM, "h": GREY, "mr": packed, "ao": GREY.T.copy(),
              "alpha": GREY, "emit": COLOR})  # fmt: skip
    (f / "material.toml").write_text(
        'color = "c.png"\nnormal = "n.png"\nheight = "h.png"\norm = "mr.png"\n'
        'orm_channels = "xrm"\nao = "ao.png"\nopacity = "alpha.png"\nemissive = "emit.png"\n'
        'normal_convention = "opengl"\n[spaces]\ncolor = "srgb"\n'
    )
    m = load_material(str(f))
    orm = m.orm_texture().levels[0]
    assert np.array_equal(orm[..., 0], GREY.T) and np.array_equal(orm[..., 1], GREY[::-1])
    assert np.array_equal(orm[..., 2], GREY.T)
    assert m.orm_maps == ("occlusion", "roughness", "metallic")
    assert "opacity and emissive maps not used" in m.description
    assert main(["materials", "--inspect", str(f)]) == 0  # a manifest folder is a material
    assert "material: manifest material.toml" in capsys.readouterr().out


def test_manifest_colour_space_linear_is_encoded(tmp_path):
    f = tmp_path / "m"
    _save(f, {"c": COLOR, "r": GREY})
    (f / "material.toml").write_text(
        'color = "c.png"\nroughness = "r.png"\n[spaces]\ncolor = "linear"\nroughness = "srgb"\n'
    )
    m = load_material(str(f))
    x = COLOR.astype(np.float64) / 255
    want = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
    assert np.allclose(m.color[..., :3] / 65535, want, atol=1e-4)
    g = GREY.astype(np.float64) / 255
    lin = np.where(g <= 0.04045, g / 12.92, ((g + 0.055) / 1.055) ** 2.4)
    assert np.abs(m.orm_texture().as_float(0)[..., 1] - lin).max() < 1 / 255


def test_manifest_default_environment_resolves_from_its_folder(tmp_path, monkeypatch):
    lib = tmp_path / "lib" / "m"
    _save(lib, {"c": COLOR})
    sky = np.full((8, 16, 3), 0.5, np.float32)
    _exr(lib / "sky.exr", sky)
    (lib / "material.toml").write_text('color = "c.png"\n[defaults]\nenvironment = "sky.exr"\n')
    cwd = tmp_path / "elsewhere"
    cwd.mkdir()
    _exr(cwd / "sky.exr", np.full((8, 16, 3), 7.0, np.float32))  # the decoys: never picked
    _save(cwd, {"c": COLOR[::-1].copy()})
    monkeypatch.chdir(cwd)
    m = load_material(str(lib))
    assert np.array_equal(m.color[..., :3], COLOR)
    assert m.defaults["environment"] == str(lib / "sky.exr")
    assert resolve({}, m).environment == str(lib / "sky.exr")
    (lib / "material.toml").write_text('color = "c.png"\n[defaults]\nenvironment = "gone.hdr"\n')
    with pytest.raises(VkParallaxError, match="gone.hdr.*no such file"):
        load_material(str(lib))


def test_manifest_paths_checked_before_anything_is_decoded(tmp_path):
    f = tmp_path / "m"
    _save(f, {"c": COLOR})
    (f / "material.toml").write_text('color = "c.png"\nroughness = "missing.png"\n')
    with pytest.raises(VkParallaxError, match="roughness = 'missing.png': no such file"):
        load_material(str(f))


# --- 4. inspect ------------------------------------------------------------------------


def test_inspect_a_library_root_and_json(tmp_path, capsys):
    root = tmp_path / "library"
    _save(root / "ambientcg" / "Rock030", {"Rock030_1K_Color": COLOR, "Rock030_1K_Roughness": GREY})
    _save(root / "polyhaven" / "brick", {"brick_diff_1k": COLOR, "notes": GREY})
    _save(root / "manifest", {"c": COLOR})
    (root / "manifest" / "material.toml").write_text('color = "c.png"\n')
    _save(root / "renders", {"preview": COLOR})
    (root / "polyhaven" / "brick" / "readme.txt").write_text("CC0")
    assert main(["materials", "--inspect", str(root)]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert any("Rock030: material" in ln for ln in lines)
    assert any("brick: material" in ln for ln in lines)
    assert any("manifest: material" in ln for ln in lines)
    assert any("renders: not a material" in ln for ln in lines)
    assert "ignored readme.txt" in out and "ignored notes.png" in out
    assert main(["materials", "--inspect", str(root), "--json"]) == 0
    rows = {os.path.basename(r["folder"]): r for r in json.loads(capsys.readouterr().out)}
    assert rows["Rock030"]["material"] and not rows["renders"]["material"]
    assert rows["brick"]["maps"] == {"color": "brick_diff_1k.png"}
    assert "readme.txt" in rows["brick"]["ignored"]


def test_materials_path_says_how_many_folders_it_skipped(tmp_path, capsys):
    _save(tmp_path / "lib" / "good", {"a_color": COLOR})
    _save(tmp_path / "lib" / "bad1", {"preview": COLOR})
    (tmp_path / "lib" / "bad2").mkdir()
    assert main(["materials", "--path", str(tmp_path / "lib")]) == 0
    cap = capsys.readouterr()
    assert "good" in cap.out and "skipped 2 folders" in cap.err


# --- 5. memory -------------------------------------------------------------------------

_PEAK = """
import sys
from vkparallax.cli import main
rc = main(sys.argv[1:])
hwm = [ln for ln in open("/proc/self/status") if ln.startswith("VmHWM")][0].split()[1]
print("PEAK", int(hwm) // 1024, "RC", rc)
"""
"""The child's peak RSS in MB: VmHWM, this process image's own high-water mark
(getrusage's ru_maxrss keeps the forking parent's peak across exec on Linux)."""


def _peak(tmp_path, argv, limit_mb: int) -> tuple[int, int, str]:
    env = dict(os.environ, VKPARALLAX_MEMORY_LIMIT_MB=str(limit_mb))
    p = subprocess.run([sys.executable, "-c", _PEAK, *argv], capture_output=True, text=True,
                       env=env, timeout=600)  # fmt: skip
    words = p.stdout.split()
    return int(words[words.index("PEAK") + 1]), int(words[words.index("RC") + 1]), p.stderr


def test_a_huge_arm_map_is_checked_from_its_header_and_not_decoded_under_lab(tmp_path):
    f = tmp_path / "m"
    f.mkdir()
    Image.fromarray(COLOR).save(f / "x_diff_1k.png")
    Image.new("RGB", (8192, 8192), (255, 128, 0)).save(f / "x_arm_1k.png")  # a few hundred KB
    assert (f / "x_arm_1k.png").stat().st_size < 2_000_000
    base = ["render", "--material", str(f), "--size", "64x48", "-o", str(tmp_path / "o.png")]
    peak, rc, err = _peak(tmp_path, [*base, "--shading", "lab"], 2000)
    assert rc == 0 and peak < 700, (peak, err)  # 8192^2 as float64 RGB alone is 1.6 GB
    peak, rc, err = _peak(tmp_path, [*base, "--shading", "pbr"], 450)
    assert rc == 2 and "roughness/metal/AO maps" in err and peak < 450, (peak, err)


# --- 6. Material's own checks ----------------------------------------------------------


def test_replacing_a_map_is_validated_like_construction(tmp_path):
    _save(tmp_path, {"c": COLOR})
    m = material_from_files(color=tmp_path / "c.png")
    with pytest.raises(SceneError, match="height values"):
        m.height = np.full((4, 4), 2.0, np.float32)
    with pytest.raises(SceneError, match="color is"):
        m.color = np.zeros((4, 4, 3), np.uint8)
    with pytest.raises(SceneError, match="normal map"):
        m.normal = "not a map"
    with pytest.raises(SceneError, match="NaN"):
        m.normal = np.full((2, 2, 3), np.nan, np.float32)
    with pytest.raises(SceneError, match="orm map"):
        m.orm = np.zeros((4, 4), np.uint8)


# --- 7. the exact flat normal ----------------------------------------------------------


def test_a_material_without_a_normal_map_is_lit_with_the_exact_normal(tmp_path, renderer):
    _save(tmp_path, {"white": np.full((8, 8, 3), 255, np.uint8)})
    m = material_from_files(color=tmp_path / "white.png")
    theta = math.radians(60)
    light = (math.sin(theta), math.cos(theta), 0.0)  # 60 degrees from the quad's normal
    for mode in (1, 2, 3):
        s = Scene(width=64, height=48, mode=mode, light=light, ambient=0.0, diffuse=1.0,
                  specular=False)  # fmt: skip
        h = renderer.render_hits(s, m, radiance=True)
        rad = h.radiance[..., :3][h.mask]
        # Lambert: albedo 1 * cos 60 = 0.5 (the 8-bit stand-in gave 0.50339: ~0.7 % high)
        assert np.abs(rad - 0.5).max() < 1e-6, (mode, rad.min(), rad.max())
    from vkparallax.reference import ReferenceRenderer

    with ReferenceRenderer() as ref:  # the numpy reference samples the same stand-in
        h = ref.render_hits(s.replace(width=16, height=12), m, radiance=True)
        assert np.abs(h.radiance[..., :3][h.mask] - 0.5).max() < 1e-6


# --- 8. defaults that fit a PBR material -----------------------------------------------


def test_pbr_material_under_a_given_environment_defaults_to_pbr_neutral(tmp_path):
    f = tmp_path / "m"
    _save(f, {"a_diff": COLOR, "a_rough": GREY})
    m = load_material(str(f))
    assert resolve({}, m).shading == "lab"  # no environment given: as before
    s = resolve({"environment": "sky"}, m)
    assert (s.shading, s.tonemap) == ("pbr", "neutral")
    s = resolve({"environment": "sky", "shading": "lab", "tonemap": "aces"}, m)
    assert (s.shading, s.tonemap) == ("lab", "aces")  # given flags win
    assert resolve({"environment": "sky", "shading": "lab"}, m).tonemap == "none"
    assert resolve({"environment": "sky", "tonemap": "aces"}, m).shading == "pbr"
    assert resolve({"environment": "none"}, m).shading == "lab"
    plain = tmp_path / "p"
    _save(plain, {"a_diff": COLOR, "a_normal": NRM})  # no PBR maps
    assert resolve({"environment": "sky"}, load_material(str(plain))).shading == "lab"
    for name in ("bricks", "shapes"):  # the built-in scene keeps lab shading exactly
        assert resolve({"environment": "sky"}, load_material(name)).shading == "lab"


def test_a_fifo_or_device_in_a_material_folder_is_never_opened(tmp_path):
    """A FIFO among a folder's maps hung `render --material`, `preview` and `materials
    --inspect` for ever (opened for reading, waiting for a writer), and `--color` naming one
    too; a link to /dev/zero was read as an empty file. Each is now listed as not a regular
    file and never opened; named as a map it is one line."""
    f = tmp_path / "rock"
    _save(f, {"rock_basecolor": COLOR})
    os.mkfifo(f / "rock_height.png")
    (f / "rock_normal.png").symlink_to("/dev/zero")
    base = [sys.executable, "-m", "vkparallax"]
    png = str(tmp_path / "x.png")

    def run(*argv: str) -> subprocess.CompletedProcess:
        try:
            return subprocess.run(
                [*base, *argv], capture_output=True, text=True, timeout=90, cwd=tmp_path
            )
        except subprocess.TimeoutExpired:
            pytest.fail(f"vkparallax {' '.join(argv)} hung on a FIFO")

    res = run("materials", "--inspect", str(f), "--json")
    assert res.returncode == 0, res.stderr
    ignored = json.loads(res.stdout)[0]["ignored"]
    assert ignored == dict.fromkeys(
        ["rock_height.png", "rock_normal.png"], "not a regular file (a FIFO, socket or device)"
    )
    res = run("render", "--material", str(f), "--size", "16x12", "-o", png)
    assert res.returncode == 0 and res.stderr.strip() == f"wrote {png}", res.stderr
    res = run("render", "--color", str(f / "rock_height.png"), "--size", "16x12", "-o", png)
    assert res.returncode == 1 and len(res.stderr.splitlines()) == 1
    assert "not a regular file" in res.stderr and "Traceback" not in res.stderr
    (f / "material.toml").write_text('color = "rock_basecolor.png"\nheight = "rock_height.png"\n')
    res = run("render", "--material", str(f), "--size", "16x12", "-o", png)
    assert res.returncode != 0 and len(res.stderr.splitlines()) == 1, res.stderr
    assert "height = 'rock_height.png': not a regular file" in res.stderr
