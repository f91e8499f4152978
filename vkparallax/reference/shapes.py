"""The closed preview shapes of spec §6 in numpy, written from the shape conventions alone
(not from the shader): for a point p near a shape, its inverse mapping (region, uv, depth
below the base surface, tangent frame T, B, N with B = T x N), R (the world length of one
texture repeat on the reference line), and the world length of one unit of u and of v at a
base-surface point, from which the reference derives each shape's texture footprint.

Shapes are centred at the origin: sphere radius 1; cube [-1, 1]^3; cylinder radius 1,
y in [-1, 1], with caps; torus in the y = 0 plane, radii 1 and 0.4. `t` is the tiling, a
positive integer on a closed shape. R and the shell's limit come from vkparallax.shapes,
shared with the GPU path so both agree on the units of height_scale."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..shapes import HALF_THICKNESS, repeat_length

TUBE = HALF_THICKNESS["torus"]
"""The torus' tube radius (its major radius is 1)."""


@dataclass
class Located:
    """The inverse mapping of N points: region (N,) int, uv (N, 2), depth (N,) (positive
    inside the base surface; world units)."""

    region: np.ndarray
    uv: np.ndarray
    depth: np.ndarray


def locate(shape: str, p: np.ndarray, t: float) -> Located:
    """(region, uv, depth) of points p (N, 3) on `shape` with tiling t."""
    return _LOCATE[shape](p, float(t))


def frame(shape: str, p: np.ndarray, region: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rows T, B, N: the tangent frame of `region` at points p (N, 3)."""
    return _FRAME[shape](p, region)


def uv_lengths(shape: str, p: np.ndarray, region: np.ndarray, t: float) -> np.ndarray:
    """(N, 2) world length of one unit of u and of v at base-surface points p (the norms of
    dp/du and dp/dv; dp/du is along T, dp/dv along B)."""
    return _LENGTHS[shape](p, region, float(t))


# -- sphere --------------------------------------------------------------------------------------
def _sphere_locate(p: np.ndarray, t: float) -> Located:
    r = np.linalg.norm(p, axis=-1)
    phi = np.arctan2(p[:, 0], p[:, 2])
    with np.errstate(invalid="ignore", divide="ignore"):
        theta = np.arccos(np.clip(p[:, 1] / r, -1.0, 1.0))
    theta = np.nan_to_num(theta, nan=0.5 * math.pi)
    uv = np.stack([t * (phi + math.pi) / math.pi, t * theta / math.pi], axis=-1)
    return Located(np.zeros(len(p), np.int64), uv, 1.0 - r)


def _sphere_frame(p: np.ndarray, region: np.ndarray) -> np.ndarray:
    n = p / np.linalg.norm(p, axis=-1, keepdims=True)
    phi = np.arctan2(p[:, 0], p[:, 2])
    tt = np.stack([np.cos(phi), np.zeros_like(phi), -np.sin(phi)], axis=-1)
    return np.stack([tt, np.cross(tt, n), n], axis=1)


def _sphere_lengths(p: np.ndarray, region: np.ndarray, t: float) -> np.ndarray:
    r = np.linalg.norm(p, axis=-1)
    sin_theta = np.hypot(p[:, 0], p[:, 2]) / r
    return np.stack([math.pi * r * sin_theta / t, np.full(len(p), math.pi / t) * r], axis=-1)


# -- cube ----------------------------------------------------------------------------------------
# Faces in the tie order of the conventions: +y, -y, +x, -x, +z, -z.
_CUBE_AXIS = np.array([1, 1, 0, 0, 2, 2])
_CUBE_SIGN = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
_CUBE_FRAMES = np.array(
    [
        [(1, 0, 0), (0, 0, 1), (0, 1, 0)],  # +y (the quad)
        [(1, 0, 0), (0, 0, -1), (0, -1, 0)],  # -y
        [(0, 0, -1), (0, -1, 0), (1, 0, 0)],  # +x
        [(0, 0, 1), (0, -1, 0), (-1, 0, 0)],  # -x
        [(1, 0, 0), (0, -1, 0), (0, 0, 1)],  # +z
        [(-1, 0, 0), (0, -1, 0), (0, 0, -1)],  # -z
    ],
    np.float64,
)


def _cube_locate(p: np.ndarray, t: float) -> Located:
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    depths = np.stack([1 - y, 1 + y, 1 - x, 1 + x, 1 - z, 1 + z], axis=-1)
    region = np.argmin(depths, axis=-1)  # first minimum: the tie order
    depth = depths[np.arange(len(p)), region]
    # u, v per face (columns in face order), then the region's pair.
    us = np.stack([x + 1, x + 1, 1 - z, z + 1, x + 1, 1 - x], axis=-1)
    vs = np.stack([z + 1, 1 - z, 1 - y, 1 - y, 1 - y, 1 - y], axis=-1)
    idx = np.arange(len(p))
    uv = np.stack([us[idx, region], vs[idx, region]], axis=-1) * (0.5 * t)
    return Located(region, uv, depth)


def _cube_frame(p: np.ndarray, region: np.ndarray) -> np.ndarray:
    return _CUBE_FRAMES[region]


def _cube_lengths(p: np.ndarray, region: np.ndarray, t: float) -> np.ndarray:
    return np.full((len(p), 2), 2.0 / t)


# -- cylinder ------------------------------------------------------------------------------------
def _cylinder_locate(p: np.ndarray, t: float) -> Located:
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    big_r = repeat_length("cylinder", t)
    depths = np.stack([1 - np.hypot(x, z), 1 - y, 1 + y], axis=-1)  # side, top, bottom
    region = np.argmin(depths, axis=-1)
    idx = np.arange(len(p))
    phi = np.arctan2(x, z)
    us = np.stack([3 * t * (phi + math.pi) / (2 * math.pi), (x + 1) / big_r, (x + 1) / big_r], -1)
    vs = np.stack([(1 - y) / big_r, (z + 1) / big_r, (1 - z) / big_r], -1)
    uv = np.stack([us[idx, region], vs[idx, region]], axis=-1)
    return Located(region, uv, depths[idx, region])


def _cylinder_frame(p: np.ndarray, region: np.ndarray) -> np.ndarray:
    phi = np.arctan2(p[:, 0], p[:, 2])
    zero, one = np.zeros_like(phi), np.ones_like(phi)
    side = np.stack(
        [
            np.stack([np.cos(phi), zero, -np.sin(phi)], -1),
            np.stack([zero, -one, zero], -1),
            np.stack([np.sin(phi), zero, np.cos(phi)], -1),
        ],
        axis=1,
    )
    caps = np.array(
        [
            [(1, 0, 0), (0, 0, 1), (0, 1, 0)],  # top
            [(1, 0, 0), (0, 0, -1), (0, -1, 0)],  # bottom
        ],
        np.float64,
    )
    out = side.copy()
    for k, cap in ((1, caps[0]), (2, caps[1])):
        out[region == k] = cap
    return out


def _cylinder_lengths(p: np.ndarray, region: np.ndarray, t: float) -> np.ndarray:
    return np.full((len(p), 2), repeat_length("cylinder", t))


# -- torus ---------------------------------------------------------------------------------------
def _torus_angles(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rho = np.hypot(p[:, 0], p[:, 2])
    return rho, np.arctan2(p[:, 0], p[:, 2]), np.arctan2(p[:, 1], rho - 1.0)


def _torus_locate(p: np.ndarray, t: float) -> Located:
    rho, phi, psi = _torus_angles(p)
    depth = TUBE - np.hypot(rho - 1.0, p[:, 1])
    u = 7 * t * (phi + math.pi) / (2 * math.pi)
    v = 2 * t * np.mod(0.5 * math.pi - psi, 2 * math.pi) / (2 * math.pi)
    return Located(np.zeros(len(p), np.int64), np.stack([u, v], -1), depth)


def _torus_frame(p: np.ndarray, region: np.ndarray) -> np.ndarray:
    _, phi, psi = _torus_angles(p)
    n = np.stack([np.cos(psi) * np.sin(phi), np.sin(psi), np.cos(psi) * np.cos(phi)], -1)
    tt = np.stack([np.cos(phi), np.zeros_like(phi), -np.sin(phi)], -1)
    return np.stack([tt, np.cross(tt, n), n], axis=1)


def _torus_lengths(p: np.ndarray, region: np.ndarray, t: float) -> np.ndarray:
    rho, _, _ = _torus_angles(p)
    tube = np.hypot(rho - 1.0, p[:, 1])
    return np.stack([rho * 2 * math.pi / (7 * t), tube * math.pi / t], -1)


_LOCATE = {
    "sphere": _sphere_locate,
    "cube": _cube_locate,
    "cylinder": _cylinder_locate,
    "torus": _torus_locate,
}
_FRAME = {
    "sphere": _sphere_frame,
    "cube": _cube_frame,
    "cylinder": _cylinder_frame,
    "torus": _torus_frame,
}
_LENGTHS = {
    "sphere": _sphere_lengths,
    "cube": _cube_lengths,
    "cylinder": _cylinder_lengths,
    "torus": _torus_lengths,
}
