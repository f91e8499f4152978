"""The image I/O package's seams: its optional readers stay unimported until a file of theirs
is read (start-up cost), and an environment reader raises its caller's error and applies its
caller's size rule (imageio/images.py `Limits`), so imageio imports nothing above it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from envfiles import rgbe, sky, write_hdr

from vkparallax.environment.load import read_hdr
from vkparallax.errors import UsageError
from vkparallax.imageio import hdr

ROOT = Path(__file__).resolve().parents[1]
MODULES = ("bands", "encode", "exr", "hdr", "images", "png", "read", "tiff", "write")


def test_importing_the_package_loads_neither_openexr_nor_tifffile():
    code = (
        "import sys\n"
        + "".join(f"import vkparallax.imageio.{m}\n" for m in MODULES)
        + "print('OpenEXR' in sys.modules, 'tifffile' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout.split() == ["False", "False"]


class _Refused(Exception):
    pass


class _Limits:
    """A caller's rule: at most `most` pixels, its own error."""

    def __init__(self, most: int) -> None:
        self.most = most
        self.seen: list[tuple[int, int]] = []

    def bad(self, path: Path | str, why: str) -> Exception:
        return _Refused(f"{path}: {why}")

    def check_size(self, path: Path | str, width: int, height: int, decode_bpp: int = 0) -> None:
        self.seen.append((width, height))
        if width * height > self.most:
            raise self.bad(path, f"{width}x{height} is too many")


def test_a_radiance_reader_applies_its_callers_rule_and_error(tmp_path):
    f = write_hdr(tmp_path / "sky.hdr", rgbe(sky(16)), rle=True)
    lenient = _Limits(10**6)
    img = hdr.read_hdr(f, lenient)
    assert img.shape == (16, 32, 3) and lenient.seen == [(32, 16)]
    assert np.array_equal(img, read_hdr(f))  # the environment's own rule reads the same
    with pytest.raises(_Refused, match="32x16 is too many"):
        hdr.read_hdr(f, _Limits(100))
    (tmp_path / "not.hdr").write_bytes(b"P6\n")
    with pytest.raises(_Refused, match="not a Radiance .hdr file"):
        hdr.read_hdr(tmp_path / "not.hdr", lenient)
    with pytest.raises(UsageError, match=r"^bad value --environment .*not a Radiance"):
        read_hdr(tmp_path / "not.hdr")
