"""Every target of a bench run, in order: the ones of targets.py, then the tap ceiling and
the quality-matched race of race.py and what the shapes, PBR and render passes cost
(costs.py), which build
on targets.py (kept apart from it so that neither imports the other both ways)."""

from __future__ import annotations

from collections.abc import Callable

from ..textures import Material
from .costs import passes_target, pbr_step_targets, pbr_target, shape_targets
from .measure import Bench, PointResult
from .race import ceiling_targets, race_targets
from .targets import (
    Target,
    full_hd_targets,
    host_overhead,
    pixel_scaling,
    steps_scaling,
    thread_scaling,
)


def measure_targets(
    bench: Bench,
    material: Material,
    size: tuple[int, int],
    results: list[PointResult],
    tick: Callable[[str], None] = lambda s: None,
) -> list[Target]:
    """All targets; `tick(label)` is called before each measured part (progress)."""
    tick("target: host overhead")
    out = [host_overhead(bench, material, max(30, bench.cfg.repeat))]
    tick(f"target: {size[0]}x{size[1]}")
    out += full_hd_targets(bench, material, size)
    tick("target: pixel scaling")
    out.append(pixel_scaling(bench, material, list(bench.cfg.sizes) + [size]))
    out.append(steps_scaling(results))
    if bench.cfg.threads:
        tick("target: thread scaling")
        out.append(thread_scaling(bench, material, size, list(bench.cfg.threads)))
    if bench.cfg.ceiling:
        tick("target: tap ceiling")
        out += ceiling_targets(bench, material, size)
    if bench.cfg.race:
        tick("target: quality-matched race")
        out += race_targets(bench, material, size)
    if bench.cfg.costs:
        tick("target: what shapes and pbr cost")
        out += shape_targets(bench, material, size)
        out.append(pbr_target(bench, material, size))
        out += pbr_step_targets(bench, material, size, list(bench.cfg.costs_steps))
    if bench.cfg.passes:
        tick("target: what render passes cost")
        out.append(passes_target(bench, material, size, tuple(bench.cfg.passes)))
    return out
