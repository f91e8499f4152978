"""Render passes (`--passes`, docs/spec.md §7.7): what the shading used at each pixel's hit,
besides the colour, as layers of the .exr output or as PNGs beside the image. (Above
vkparallax.output, whose writers it uses and which never imports it; imported lazily, so the
renderer's import does not pull in the image writers.)

Both renderers produce the same layers (Hits.passes): the Vulkan shaders write them into
their own buffer when asked (glsl/passes.glsl), the numpy reference computes them from its
own lookups (vkparallax/reference/passes.py). Every layer is NaN where the ray misses (the
EXR keeps it so; a PNG marks those pixels with alpha 0, the depth PNG with 65535):

- albedo    (H, W, 3): the linear base colour the shading used at the (displaced) hit: pbr's
            colour texel decoded from sRGB (the shader's curve), lab's texel as it is.
- normal    (H, W, 3): the unit shading normal in world space (the quad's tangent frame T =
            +x, B = +z, N = +y; a shape's region frame); the surface normal without bump.
- depth     (H, W):    what --depth-out writes: the hit's depth below the surface in UV
            units (0 without parallax; a shape's in units of its repeat length).
- ao        (H, W):    the ORM map's occlusion (R) the pbr environment term is scaled by; 1
            without an ORM map and under lab (it has no AO).
- occlusion (H, W):    the relief's visibility of the environment the pbr shading applies
            (--environment-occlusion, docs/pbr.md); 1 where it is off: lab, no environment.

`view` and `serve` show one pass at a time (--pass NAME, SHOWN): shown_pixels gives the pixels
they show, the PNG writer's own (pass_pixels), so what they show is what `render` writes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .errors import UsageError
from .tonemap import quantise, shader_srgb_encode

if TYPE_CHECKING:
    from .imageio.encode import Encoding

PASSES = ("albedo", "normal", "depth", "ao", "occlusion")
"""Every pass, in the order they are written."""

EXR_CHANNELS = {
    "albedo": ("R", "G", "B"),
    "normal": ("X", "Y", "Z"),
    "depth": ("Z",),
    "ao": ("Y",),
    "occlusion": ("Y",),
}
"""Each pass's channels in an .exr: layer `albedo` has albedo.R, albedo.G, albedo.B, ..."""

Layers = Mapping[str, np.ndarray]


def parse_passes(text: str) -> tuple[str, ...]:
    """The passes of a --passes value: a comma list of PASSES names or `all` (UsageError,
    one line, for anything else; duplicates are dropped, the order is PASSES')."""
    names = [t.strip().lower() for t in str(text).split(",")]
    if names == ["all"]:
        return PASSES
    bad = [n for n in names if n not in PASSES]
    if bad or not names:
        raise UsageError(
            f"bad value --passes {text}: expected a comma list of {', '.join(PASSES)} or all"
        )
    return tuple(n for n in PASSES if n in names)


def pass_layers(raw: np.ndarray, depth: np.ndarray, mask: np.ndarray) -> dict[str, np.ndarray]:
    """The layers of the Vulkan renderer's pass buffer, (H, W, 8) float32 per pixel (albedo,
    AO, normal, visibility: glsl/passes.glsl), with the aux buffer's depth and coverage: what
    layers_of makes of the values at the hits, by whole-image selects (no gather and
    scatter of the hit pixels; BENCHMARKS.md, "Render passes in animate, preview, bench")."""
    hit, nan = mask[..., None], np.float32(np.nan)
    out = {
        "albedo": np.where(hit, raw[..., 0:3], nan).astype(np.float32, copy=False),
        "normal": np.where(hit, raw[..., 4:7], nan).astype(np.float32, copy=False),
        "depth": np.where(mask, depth, nan).astype(np.float32, copy=False),
        "ao": np.where(mask, raw[..., 3], nan).astype(np.float32, copy=False),
        "occlusion": np.where(mask, raw[..., 7], nan).astype(np.float32, copy=False),
    }
    return {n: out[n] for n in PASSES}


def layers_of(
    mask: np.ndarray,
    albedo: np.ndarray,
    normal: np.ndarray,
    ao: np.ndarray,
    occlusion: np.ndarray,
    depth: np.ndarray,
) -> dict[str, np.ndarray]:
    """Every pass as (H, W[, 3]) float32, NaN off the surface, from the values at the hits
    (`mask`'s True pixels in row order) and the (H, W) depth image."""
    out: dict[str, np.ndarray] = {}
    for name, v in (("albedo", albedo), ("normal", normal), ("ao", ao), ("occlusion", occlusion)):
        v = np.asarray(v, np.float32)
        img = np.full(mask.shape + v.shape[1:], np.nan, np.float32)
        img[mask] = v
        out[name] = img
    out["depth"] = np.where(mask, depth, np.nan).astype(np.float32)
    return {n: out[n] for n in PASSES}


def exr_channels(layers: Layers | None, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The .exr channels of the passes `names` (EXR_CHANNELS) as (H, W) float32 planes, from
    Hits.passes (`layers`; None: no passes were rendered, so `names` must be empty)."""
    if not names:
        return {}
    if layers is None:
        raise ValueError("exr_channels: the render has no passes (render_hits(passes=True))")
    out = {}
    for name in names:
        img = layers[name]
        planes = img[..., None] if img.ndim == 2 else img
        for k, ch in enumerate(EXR_CHANNELS[name]):
            out[f"{name}.{ch}"] = planes[..., k]
    return out


def pass_paths(output: Path, names: tuple[str, ...]) -> dict[str, Path]:
    """The PNG beside an image output for each pass: x.png -> x.albedo.png, ... (none for an
    .exr, whose passes are its layers)."""
    from .imageio.write import is_hdr

    output = Path(output)
    if is_hdr(output) or not names:
        return {}
    return {n: output.with_name(f"{output.stem}.{n}.png") for n in names}


def check_passes(names: tuple[str, ...], output: Path, *, grid: bool = False) -> None:
    """UsageError, before any work, for passes that cannot be written: with -o - (stdout
    carries the image alone) or --grid (four renders, one set of passes would be a guess)."""
    from .output import is_stdout

    if not names:
        return
    if is_stdout(output):
        raise UsageError(
            "bad value --passes with -o -: stdout carries the image alone; give -o a file name"
        )
    if grid:
        raise UsageError(
            "bad value --passes with --grid: passes are one render's; expected no --grid"
        )


def pass_pixels(name: str, layers: Layers, *, pbr: bool, bit_depth: int = 8) -> np.ndarray:
    """(H, W, 4) RGBA (uint8, or uint16 for `bit_depth` 16) of a pass other than depth, as
    its PNG holds it: albedo as the colour map stores it (pbr: sRGB encoded), normal as
    0.5 + 0.5 n, ao and occlusion grey, alpha 0 off the surface."""
    img = layers[name]
    hit = np.isfinite(img if img.ndim == 2 else img[..., 0])
    v = np.nan_to_num(img if img.ndim == 3 else np.repeat(img[..., None], 3, -1), nan=0.0)
    if name == "albedo" and pbr:
        v = shader_srgb_encode(v)  # (the inverse of the shading's decode)
    elif name == "normal":
        v = 0.5 + 0.5 * v
    v = np.clip(v, 0.0, 1.0)
    top = (1 << bit_depth) - 1
    rgba = np.empty(img.shape[:2] + (4,), np.uint16 if bit_depth == 16 else np.uint8)
    rgba[..., :3] = quantise(v, bit_depth)
    rgba[..., 3] = np.where(hit, top, 0)
    return rgba


def pass_rgba8(name: str, layers: Layers, *, pbr: bool, height_scale: float) -> np.ndarray:
    """(H, W, 4) uint8 of any pass, for an 8-bit picture of it (a clip's frames, a
    preview's row, what `view` and `serve` show): pass_pixels at 8 bits; depth as the 16-bit
    depth PNG's grey in 8 bits, round(v / 257) (0 at the surface, 255 at the deepest and off
    the surface), alpha 0 off the surface."""
    if name != "depth":
        return pass_pixels(name, layers, pbr=pbr)
    from .imageio.write import depth_png_values

    d = layers["depth"]
    q = depth_png_values(d, height_scale)  # (65535 off the surface: white)
    rgba = np.empty(d.shape + (4,), np.uint8)
    rgba[..., :3] = ((q.astype(np.uint32) + 128) // 257).astype(np.uint8)[..., None]
    rgba[..., 3] = np.where(np.isfinite(d), 255, 0)
    return rgba


def png_writer(
    name: str,
    layers: Layers,
    *,
    pbr: bool,
    height_scale: float,
    bit_depth: int = 8,
    encoding: Encoding | None = None,
) -> Callable[[Path], None]:
    """The write(tmp) of one pass as a PNG: pass_pixels at 8 or 16 bits (`bit_depth`);
    depth as --depth-out's 16-bit PNG (depth / height_scale * 65534, 65535 off the
    surface)."""
    from .imageio.write import depth_writer, image_writer, png16_writer

    if name == "depth":
        return depth_writer(layers[name], height_scale, Path("depth.png"))
    rgba = pass_pixels(name, layers, pbr=pbr, bit_depth=bit_depth)
    if bit_depth == 16:
        return png16_writer(rgba, encoding)
    return image_writer(rgba, Path(f"{name}.png"), encoding)


SHOWN = ("image", *PASSES)
"""What `view` and `serve` can show: the shaded image, or one pass (--pass, the A key)."""


def parse_shown(text: str, what: str = "--pass") -> str:
    """A --pass value: `image` or one of PASSES (UsageError, one line, for anything else)."""
    name = str(text).strip().lower()
    if name not in SHOWN:
        shown = str(text)[:40]
        raise UsageError(f"bad value {what} {shown}: expected one of {', '.join(SHOWN)}")
    return name


def shown_pixels(name: str, layers: Layers, *, pbr: bool, height_scale: float) -> np.ndarray:
    """The (H, W, 4) uint8 image `view` and `serve` show for pass `name`: pass_rgba8, the 8-bit
    PNG's pixels that `render --passes NAME` writes; depth opaque (white off the surface)."""
    rgba = pass_rgba8(name, layers, pbr=pbr, height_scale=height_scale)
    if name == "depth":
        rgba[..., 3] = 255
    return rgba
