"""Unbounded sizes (#15 item 6): jobs too big for the machine are refused at once with one
line; texture loading and baking peak at a small multiple of their texels; and the row-band
code that made that possible gives the very bits the whole-image code of main gave
(tests/whole_image.py holds that code)."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
import whole_image as old
from PIL import Image

from vkparallax.cli import main
from vkparallax.imageio import bands
from vkparallax.imageio import png as ipng
from vkparallax.imageio import read as iread

ROOT = Path(__file__).resolve().parents[1]
ODD_EVEN = [(1, 1), (1, 6), (7, 1), (2, 3), (5, 7), (16, 12), (33, 20), (9, 64)]


@pytest.fixture
def tiny_bands(monkeypatch):
    """Row bands of one or two rows, so that every band boundary case is exercised."""
    monkeypatch.setattr(bands, "BAND_BYTES", 64)


def _smooth(h: int, w: int, c: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:h, 0:w] / np.array([h, w])[:, None, None]
    base = 0.5 + 0.3 * np.sin(7 * u + 1) * np.cos(5 * v)
    return np.clip(base[..., None] + 0.15 * rng.random((h, w, c)), 0, 1)


def _png(path: Path, a: np.ndarray) -> Path:
    path.write_bytes(ipng.encode_png(a))
    return path


# --- the banded code equals the whole-image code -----------------------------------------


@pytest.mark.parametrize("shape", ODD_EVEN + [(37, 53), (64, 48)])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_banded_mip_chain_equals_the_whole_image_one(shape, dtype):
    from vkparallax.textures.mips import texel_levels

    a = np.random.default_rng(1).random(shape + (3,)).astype(np.float32)
    top = float(np.iinfo(dtype).max)
    want = [np.clip(np.rint(lv * top), 0, top).astype(dtype) for lv in old.mip_chain(a)]
    for step in (1, 2, 3, 5, 1000):
        bands = (a[r : r + step] for r in range(0, shape[0], step))
        got = texel_levels(bands, shape[1], shape[0], 3, dtype)
        assert len(got) == len(want)
        for lv, (g, w) in enumerate(zip(got, want, strict=True)):
            assert g.dtype == w.dtype and np.array_equal(g, w), (shape, step, lv)


@pytest.mark.parametrize("kernel", ["sobel", "scharr", "central"])
@pytest.mark.parametrize("wrap", [True, False])
def test_banded_normals_equal_the_whole_image_ones(tiny_bands, kernel, wrap):
    from vkparallax.textures import bake

    for shape in ODD_EVEN:
        h = _smooth(*shape, 1)[..., 0].astype(np.float32)
        want = old.normals_from_height(h, 0.07, strength=1.5, kernel=kernel, wrap=wrap)
        got = bake.normals_from_height(h, 0.07, strength=1.5, kernel=kernel, wrap=wrap)
        assert got.dtype == np.float32 and np.array_equal(got, want), shape
        gx, gy = bake.height_gradient(h, kernel, wrap)
        ox, oy = old.height_gradient(h, kernel, wrap)
        assert np.array_equal(gx, ox) and np.array_equal(gy, oy), shape


def test_banded_blur_colour_height_and_detection_equal_the_whole_image_ones(tiny_bands):
    from vkparallax.textures import bake

    for shape in ODD_EVEN:
        rgb = _smooth(*shape, 3, seed=2).astype(np.float32)
        for sigma in (0.0, 0.7, 2.5):
            assert np.array_equal(
                bake.gaussian_blur(rgb[..., 0], sigma), old.gaussian_blur(rgb[..., 0], sigma)
            )
            for invert in (False, True):
                got = bake.height_from_color(rgb, blur=sigma, invert=invert)
                assert np.array_equal(got, old.height_from_color(rgb, blur=sigma, invert=invert))
        normals = (old.normals_from_height(rgb[..., 0], 0.05) * 0.5 + 0.5).astype(np.float32)
        for px in (rgb, normals, np.repeat(rgb[..., :1], 3, -1)):
            assert bake.detect_source("RGB", px) == old.detect_source("RGB", px), shape


def test_exact_median_of_detection_at_the_threshold():
    from vkparallax.textures import bake

    # Four texels: two decode to |n| - 1 just under 0.06, two just over: the median is the
    # mean of the middle two, which a count below the threshold alone cannot tell.
    for lo, hi in ((0.05, 0.0699), (0.059, 0.0605), (0.0599, 0.0601)):
        z = np.array([1 + lo, 1 + lo, 1 + hi, 1 + hi])
        px = np.zeros((1, 4, 3), np.float32)
        px[0, :, 2] = (z + 1) / 2
        assert bake.detect_source("RGB", px) == old.detect_source("RGB", px), (lo, hi)


@pytest.mark.parametrize("bits", [8, 16])
def test_file_materials_upload_the_texels_main_uploaded(tmp_path, tiny_bands, bits):
    from vkparallax.imageio.read import read_image
    from vkparallax.textures import material_from_files

    top = 255 if bits == 8 else 65535
    dtype = np.uint8 if bits == 8 else np.uint16

    def write(name, a):
        return _png(tmp_path / name, np.rint(a * top).astype(dtype))

    nrm = old.normals_from_height(_smooth(20, 30, 1)[..., 0], 0.05) * 0.5 + 0.5
    files = {
        "c": write("c.png", _smooth(11, 7, 3)),
        "g": write("g.png", _smooth(13, 9, 2)),  # grey + alpha
        "h": write("h.png", _smooth(17, 12, 1)),
        "rgbh": write("rgbh.png", _smooth(5, 3, 3)),  # a height stored as colour
        "n": write("n.png", np.dstack([nrm, _smooth(20, 30, 1)])),  # alpha = height
    }
    cases = [
        dict(color="c"),
        dict(color="g"),
        dict(height="h"),
        dict(height="rgbh", invert_height=True),
        dict(normal="n"),
        dict(normal="n", normal_convention="opengl", invert_height=True),
        dict(color="c", normal="n", height="h", height_scale=0.11),
    ]
    for case in cases:
        kw = {k: (files[v] if k in ("color", "normal", "height") else v) for k, v in case.items()}
        m = material_from_files(**kw)
        imgs = {k: read_image(kw[k]) for k in ("color", "normal", "height") if k in kw}
        c, n, h, h_bits = old.material_maps(
            imgs.get("color"),
            imgs.get("normal"),
            imgs.get("height"),
            kw.get("normal_convention", "directx"),
            kw.get("invert_height", False),
            kw.get("height_scale", 0.05),
        )
        assert m.height_bits == (16 if h_bits > 8 else 8)
        assert np.array_equal(m.color, c) and np.array_equal(m.normal, n), case
        assert np.array_equal(m.height, h), case
        want = old.texture_levels(c, n, h, h_bits)
        for key, tex in m.texture_levels().items():
            if key == "normal" and not {"normal", "height"} & set(kw):
                from vkparallax.textures.material import FLAT_NORMAL

                assert tex is FLAT_NORMAL  # no map: the exact (0, 0, 1), not 8-bit 128/255
                continue
            assert all(np.array_equal(a, b) for a, b in zip(tex.levels, want[key], strict=True))


def test_bake_outputs_what_main_baked(tmp_path, tiny_bands):
    from vkparallax.imageio.read import read_image
    from vkparallax.textures import bake

    h = read_image(_png(tmp_path / "h.png", np.rint(_smooth(19, 14, 1) * 65535).astype("u2")))
    c = read_image(_png(tmp_path / "c.png", np.rint(_smooth(9, 16, 3) * 255).astype("u1")))
    for img, source, kw in [
        (h, "height", dict(kernel="scharr", wrap=False, strength=2.0)),
        (h, "height", dict(invert=True)),
        (c, "height", {}),
        (c, "color", dict(blur=1.5)),
        (c, "color", dict(blur=0, invert=True)),
    ]:
        got = bake.bake_maps(img, source, height_scale=0.07, **kw)
        px = img.pixels
        if source == "height":
            hh = px[..., 0] if img.mode == "L" else old.luminance(px[..., :3])
            hh = 1.0 - hh if kw.get("invert") else hh
        else:
            hh = old.height_from_color(px[..., :3], blur=kw["blur"], invert=kw.get("invert", False))
        args = {k: v for k, v in kw.items() if k in ("kernel", "wrap", "strength")}
        n = old.normals_from_height(hh, 0.07, **args)
        hh = np.asarray(hh, np.float32)
        for conv, bits in (("directx", 8), ("opengl", 16)):
            want = old.encode_normal_height(n, hh, convention=conv, bits=bits)
            assert np.array_equal(got.encode(conv, bits), want), (source, kw)
        assert np.array_equal(got.height_texels(16), old.quantise(np.clip(hh, 0, 1)[..., None], 16))


def test_float32_integration_is_the_float64_one_to_16_bits():
    from vkparallax.textures import bake
    from vkparallax.textures.procedural import fractal_noise

    h0 = fractal_noise((96, 160), seed=3, beta=3.0)
    n = old.normals_from_height(h0, 0.08, kernel="central")
    for kernel in ("central", "sobel"):
        got, scale = bake.height_from_normals(n, kernel=kernel)
        want, want_scale = old.height_from_normals(n, kernel=kernel)
        assert got.dtype == np.float32 and np.abs(got - want).max() < 1 / 65535
        assert scale == pytest.approx(want_scale, rel=1e-5)


@pytest.mark.parametrize("shape", [(1, 1, 1), (5, 7, 3), (300, 41, 4), (2, 9, 2)])
def test_streamed_png_decodes_to_the_same_texels(tmp_path, tiny_bands, shape):
    rng = np.random.default_rng(4)
    for dtype in (np.uint8, np.uint16):
        a = rng.integers(0, np.iinfo(dtype).max, size=shape, dtype=dtype)
        ipng.write_png(tmp_path / "a.png", a)
        assert (tmp_path / "a.png").read_bytes() == ipng.encode_png(a)
        (tmp_path / "b.png").write_bytes(old.encode_png(a))
        got, want = iread.read_image(tmp_path / "a.png"), iread.read_image(tmp_path / "b.png")
        assert np.array_equal(got.data, want.data) and np.array_equal(got.data, a)


def test_decoded_images_keep_their_storage_type(tmp_path):
    a8 = np.arange(60, dtype=np.uint8).reshape(4, 5, 3)
    img = iread.read_image(_png(tmp_path / "a.png", a8))
    assert img.data.dtype == np.uint8 and np.array_equal(img.data, a8)
    assert img.pixels.dtype == np.float32 and np.array_equal(img.pixels, a8 / np.float32(255))
    a16 = (np.arange(20, dtype=np.uint16) * 3000).reshape(4, 5, 1)
    img = iread.read_image(_png(tmp_path / "b.png", a16))
    assert img.data.dtype == np.uint16 and img.bits == 16 and np.array_equal(img.data, a16)
    info = iread.probe(tmp_path / "b.png")
    assert (info.width, info.height, info.mode, info.bits) == (5, 4, "L", 16)


# --- refusing what will not fit ------------------------------------------------------------


def _header_only_png(path: Path, w: int, h: int, ctype: int = 2) -> Path:
    """A PNG whose header says w x h but whose pixels are missing: reading its header (all an
    estimate does) works, decoding it fails -- so exit 2 proves nothing was decoded."""

    def chunk(k: bytes, d: bytes) -> bytes:
        return struct.pack(">I", len(d)) + k + d + struct.pack(">I", zlib.crc32(k + d))

    ihdr = struct.pack(">IIBBBBB", w, h, 8, ctype, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0"))
    path.write_bytes(png)
    return path


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_a_16384_grid_is_refused_at_once(tmp_path, capsys):
    out = tmp_path / "g.png"
    t0 = time.perf_counter()
    assert main(["render", "--grid", "--size", "16384x16384", "-o", str(out)]) == 2
    assert time.perf_counter() - t0 < 0.5
    line = _one_error_line(capsys)
    for part in ("16384x16384", "32768x32768", "GB of memory", "available", "8192x8192"):
        assert part in line, line
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "argv, part",
    [
        (["render", "--size", "8192x8192"], "images"),
        (["render", "--size", "4000x4000", "--backend", "reference"], "reference renderer"),
        (["render", "--size", "4000x4000", "--depth-out", "{d}/d.npy"], "depth"),
        (["render", "--color", "{big}"], "textures"),
        (["render", "--height", "{big}", "--backend", "reference"], "textures"),
        (["render", "--material", "{d}/mat"], "textures"),
    ],
)
def test_memory_limit_refuses_a_render_before_any_work(tmp_path, capsys, monkeypatch, argv, part):
    big = _header_only_png(tmp_path / "big.png", 12000, 8000)
    (tmp_path / "mat").mkdir()
    (tmp_path / "mat" / "material.toml").write_text('color = "../big.png"\n')
    argv = [a.format(d=tmp_path, big=big) for a in argv] + ["-o", str(tmp_path / "o.png")]
    monkeypatch.setenv("VKPARALLAX_MEMORY_LIMIT_MB", "400")
    t0 = time.perf_counter()
    assert main(argv) == 2
    assert time.perf_counter() - t0 < 0.5
    line = _one_error_line(capsys)
    assert "GB of memory" in line and f"({part} " in line, line
    assert "0.4 GB available ($VKPARALLAX_MEMORY_LIMIT_MB)" in line, line
    assert not (tmp_path / "o.png").exists()
    if "{big}" in " ".join(argv) or "mat" in argv[-3]:
        # With room enough the file is decoded, and found truncated: the refusal came first.
        monkeypatch.setenv("VKPARALLAX_MEMORY_LIMIT_MB", "1e9")
        assert main(argv) == 1 and "truncated" in _one_error_line(capsys)


def test_memory_limit_refuses_a_bake_before_decoding(tmp_path, capsys, monkeypatch):
    big = _header_only_png(tmp_path / "big.png", 12000, 8000, ctype=0)
    out = tmp_path / "o.png"
    monkeypatch.setenv("VKPARALLAX_MEMORY_LIMIT_MB", "400")
    assert main(["bake", str(big), "-o", str(out)]) == 2
    line = _one_error_line(capsys)
    assert f"bake {big} needs about" in line and "(bake " in line and "0.4 GB available" in line
    monkeypatch.setenv("VKPARALLAX_MEMORY_LIMIT_MB", "1200")
    assert main(["bake", str(big), "-o", str(out), "--from", "normal"]) == 2
    assert "--from normal needs about" in _one_error_line(capsys)
    monkeypatch.setenv("VKPARALLAX_MEMORY_LIMIT_MB", "1e9")
    assert main(["bake", str(big), "-o", str(out)]) == 1 and not out.exists()


def test_memory_limit_of_auto_detected_normals_is_checked_after_detection(
    tmp_path, capsys, monkeypatch
):
    from vkparallax import budget

    n = old.normals_from_height(_smooth(300, 400, 1)[..., 0], 0.05) * 0.5 + 0.5
    src = _png(tmp_path / "n.png", np.rint(n * 255).astype(np.uint8))
    normal_bake = budget.bake_estimate(budget.Estimate("x"), src, "normal", bits="auto", png=True)
    cheap = budget.bake_estimate(budget.Estimate("x"), src, None, bits="auto", png=True)
    assert normal_bake.total > cheap.total
    room = budget.BASE + (cheap.total + normal_bake.total) // 2
    monkeypatch.setenv("VKPARALLAX_MEMORY_LIMIT_MB", str(room / 1e6))
    assert main(["bake", str(src), "-o", str(tmp_path / "o.png")]) == 2
    assert "--from normal needs about" in capsys.readouterr().err


def test_bad_memory_limit_is_a_usage_error(tmp_path, capsys, monkeypatch):
    for bad in ("lots", "0", "-5"):
        monkeypatch.setenv("VKPARALLAX_MEMORY_LIMIT_MB", bad)
        assert main(["render", "--size", "64x64", "-o", str(tmp_path / "o.png")]) == 2
        assert "VKPARALLAX_MEMORY_LIMIT_MB" in _one_error_line(capsys)


def test_available_memory_from_meminfo_and_cgroups(tmp_path, monkeypatch):
    from vkparallax import budget

    monkeypatch.delenv("VKPARALLAX_MEMORY_LIMIT_MB", raising=False)
    have, where = budget.available()
    assert have > 0 and where in ("MemAvailable", "cgroup memory limit")
    # cgroup v2: the tightest of the own group and its parents; page cache is reclaimable.
    root = tmp_path / "cg"
    (root / "a" / "b").mkdir(parents=True)
    for d, limit, used in (
        (root, "max", 10),
        (root / "a", 3000, 2000),
        (root / "a" / "b", 9000, 1),
    ):
        (d / "memory.max").write_text(f"{limit}\n")
        (d / "memory.current").write_text(f"{used}\n")
    (root / "a" / "memory.stat").write_text("anon 5\ninactive_file 500\n")
    monkeypatch.setattr(budget, "_own_cgroups", lambda: ["/a/b"])
    assert budget._cgroup_headroom(root) == 3000 - 2000 + 500
    # cgroup v1
    v1 = tmp_path / "v1"
    (v1 / "memory").mkdir(parents=True)
    (v1 / "memory" / "memory.limit_in_bytes").write_text("4000\n")
    (v1 / "memory" / "memory.usage_in_bytes").write_text("1000\n")
    (v1 / "memory" / "memory.stat").write_text("total_inactive_file 250\n")
    assert budget._cgroup_headroom(v1) == 3250
    (v1 / "memory" / "memory.limit_in_bytes").write_text("9223372036854771712\n")
    assert budget._cgroup_headroom(v1) is None


def test_a_texture_over_the_device_limit_is_refused_before_its_texels_are_made(
    tmp_path, renderer, monkeypatch
):
    from vkparallax.errors import DeviceError
    from vkparallax.scene import Scene
    from vkparallax.textures import material_from_files

    m = material_from_files(height=_png(tmp_path / "h.png", np.zeros((8, 40, 1), np.uint8)))
    monkeypatch.setattr(renderer.ctx, "max_image_dim", 32)
    with pytest.raises(DeviceError, match=r"its normal map is 40x8 texels, more than the 32"):
        renderer.render(Scene(width=16, height=16), m)
    assert m._levels is None  # nothing was built, nothing uploaded


def test_a_height_field_over_the_storage_buffer_range_is_refused_for_cone_only(
    tmp_path, renderer, monkeypatch
):
    # lavapipe binds at most 128 MB of storage buffer (8 M cells of 16 bytes): a 4096x4096
    # height map used to be bound anyway (a validation error; 16384x8192 crashed lavapipe).
    from vkparallax.errors import DeviceError
    from vkparallax.scene import Scene
    from vkparallax.textures import material_from_files

    h = (np.arange(8 * 40, dtype=np.uint8).reshape(8, 40, 1) * 7) % 255
    m = material_from_files(height=_png(tmp_path / "h.png", h))
    limits = renderer.ctx.properties.limits
    monkeypatch.setattr(limits, "maxStorageBufferRange", 16 * 8 * 40 - 16)
    scene = Scene(width=24, height=16, eye=(0.0, 1.2, 1.2))
    pom = renderer.render(scene, m)  # the validation layer is on: nothing oversized is bound
    for method in ("cone", "exact"):
        with pytest.raises(DeviceError, match=r"40x8 height map .* storage-buffer range"):
            renderer.render(scene.replace(method=method), m)
    monkeypatch.undo()
    m2 = material_from_files(height=_png(tmp_path / "h2.png", h))
    assert np.array_equal(renderer.render(scene, m2), pom)  # the stand-in changes no pixel
    renderer.render(scene.replace(method="cone"), m2)


# --- peaks, measured --------------------------------------------------------------------


_CHILD = """import sys
from vkparallax.cli import main
rc = main(sys.argv[1:])
hwm = next(ln for ln in open("/proc/self/status") if ln.startswith("VmHWM:"))
sys.stderr.write("\\n" + hwm)
sys.exit(rc)
"""


def _peak(argv: list[str]) -> int:
    """Peak RSS in bytes of `vkparallax argv` in a child process: its own VmHWM. (Not the
    rusage of the child: Linux counts the forked copy of this test process in that.)"""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", _CHILD, *argv], capture_output=True, env=env)
    err = r.stderr.decode()
    assert r.returncode == 0, err
    return int(err.strip().splitlines()[-1].split()[1]) * 1024


def test_peak_of_a_large_colour_texture_is_a_small_multiple_of_its_texels(tmp_path):
    # A 4096x2048 noise PNG: 44.7 MB of RGBA8 texels with mips. main peaked 460 MB above a
    # texture-less render (10x the texels: float64 / float32 copies of the whole image);
    # now the texels, their staging copy and the device image (host memory on lavapipe).
    w, h = 4096, 2048
    a = np.random.default_rng(5).integers(0, 256, size=(h, w, 3), dtype=np.uint8)
    Image.fromarray(a).save(tmp_path / "c.png", compress_level=1)
    del a
    render = ["render", "--size", "32x32"]
    base = _peak([*render, "-o", str(tmp_path / "a.png")])
    argv = ["--color", str(tmp_path / "c.png"), "-o", str(tmp_path / "b.png")]
    peak = _peak([*render, *argv])
    texels = 4 * w * h * 4 // 3
    assert peak - base < 4 * texels, f"{(peak - base) / 1e6:.0f} MB for {texels / 1e6:.0f} MB"
    # the estimate the command checked is honest: at least the peak, not far above it
    from vkparallax import budget
    from vkparallax.cli import build_parser
    from vkparallax.cli import render as cli_render

    seen = []
    real, budget.check = budget.check, seen.append
    try:
        cli_render.check_size(build_parser().parse_args(["render", "--size", "32x32", *argv]))
    finally:
        budget.check = real
    assert peak <= seen[0].total <= 3 * peak, (peak, seen[0].parts)


def test_bake_estimate_is_at_least_its_peak(tmp_path):
    from vkparallax import budget

    a = np.random.default_rng(6).integers(0, 256, size=(1536, 2048), dtype=np.uint8)
    Image.fromarray(a).save(tmp_path / "h.png", compress_level=1)
    peak = _peak(["bake", str(tmp_path / "h.png"), "-o", str(tmp_path / "b.png")])
    est = budget.bake_estimate(
        budget.Estimate("x").add("base", budget.BASE),
        tmp_path / "h.png",
        None,
        bits="auto",
        png=True,
    )
    assert peak <= est.total <= 4 * peak, (peak, est.parts)
