"""What a benchmark sweeps: the parameter lists, the view presets, the --quick defaults and
the expansion into points. One point is one scene rendered on every backend."""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import TypedDict, TypeVar

from ..errors import SceneError, UsageError
from ..scene import MAX_SIZE, MODES, SAMPLES_MAX, Scene, check_field, with_shape
from ..shapes import CLOSED

T = TypeVar("T")

VIEWS: dict[str, dict] = {
    "default": {},  # the scene flags' camera (--eye/--target/--fov, spec §1.5 by default)
    "down": {"eye": (0.0, 1.3, 0.0), "target": (0.0, 0.0, 0.0), "fov": 45.0},
    "grazing": {"eye": (0.0, 0.25, 1.3), "target": (0.0, 0.0, -0.4), "fov": 30.0},
}
"""Camera presets. 'down' looks straight down (about 20 degrees from the normal on average,
the quad fills the image); 'grazing' skims the surface (about 75 degrees, ~57% of the
pixels on the quad); 'default' is spec §1.5's camera (about 57 degrees, ~43% on the quad)."""

PREVIEW_VIEW = "preview"
"""The view of every closed-shape point (spec §6's preview camera, or the camera flags given
with --shape): the presets above frame the quad."""

STEP_MODES = ("fixed", "max")
"""fixed: --steps N means step size 1/N for every pixel (the seed's arrow key);
max: --steps N means --max-samples N (the view-angle sample count of spec §3)."""


@dataclass
class SweepConfig:
    """Everything that decides which points are measured and how (stored in the JSON)."""

    sizes: list[tuple[int, int]]
    steps: list[int]
    modes: list[int]
    methods: list[str]
    materials: list[str]
    views: list[str]
    step_mode: str = "fixed"
    repeat: int = 10
    warmup: int = 2
    reference_repeat: int = 1
    device: str = "auto"
    peer: bool = True
    reference: bool = True  # the numpy baseline at all (False: the target is n/a too)
    reference_points: bool = True  # ... at every point (False: for the targets only)
    quality: bool = True
    quality_max_pixels: int = 640 * 480
    targets: bool = True
    quick: bool = False
    threads: list[int] = field(default_factory=list)  # LP_NUM_THREADS values (targets)
    shadings: list[str] = field(default_factory=lambda: ["lab"])  # --shadings lab,pbr
    race: bool = False  # the quality-matched race against the GL peer (bench/race.py)
    ceiling: bool = False  # the march's taps/s against the tap ceiling (bench/ceiling.py)
    costs: bool = False  # shapes vs the quad per surface pixel, pbr vs lab (bench/costs.py)
    costs_steady: bool = False  # ... and each shape's second frame in a row (reported)
    costs_methods: list[str] = field(default_factory=list)  # methods' time and error per shape
    costs_steps: list[int] = field(default_factory=list)  # pbr vs lab at fixed steps 1/N
    passes: list[str] = field(default_factory=list)  # --passes: with the pass buffer vs without
    shapes: list[str] = field(default_factory=lambda: ["quad"])  # spec §6 (--shapes)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["sizes"] = [f"{w}x{h}" for w, h in self.sizes]
        return d


def default_threads() -> list[int]:
    """lavapipe thread counts the thread-scaling target measures: 1, 2, 4, ... up to the
    CPUs this process may use, and that count itself."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    out = [1 << k for k in range(n.bit_length()) if 1 << k <= n]
    return sorted(set(out + [n]))


class _Preset(TypedDict):
    sizes: list[tuple[int, int]]
    steps: list[int]
    modes: list[int]
    views: list[str]
    repeat: int
    warmup: int
    reference_repeat: int


class Preset(_Preset, total=False):
    """A sweep preset (--quick, full): the values of the flags not given."""

    methods: list[str]  # absent: every method


QUICK: Preset = {
    "sizes": [(160, 120), (320, 240), (640, 480)],
    "steps": [4, 8, 16, 32, 64],
    "modes": [2, 3],
    "methods": ["pom"],  # the spec's default method; --methods adds the others
    "views": ["default", "down", "grazing"],
    "repeat": 5,
    "warmup": 2,
    "reference_repeat": 1,
}
"""--quick: small sizes, few steps, few repeats (under two minutes on 2 cores)."""

FULL: Preset = {
    "sizes": [(640, 480), (1280, 720), (1920, 1080)],
    "steps": [4, 8, 16, 32, 64, 128, 256],
    "modes": [0, 1, 2, 3],
    "views": ["default", "down", "grazing"],
    "repeat": 10,
    "warmup": 2,
    "reference_repeat": 1,
}


@dataclass(frozen=True)
class Point:
    """One measured configuration. samples is None for modes without parallax (0 and 2),
    where the step size changes nothing."""

    width: int
    height: int
    material: str
    view: str
    mode: int
    method: str
    samples: int | None
    step_mode: str = "fixed"
    shading: str = "lab"
    shape: str = "quad"

    @property
    def size(self) -> str:
        return f"{self.width}x{self.height}"

    @property
    def step_size(self) -> float | None:
        return None if self.samples is None else 1.0 / self.samples

    @property
    def parallax(self) -> bool:
        return MODES[self.mode][1]

    @property
    def march_samples(self) -> int:
        """samples of a point with a march (ValueError for one without: modes 0 and 2)."""
        if self.samples is None:
            raise ValueError(f"the point {self.size} mode {self.mode} has no march")
        return self.samples

    def scene(self, base: Scene) -> Scene:
        """The base scene (the shared scene flags) with this point's settings. A closed
        shape keeps the base's camera when the base is that shape (the flags gave --shape),
        else takes its preview camera (`scene.with_shape`)."""
        if self.shape != base.shape:
            base = with_shape(base, self.shape)
        changes: dict = {} if self.shape in CLOSED else dict(VIEWS[self.view])
        changes.update(width=self.width, height=self.height, mode=self.mode, method=self.method)
        changes["shading"] = self.shading
        if self.samples is not None:
            if self.step_mode == "fixed":
                changes["step_size"] = 1.0 / self.samples
            else:
                changes.update(
                    step_size=None,
                    max_samples=self.samples,
                    min_samples=min(base.min_samples, self.samples),
                )
        return base.replace(**changes)

    def key(self) -> tuple:
        return (
            self.width,
            self.height,
            self.material,
            self.shape,
            self.view,
            self.mode,
            self.method,
            self.samples,
            self.shading,
        )

    def as_dict(self) -> dict:
        d = asdict(self)
        d["size"] = self.size
        d["step_size"] = self.step_size
        return d


def expand(cfg: SweepConfig) -> list[Point]:
    """All points in measuring order: material, shape, view, size, mode, method, steps (so
    that one series -- everything but the step count -- is measured back to back). A closed
    shape is measured once, in its PREVIEW_VIEW, not once per view."""
    points = []
    for mat, shape in itertools.product(cfg.materials, cfg.shapes):
        views = [PREVIEW_VIEW] if shape in CLOSED else cfg.views
        for view, (w, h), mode, method, sh in itertools.product(
            views, cfg.sizes, cfg.modes, cfg.methods, cfg.shadings
        ):
            if MODES[mode][1]:
                for n in cfg.steps:
                    points.append(Point(w, h, mat, view, mode, method, n, cfg.step_mode, sh, shape))
            elif method == cfg.methods[0]:  # no march: the method is irrelevant, measure once
                points.append(Point(w, h, mat, view, mode, method, None, cfg.step_mode, sh, shape))
    return points


# -- parsing of the list flags (argparse types: errors become spec §4 one-liners) -----------
def parse_list(text: str, flag: str, item: Callable[[str], T]) -> list[T]:
    """Comma-separated values of `item(str)`; UsageError naming the flag on a bad one."""
    parts = [p.strip() for p in str(text).split(",") if p.strip()]
    if not parts:
        raise UsageError(f"bad value {flag} {text!r}: expected a comma-separated list")
    out = []
    for p in parts:
        try:
            out.append(item(p))
        except (ValueError, ZeroDivisionError) as e:
            raise UsageError(f"bad value {flag} {text!r}: {e}") from None
    return list(dict.fromkeys(out))


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(p) for p in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"{text!r} is not WxH (e.g. 640x480)") from None
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise ValueError(f"{text!r}: width and height must be 1..{MAX_SIZE}")
    return w, h


def parse_steps(text: str) -> int:
    """A sample count N (4, 32, ...) or a step size 1/N or 0.03125 (-> N = ceil(1/S))."""
    t = text.strip()
    try:
        if "/" in t:
            num, den = t.split("/", 1)
            s = float(num) / float(den)
        elif any(c in t for c in ".eE"):
            s = float(t)
        else:
            n = int(t)
            check_field("max_samples", n)
            return n
        check_field("step_size", s)
    except SceneError:
        raise ValueError(
            f"{t!r}: expected a sample count 1..{SAMPLES_MAX} or a step 1/{SAMPLES_MAX}..1"
        ) from None
    return max(1, math.ceil(1.0 / s - 1e-4))


def parse_mode(text: str) -> int:
    m = int(text)
    if m not in MODES:
        raise ValueError(f"{text!r} is not a mode (0, 1, 2 or 3)")
    return m


def step_label(n: int | None) -> str:
    """'1/32' for 32 samples, '-' for no march."""
    return "-" if n is None else f"1/{n}"
