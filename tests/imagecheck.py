"""Golden-image comparison with tolerances; a failing comparison writes [got | want | diff]
into tests/_failures/ so a failure can be read at a glance."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from PIL import Image

from vkparallax.reference.metrics import image_metrics, write_diff_image

HERE = Path(__file__).parent
GOLDEN = HERE / "golden"
FAILURES = HERE / "_failures"


def assert_close(
    got: np.ndarray,
    want: np.ndarray,
    name: str,
    *,
    max_share: float = 0.005,
    threshold: int = 8,
    min_psnr: float = 40.0,
) -> object:
    """Fail (writing a diff image) unless at most `max_share` of pixels differ by more than
    `threshold` in some channel and the PSNR is at least `min_psnr`."""
    m = image_metrics(got, want, threshold=threshold)
    share = m.share_over
    if share > max_share or m.psnr < min_psnr:
        FAILURES.mkdir(exist_ok=True)
        path = write_diff_image(got, want, FAILURES / f"{name}.png", panels=True)
        raise AssertionError(
            f"{name}: {share:.2%} of pixels differ by > {threshold} "
            f"(allowed {max_share:.2%}), PSNR {m.psnr:.1f} dB "
            f"(min {min_psnr}); diff written to {path}"
        )
    return m


def check_golden(got: np.ndarray, name: str, **tol: float) -> object:
    """Compare with tests/golden/<name>.png; VKPARALLAX_UPDATE_GOLDENS=1 rewrites it."""
    path = GOLDEN / f"{name}.png"
    if os.environ.get("VKPARALLAX_UPDATE_GOLDENS") == "1":
        GOLDEN.mkdir(exist_ok=True)
        Image.fromarray(got, "RGBA").save(path)
    assert path.exists(), f"missing golden {path}: run with VKPARALLAX_UPDATE_GOLDENS=1"
    want = np.asarray(Image.open(path).convert("RGBA"))
    return assert_close(got, want, f"golden-{name}", **tol)
