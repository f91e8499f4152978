"""The preview shapes of spec §6 as numbers the host needs: which shapes exist, the world
length R of one texture repeat, how deep the shell may be, the bounding radius and the
preview camera. The geometry itself (intersection, inverse mapping, marching) lives in the
shader (glsl/shape*.glsl) and, independently, in the numpy reference; both read R from here
so the two agree on the units of height_scale."""

from __future__ import annotations

import math

SHAPES = ("quad", "sphere", "cube", "cylinder", "torus")
"""--shape names; `quad` is spec §1's square (the default)."""

CLOSED = SHAPES[1:]
"""The analytic closed shapes."""

SHAPE_IDS = {name: i for i, name in enumerate(SHAPES)}
"""--shape name -> the shape kernel's SHAPE specialization constant."""

HALF_THICKNESS = {"sphere": 1.0, "cube": 1.0, "cylinder": 1.0, "torus": 0.4}
"""The shell depth height_scale * R must stay below (else the inset would vanish)."""

BOUNDING_RADIUS = {"sphere": 1.0, "cube": math.sqrt(3.0), "cylinder": math.sqrt(2.0), "torus": 1.4}
"""Radius of the smallest origin-centred sphere holding the shape."""

PREVIEW_FOV = 45.0
PREVIEW_TARGET = (0.0, 0.0, 0.0)


def repeat_length(shape: str, tiling: float) -> float:
    """R: the world length of one texture repeat along u on the shape's reference line
    (the quad: 2 / tiling)."""
    t = float(tiling)
    return {
        "quad": 2.0 / t,
        "sphere": math.pi / t,
        "cube": 2.0 / t,
        "cylinder": 2.0 * math.pi / (3.0 * t),
        "torus": 0.4 * math.pi / t,
    }[shape]


def preview_eye(shape: str) -> tuple[float, float, float]:
    """The preview camera's position: 3 * bounding radius along normalize(1, 1, 2)."""
    r = 3.0 * BOUNDING_RADIUS[shape] / math.sqrt(6.0)
    return (r, r, 2.0 * r)


def preview_camera(shape: str) -> dict[str, tuple[float, float, float] | float]:
    """eye, target and fov of the preview camera that frames a closed shape whole."""
    return {"eye": preview_eye(shape), "target": PREVIEW_TARGET, "fov": PREVIEW_FOV}


def pole_camera(shape: str) -> dict[str, tuple[float, float, float] | float]:
    """eye, target and fov of a camera looking down at a closed shape's +y pole (the sphere's
    pole, the cylinder's cap, the cube's top face, the torus' hole) from the preview
    distance, tilted 15 degrees toward +z (straight down the view would meet the camera's up
    vector): where the sphere's u step and the rims' footprints are largest
    (tools/figures/specks.py)."""
    d, a = 3.0 * BOUNDING_RADIUS[shape], math.radians(15.0)
    return {
        "eye": (0.0, d * math.cos(a), d * math.sin(a)),
        "target": PREVIEW_TARGET,
        "fov": PREVIEW_FOV,
    }


def shape_problem(
    shape: str, *, tiling: float, silhouette: bool, height_scale: float | None
) -> str | None:
    """Why these values cannot go with this shape (one line), or None when they can."""
    if shape == "quad":
        return None
    if silhouette:
        return (
            f"bad value silhouette True (--silhouette) with --shape {shape}: a closed shape has "
            "no edges to clip; its silhouette is always the displaced outline"
        )
    if tiling % 1 != 0:
        return (
            f"bad value tiling {tiling:g} (--tiling) with --shape {shape}: expected a whole "
            "number (the mapping would have a seam)"
        )
    if height_scale is not None:
        depth = height_scale * repeat_length(shape, tiling)
        limit = HALF_THICKNESS[shape]
        most = limit / repeat_length(shape, tiling)
        if depth >= limit:
            return (
                f"bad value height_scale {height_scale:g} (--height-scale) with --shape {shape} "
                f"and --tiling {tiling:g}: the shell would be {depth:g} deep, expected less than "
                f"the shape's half thickness {limit:g} (height_scale < {most:g})"
            )
    return None


def screen_rect(
    eye: tuple[float, float, float],
    basis: tuple,
    tan_half_fov: float,
    width: int,
    height: int,
    radius: float,
) -> tuple[int, int, int, int]:
    """Pixels (x0, y0, x1, y1), end exclusive, holding every pixel whose ray can meet the
    origin-centred sphere of `radius` (the shape's bounding sphere), seen by the pinhole
    camera at `eye` with basis (forward, right, up) (vkparallax.camera): its tangent planes
    through the eye that contain the up (right) axis give the extent along right (up). The
    whole image where the eye is too close to tell; (0, 0, 0, 0) when it is behind."""
    forward, right, up = (tuple(float(c) for c in v) for v in basis)

    def dot(a: tuple, b: tuple) -> float:
        return sum(x * y for x, y in zip(a, b, strict=True))

    c = tuple(-e for e in eye)  # the origin in camera terms
    cx, cy, cz = dot(c, right), dot(c, up), dot(c, forward)
    full = (0, 0, width, height)
    aspect = width / height
    extent = []
    for lateral in (cx, cy):
        d = math.hypot(lateral, cz)
        if d <= radius * 1.0001:
            return full
        mid, half = math.atan2(lateral, cz), math.asin(radius / d)
        lo, hi = mid - half, mid + half
        if hi <= -math.pi / 2 or lo >= math.pi / 2:
            return (0, 0, 0, 0)
        if lo <= -math.pi / 2 or hi >= math.pi / 2:
            return full
        extent.append((math.tan(lo), math.tan(hi)))
    (xl, xh), (yl, yh) = extent
    x0 = (xl / (aspect * tan_half_fov) + 1) * width / 2
    x1 = (xh / (aspect * tan_half_fov) + 1) * width / 2
    y0 = (1 - yh / tan_half_fov) * height / 2
    y1 = (1 - yl / tan_half_fov) * height / 2
    ix0, iy0 = max(0, math.floor(x0) - 1), max(0, math.floor(y0) - 1)
    ix1, iy1 = min(width, math.ceil(x1) + 1), min(height, math.ceil(y1) + 1)
    if ix0 >= ix1 or iy0 >= iy1:
        return (0, 0, 0, 0)
    return (ix0, iy0, ix1, iy1)
