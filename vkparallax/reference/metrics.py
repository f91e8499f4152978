"""How far one render is from another: image metrics (PSNR, absolute errors, share of pixels
over a threshold), hit metrics against the exact hit (texture-coordinate error in height-map
texels, share of hits on the wrong surface layer), and magnified diff images.
Definitions: docs/reference.md."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..errors import UsageError
from ..hits import Hits
from ..textures.material import Material
from .exact import first_crossing

DEFAULT_THRESHOLD = 8
"""Max channel error (of 255) above which a pixel counts as different."""

LAYER_TOLERANCE = 0.005
"""Wrong-layer tolerance as a fraction of height_scale (just over one 8-bit height step)."""


@dataclass
class ImageMetrics:
    """a vs b over the R, G, B and alpha channels of all pixels (errors in 0..255 units)."""

    psnr: float  # dB, 10*log10(255^2 / MSE); inf when identical
    max_abs: int
    mean_abs: float
    share_over: float  # share of pixels whose largest channel error > threshold
    threshold: int
    pixels: int

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class HitMetrics:
    """A method's hits vs the exact hits, over the pixels that hit the quad in both.

    uv_err_*: distance between the two final uvs in height-map texels.
    depth_err_mean: mean |depth - exact depth| as a fraction of height_scale.
    wrong_layer_share: share of those pixels whose hit is on a later crossing of the ray with
        the height field than the first one (see `wrong_layer`).
    psnr: image PSNR of the method's image against the exact one.
    """

    uv_err_mean: float
    uv_err_p95: float
    uv_err_max: float
    depth_err_mean: float
    wrong_layer_share: float
    psnr: float
    pixels: int

    def as_dict(self) -> dict:
        return asdict(self)


def _rgba(img: np.ndarray, what: str) -> np.ndarray:
    """(H, W, 4) int32 of an 8-bit RGB or RGBA image; no alpha counts as opaque (255)."""
    a = np.asarray(img)
    if a.ndim != 3 or a.shape[2] not in (3, 4):
        raise UsageError(f"{what} has shape {a.shape}: expected an (H, W, 3|4) image")
    if a.shape[2] == 3:
        a = np.dstack([a, np.full(a.shape[:2], 255, a.dtype)])
    return a.astype(np.int32)


def image_metrics(
    a: np.ndarray, b: np.ndarray, *, threshold: int = DEFAULT_THRESHOLD
) -> ImageMetrics:
    """PSNR, max/mean absolute error and share of pixels over `threshold` of two 8-bit images
    of the same size, over all four channels (RGBA; an image without alpha is opaque)."""
    x, y = _rgba(a, "image A"), _rgba(b, "image B")
    if x.shape != y.shape:
        raise UsageError(
            f"images differ in size: {x.shape[1]}x{x.shape[0]} vs {y.shape[1]}x{y.shape[0]}"
        )
    err = np.abs(x - y)
    mse = float((err.astype(np.float64) ** 2).mean()) if err.size else 0.0
    pixels = x.shape[0] * x.shape[1]
    return ImageMetrics(
        psnr=math.inf if mse == 0 else 10 * math.log10(255.0**2 / mse),
        max_abs=int(err.max()) if err.size else 0,
        mean_abs=float(err.mean()) if err.size else 0.0,
        share_over=float((err.max(axis=-1) > threshold).mean()) if pixels else 0.0,
        threshold=int(threshold),
        pixels=pixels,
    )


def wrong_layer(
    hits: Hits,
    exact_hits: Hits,
    material: Material,
    *,
    height_scale: float | None = None,
    tolerance: float = LAYER_TOLERANCE,
) -> np.ndarray:
    """(H, W) bool: the method's hit lies on a different (later) crossing of the ray with the
    height field than the first one.

    With d, d_e the method's and the exact depth and tol = tolerance*height_scale: d > d_e + tol
    AND somewhere on the straight segment from the exact hit point (uv_e, d_e) to the method's
    (uv, d) the segment is in the air at least tol above the height field (level 0, bilinear):
    the ray left the first solid it entered, so the method tunnelled through it. For a method
    that marches along the eye ray the segment *is* the ray. A hit short of the exact one is
    never on another layer (nothing lies between the eye and the first crossing)."""
    hs = float(material.height_scale if height_scale is None else height_scale)
    tol = tolerance * hs
    both = _both(hits, exact_hits)
    out = np.zeros(both.shape, bool)
    d = hits.depth[both].astype(np.float64)
    de = exact_hits.depth[both].astype(np.float64)
    deeper = d > de + tol
    if not deeper.any() or hs == 0:
        return out
    uv = hits.uv[both][deeper].astype(np.float64)
    uve = exact_hits.uv[both][deeper].astype(np.float64)
    d, de = d[deeper], de[deeper]
    step = (uv - uve) / (d - de)[:, None]
    heights = material.texture_levels()["height"].as_float(0)[..., 0]
    _, air = first_crossing(
        heights, uve - de[:, None] * step, step, de, d, hs, solid=False, margin=tol
    )
    sel = np.flatnonzero(both)[np.flatnonzero(deeper)[air]]
    out.flat[sel] = True
    return out


def hit_metrics(
    hits: Hits,
    exact_hits: Hits,
    material: Material,
    *,
    height_scale: float | None = None,
    tolerance: float = LAYER_TOLERANCE,
    where: np.ndarray | None = None,
    shape: str = "quad",
) -> HitMetrics:
    """A method's hits against the exact hits of the same scene (see HitMetrics).

    height_scale: the one both renders used (default the material's).
    where: optional (H, W) bool, restrict the hit statistics to these pixels (e.g.
        `texture_lod(...) <= 0`, where marching samples level 0 like the exact hit).
        The PSNR is always over the whole image.
    shape: the scene's shape. On a closed shape uv differences are taken modulo one repeat
        (the mapping's uv jumps by whole repeats at its seams, where two renders may land on
        either side), and wrong_layer_share, defined on the quad's height field, is NaN."""
    hs = float(material.height_scale if height_scale is None else height_scale)
    both = _both(hits, exact_hits)
    if where is not None:
        both = both & np.asarray(where, bool)
    n = int(both.sum())
    if n:
        err = uv_error(hits, exact_hits, material, shape=shape)[both]
        derr = np.abs(hits.depth[both].astype(np.float64) - exact_hits.depth[both])
        if shape == "quad":
            layer = wrong_layer(hits, exact_hits, material, height_scale=hs, tolerance=tolerance)
            # (wrong_layer looks at every pixel hit in both; `both` may be narrower)
            layer_share = float(layer[both].mean())
        else:
            layer_share = math.nan
        stats = (
            float(err.mean()),
            float(np.percentile(err, 95)),
            float(err.max()),
            float(derr.mean() / hs) if hs > 0 else 0.0,
            layer_share,
        )
    else:
        stats = (0.0, 0.0, 0.0, 0.0, 0.0)
    psnr = image_metrics(hits.image, exact_hits.image).psnr
    return HitMetrics(*stats, psnr=psnr, pixels=n)


def uv_error(
    hits: Hits, exact_hits: Hits, material: Material, *, shape: str = "quad"
) -> np.ndarray:
    """(H, W) distance between the two final uvs in height-map texels (NaN where either
    missed); on a closed shape modulo one repeat (see hit_metrics)."""
    wh = np.asarray(material.texture_levels()["height"].size, np.float64)
    duv = hits.uv.astype(np.float64) - exact_hits.uv.astype(np.float64)
    if shape != "quad":
        duv = duv - np.round(duv)
    return np.sqrt(((duv * wh) ** 2).sum(-1))


@dataclass
class ShapeErrors:
    """A render of a closed shape against the exact hit of the same scene.

    psnr: of the whole image (dB). within: share of the pixels hit by either render whose uv
    is within `tolerance` height-map texels of the exact hit's (a pixel only one of them hits
    counts as outside). outline: pixels hit by exactly one of them."""

    psnr: float
    within: float
    outline: int

    def as_dict(self) -> dict:
        return asdict(self)


def shape_errors(
    hits: Hits, exact_hits: Hits, material: Material, shape: str, *, tolerance: float = 0.5
) -> ShapeErrors:
    """How far `hits` is from the exact hits on a closed shape (see ShapeErrors)."""
    err = uv_error(hits, exact_hits, material, shape=shape)
    with np.errstate(invalid="ignore"):
        close = hits.mask & exact_hits.mask & (err < tolerance)
    either = int((hits.mask | exact_hits.mask).sum())
    return ShapeErrors(
        psnr=image_metrics(hits.image, exact_hits.image).psnr,
        within=float(close.sum()) / either if either else 1.0,
        outline=int((hits.mask != exact_hits.mask).sum()),
    )


def _both(a: Hits, b: Hits) -> np.ndarray:
    if a.mask.shape != b.mask.shape:
        raise UsageError(f"hits differ in size: {a.mask.shape} vs {b.mask.shape}")
    with np.errstate(invalid="ignore"):
        ok = (
            a.mask
            & b.mask
            & np.isfinite(a.uv).all(-1)
            & np.isfinite(b.uv).all(-1)
            & np.isfinite(a.depth)
            & np.isfinite(b.depth)
        )
    return ok


def diff_image(a: np.ndarray, b: np.ndarray, magnify: float = 8.0) -> np.ndarray:
    """(H, W, 4) uint8, opaque: |a - b| per colour channel times `magnify`, clipped; an alpha
    difference lifts all three channels (shows grey), so it is never invisible."""
    x, y = _rgba(a, "image A"), _rgba(b, "image B")
    if x.shape != y.shape:
        raise UsageError(f"images differ in size: {x.shape} vs {y.shape}")
    err = np.abs(x - y)
    out = np.full(x.shape[:2] + (4,), 255, np.uint8)
    rgb = np.maximum(err[..., :3], err[..., 3:4])
    out[..., :3] = np.clip(rgb * float(magnify), 0, 255).astype(np.uint8)
    return out


def write_diff_image(
    a: np.ndarray, b: np.ndarray, path: str | Path, magnify: float = 8.0, *, panels: bool = False
) -> Path:
    """Write the magnified difference of a and b as a PNG (atomically); with panels=True the
    image is [a | b | diff] side by side, for reading a failed test at a glance."""
    from ..imageio.write import rgba_png_writer
    from ..output import atomic_write

    img = diff_image(a, b, magnify)
    if panels:

        def rgba(x: np.ndarray) -> np.ndarray:
            x = np.asarray(x, np.uint8)
            return x if x.shape[2] == 4 else np.dstack([x, np.full(x.shape[:2], 255, np.uint8)])

        img = np.concatenate([rgba(a), rgba(b), img], axis=1)
    path = Path(path)
    atomic_write(path, rgba_png_writer(img))
    return path


SPECK_THRESHOLD = 48
"""Max channel difference (of 255) that makes a pixel stand out in speck_mask."""


def _closest_neighbour(img: np.ndarray) -> np.ndarray:
    """(H, W) the smallest max-channel difference between each pixel and its 8 neighbours
    (the image's edge repeated)."""
    c = img[..., :3].astype(np.int32)
    h, w = c.shape[:2]
    pad = np.pad(c, ((1, 1), (1, 1), (0, 0)), mode="edge")
    out = np.full((h, w), np.iinfo(np.int32).max, np.int32)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dy or dx:
                q = pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
                out = np.minimum(out, np.abs(q - c).max(-1))
    return out


def speck_mask(
    got: np.ndarray, want: np.ndarray, *, threshold: int = SPECK_THRESHOLD
) -> np.ndarray:
    """(H, W) the specks of image `got` against the reference image `want` (RGB(A) uint8 of
    one size): pixels that differ by more than `threshold` (max channel) from the reference's
    pixel and from every one of their 8 neighbours, where the reference's pixel does not stand
    out of its own neighbours so (a lone pixel there is detail, not a speck). A march error
    of a few pixels is no speck; a single pixel of the wrong surface (the undisplaced shape
    past the outline, a hole through it) is. tools/figures/specks.py counts them."""
    if got.shape != want.shape:
        raise UsageError(f"images differ in size: {got.shape} vs {want.shape}")
    far = np.abs(got[..., :3].astype(np.int32) - want[..., :3].astype(np.int32)).max(-1)
    return (
        (far > threshold)
        & (_closest_neighbour(got) > threshold)
        & (_closest_neighbour(want) <= threshold)
    )


def lone_hits(mask: np.ndarray) -> np.ndarray:
    """(H, W) the hit pixels of a closed shape's render none of whose 8 neighbours is hit:
    a pixel of surface alone in the background, which a displaced shape at a few texels a
    pixel does not make (the LOD fade drew the undisplaced shape past the outline there;
    docs/shapes.md, "Specks"). No reference needed."""
    m = np.asarray(mask, bool)
    h, w = m.shape
    pad = np.pad(m, 1)
    near = np.zeros((h, w), bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dy or dx:
                near |= pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
    return m & ~near
