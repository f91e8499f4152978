"""A soak: many frames through the API alternating every pipeline variant, size, material and
method, with the process's resident memory sampled -- the evidence that native memory stays
flat (docs/performance.md, "The leak"). Used by tests/test_soak.py (short) and
tools/figures/soak.py (long, figures for the docs)."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from .scene import METHODS, Scene

if TYPE_CHECKING:
    from .render import Renderer

SIZES = ((32, 24), (48, 36), (64, 40))
VARIANTS: tuple[dict, ...] = (
    {},
    {"specular": False},
    {"specular_model": "phong"},
    {"shading_normal": "surface"},
    {"step_size": 1 / 16},
    {"shadows": "hard"},
    {"shadows": "soft"},
    {"silhouette": True},
    {"samples_from": "footprint"},
)
"""Scene changes that select other pipeline variants (specialization constants)."""


def rss_mb(pid: int | str = "self") -> float:
    """Resident set size of a process (MB), from /proc."""
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError(f"no VmRSS for {pid}")


def cycle(materials: list[str]) -> list[tuple[Scene, str]]:
    """One pass over every mode x method x variant, sizes and materials interleaved so that
    consecutive frames differ in pipeline, size and material."""
    out = []
    sizes, mats = itertools.cycle(SIZES), itertools.cycle(materials)
    for mode, method, variant in itertools.product(range(4), METHODS, VARIANTS):
        w, h = next(sizes)
        out.append((Scene(width=w, height=h, mode=mode, method=method, **variant), next(mats)))
    return out


@dataclass
class SoakResult:
    """RSS (MB) at the start, after the warm-up pass and at the end, and per sample."""

    frames: int
    start_mb: float
    warm_mb: float
    end_mb: float
    samples: list[tuple[int, float]] = field(default_factory=list)

    @property
    def growth_mb(self) -> float:
        return self.end_mb - self.warm_mb

    @property
    def mb_per_1000(self) -> float:
        return 1000 * self.growth_mb / max(1, self.frames)


def soak(
    frames: int,
    *,
    renderer: Renderer | None = None,
    materials: list[str] | None = None,
    every: int = 500,
    tick: Callable[[int, float], None] = lambda k, mb: None,
) -> SoakResult:
    """Render one warm-up cycle (every pipeline built and JIT-compiled) and then `frames`
    frames of the cycle again and again; RSS is sampled every `every` frames."""
    from .render import Renderer
    from .textures import builtin_names, load_material

    names = materials or builtin_names()
    loaded = {n: load_material(n) for n in names}
    own = renderer is None
    r = renderer if renderer is not None else Renderer()
    try:
        start = rss_mb()
        scenes = cycle(names)
        for s, m in scenes:
            r.render(s, loaded[m])
        warm = rss_mb()
        result = SoakResult(frames, start, warm, warm, [(0, warm)])
        for k, (s, m) in zip(range(1, frames + 1), _forever(scenes), strict=False):
            r.render(s, loaded[m])
            if k % every == 0 or k == frames:
                mb = rss_mb()
                result.samples.append((k, mb))
                tick(k, mb)
        result.end_mb = rss_mb()
        return result
    finally:
        if own:
            r.close()


def _forever(items: list) -> Iterator:
    while True:
        yield from items
