"""The scene of SPEC.md §1-3 as one frozen dataclass, and the camera maths that both the
Vulkan renderer and the numpy reference use (so they cannot disagree on where a pixel looks).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .errors import UsageError

Vec3 = tuple[float, float, float]

MODES = {0: (False, False), 1: (False, True), 2: (True, False), 3: (True, True)}
"""mode -> (bump, parallax), the seed's table."""

METHODS = ("pom", "offset", "steep", "relief", "secant", "cone", "exact")
"""Marching methods the Vulkan shader implements (docs/methods.md); `pom` is SPEC's default."""

SPECULAR_MODELS = ("blinn", "phong")
SHADING_NORMALS = ("bumped", "surface")
SHADOWS = ("off", "hard", "soft")
SAMPLES_FROM = ("angle", "footprint")


@dataclass(frozen=True)
class Scene:
    """Everything that decides a frame except the textures. Defaults are SPEC.md's."""

    width: int = 800
    height: int = 600
    eye: Vec3 = (0.0, 1.2, 2.2)
    target: Vec3 = (0.0, 0.0, 0.0)
    fov: float = 45.0
    light: Vec3 = (0.5, 1.0, 0.7)
    background: Vec3 = (0.0, 0.0, 0.0)
    mode: int = 3
    method: str = "pom"
    min_samples: int = 8
    max_samples: int = 32
    step_size: float | None = None
    height_scale: float | None = None  # None: the material's default
    tiling: float = 1.0
    specular: bool = True
    specular_model: str = "blinn"
    specular_strength: float = 0.5
    shininess: float = 60.0
    ambient: float = 0.3
    diffuse: float = 0.7
    shading_normal: str = "bumped"
    shadows: str = "off"
    shadow_softening: float = 4.0
    refine_steps: int = 5
    lod_threshold: float = 8.0
    samples_from: str = "angle"
    silhouette: bool = False
    extra: dict = field(default_factory=dict, compare=False, hash=False)

    @property
    def bump(self) -> bool:
        return MODES[self.mode][0]

    @property
    def parallax(self) -> bool:
        return MODES[self.mode][1]

    def replace(self, **changes: object) -> Scene:
        """A copy with some fields changed, validated again."""
        return dataclasses.replace(self, **changes).validated()

    def validated(self) -> Scene:
        """Raise UsageError naming the first field that is out of range; return self."""
        _check(1 <= self.width <= 16384, f"--size width {self.width}", "1..16384 pixels")
        _check(1 <= self.height <= 16384, f"--size height {self.height}", "1..16384 pixels")
        for name in ("eye", "target", "light", "background"):
            v = getattr(self, name)
            _check(
                len(v) == 3 and all(math.isfinite(c) for c in v),
                f"--{name} {v}",
                "three finite numbers X,Y,Z",
            )
        _check(0.0 < self.fov < 180.0, f"--fov {self.fov}", "an angle strictly between 0 and 180")
        _check(self.mode in MODES, f"--mode {self.mode}", "0, 1, 2 or 3")
        _check(self.method in METHODS, f"--method {self.method!r}", "one of " + ", ".join(METHODS))
        _check(1 <= self.min_samples <= 4096, f"--min-samples {self.min_samples}", "1..4096")
        _check(1 <= self.max_samples <= 4096, f"--max-samples {self.max_samples}", "1..4096")
        _check(
            self.min_samples <= self.max_samples,
            f"--min-samples {self.min_samples} > --max-samples {self.max_samples}",
            "min-samples <= max-samples",
        )
        if self.step_size is not None:
            _check(
                math.isfinite(self.step_size) and 1 / 4096 <= self.step_size <= 1,
                f"--step-size {self.step_size}",
                "a step between 1/4096 and 1",
            )
        if self.height_scale is not None:
            _check(
                math.isfinite(self.height_scale) and 0 <= self.height_scale <= 10,
                f"--height-scale {self.height_scale}",
                "a number between 0 and 10",
            )
        _check(
            math.isfinite(self.tiling) and 0 < self.tiling <= 1e4,
            f"--tiling {self.tiling}",
            "a positive number",
        )
        for name in ("specular_strength", "shininess", "ambient", "diffuse", "shadow_softening"):
            v = getattr(self, name)
            _check(
                math.isfinite(v) and 0 <= v <= 1e4,
                f"--{name.replace('_', '-')} {v}",
                "a finite number >= 0",
            )
        _check(
            self.specular_model in SPECULAR_MODELS,
            f"--specular-model {self.specular_model!r}",
            "blinn or phong",
        )
        _check(
            self.shading_normal in SHADING_NORMALS,
            f"--shading-normal {self.shading_normal!r}",
            "bumped or surface",
        )
        _check(self.shadows in SHADOWS, f"--shadows {self.shadows!r}", "off, hard or soft")
        _check(
            self.samples_from in SAMPLES_FROM,
            f"--samples-from {self.samples_from!r}",
            "angle or footprint",
        )
        _check(0 <= self.refine_steps <= 64, f"--refine-steps {self.refine_steps}", "0..64")
        _check(
            math.isfinite(self.lod_threshold),
            f"--lod-threshold {self.lod_threshold}",
            "a finite number",
        )
        return self


def _check(ok: bool, given: str, expected: str) -> None:
    if not ok:
        raise UsageError(f"bad value {given}: expected {expected}")


@dataclass(frozen=True)
class Camera:
    """Pinhole camera of SPEC §1: world-space basis and the image-plane scale."""

    eye: np.ndarray  # (3,)
    forward: np.ndarray
    right: np.ndarray
    up: np.ndarray
    tan_half_fov: float
    aspect: float


def camera(scene: Scene) -> Camera:
    """The camera basis: forward toward the target, right = forward x up(0,1,0)."""
    eye = np.asarray(scene.eye, dtype=np.float64)
    f = np.asarray(scene.target, dtype=np.float64) - eye
    if np.linalg.norm(f) < 1e-9:
        raise UsageError(f"bad value --eye {scene.eye} equals --target: expected distinct points")
    f /= np.linalg.norm(f)
    r = np.cross(f, [0.0, 1.0, 0.0])
    if np.linalg.norm(r) < 1e-6:
        # Looking straight up or down: SPEC's up (0,1,0) is degenerate; use -Z as up instead,
        # so that image rows still run toward +z (texture v) as from the default camera.
        r = np.cross(f, [0.0, 0.0, -1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    return Camera(eye, f, r, u, math.tan(math.radians(scene.fov) / 2), scene.width / scene.height)


def light_dir(scene: Scene) -> np.ndarray:
    """World direction toward the light, normalised (SPEC §1)."""
    v = np.asarray(scene.light, dtype=np.float64)
    n = np.linalg.norm(v)
    if n < 1e-12:
        raise UsageError(f"bad value --light {scene.light}: expected a non-zero direction")
    return v / n


def pixel_rays(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Origins (3,) and unit directions (H, W, 3) of every pixel's ray, SPEC §1."""
    cam = camera(scene)
    w, h = scene.width, scene.height
    x = (2 * (np.arange(w) + 0.5) / w - 1) * cam.aspect * cam.tan_half_fov
    y = (1 - 2 * (np.arange(h) + 0.5) / h) * cam.tan_half_fov
    d = cam.forward + x[None, :, None] * cam.right + y[:, None, None] * cam.up
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    return cam.eye, d
