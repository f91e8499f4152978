"""Writing rendered images: atomically (temp file + rename), PNG by default, and the
labelled 2x2 grid of the seed's figure 4."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .errors import UsageError

MODE_LABELS = {
    0: "0: no bump, no parallax",
    1: "1: parallax only",
    2: "2: bump only",
    3: "3: bump + parallax",
}


def save_image(rgba: np.ndarray, path: Path) -> None:
    """Save (H, W, 4) uint8 to `path` (format from the extension), atomically."""
    from .cli.common import atomic_write

    path = Path(path)
    fmt = Image.registered_extensions().get(path.suffix.lower())
    if fmt is None:
        raise UsageError(f"bad output name {path}: expected an image extension such as .png")
    img = Image.fromarray(np.ascontiguousarray(rgba), "RGBA")
    if fmt in ("JPEG", "BMP"):
        img = img.convert("RGB")
    atomic_write(path, lambda tmp: img.save(tmp, format=fmt))


def grid(images: dict[int, np.ndarray], labels: dict[int, str] | None = None) -> np.ndarray:
    """Four (H, W, 4) images in a labelled 2x2 grid (mode 0 top left, 3 bottom right)."""
    labels = labels or MODE_LABELS
    h, w = images[0].shape[:2]
    out = Image.new("RGBA", (2 * w, 2 * h))
    try:
        font = ImageFont.load_default(size=max(12, h // 24))
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    for k, im in images.items():
        tile = Image.fromarray(im, "RGBA")
        d = ImageDraw.Draw(tile)
        pad = max(4, h // 60)
        box = d.textbbox((pad, pad), labels[k], font=font)
        d.rectangle(
            (box[0] - pad // 2, box[1] - pad // 2, box[2] + pad // 2, box[3] + pad // 2),
            fill=(0, 0, 0, 255),
        )
        d.text((pad, pad), labels[k], fill=(255, 255, 255, 255), font=font)
        out.paste(tile, ((k % 2) * w, (k // 2) * h))
    return np.asarray(out)
