"""The one measurement loop of every benchmark (`vkparallax bench` and the scripts in tools/):
a warm-up, then rounds that run every case once in turn, so a load change on this shared
machine hits every case alike; per case and metric one value per timed round, and their
medians.

A case is a function of no arguments. Around each call the harness takes the wall time
(`time.perf_counter`) and the process's CPU time (all threads: lavapipe's workers
included), in milliseconds, as the metrics "wall" and "cpu". A case may return its own
metrics ({name: ms or None}); a returned "wall" or "cpu" replaces the harness's (a frame
that times a narrower span itself, as `Bench.vk_frame` does, keeps its own figure).

    rounds = interleaved({"lab": lab_frame, "pbr": pbr_frame}, warmup=2, repeat=9)
    rounds.median("pbr") / rounds.median("lab")      # ratio of the medians
    rounds.ratio("pbr", "lab", "gpu")                # median of the per-round ratios
    rounds.machine                                   # CPU model, cores, device

Ratios are what to read on a shared machine; absolute times move with the load."""

from __future__ import annotations

import math
import resource
import statistics
import time
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Generic, TypeVar

from . import system

if TYPE_CHECKING:
    import numpy as np

    from ..backends import Backend
    from ..scene import Scene
    from ..textures import Material

K = TypeVar("K", bound=Hashable)

Metrics = Mapping[str, float | None]
Case = Callable[[], Metrics | None]


def cpu_ms() -> float:
    """CPU time of this process so far (all threads), in milliseconds."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return (r.ru_utime + r.ru_stime) * 1e3


def finite(values: list[float | None]) -> list[float]:
    """The values that were measured (not None, not inf/nan)."""
    return [float(v) for v in values if v is not None and math.isfinite(v)]


@dataclass
class Rounds(Generic[K]):
    """What `interleaved` measured: `series[case][metric]` holds one value per timed round
    (None where that round's case gave none), in round order, so rounds line up across
    cases. `device` names the device measured, when the caller said."""

    series: dict[K, dict[str, list[float | None]]] = field(default_factory=dict)
    device: str | None = None

    def values(self, case: K, metric: str = "wall") -> list[float | None]:
        """The per-round values of one case's metric ([] when never measured)."""
        return self.series.get(case, {}).get(metric, [])

    def median(self, case: K, metric: str = "wall") -> float | None:
        """The median of a case's metric over the timed rounds (None: nothing measured)."""
        v = finite(self.values(case, metric))
        return statistics.median(v) if v else None

    def must(self, case: K, metric: str = "wall") -> float:
        """`median`, for a metric every round gives (ValueError when nothing was measured)."""
        m = self.median(case, metric)
        if m is None:
            raise ValueError(f"no finite {metric} time was measured for {case!r}")
        return m

    def medians(self) -> dict[K, dict[str, float | None]]:
        """{case: {metric: median}} of every case and metric."""
        return {c: {m: self.median(c, m) for m in ms} for c, ms in self.series.items()}

    def ratio(self, a: K, b: K, metric: str = "wall") -> float | None:
        """The median over rounds of a's value over b's in the same round (the pairs side by
        side: steadier than the ratio of the medians when the load drifts)."""
        r = self.ratios(a, b, metric)
        return statistics.median(r) if r else None

    def ratios(self, a: K, b: K, metric: str = "wall") -> list[float]:
        """a's value over b's, round by round (rounds where either is missing left out)."""
        pairs = zip(self.values(a, metric), self.values(b, metric), strict=True)
        return [x / y for x, y in pairs if x is not None and y is not None and y != 0]

    @property
    def machine(self) -> dict:
        """The CPU model, the CPUs this process may use and the device (system.machine)."""
        return system.machine(self.device)

    def record(self, case: K, metrics: Mapping[str, float | None]) -> None:
        per = self.series.setdefault(case, {})
        n = len(next(iter(per.values()))) if per else 0
        for k, value in metrics.items():
            per.setdefault(k, [None] * n).append(value)
        for series in per.values():  # a metric this round did not give: None, rounds aligned
            if len(series) == n:
                series.append(None)


def interleaved(
    cases: Mapping[K, Case],
    warmup: int,
    repeat: int,
    *,
    tick: Callable[[int], None] | None = None,
    into: Rounds[K] | None = None,
    device: str | None = None,
) -> Rounds[K]:
    """Run `warmup` untimed rounds, then `repeat` timed rounds; each round calls every case
    once, in the order given. `tick(1)` after each call (progress). `into`: fill this Rounds
    (the rounds timed so far stay there if a case raises, Ctrl-C included). Returns it."""
    rounds: Rounds[K] = into if into is not None else Rounds()
    if device is not None:
        rounds.device = device
    for i in range(warmup + repeat):
        for key, case in cases.items():
            c0 = cpu_ms()
            t0 = time.perf_counter()
            got = case()
            wall = (time.perf_counter() - t0) * 1e3
            cpu = cpu_ms() - c0
            if got is not None and not isinstance(got, Mapping):
                raise TypeError(
                    f"benchmark case {key!r} returned a {type(got).__name__}: expected "
                    "{metric: ms} or None"
                )
            if i >= warmup:
                rounds.record(key, {"wall": wall, "cpu": cpu, **(got or {})})
            if tick is not None:
                tick(1)
    return rounds


def frame_case(
    renderer: Backend, scene: Scene, material: Material, out: np.ndarray | None = None
) -> Case:
    """One `Renderer.render` as a case: wall and CPU ms by the harness, and the renderer's
    own figures of the frame: "gpu" (timestamps around its command buffer), "dispatch" (the
    march dispatch alone), "host" (the renderer's wall time, parameter write to readback);
    None where the device has no timestamps. `out`: render into this array."""

    def frame() -> Metrics | None:
        renderer.render(scene, material, out=out)
        t = renderer.last_timing
        if t is None:
            return None
        return {"gpu": t.gpu_ms, "dispatch": t.dispatch_ms, "host": t.wall_ms}

    return frame
