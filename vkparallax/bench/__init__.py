"""The benchmark behind `vkparallax bench`: frame time vs step size per mode, method, size,
material and view on one Vulkan device, the quality of each point against the exact hit,
and two baselines measured in the same run -- the numpy reference renderer and the same
POM as an OpenGL fragment shader through moderngl (the "peer").

Modules: config (what is swept, presets, points), measure (one point: timing and quality),
peer_gl + peer_glsl (the OpenGL peer), targets (the performance targets), sweep (the run,
progress, Ctrl-C), report (the terminal table), files (CSV, JSON), plot (the figure),
system (machine and driver facts), harness (the warm-up / interleave / median loop every
benchmark uses). See docs/bench.md."""

from __future__ import annotations

from .config import VIEWS, Point, SweepConfig, expand
from .measure import PointResult, Stats

__all__ = ["VIEWS", "Point", "PointResult", "Stats", "SweepConfig", "expand"]
