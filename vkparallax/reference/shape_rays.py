"""Where rays meet a closed shape or its inset, vectorised over N rays (float64).

`entry(shape, inset, eye, dirs)` is the first t >= 0 at which the ray eye + t*dir is inside
the shape shrunk by `inset` (world units along the inward normal: a sphere of radius
1 - inset, a cube of half side 1 - inset, a cylinder of radius and half height 1 - inset, a
torus of tube radius 0.4 - inset) -- exactly the set depth(p) >= inset of the inverse
mapping in shapes.py. `span` is an interval of t that contains every point of the base
shape on the ray. Sphere, cube and cylinder are closed-form; the torus is sphere-traced on
its exact signed distance (depth is one), which cannot step over the surface, so the first
entry is never skipped however grazing the ray."""

from __future__ import annotations

import numpy as np

from .shapes import TUBE

TRACE_STEPS = 2000
"""Most sphere-tracing steps for a torus entry (grazing rays converge slowly)."""

TRACE_MIN_STEP = 1e-5
"""Smallest sphere-tracing step (world units): a ray can only skip a part of the torus whose
chord is shorter than this (at most ~1e-11 deep)."""

BISECT_STEPS = 40
"""Bisections of a bracketed entry (the bracket is at most a sphere-tracing step long)."""


def entry(shape: str, inset: float, eye: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """(N,) the first t >= 0 at which each ray is inside the inset shape; NaN if never."""
    if shape == "sphere":
        t0, t1 = _sphere(eye, dirs, 1.0 - inset)
    elif shape == "cube":
        t0, t1 = _box(eye, dirs, 1.0 - inset)
    elif shape == "cylinder":
        t0, t1 = _cylinder(eye, dirs, 1.0 - inset, 1.0 - inset)
    elif shape == "torus":
        return _torus_entry(eye, dirs, TUBE - inset)
    else:
        raise ValueError(f"unknown shape {shape!r}")
    ok = np.isfinite(t0) & (t1 >= 0) & (t0 <= t1)
    return np.where(ok, np.maximum(t0, 0.0), np.nan)


def span(shape: str, eye: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(t0, t1) (N,) bounding every point of the base shape on each ray (NaN: none)."""
    if shape == "sphere":
        t0, t1 = _sphere(eye, dirs, 1.0)
    elif shape == "cube":
        t0, t1 = _box(eye, dirs, 1.0)
    elif shape == "cylinder":
        t0, t1 = _cylinder(eye, dirs, 1.0, 1.0)
    else:
        t0, t1 = _cylinder(eye, dirs, 1.0 + TUBE, TUBE)
    ok = np.isfinite(t0) & (t1 >= 0) & (t0 <= t1)
    return np.where(ok, np.maximum(t0, 0.0), np.nan), np.where(ok, t1, np.nan)


def _sphere(eye: np.ndarray, d: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    b = d @ eye
    c = eye @ eye - r * r
    disc = b * b - c
    sq = np.sqrt(np.maximum(disc, 0.0))
    bad = disc < 0
    return np.where(bad, np.nan, -b - sq), np.where(bad, np.nan, -b + sq)


def _slab(e: float, d: np.ndarray, a: float) -> tuple[np.ndarray, np.ndarray]:
    """t interval where |e + t d| <= a along one axis (+-inf if parallel and inside)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = (-a - e) / d
        tb = (a - e) / d
    lo, hi = np.minimum(ta, tb), np.maximum(ta, tb)
    par = d == 0
    inside = abs(e) <= a
    lo = np.where(par, -np.inf if inside else np.nan, lo)
    hi = np.where(par, np.inf if inside else np.nan, hi)
    return lo, hi


def _box(eye: np.ndarray, d: np.ndarray, a: float) -> tuple[np.ndarray, np.ndarray]:
    lo = np.full(len(d), -np.inf)
    hi = np.full(len(d), np.inf)
    for k in range(3):
        a0, a1 = _slab(float(eye[k]), d[:, k], a)
        lo, hi = np.maximum(lo, a0), np.minimum(hi, a1)  # NaN propagates
    return lo, hi


def _cylinder(
    eye: np.ndarray, d: np.ndarray, r: float, half: float
) -> tuple[np.ndarray, np.ndarray]:
    """Radius r about the y axis, |y| <= half."""
    a = d[:, 0] ** 2 + d[:, 2] ** 2
    b = d[:, 0] * eye[0] + d[:, 2] * eye[2]
    c = eye[0] ** 2 + eye[2] ** 2 - r * r
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = b * b - a * c
        sq = np.sqrt(np.maximum(disc, 0.0))
        c0 = np.where(disc < 0, np.nan, (-b - sq) / a)
        c1 = np.where(disc < 0, np.nan, (-b + sq) / a)
    par = a == 0
    c0 = np.where(par, -np.inf if c <= 0 else np.nan, c0)
    c1 = np.where(par, np.inf if c <= 0 else np.nan, c1)
    s0, s1 = _slab(float(eye[1]), d[:, 1], half)
    return np.maximum(c0, s0), np.minimum(c1, s1)


def torus_distance(p: np.ndarray, tube: float) -> np.ndarray:
    """Signed distance of points (N, 3) to the torus of major radius 1 (negative inside)."""
    return np.hypot(np.hypot(p[:, 0], p[:, 2]) - 1.0, p[:, 1]) - tube


def _torus_entry(eye: np.ndarray, d: np.ndarray, tube: float) -> np.ndarray:
    """Sphere tracing with a floor on the step (TRACE_MIN_STEP), so grazing rays do not
    crawl; a step that lands inside brackets the entry, then bisection."""
    t0, t1 = _cylinder(eye, d, 1.0 + tube, tube)
    ok = np.isfinite(t0) & (t1 >= 0) & (t0 <= t1)
    out = np.full(len(d), np.nan)
    idx = np.flatnonzero(ok)
    t = np.maximum(t0[idx], 0.0)
    prev = t.copy()
    end = t1[idx]
    lo_all, hi_all, rows = [], [], []
    for _ in range(TRACE_STEPS):
        if not len(idx):
            break
        dist = torus_distance(eye + t[:, None] * d[idx], tube)
        inside = dist <= 0
        lo_all.append(prev[inside])
        hi_all.append(t[inside])
        rows.append(idx[inside])
        keep = ~inside & (t <= end)
        step = np.maximum(dist, TRACE_MIN_STEP)
        idx, prev, t, end = idx[keep], t[keep], (t + step)[keep], end[keep]
    if not rows:
        return out
    rows_a = np.concatenate(rows)
    lo, hi = np.concatenate(lo_all), np.concatenate(hi_all)
    for _ in range(BISECT_STEPS):
        mid = 0.5 * (lo + hi)
        ins = torus_distance(eye + mid[:, None] * d[rows_a], tube) <= 0
        hi = np.where(ins, mid, hi)
        lo = np.where(ins, lo, mid)
    out[rows_a] = hi
    return out
