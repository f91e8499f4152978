"""The diffuse environment term of `--shading pbr` (spec §7) as a polynomial in the normal:
irradiance / pi at the unit world normal n is the sum of TERMS (monomials x^a y^b z^c of n,
degree <= DEGREE) times RGB coefficients, evaluated in the shader from the parameter block
instead of a texture tap and its direction mapping per pixel. On the sphere the polynomials of
degree <= 2 span the spherical harmonics of bands 0-2, so DEGREE 2 is the classic L2
irradiance of Ramamoorthi and Hanrahan (2001); DEGREE 4 adds band 4 (band 3 of the clamped
cosine is zero), which cuts the truncation's ringing under small bright lights (measured in
docs/pbr.md).

`fit`: the exact irradiance / pi (the cosine-weighted mean radiance over the SRC_W x SRC_H
source texels, normalised by the weights' own sum, so a constant environment gives exactly
that constant) at the FIT_W x FIT_H equirect texel directions, fitted by weighted least
squares (weights: solid angles); the environment's own frame. `world_coefficients`: the same
polynomial turned by --environment-rotation (refitted exactly: a rotated polynomial of degree
<= DEGREE on the sphere is again one)."""

from __future__ import annotations

import functools

import numpy as np

from .equirect import texel_directions

DEGREE = 2
FIT_W, FIT_H = 64, 32


def _terms(degree: int) -> tuple[tuple[int, int, int], ...]:
    # (a, b, c) of x^a y^b z^c: y at most once (y^2 = 1 - x^2 - z^2 on the sphere)
    out = []
    for b in (0, 1):
        for t in range(degree + 1 - b):
            for a in range(t, -1, -1):
                out.append((a, b, t - a))
    return tuple(sorted(out, key=lambda e: (sum(e), e[1], -e[0])))


TERMS = _terms(DEGREE)
"""The polynomial's monomials (a, b, c): x^a y^b z^c, in glsl/pbr.glsl's order."""
N_TERMS = len(TERMS)


def monomials(d: np.ndarray) -> np.ndarray:
    """(N, N_TERMS) the TERMS at unit directions (N, 3)."""
    d = np.asarray(d, np.float64)
    return np.stack([d[:, 0] ** a * d[:, 1] ** b * d[:, 2] ** c for a, b, c in TERMS], axis=-1)


@functools.cache
def _fit_points() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    d, w = texel_directions(FIT_W, FIT_H)
    m = monomials(d) * np.sqrt(w)[:, None]
    return d, np.sqrt(w), np.linalg.pinv(m)


def exact(
    radiance: np.ndarray, dirs: np.ndarray, solid_angle: np.ndarray, n: np.ndarray
) -> np.ndarray:
    """(N, 3) irradiance / pi at unit normals n (N, 3) by the cosine-weighted mean over the
    source texels (radiance (M, 3) at directions (M, 3) with solid angles (M,))."""
    out = np.empty((len(n), 3))
    for i in range(0, len(n), 512):
        w = np.maximum(n[i : i + 512] @ dirs.T, 0.0) * solid_angle
        out[i : i + 512] = (w @ radiance) / w.sum(-1, keepdims=True)
    return out


def fit(radiance: np.ndarray, dirs: np.ndarray, solid_angle: np.ndarray) -> np.ndarray:
    """(N_TERMS, 3) coefficients of irradiance / pi in the environment's frame."""
    d, sw, pinv = _fit_points()
    target = exact(np.asarray(radiance, np.float64), dirs, solid_angle, d)
    return pinv @ (target * sw[:, None])


def world_coefficients(coef: np.ndarray, cos: float = 1.0, sin: float = 0.0) -> np.ndarray:
    """(N_TERMS, 3) the polynomial in world normals of an environment turned by
    --environment-rotation (cos, sin: the shader's env_cos, env_sin; the environment is
    looked up at r = (c x + s z, y, -s x + c z))."""
    if cos == 1.0 and sin == 0.0:
        return np.asarray(coef, np.float64)
    d, sw, pinv = _fit_points()
    r = np.stack([cos * d[:, 0] + sin * d[:, 2], d[:, 1], -sin * d[:, 0] + cos * d[:, 2]], -1)
    return pinv @ ((monomials(r) @ coef) * sw[:, None])


def evaluate(coef: np.ndarray, n: np.ndarray) -> np.ndarray:
    """(N, 3) irradiance / pi at unit world normals (N, 3): the shader's sum, clamped at 0."""
    return np.maximum(monomials(n) @ coef, 0.0)
