"""The registry of marching methods the reference can emulate, and what a method gets.

A method is one function in its own module, `march_<name>(inp: MarchInput) -> MarchResult`,
registered with `@register("<name>")`; add the module's name to `METHOD_MODULES` so it is
imported on first use. Each works on all N pixels at once (numpy arrays; Python loops only
over steps, never over pixels) and calls `inp.advance(k)` as k more pixels are resolved, which
drives the progress bar."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import UsageError
from ..scene import Scene
from .sampling import Sampler

METHOD_MODULES = {
    "exact": ".exact",
    "pom": ".pom",
    "offset": ".offset",
    "steep": ".steep",
    "relief": ".relief",
    "secant": ".secant",
    "cone": ".cone",
}
"""method name -> module (relative to this package) that registers it."""

_REGISTRY: dict[str, Callable[[MarchInput], MarchResult]] = {}


@dataclass
class MarchInput:
    """What a method needs per pixel (N pixels that hit the quad).

    uv0:          (N, 2) texture coordinates of the plane point.
    e_ts:         (N, 3) unit tangent-space direction toward the eye (ez > 0).
    height:       the height map's Sampler (trilinear on uploaded levels; `.level0` raw).
    height_lod:   (N,) the height map's LOD per pixel; every height sample of a march uses it.
    height_scale: depth of height 0 below the polygon, UV units.
    scene:        sample counts, step size, refine steps, ...
    advance:      call with the number of pixels just resolved (progress).
    """

    uv0: np.ndarray
    e_ts: np.ndarray
    height: Sampler
    height_lod: np.ndarray
    height_scale: float
    scene: Scene
    advance: Callable[[int], None] = lambda n: None

    @property
    def count(self) -> int:
        return len(self.uv0)

    @property
    def offset_max(self) -> np.ndarray:
        """(N, 2) uv shift at the full depth: -(ex, ey)/ez * height_scale (spec §3)."""
        return -self.e_ts[:, :2] / self.e_ts[:, 2:3] * self.height_scale


@dataclass
class MarchResult:
    """Per pixel: final uv (N, 2) (unwrapped) and hit depth (N,) below the polygon, UV units."""

    uv: np.ndarray
    depth: np.ndarray


def register(
    name: str,
) -> Callable[[Callable[[MarchInput], MarchResult]], Callable[[MarchInput], MarchResult]]:
    """Decorator: make `fn` the reference's method `name`."""

    def deco(fn: Callable[[MarchInput], MarchResult]) -> Callable[[MarchInput], MarchResult]:
        _REGISTRY[name] = fn
        return fn

    return deco


def method_names() -> list[str]:
    """Every method the reference knows, 'exact' first."""
    return list(METHOD_MODULES)


def get_method(name: str) -> Callable[[MarchInput], MarchResult]:
    """The registered function of method `name` (UsageError naming the choices if unknown)."""
    if name not in METHOD_MODULES:
        raise UsageError(
            f"the reference renderer has no method {name!r}: expected one of "
            + ", ".join(METHOD_MODULES)
        )
    if name not in _REGISTRY:
        importlib.import_module(METHOD_MODULES[name], __package__)
    return _REGISTRY[name]


def angle_sample_count(scene: Scene, ez: np.ndarray) -> np.ndarray:
    """(N,) int: spec §3's sample count, as the shader computes it (float32):
    n = ceil(1/step_size - 1e-4) with a fixed step, else floor(mix(max, min, ez) + 0.5)."""
    if scene.step_size is not None:
        s = np.float32(scene.step_size)
        n = int(np.ceil(np.float32(1.0) / s - np.float32(1e-4)))
        return np.full(ez.shape, max(n, 1), np.int64)
    lo, hi = np.float32(scene.min_samples), np.float32(scene.max_samples)
    ez32 = ez.astype(np.float32)
    mix = hi * (np.float32(1.0) - ez32) + lo * ez32
    return np.maximum(np.floor(mix + np.float32(0.5)).astype(np.int64), 1)
