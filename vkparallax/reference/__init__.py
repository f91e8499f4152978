"""The numpy reference renderer: spec §1-3 computed on the CPU without Vulkan, to check the
shader against (`render`, method 'pom' step for step) and to measure every marching method
against the exact hit of the height field (method 'exact'; `metrics.hit_metrics`), on the quad
and on every closed shape of spec §6 (`SHAPES`; there the exact hit only).
See docs/reference.md."""

from __future__ import annotations

from ..shapes import SHAPES
from .march import method_names
from .metrics import HitMetrics, ImageMetrics, hit_metrics, image_metrics, write_diff_image
from .render import render, texture_lod
from .renderer import ReferenceRenderer

__all__ = [
    "SHAPES",
    "HitMetrics",
    "ImageMetrics",
    "ReferenceRenderer",
    "hit_metrics",
    "image_metrics",
    "method_names",
    "render",
    "texture_lod",
    "write_diff_image",
]
