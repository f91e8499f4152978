"""The README's three ways in, end to end through the command line: a built-in material,
your own colour photo + 16-bit height map, and the seed's DDS pair (*_colormap.dds +
*_normalmap.dds with the height in alpha, here baked by `vkparallax bake`)."""

from __future__ import annotations

import numpy as np
from PIL import Image

from vkparallax.cli import main
from vkparallax.imageio.png import encode_png


def _height16(n: int = 64) -> np.ndarray:
    y, x = np.mgrid[0:n, 0:n] / n
    dome = np.clip(1 - ((x - 0.5) ** 2 + (y - 0.5) ** 2) * 6, 0, 1)
    return np.rint(dome * 65535).astype(np.uint16)


def _photo(n: int = 64) -> np.ndarray:
    rng = np.random.default_rng(5)
    return rng.integers(60, 200, (n, n, 3), dtype=np.uint8)


def _render(tmp_path, name, *args):
    out = tmp_path / f"{name}.png"
    assert main(["render", "-o", str(out), "--size", "96x72", *args]) == 0
    return np.asarray(Image.open(out))


def test_builtin_material(tmp_path):
    a = _render(tmp_path, "a", "--material", "cobbles")
    assert a.shape == (72, 96, 4) and a[..., :3].std() > 5


def test_your_colour_and_16_bit_height(tmp_path):
    Image.fromarray(_photo()).save(tmp_path / "photo.jpg")
    (tmp_path / "height16.png").write_bytes(encode_png(_height16()[..., None]))
    args = ["--color", str(tmp_path / "photo.jpg"), "--height", str(tmp_path / "height16.png")]
    flat = _render(tmp_path, "flat", *args, "--mode", "0")
    full = _render(tmp_path, "full", *args, "--mode", "3")
    assert (np.abs(flat.astype(int) - full.astype(int)).max(axis=-1) > 8).mean() > 0.05


def test_the_seeds_dds_pair(tmp_path, capsys):
    src = tmp_path / "src"  # (not in the material folder: `h` names a height map there)
    src.mkdir()
    (src / "h.png").write_bytes(encode_png(_height16()[..., None]))
    normal = tmp_path / "rocks_normalmap.dds"
    assert main(["bake", str(src / "h.png"), "-o", str(normal)]) == 0
    Image.fromarray(_photo()).save(tmp_path / "rocks_colormap.dds")
    args = ["--color", str(tmp_path / "rocks_colormap.dds"), "--normal", str(normal)]
    flat = _render(tmp_path, "flat", *args, "--mode", "0")
    full = _render(tmp_path, "full", *args, "--mode", "3")
    # the normal map's alpha carried the dome: parallax and bump change the picture
    assert (np.abs(flat.astype(int) - full.astype(int)).max(axis=-1) > 8).mean() > 0.05
    # and as a material folder with the seed's names
    folder = _render(tmp_path, "folder", "--material", str(tmp_path), "--mode", "3")
    assert np.array_equal(folder, full)
