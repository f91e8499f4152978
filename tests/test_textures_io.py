"""Loading texture files: every format and channel layout gives the same pixels, 16-bit
precision survives, bad files give one clear InputError."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from PIL import Image

from vkparallax.errors import InputError
from vkparallax.imageio.png import encode_png
from vkparallax.imageio.read import read_image
from vkparallax.imageio.write import write_image


def _smooth(h: int, w: int, c: int, seed: int = 0) -> np.ndarray:
    """Smooth uint8 test image (BC/JPEG friendly), (h, w, c)."""
    v, u = np.mgrid[0:h, 0:w] / np.array([max(h - 1, 1), max(w - 1, 1)])[:, None, None]
    chans = [u, v, 0.5 + 0.5 * np.sin(3 * u + 2 * v + seed), 1 - 0.5 * u * v]
    return np.rint(np.stack(chans[:c], -1) * 255).astype(np.uint8)


RGBA = _smooth(37, 53, 4)  # odd, non-power-of-two on purpose

LAYOUTS = {  # Pillow mode -> the channels of RGBA it holds
    "L": (0,),
    "LA": (0, 3),
    "RGB": (0, 1, 2),
    "RGBA": (0, 1, 2, 3),
}


# Every (format, layout) pair the format can hold; BMP has no grey+alpha layout.
FORMAT_LAYOUTS = [
    (ext, mode)
    for ext in (".png", ".tga", ".bmp", ".dds")
    for mode in LAYOUTS
    if not (ext == ".bmp" and mode == "LA")
]


@pytest.mark.parametrize("ext,mode", FORMAT_LAYOUTS)
def test_lossless_formats_load_exact_pixels(tmp_path, ext, mode):
    src = RGBA[..., list(LAYOUTS[mode])]
    path = tmp_path / f"t{ext}"
    Image.fromarray(src[..., 0] if mode == "L" else src, mode).save(path)
    img = read_image(path)
    assert img.bits == 8 and img.size == (53, 37)
    got = np.rint(img.pixels * 255).astype(np.uint8)
    if ext == ".bmp" and mode == "RGBA":  # Pillow writes BMP alpha as padding: RGB only
        assert img.mode == "RGB" and np.array_equal(got, src[..., :3])
        return
    assert img.mode == mode and np.array_equal(got, src)


@pytest.mark.parametrize("channels", [1, 2, 3, 4])
def test_png_16_bit_every_layout_keeps_all_bits(tmp_path, channels):
    rng = np.random.default_rng(channels)
    src = rng.integers(0, 65536, (19, 23, channels)).astype(np.uint16)
    path = tmp_path / "deep.png"
    path.write_bytes(encode_png(src))
    img = read_image(path)
    assert img.bits == 16 and img.mode == {1: "L", 2: "LA", 3: "RGB", 4: "RGBA"}[channels]
    assert np.array_equal(np.rint(img.pixels * 65535).astype(np.uint16), src)


def test_pillow_written_16_bit_grey_png(tmp_path):
    src = (np.arange(64 * 3, dtype=np.uint32).reshape(3, 64) * 341).astype(np.uint16)
    path = tmp_path / "g16.png"
    Image.fromarray(src).save(path)  # Pillow's own I;16 writer
    img = read_image(path)
    assert img.bits == 16 and np.array_equal(np.rint(img.pixels[..., 0] * 65535), src)


def test_palette_png_with_and_without_transparency(tmp_path):
    pal = Image.fromarray(RGBA[..., :3]).quantize(64)
    pal.save(tmp_path / "p.png")
    img = read_image(tmp_path / "p.png")
    assert img.mode == "RGB"
    assert np.array_equal(
        np.rint(img.pixels * 255).astype(np.uint8), np.asarray(pal.convert("RGB"))
    )
    pal.info["transparency"] = 0
    pal.save(tmp_path / "pt.png", transparency=0)
    img = read_image(tmp_path / "pt.png")
    assert img.mode == "RGBA" and img.pixels[..., 3].min() == 0


def test_jpeg_loads_close(tmp_path):
    Image.fromarray(RGBA[..., :3]).save(tmp_path / "c.jpg", quality=95)
    img = read_image(tmp_path / "c.jpg")
    err = np.abs(img.pixels * 255 - RGBA[..., :3]).max()
    assert img.mode == "RGB" and err <= 12


def test_dds_bc3_written_by_pillow_loads_with_small_error(tmp_path):
    path = tmp_path / "n.dds"
    write_image(path, RGBA, dds_format="bc3")
    img = read_image(path)
    assert img.mode == "RGBA" and img.size == (53, 37)
    err = np.abs(img.pixels * 255 - RGBA.astype(np.float64))
    # Measured on this image (three unrelated gradients, so 4x4 blocks are not on one colour
    # line): RGB max 25, mean 3.9 of 255; alpha (8 interpolated levels) max 4.
    assert err[..., :3].max() <= 32 and err[..., :3].mean() < 5
    assert err[..., 3].max() <= 6


def test_dds_bc1_loads_with_the_same_colour_error(tmp_path):
    path = tmp_path / "c.dds"
    write_image(path, RGBA[..., :3], dds_format="bc1")
    err = np.abs(read_image(path).pixels[..., :3] * 255 - RGBA[..., :3])
    assert err.max() <= 32 and err.mean() < 5


def test_dds_bc2_hand_made_block_decodes_exactly(tmp_path):
    # One 4x4 DXT3 block: explicit 4-bit alpha 0..15 (pixel order), colour 0 = pure red.
    alpha = bytes((2 * i) | ((2 * i + 1) << 4) for i in range(8))
    block = alpha + struct.pack("<HHI", 0xF800, 0x001F, 0)
    hdr = (
        b"DDS "
        + struct.pack("<7I", 124, 0x1 | 0x2 | 0x4 | 0x1000 | 0x80000, 4, 4, 16, 0, 0)
        + b"\0" * 44
        + struct.pack("<4I", 32, 0x4, int.from_bytes(b"DXT3", "little"), 0)
        + b"\0" * 16
        + struct.pack("<5I", 0x1000, 0, 0, 0, 0)
    )
    (tmp_path / "b.dds").write_bytes(hdr + block)
    img = read_image(tmp_path / "b.dds")
    assert np.array_equal(np.rint(img.pixels[..., 3] * 255), (np.arange(16) * 17).reshape(4, 4))
    assert np.allclose(img.pixels[..., 0], 1) and np.allclose(img.pixels[..., 1:3], 0)


def test_one_by_one_and_odd_sizes(tmp_path):
    for w, h in ((1, 1), (1, 7), (13, 1), (255, 3)):
        write_image(tmp_path / "x.png", _smooth(h, w, 3))
        assert read_image(tmp_path / "x.png").size == (w, h)


def _png_header_only(w: int, h: int) -> bytes:
    def chunk(k, d):
        return struct.pack(">I", len(d)) + k + d + struct.pack(">I", zlib.crc32(k + d))

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0"))


@pytest.mark.parametrize(
    "name, content, message",
    [
        ("missing.png", None, "no such file"),
        ("empty.png", b"", "empty"),
        ("text.png", b"this is not an image at all", "not a valid PNG"),
        ("notes.txt", b"hello", "unsupported extension"),
        ("huge.png", _png_header_only(20000, 4), "out of range"),
        ("bomb.png", _png_header_only(16000, 16000), "too many pixels"),
        ("jpeg.png", "jpeg", "holds JPEG data"),
        ("truncated.png", "truncated", "truncated"),
        ("garbage.dds", b"DDS " + b"\xff" * 40, "DDS"),
    ],
)
def test_bad_files_raise_input_error_naming_the_file(tmp_path, name, content, message):
    path = tmp_path / name
    if content == "jpeg":
        Image.fromarray(RGBA[..., :3]).save(path, format="JPEG")
    elif content == "truncated":
        path.write_bytes(encode_png(_smooth(64, 64, 3))[:300])
    elif content is not None:
        path.write_bytes(content)
    with pytest.raises(InputError) as e:
        read_image(path, "height map")
    text = str(e.value)
    assert message in text and str(path) in text and "height map" in text
    assert "\n" not in text


def test_folder_is_not_an_image(tmp_path):
    with pytest.raises(InputError, match="folder"):
        read_image(tmp_path)
