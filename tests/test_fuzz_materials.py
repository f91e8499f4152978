"""Fuzzing material folders (issue 28.2, 29): files named from the naming table (any case,
separator, prefix, resolution word), in any format this reads, of random sizes, bit depths
and channel counts, some corrupt (truncated, bytes flipped, another format's bytes, empty).
Loading the folder -- and decoding every map it names, the ORM map included -- gives a
Material or one VkParallaxError line, never another exception; `materials --inspect`
of it never fails otherwise either."""

from __future__ import annotations

import io
import tempfile
import warnings
from pathlib import Path

import numpy as np
import OpenEXR
import tifffile
from fuzzprofile import fuzz_settings
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image

from vkparallax.errors import VkParallaxError
from vkparallax.textures import catalog, load_material
from vkparallax.textures.naming import NAMES

EXTS = [".png", ".jpg", ".tga", ".bmp", ".dds", ".webp", ".tif", ".tiff", ".exr", ".txt"]
WORDS = [n.word for n in NAMES] + ["NormalGL", "nor_dx", "Mixed_AO", "preview", "1k"]


def _image_bytes(ext: str, a: np.ndarray) -> bytes:
    """`a` (uint8/uint16/float32, 1-4 channels) written in the format of `ext`."""
    if ext == ".exr":
        f = a.astype(np.float32) / (255.0 if a.dtype == np.uint8 else 1.0)
        if a.dtype == np.uint16:
            f = a.astype(np.float32) / 65535
        name = {1: "Y", 3: "RGB", 4: "RGBA"}.get(f.shape[2], "Y")
        chans = {name: f[..., 0] if name == "Y" else f[..., : len(name)].copy()}
        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "x.exr"
            hdr = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
            OpenEXR.File(hdr, chans).write(str(p))
            return p.read_bytes()
    if ext in (".tif", ".tiff"):
        buf = io.BytesIO()
        b = a[..., 0] if a.shape[2] == 1 else a
        tifffile.imwrite(buf, b, photometric="rgb" if a.shape[2] >= 3 else "minisblack")
        return buf.getvalue()
    if ext == ".txt":
        return b"not an image"
    b = a if a.dtype == np.uint8 else (a.astype(np.float64) / (a.max() or 1) * 255).astype(np.uint8)
    if ext in (".jpg", ".bmp") and b.shape[2] in (2, 4):
        b = b[..., :3] if b.shape[2] == 4 else b[..., :1]
    if b.shape[2] == 2:
        b = np.dstack([b, b])[..., :4]
    im = Image.fromarray(b[..., 0] if b.shape[2] == 1 else b)
    if ext == ".dds" and im.mode not in ("RGB", "RGBA", "L"):
        im = im.convert("RGBA")
    buf = io.BytesIO()
    fmt = {".png": "PNG", ".jpg": "JPEG", ".tga": "TGA", ".bmp": "BMP", ".dds": "DDS"}
    im.save(buf, format=fmt.get(ext, "WEBP"))
    return buf.getvalue()


@st.composite
def files(draw) -> tuple[str, bytes]:
    word = draw(st.sampled_from(WORDS))
    word = draw(st.sampled_from([word, word.upper(), word.capitalize()]))
    prefix = draw(st.sampled_from(["", "rock", "Rock030_1K-PNG", "a b", "T_Brick"]))
    suffix = draw(st.sampled_from(["", "1k", "4K", "LOD0", "v2"]))
    sep = draw(st.sampled_from(["_", "-", ".", " "]))
    stem = sep.join(x for x in (prefix, word, suffix) if x)
    ext = draw(st.sampled_from(EXTS))
    w, h = draw(st.integers(1, 24)), draw(st.integers(1, 24))
    c = draw(st.sampled_from([1, 2, 3, 4]))
    dtype = draw(st.sampled_from([np.uint8, np.uint16, np.float32]))
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    if dtype == np.float32:
        a = rng.uniform(-0.5, 1.5, (h, w, c)).astype(np.float32)
        if draw(st.booleans()):
            a.flat[0] = draw(st.sampled_from([np.nan, np.inf, -np.inf, 1e30]))
        if ext not in (".exr", ".tif", ".tiff"):
            a = (np.clip(np.nan_to_num(a), 0, 1) * 255).astype(np.uint8)
    else:
        a = rng.integers(0, np.iinfo(dtype).max, (h, w, c), dtype=dtype, endpoint=True)
    try:
        data = _image_bytes(ext, a)
    except (OSError, ValueError, TypeError, KeyError):
        data = bytes(rng.integers(0, 256, 64, dtype=np.uint8))
    damage = draw(st.sampled_from(["none", "none", "truncate", "flip", "empty", "swap"]))
    if damage == "truncate" and data:
        data = data[: draw(st.integers(0, len(data) - 1))]
    elif damage == "flip" and data:
        b = bytearray(data)
        for i in rng.integers(0, len(b), 4):
            b[i] ^= 0xFF
        data = bytes(b)
    elif damage == "empty":
        data = b""
    elif damage == "swap":
        data = _image_bytes(".png", np.zeros((2, 2, 3), np.uint8))
    return stem + ext, data


@given(st.lists(files(), min_size=1, max_size=6))
@fuzz_settings(60, 0.5)
def test_any_material_folder_loads_or_is_one_error(entries):
    with tempfile.TemporaryDirectory(prefix="vkparallax-fuzz-") as d:
        folder = Path(d) / "m"
        folder.mkdir()
        for name, data in entries:
            (folder / name).write_bytes(data)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a numpy / Pillow warning would leak onto stderr
            catalog.below(folder)
            catalog.entry(folder)
            try:
                m = load_material(str(folder))
                m.texture_levels()
                m.orm_texture()
            except VkParallaxError as e:
                msg = str(e)
                assert msg and "\n" not in msg and "internal error" not in msg, msg
