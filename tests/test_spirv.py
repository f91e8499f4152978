"""The committed SPIR-V is built from the committed GLSL, is valid, and the Python parameter
block matches the shader's uniform block member by member."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from vkparallax.render.params import PARAMS_DTYPE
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


@pytest.mark.parametrize("src", SOURCES, ids=lambda p: p.name)
def test_spirv_val(src):
    spv = ROOT / "spirv" / (src.stem + ".spv")
    r = subprocess.run(
        ["spirv-val", "--target-env", "vulkan1.1", str(spv)], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr


def test_params_dtype_matches_shader_block():
    refl = reflect(load_spirv("render"))
    members = refl.blocks["Params"]
    assert [n for n, _ in members] == list(PARAMS_DTYPE.names)
    for name, offset in members:
        assert PARAMS_DTYPE.fields[name][1] == offset, name
    last, last_off = members[-1]
    assert PARAMS_DTYPE.itemsize == last_off + PARAMS_DTYPE.fields[last][0].itemsize
    assert PARAMS_DTYPE.itemsize % 16 == 0


def test_bindings_reflected():
    kinds = {b.binding: b.kind for b in reflect(load_spirv("render")).bindings}
    assert kinds[0] == "uniform_buffer"
    assert kinds[1] == kinds[2] == kinds[3] == "combined_image_sampler"
    # the pixels, the hit output and the segment list are storage buffers (no image, no copy)
    assert kinds[4] == kinds[5] == kinds[6] == "storage_buffer"


def test_spirv_ships_inside_the_package():
    """Installed (`pip install .` or the editable install of `make test`), every module is
    found through the package, so users need no shader compiler."""
    from importlib import resources

    pkg = resources.files("vkparallax.spirv")
    for src in SOURCES:
        assert pkg.joinpath(src.stem + ".spv").is_file(), src.stem
