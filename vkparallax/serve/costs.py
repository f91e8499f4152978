"""What a frame of `vkparallax serve` costs on this machine, known before it is rendered.

A frame's *work* is a count that grows with what the shader does: pixels x (the march's
samples a pixel + its refine steps + `BASE_SAMPLES`, the per-pixel work that does not scale
with samples: shading, fetches, the write) -- no samples without parallax. What one unit of
work costs depends on the variant (method, shape, shading, shadows, ...: one pipeline), so
each variant has its own rate: an EWMA of the seconds per unit its frames took on the render
thread here (`record`). A variant not measured yet is predicted from the rate of the others
(`rate`, normalised by a static factor per method, shape, shading and shadows: `FACTORS`,
measured on lavapipe, a little pessimistic) and, before any frame at all, from `PRIOR_S`.

The first frame of a variant is not a sample of its rate: on lavapipe it also compiles the
variant's pipelines (llvmpipe JIT-compiles a pipeline at its first dispatch, not at
vkCreateComputePipelines: docs/serve.md, *The frame budget*), seconds against milliseconds.
It is a *cold* frame; its time goes to `compile_s` (what the render loop charges in advance to
the session that asks for a cold variant) instead.

Hand-written, not a library: the model is four dictionaries and an EWMA, specific to this
shader's variants."""

from __future__ import annotations

import math
import threading
from collections.abc import Iterable
from dataclasses import dataclass

from ..render.params import specialization
from ..scene import Scene
from .protocol import ProtocolError, check_budget

FRAME_BUDGET_MS = 500.0
"""Default `serve --frame-budget-ms`: the longest one client's frame may be predicted to hold
the render thread."""
BASE_SAMPLES = 32
"""Work a pixel costs beyond its march, in samples (fitted: pom at 32 and 128 samples)."""
PRIOR_S = 1.1e-9
"""Seconds per unit of work before anything was measured: pom on the quad, lab shading,
lavapipe with one thread (320x240: 5.7 ms for 5.3 M units)."""
COMPILE_PRIOR_S = 1.0
"""Seconds a cold frame (pipeline compiles) is expected to take before one was measured."""
ALPHA = 0.3
"""EWMA weight of a new measurement."""
CLAMP = 4.0
"""One measurement moves a known rate by at most this factor (a frame slowed down by a
busy machine does not make the variant look 10x dearer at once)."""

FACTORS: dict[str, dict[str, float]] = {
    "method": {
        "pom": 1.0,
        "offset": 0.55,
        "steep": 1.15,
        "relief": 1.7,
        "secant": 1.55,
        "cone": 1.7,
        "exact": 2.8,
    },
    "shape": {"quad": 1.0, "sphere": 1.25, "cube": 1.0, "cylinder": 0.75, "torus": 3.1},
    "shading": {"lab": 1.0, "pbr": 1.1},
    "shadows": {"off": 1.0, "hard": 1.1, "soft": 1.1},
}
"""Cost of a unit of work relative to pom on the quad, lab shading, no shadows: warm frames on
lavapipe, 320x240, one dimension changed at a time (`tools/figures/serve_costs.py`), rounded
up; only used for a variant not yet measured (the exact torus with pbr and soft shadows: 10.5 from
these, 9.0 measured). Method and shadows matter only with parallax (modes 1 and 3). Not
pessimistic on purpose: a variant refused on its prediction is never measured."""


def work(scene: Scene) -> float:
    """Units of work of one scene (see the module docstring)."""
    samples = 0
    if scene.parallax:
        n = math.ceil(1 / scene.step_size - 1e-9) if scene.step_size else scene.max_samples
        samples = n + scene.refine_steps
    return float(scene.width * scene.height * (samples + BASE_SAMPLES))


def factor(scene: Scene) -> float:
    """The static factor of a scene's variant (FACTORS)."""
    f = FACTORS["shape"].get(scene.shape, 3.0) * FACTORS["shading"].get(scene.shading, 1.3)
    if scene.parallax:
        f *= FACTORS["method"].get(scene.method, 3.0) * FACTORS["shadows"].get(scene.shadows, 1.5)
    return f


def variant(scene: Scene) -> tuple:
    """What picks the pipelines of a frame: the shape and the specialization constants."""
    return (scene.shape, *specialization(scene))


def describe(scene: Scene) -> str:
    """A variant in words, for messages: `torus, exact, pbr, soft shadows`."""
    parts = [scene.shape, scene.method if scene.parallax else f"mode {scene.mode}", scene.shading]
    if scene.parallax and scene.shadows != "off":
        parts.append(f"{scene.shadows} shadows")
    return ", ".join(parts)


@dataclass(frozen=True)
class Prediction:
    """A frame's predicted render-thread seconds, and whether it is of a variant not rendered
    yet (cold: its pipelines compile first, `compile_s` more) or predicted from its own
    measured frames (measured)."""

    seconds: float
    cold: bool
    measured: bool
    calibrated: bool = True  # False: no frame at all was measured yet (PRIOR_S)


class CostModel:
    """Rates by variant, shared by every session (they measure the same machine); used from
    the event loop (`predict`, `check`) and the render thread (`record`), hence the lock."""

    def __init__(self, prior_s: float = PRIOR_S, compile_prior_s: float = COMPILE_PRIOR_S) -> None:
        self._lock = threading.Lock()
        self._rates: dict[tuple, float] = {}  # variant -> seconds per normalised unit
        self._rate = prior_s  # over every variant
        self._measured = False
        self._warm: set[tuple] = set()  # variants rendered at least once
        self.compile_s = compile_prior_s
        self.compiles = 0  # cold frames measured

    def rate(self, scene: Scene | None = None) -> float:
        """Seconds per normalised unit (work x factor) of `scene`'s variant, else overall."""
        with self._lock:
            if scene is None:
                return self._rate
            return self._rates.get(variant(scene), self._rate)

    def cold(self, scene: Scene) -> bool:
        """No frame of this variant was rendered yet."""
        with self._lock:
            return variant(scene) not in self._warm

    def predict(self, scenes: Iterable[Scene]) -> Prediction:
        """The frame's render-thread seconds (a grid: its cells together), pipelines aside."""
        total, cold, measured = 0.0, False, True
        with self._lock:
            for s in scenes:
                v = variant(s)
                rate = self._rates.get(v)
                measured &= rate is not None
                cold |= v not in self._warm
                total += work(s) * factor(s) * (self._rate if rate is None else rate)
            calibrated = self._measured
        return Prediction(total, cold, measured, calibrated)

    def record(self, scene: Scene, seconds: float, *, cold: bool) -> None:
        """One scene rendered in `seconds` on the render thread (cold: its variant's first)."""
        v = variant(scene)
        with self._lock:
            self._warm.add(v)
            if cold:
                self.compile_s = _ewma(self.compile_s, seconds, first=self.compiles == 0)
                self.compiles += 1
                return
            per_unit = seconds / max(1.0, work(scene) * factor(scene))
            known = self._rates.get(v)
            self._rates[v] = per_unit if known is None else _ewma(known, per_unit)
            self._rate = _ewma(self._rate, per_unit, first=not self._measured)
            self._measured = True

    def check(self, scenes: list[Scene], bound_ms: float, sample_pixels: int | None = None) -> None:
        """ProtocolError for a frame predicted over `bound_ms` (or over the sample-pixel cap
        `sample_pixels`, `serve --frame-budget`, when there is one)."""
        if sample_pixels is not None:
            check_budget(scenes, sample_pixels)
        p = self.predict(scenes)
        if p.seconds * 1e3 <= bound_ms:
            return
        how = (
            "from this variant's frames measured here"
            if p.measured
            else "from the frames measured here so far"
            if p.calibrated
            else "before any frame was measured"
        )
        raise ProtocolError(
            f"frame refused: predicted {_ms(p.seconds)} of render time ({describe(scenes[0])}, "
            f"{scenes[0].width}x{scenes[0].height}{', a grid' if len(scenes) > 1 else ''}; "
            f"{how}), over this server's budget of {bound_ms:g} ms per frame; lower the size "
            "or the samples, or pick a cheaper method, shape or shading (serve --frame-budget-ms "
            "sets the budget)"
        )


def _ewma(old: float, new: float, *, first: bool = False) -> float:
    if first:
        return new
    new = min(max(new, old / CLAMP), old * CLAMP)
    return old + ALPHA * (new - old)


def _ms(seconds: float) -> str:
    return f"{seconds:.1f} s" if seconds >= 10 else f"{seconds * 1e3:,.0f} ms"
