"""The committed SPIR-V is built from the committed GLSL, is valid, and the Python parameter
block matches the shader's uniform block member by member."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from vkparallax.render import abi
from vkparallax.render.abi import SHAPE_PARAMS_DTYPE
from vkparallax.render.params import PARAMS_DTYPE
from vkparallax.scene import METHODS
from vkparallax.vk.spirv import load_spirv, reflect

ROOT = Path(__file__).resolve().parents[1]
SOURCES = sorted((ROOT / "glsl").glob("*.comp"))


def test_there_are_shaders():
    assert SOURCES, "no glsl/*.comp"


@pytest.mark.parametrize("src", SOURCES, ids=lambda p: p.name)
def test_spirv_is_not_stale(src, tmp_path):
    assert shutil.which("glslangValidator"), (
        "glslangValidator missing: apt-get install glslang-tools"
    )
    out = tmp_path / "x.spv"
    subprocess.run(
        [
            "glslangValidator",
            "-V",
            "--target-env",
            "vulkan1.1",
            f"-I{ROOT / 'glsl'}",
            "-o",
            str(out),
            str(src),
        ],
        check=True,
        capture_output=True,
    )
    committed = ROOT / "spirv" / (src.stem + ".spv")
    assert committed.exists(), f"{committed} missing: run `make shaders`"
    assert out.read_bytes() == committed.read_bytes(), f"{committed.name} is stale: `make shaders`"


INCLUDES = sorted((ROOT / "glsl").glob("*.glsl"))
TEMPLATES = {"march.glsl": "march_plane.glsl", "march_shadow.glsl": "shadow_plane.glsl"}
"""The includes written over a ray the includer describes, and one includer of each."""


@pytest.mark.parametrize("inc", INCLUDES, ids=lambda p: p.name)
def test_every_include_stands_on_its_own(inc, tmp_path):
    """Each include compiles as a kernel's only include: it has its guard and includes what it
    uses (no order the includer must know). The two templates refuse to compile without their
    ray, and compile through an includer that gives one."""
    name = TEMPLATES.get(inc.name, inc.name)
    text = (
        "#version 450\n#extension GL_GOOGLE_include_directive : require\n"
        f'#include "{name}"\n#include "{name}"\nlayout(local_size_x = 1) in;\nvoid main() {{}}\n'
    )
    src = tmp_path / "alone.comp"
    src.write_text(text)
    cmd = ["glslangValidator", "-V", "--target-env", "vulkan1.1", f"-I{ROOT / 'glsl'}"]
    r = subprocess.run(
        [*cmd, "-o", str(tmp_path / "a.spv"), str(src)], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "#ifndef VKPARALLAX_" in inc.read_text()
    if inc.name in TEMPLATES:
        src.write_text(text.replace(name, inc.name))
        r = subprocess.run(
            [*cmd, "-o", str(tmp_path / "b.spv"), str(src)], capture_output=True, text=True
        )
        assert r.returncode != 0 and "#error" in r.stdout + r.stderr


@pytest.mark.parametrize("src", SOURCES, ids=lambda p: p.name)
def test_spirv_val(src):
    spv = ROOT / "spirv" / (src.stem + ".spv")
    r = subprocess.run(
        ["spirv-val", "--target-env", "vulkan1.1", str(spv)], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize(
    "kernel, block, dtype",
    [
        ("render", "Params", PARAMS_DTYPE),
        ("classify", "Params", PARAMS_DTYPE),
        ("shape", "ShapeParams", SHAPE_PARAMS_DTYPE),
        ("cone", "ConeParams", abi.CONE_DTYPE),
        ("horizon", "HorizonParams", abi.HORIZON_DTYPE),
        ("ceiling", "CeilingParams", abi.CEILING_DTYPE),
    ],
    ids=[
        "render.Params",
        "classify.Params",
        "shape.ShapeParams",
        "cone.ConeParams",
        "horizon.HorizonParams",
        "ceiling.CeilingParams",
    ],
)
def test_block_dtype_matches_shader_block(kernel, block, dtype):
    """Each uniform block has one definition in Python (a numpy dtype) checked here member by
    member against the SPIR-V."""
    refl = reflect(load_spirv(kernel))
    members = refl.blocks[block]
    assert [n for n, _ in members] == list(dtype.names)
    for name, offset in members:
        assert dtype.fields[name][1] == offset, name
    last, last_off = members[-1]
    assert dtype.itemsize == last_off + dtype.fields[last][0].itemsize
    assert dtype.itemsize % 16 == 0


def test_bindings_reflected_by_name():
    """Descriptors are bound by the names the shader gives them (kernel.write_set)."""
    by_name = {b.name: b.kind for b in reflect(load_spirv("render")).bindings}
    assert by_name["ParamsBlock"] == "storage_buffer"
    for name in ("color_map", "normal_map", "height_map"):
        assert by_name[name] == "combined_image_sampler"
    for m in ("color", "normal", "height"):  # single-level textures (F_MAG, F_BAND)
        assert by_name[f"{m}_lo"] == by_name[f"{m}_hi"] == "combined_image_sampler"
    # the pixels, the hit output, the dispatch lists and the dispatch's own record are storage
    # buffers (no image, no copy)
    for name in ("Pixels", "Aux", "Lists", "Band", "HeightCells", "MaxMip"):
        assert by_name[name] == "storage_buffer", name
    classify = {b.name: b.kind for b in reflect(load_spirv("classify")).bindings}
    assert classify == {
        "ParamsBlock": "storage_buffer",
        "AllSegments": "storage_buffer",
        "Lists": "storage_buffer",
        "Records": "storage_buffer",
        "Ranks": "storage_buffer",
    }
    cone = {b.name: b.kind for b in reflect(load_spirv("cone")).bindings}
    assert cone == {
        "ConeParams": "uniform_buffer",
        "HeightCells": "storage_buffer",
        "MaxMip": "storage_buffer",
    }


def test_abi_header_is_generated_from_python():
    """glsl/abi.glsl (flags, method ids, specialization constant ids, the cone kernel's local
    size) is what vkparallax/render/abi.py generates: one definition of each constant."""
    committed = (ROOT / "glsl" / "abi.glsl").read_text()
    assert committed == abi.glsl_header(), "glsl/abi.glsl is stale: run `make shaders`"
    bits = list(abi.FLAGS.values())
    assert len(set(bits)) == len(bits) and all(b & (b - 1) == 0 for b in bits)
    assert abi.METHOD_IDS == {m: i for i, m in enumerate(METHODS)}
    for name in abi.FLAGS:
        assert f"#define {name} {abi.FLAGS[name]}\n" in committed
    for name, i in abi.METHOD_IDS.items():
        assert f"#define M_{name.upper()} {i}\n" in committed


def test_parameter_blocks_are_generated_from_the_dtypes():
    """The render and shape kernels' parameter structs are declared once, in the generated
    header, from render/abi.py's dtypes: no GLSL source writes one by hand, and the shape
    kernel's block names its own members (its ray rows and world light)."""
    header = abi.glsl_header()
    for struct, dtype in (("Params", PARAMS_DTYPE), ("ShapeParams", SHAPE_PARAMS_DTYPE)):
        assert f"struct {struct} {{" in header
        for name in dtype.names:
            assert f" {name};" in header or f" {name}[" in header, (struct, name)
    for src in (ROOT / "glsl").glob("*"):
        if src.name != "abi.glsl" and src.suffix in (".glsl", ".comp"):
            assert "struct Params" not in src.read_text(), src.name
    assert {"ray_dx", "ray_dy", "ray_d0", "light_world"} <= set(SHAPE_PARAMS_DTYPE.names)
    assert not {"hom_u", "light", "tonemap"} & set(SHAPE_PARAMS_DTYPE.names)
    assert "tonemap" not in PARAMS_DTYPE.names  # (the curve is a specialization constant)
    for name in SHAPE_PARAMS_DTYPE.names:  # the same layout: pack_shape views the block
        assert (
            SHAPE_PARAMS_DTYPE.fields[name][1:]
            == PARAMS_DTYPE.fields[PARAMS_DTYPE.names[SHAPE_PARAMS_DTYPE.names.index(name)]][1:]
        )
    assert SHAPE_PARAMS_DTYPE.itemsize == PARAMS_DTYPE.itemsize
    for kernel, block, macro in (
        ("cone", "ConeParams", "CONE_PARAMS_MEMBERS"),
        ("horizon", "HorizonParams", "HORIZON_PARAMS_MEMBERS"),
        ("ceiling", "CeilingParams", "CEILING_PARAMS_MEMBERS"),
    ):  # the uniform blocks: their members are the generated macro's
        text = (ROOT / "glsl" / f"{kernel}.comp").read_text()
        assert f"uniform {block} {{ {macro} }}" in text, kernel
        assert f"#define {macro} " in header


@pytest.mark.parametrize(
    "kernel, block, dtype",
    [
        ("render", "Band", abi.RECORD_DTYPE),
        ("classify", "Record", abi.RECORD_DTYPE),
        ("classify", "AllSegments", abi.SEGMENTS_HEAD_DTYPE),
        ("shape", "ShapeRect", abi.SHAPE_RECT_DTYPE),
        ("shape", "ShapeTiles", abi.SHAPE_TILES_HEAD_DTYPE),
    ],
    ids=lambda v: v if isinstance(v, str) else "",
)
def test_buffer_heads_match_their_dtypes(kernel, block, dtype):
    """The buffers shared by the host and the kernels (records, segment list, the shape's
    rectangle and tiles) are declared from render/abi.py's dtypes: their heads' members and
    offsets in the SPIR-V are the dtype's, a runtime array (if any) right after."""
    members = reflect(load_spirv(kernel)).blocks[block]
    head = members[: len(dtype.names)]
    assert [n for n, _ in head] == list(dtype.names)
    for name, offset in head:
        assert dtype.fields[name][1] == offset, name
    if len(members) > len(head):
        assert members[len(head)][1] == dtype.itemsize


def test_binding_numbers_are_the_generated_ones():
    """Every kernel's reflected descriptor bindings are render/abi.py's tables (numbered
    there once, declared in GLSL through abi.glsl's B_* macros, never by number)."""
    by_kernel = {"render": abi.SURFACE_BINDINGS, "shape": abi.SURFACE_BINDINGS}
    for prefix, table in abi.KERNEL_BINDINGS.items():
        by_kernel[prefix.rstrip("_").lower()] = table
    by_kernel["classify"] = {"ParamsBlock": 0, **by_kernel["classify"]}
    for kernel, table in by_kernel.items():
        got = {b.name: b.binding for b in reflect(load_spirv(kernel)).bindings}
        assert got == {n: table[n] for n in got}, kernel
        assert set(got) == set(table) or kernel in ("render", "shape"), kernel
    used = set()
    for kernel in ("render", "shape"):
        used |= {b.name for b in reflect(load_spirv(kernel)).bindings}
    assert used == set(abi.SURFACE_BINDINGS)
    header = abi.glsl_header()
    for src in (ROOT / "glsl").glob("*"):
        if src.name != "abi.glsl" and src.suffix in (".glsl", ".comp"):
            for line in src.read_text().splitlines():
                if "binding = " in line:
                    macro = line.split("binding = ")[1].split(")")[0]
                    assert macro.startswith("B_") and f"#define {macro} " in header, line


def test_shaders_use_the_generated_constants():
    """No GLSL source spells a constant of the header by value: the ids and bits appear only
    through their names."""
    for src in (ROOT / "glsl").glob("*"):
        if src.name == "abi.glsl" or src.suffix not in (".glsl", ".comp"):
            continue
        text = src.read_text()
        assert "constant_id = 0" not in text and "local_size_x_id = 2" not in text, src.name
        for name in (*abi.FLAGS, *(f"M_{m.upper()}" for m in abi.METHOD_IDS)):
            assert f"const int {name} =" not in text, (src.name, name)


def test_cell_words_are_read_through_their_names():
    """The height field's cells: the host writes abi.CELL_DTYPE (render/fields.py) and every
    kernel reads them through cell_words.glsl's CELL_* names, none by component."""
    import numpy as np

    from vkparallax.render.fields import cell_arrays
    from vkparallax.textures import load_material

    texture = load_material("bricks").texture_levels()["height"]
    cells = cell_arrays(texture)[0].view(abi.CELL_DTYPE).ravel()
    corners = np.stack(
        [cells["corners_top"] & 0xFFFF, cells["corners_top"] >> 16]
        + [cells["corners_bottom"] & 0xFFFF, cells["corners_bottom"] >> 16]
    )
    assert np.array_equal(cells["top"], (corners.max(0) / 65535.0).astype(np.float32))
    assert not cells["cone"].any()  # (glsl/cone.comp fills it)
    header = abi.glsl_header()
    for m, comp in zip(abi.CELL_DTYPE.names, "xyzw", strict=True):
        assert f"#define CELL_{m.upper()} {comp} " in header
    for src in (*(ROOT / "glsl").glob("*.comp"), *(ROOT / "glsl").glob("*.glsl")):
        if src.name in ("abi.glsl", "cell_words.glsl"):
            continue
        text = src.read_text()
        for word in (".x", ".y", ".z", ".w"):
            for var in ("c", "cc", "cell"):
                uses = f"uintBitsToFloat({var}{word})"
                assert uses not in text, (src.name, uses)


def test_spirv_ships_inside_the_package():
    """Installed (`pip install .` or the editable install of `make test`), every module is
    found through the package, so users need no shader compiler."""
    from importlib import resources

    pkg = resources.files("vkparallax.spirv")
    for src in SOURCES:
        assert pkg.joinpath(src.stem + ".spv").is_file(), src.stem


def test_render_shader_has_no_uniform_buffer():
    """Mesa 22.3's lavapipe recompiles, at every submit and without freeing it, a shader whose
    branches depend on uniform-buffer values only (glsl/params.glsl): the render kernel reads
    its parameters from a storage buffer, and nothing from a uniform buffer."""
    refl = reflect(load_spirv("render"))
    assert all(b.kind != "uniform_buffer" for b in refl.bindings), refl.bindings
