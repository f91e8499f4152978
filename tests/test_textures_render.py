"""16-bit heights reach the GPU: on a gentle ramp 8-bit heights terrace, 16-bit ones do not.

Needs the Vulkan renderer (lavapipe in CI): the session `renderer` fixture of conftest.py."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax.imageio.png import encode_png
from vkparallax.scene import Scene
from vkparallax.textures import Material, material_from_files

pytest.importorskip("vkparallax.render")

N = 256
SCALE = 0.3


def _ramp() -> np.ndarray:
    """Height 0.45 -> 0.55 down the rows: ~26 8-bit levels over 256 texels (10 per step)."""
    v = (np.arange(N) + 0.5) / N
    return np.repeat((0.45 + 0.1 * v)[:, None], N, 1).astype(np.float32)


def _material(bits: int) -> Material:
    normal = np.zeros((N, N, 3), np.float32)
    normal[..., 2] = 1
    return Material(
        name=f"ramp{bits}",
        color=np.full((N, N, 4), 200, np.uint8),
        normal=normal,
        height=_ramp(),
        height_scale=SCALE,
        height_bits=bits,
    )


def _terrace_rms(renderer, material: Material) -> float:
    """RMS of the hit depth down the centre column about a smooth (cubic) fit."""
    scene = Scene(
        width=64,
        height=160,
        mode=1,
        min_samples=64,
        max_samples=64,
        eye=(0.0, 1.0, 1.5),
        specular=False,
    )
    hits = renderer.render_hits(scene, material)
    col = hits.mask[:, 32]
    rows = np.nonzero(col)[0]
    k = (rows[-1] - rows[0]) // 5  # the middle 60%: away from the ramp's wrap-around seam
    sel = np.arange(rows[0] + k, rows[-1] - k)
    d = hits.depth[sel, 32].astype(np.float64)
    fit = np.polyval(np.polyfit(sel, d, 3), sel)
    return float(np.sqrt(np.mean((d - fit) ** 2)))


def test_16_bit_height_removes_terracing(renderer):
    assert _material(16).texture_levels()["height"].format == "R16_UNORM"
    assert _material(8).texture_levels()["height"].format == "R8_UNORM"
    step = SCALE / 255  # depth of one 8-bit height level
    rms8 = _terrace_rms(renderer, _material(8))
    rms16 = _terrace_rms(renderer, _material(16))
    # Measured on lavapipe: rms8 3.2e-4 (~ step/sqrt(12), a staircase), rms16 1.3e-5.
    assert rms8 > 0.15 * step
    assert rms16 < 0.05 * step and rms16 < 0.2 * rms8


def test_16_bit_png_height_file_gives_r16(tmp_path):
    (tmp_path / "h.png").write_bytes(encode_png(np.rint(_ramp() * 65535).astype(np.uint16)))
    m = material_from_files(height=tmp_path / "h.png")
    t = m.texture_levels()["height"]
    assert m.height_bits == 16 and t.format == "R16_UNORM" and t.levels[0].dtype == np.uint16
    np.testing.assert_allclose(t.as_float(0)[..., 0], _ramp(), atol=1e-5)
