"""The Scene's value rules and limits: each rule takes a value and returns it normalised (a
Python int, float, tuple of floats, str or bool) or raises `Invalid` with what it expected;
the schema (scene_fields.py) gives every field one rule and turns `Invalid` into the
SceneError that names the field and its flag. Also the choices of the named fields."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterable
from typing import TypeGuard

from .shading_model import SHADINGS as SHADINGS

Vec3 = tuple[float, float, float]
Rule = Callable[[object], object]
"""value -> the normalised value, or `Invalid`."""

MODES = {0: (False, False), 1: (False, True), 2: (True, False), 3: (True, True)}
"""mode -> (bump, parallax), the seed's table."""

METHODS = ("pom", "offset", "steep", "relief", "secant", "cone", "exact")
"""Marching methods the Vulkan shader implements (docs/methods.md); `pom` is the spec's default."""

SPECULAR_MODELS = ("blinn", "phong")
SHADING_NORMALS = ("bumped", "surface")
SHADOWS = ("off", "hard", "soft")
SAMPLES_FROM = ("angle", "footprint")
TONEMAPS = ("none", "aces", "neutral")
ENV_OCCLUSIONS = ("on", "off")
"""pbr: whether the height field occludes the environment (docs/pbr.md)."""
ENVIRONMENTS = ("studio", "sky", "uniform", "none")
"""Built-in environments of `--environment` (or a .hdr/.exr file; `none`: no environment light)."""
SUNS = ("off", "auto")
"""`--sun`: auto makes the environment's dominant light the directional light (sun.py)."""

MAX_SIZE = 16384
"""Largest image side (the Vulkan limit of most devices; a device may allow less)."""
HEIGHT_SCALE_MAX = 10.0
TILING_MAX = 1e4
SAMPLES_MAX = 4096
VEC_MAX = 1e6
"""Largest coordinate of a vector field (eye, target, light): the GPU takes float32, and a
finite float64 such as 3e38 would be infinite there (found by tests/test_fuzz_scene.py)."""
MIN_LENGTH = 1e-6
"""Shortest eye-to-target distance and light vector: shorter ones have no direction the
camera or float32 can use (eye 3e-268 from the target was a Scene the camera refused)."""


class Invalid(ValueError):
    """A value a rule refuses: `value` as shown in the message and what was `expected`."""

    def __init__(self, value: object, expected: str) -> None:
        super().__init__(expected)
        self.value, self.expected = value, expected


def _real(v: object) -> TypeGuard[numbers.Real]:
    """A number: int, float, or a numpy scalar (np.float32(1.0), np.int64(3): numpy
    registers them as numbers.Real); never a bool (np.bool_ is no number to numpy either)."""
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _plain(v: object) -> int | float | None:
    """A number as a Python int or float (a numpy scalar compared with a limit would be
    compared in its own precision: float16 overflows on 1e6); None for anything else."""
    if not _real(v):
        return None
    return int(v) if isinstance(v, numbers.Integral) else float(v)


def _finite(v: int | float) -> bool:
    """math.isfinite that says False (not OverflowError) for an int too big for a float."""
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def integer(lo: int, hi: int) -> Rule:
    """An integer lo..hi (an integral float such as 3.0 too)."""

    def check(v: object) -> int:
        x = _plain(v)
        if x is None or x != x or x % 1 != 0 or not _finite(x):
            raise Invalid(v, f"an integer {lo}..{hi}")
        if not lo <= x <= hi:
            raise Invalid(x, f"an integer {lo}..{hi}")
        return int(x)

    return check


def number(
    lo: float, hi: float, expected: str, *, open_lo: bool = False, open_hi: bool = False
) -> Rule:
    """A finite number lo..hi (`open_lo`/`open_hi`: the limit itself excluded)."""

    def check(v: object) -> float:
        x = _plain(v)
        if x is None or not _finite(x):
            raise Invalid(v, expected)
        if x < lo or x > hi or (open_lo and x == lo) or (open_hi and x == hi):
            raise Invalid(x, expected)
        return float(x)

    return check


def vec3(v: object) -> Vec3:
    """Three finite numbers within +-VEC_MAX."""
    expected = f"three finite numbers X,Y,Z within +-{n(VEC_MAX)}"
    if not isinstance(v, Iterable):
        raise Invalid(v, expected)
    try:
        items = tuple(_plain(c) for c in v)
    except TypeError:
        raise Invalid(v, expected) from None
    nums = tuple(c for c in items if c is not None and _finite(c) and abs(c) <= VEC_MAX)
    if len(items) != 3 or len(nums) != 3:
        raise Invalid(v, expected)
    x, y, z = nums
    return float(x), float(y), float(z)


def nonnegative3(v: object) -> Vec3:
    """A vec3 of factors >= 0 (a light's colour)."""
    c = vec3(v)
    if min(c) < 0:
        raise Invalid(v, "R,G,B factors >= 0")
    return c


def colour(v: object) -> Vec3:
    """A vec3 of components in 0..1."""
    c = vec3(v)
    if min(c) < 0 or max(c) > 1:
        raise Invalid(v, "R,G,B components in 0..1")
    return c


def choice(options: tuple[str, ...], files: tuple[str, ...] = ()) -> Rule:
    """One of `options`, or (when `files` lists extensions) a file name ending in one."""

    def check(v: object) -> str:
        if not isinstance(v, str) or not (v in options or (files and v.lower().endswith(files))):
            also = f" or a {' / '.join(files)} file" if files else ""
            raise Invalid(v, "one of " + ", ".join(options) + also)
        return v

    return check


def boolean(v: object) -> bool:
    if not isinstance(v, bool):
        raise Invalid(v, "true or false")
    return v


def mode(v: object) -> int:
    if not _real(v) or not isinstance(v, numbers.Integral) or v not in MODES:
        raise Invalid(v, "0, 1, 2 or 3")
    return int(v)


def optional(check: Rule) -> Rule:
    """`check`, or None (the field's "not set")."""

    def inner(v: object) -> object:
        return None if v is None else check(v)

    return inner


def n(v: float) -> str:
    """A limit as a user types it: 10000, 1000000, 0.5 (not 1e+06)."""
    return str(int(v)) if float(v).is_integer() else format(v, "g")


def upto(hi: float) -> Rule:
    """A number 0..hi, its message naming both limits."""
    return number(0.0, hi, f"a number between 0 and {n(hi)}")
