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


def preview_camera(shape: str) -> dict[str, object]:
    """eye, target and fov of the preview camera that frames a closed shape whole."""
    return {"eye": preview_eye(shape), "target": PREVIEW_TARGET, "fov": PREVIEW_FOV}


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
