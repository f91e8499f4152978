"""Measuring a group of points (one material, view and size; every mode and step count):
warm-up, then `repeat` rounds that render each point once on Vulkan and once on the OpenGL
peer, so a load change on this shared machine hits every ratio alike; then per point the
numpy reference and the quality of the Vulkan hits against the exact hit.

Times are milliseconds. Vulkan: `gpu` from the timestamp queries around the frame's command
buffer (background fill, dispatch), `dispatch` around the dispatch alone, `wall` from just
before the parameter write to the pixels copied into a preallocated numpy array (submit ->
fence -> readback), `host` = wall - gpu per frame, `cpu` the process's CPU time over the same
span (all threads: lavapipe's workers included; steadier than wall time on a shared
machine). Peer: the same wall and CPU spans (parameter write -> clear + draw -> read_into a
preallocated array) and GL timer queries where they time the work."""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import UsageError
from ..hits import Hits
from ..scene import Scene, height_scale_of, resolve
from ..textures import Material
from .config import Point, SweepConfig
from .harness import Case, Rounds, cpu_ms, interleaved

if TYPE_CHECKING:
    from ..backends import FrameRenderer
    from .peer_gl import GLPeer

PEER_EQUAL_PSNR = 45.0
"""Peer and Vulkan images at or above this PSNR (dB) count as equal image quality."""


@dataclass
class Stats:
    """Median, min and max of a list of times (ms) and how many there were."""

    median: float
    min: float
    max: float
    n: int

    @classmethod
    def of(cls, values: list[float | None]) -> Stats | None:
        v = [float(x) for x in values if x is not None and math.isfinite(x)]
        if not v:
            return None
        return cls(statistics.median(v), min(v), max(v), len(v))


@dataclass
class PointResult:
    """Everything measured at one point (see the module doc for the time definitions)."""

    point: Point
    vk_wall: Stats | None = None
    vk_gpu: Stats | None = None
    vk_host: Stats | None = None
    vk_dispatch: Stats | None = None
    vk_cpu: Stats | None = None
    coverage: float | None = None  # share of pixels on the quad
    quality: dict | None = None  # HitMetrics vs the exact hit (+ quality_size)
    peer: dict = field(default_factory=lambda: {"status": "off"})
    reference: dict = field(default_factory=lambda: {"status": "off"})

    def as_dict(self) -> dict:
        d: dict = {"point": self.point.as_dict()}
        for k in ("vk_wall", "vk_gpu", "vk_host", "vk_dispatch", "vk_cpu"):
            s = getattr(self, k)
            d[k] = asdict(s) if s is not None else None
        d["coverage"] = self.coverage
        d["quality"] = self.quality
        d["peer"] = _stats_dicts(self.peer)
        d["reference"] = _stats_dicts(self.reference)
        return d


def _stats_dicts(d: dict) -> dict:
    return {k: (asdict(v) if isinstance(v, Stats) else v) for k, v in d.items()}


def median(stats: Stats | None) -> float:
    """The median of a measured series (ValueError for one where nothing was measured)."""
    if stats is None:
        raise ValueError("no finite time was measured")
    return stats.median


def speedup(other: Stats | None, ours: Stats | None) -> float | None:
    """How many times faster ours is than other (median wall times)."""
    if other is None or ours is None or ours.median <= 0:
        return None
    return other.median / ours.median


def quality_scene(scene: Scene, max_pixels: int) -> Scene:
    """The scene itself, or a smaller one of the same aspect when it has over max_pixels
    (the exact reference is numpy: quality is a property of the method, not of the size)."""
    px = scene.width * scene.height
    if max_pixels <= 0 or px <= max_pixels:
        return scene
    s = math.sqrt(max_pixels / px)
    return scene.replace(
        width=max(1, round(scene.width * s)), height=max(1, round(scene.height * s))
    )


def exact_scene(scene: Scene) -> Scene:
    """The scene the exact hit is computed for: parallax on (mode 0 -> 1, 2 -> 3) so a mode
    without parallax is measured against the surface it leaves out; march settings reset
    (the exact hit has none), so one exact render serves a whole series."""
    d = Scene()
    mode = {0: 1, 2: 3}.get(scene.mode, scene.mode)
    return scene.replace(
        mode=mode,
        method=d.method,
        step_size=None,
        min_samples=d.min_samples,
        max_samples=d.max_samples,
    )


@dataclass
class _Run:
    """One point's frames while its group is being measured (`rounds`: its timed rounds,
    metrics wall, gpu, cpu, dispatch and, with the peer, peer_wall, peer_gpu, peer_cpu)."""

    point: Point
    scene: Scene
    mat: Material
    res: PointResult
    image: np.ndarray | None = None
    peer_image: np.ndarray | None = None

    @property
    def use_peer(self) -> bool:
        return self.res.peer.get("status") == "ok"

    def finish_timing(self, rounds: Rounds) -> None:
        res, key = self.res, id(self)
        walls, gpus = rounds.values(key, "wall"), rounds.values(key, "gpu")
        res.vk_wall, res.vk_gpu = Stats.of(walls), Stats.of(gpus)
        res.vk_dispatch = Stats.of(rounds.values(key, "dispatch"))
        res.vk_cpu = Stats.of(rounds.values(key, "cpu"))
        res.vk_host = Stats.of(
            [w - g for w, g in zip(walls, gpus, strict=True) if g is not None and w is not None]
        )
        if self.use_peer and self.peer_image is not None and self.image is not None:
            from ..reference import image_metrics

            pw = Stats.of(rounds.values(key, "peer_wall"))
            psnr = image_metrics(self.peer_image, self.image).psnr
            pc = Stats.of(rounds.values(key, "peer_cpu"))
            res.peer.update(
                wall=pw,
                cpu=pc,
                cpu_speedup=speedup(pc, res.vk_cpu),
                gpu=Stats.of(rounds.values(key, "peer_gpu")),
                psnr_vs_vulkan=psnr,
                equal_quality=psnr >= PEER_EQUAL_PSNR,
                speedup=speedup(pw, res.vk_wall),
            )


def adjacent(rounds: Rounds[str]) -> list[float | None]:
    """The Vulkan frames around each of `between_vulkan`'s calls, in order."""
    before, after = rounds.values("before"), rounds.values("after")
    return [t for pair in zip(before, after, strict=True) for t in pair]


def reference_shapes(scene: Scene) -> None:
    """UsageError (the point's reference/quality: n/a) when the numpy reference does not
    model the scene's shape (it lists the shapes it renders in `reference.SHAPES`)."""
    from .. import reference

    if scene.shape not in getattr(reference, "SHAPES", ("quad",)):
        raise UsageError(f"the reference renders no --shape {scene.shape}")


def groups(points: list[Point]) -> list[list[Point]]:
    """Consecutive points sharing material, shape, view and size (expand() orders them so)."""
    out: list[list[Point]] = []

    def key(p: Point) -> tuple:
        return (p.material, p.shape, p.view, p.width, p.height)

    for p in points:
        if out and key(out[-1][0]) == key(p):
            out[-1].append(p)
        else:
            out.append([p])
    return out


class Bench:
    """The backends of one benchmark run and the caches they share."""

    def __init__(
        self,
        cfg: SweepConfig,
        given: dict,
        materials: dict[str, Material],
        renderer: FrameRenderer,
        peer: GLPeer | None,
        peer_reason: str,
    ) -> None:
        self.cfg, self.given, self.materials = cfg, given, materials
        self.renderer, self.peer, self.peer_reason = renderer, peer, peer_reason
        self._exact: dict[tuple, Hits] = {}
        self._bases: dict[int, Scene] = {}
        self._reference_methods: list[str] | None = None
        self._out: dict[tuple[str, int, int], np.ndarray] = {}
        self.last_cpu_ms = 0.0  # CPU time of the last vk_frame / peer_frame
        self.last_dispatch_ms: float | None = None  # dispatch GPU time of the last vk_frame

    def _buffer(self, who: str, w: int, h: int) -> np.ndarray:
        """A preallocated (h, w, 4) uint8 array each side reads its pixels into."""
        key = (who, w, h)
        buf = self._out.get(key)
        if buf is None:
            buf = self._out[key] = np.empty((h, w, 4), np.uint8)
        return buf

    def base(self, material: Material) -> Scene:
        """The scene the user's flags describe for `material` (flags > its defaults > spec)."""
        b = self._bases.get(id(material))
        if b is None:
            b = self._bases[id(material)] = resolve(self.given, material)
        return b

    # -- one Vulkan / peer frame -----------------------------------------------------------
    def vk_frame(self, scene: Scene, material: Material) -> tuple[np.ndarray, float, float | None]:
        """(image, wall ms, gpu ms) of one Vulkan frame: parameter write to the pixels in a
        preallocated array (`render(out=...)`, as the peer's `read_into`), then copied out of
        the timed span. Sets last_cpu_ms and last_dispatch_ms."""
        r = self.renderer
        buf = self._buffer("vk", scene.width, scene.height)
        c0, t0 = cpu_ms(), time.perf_counter()
        r.render(scene, material, out=buf)
        wall = (time.perf_counter() - t0) * 1e3
        self.last_cpu_ms = cpu_ms() - c0
        timing = r.last_timing
        assert timing is not None  # set by render()
        self.last_dispatch_ms = timing.dispatch_ms
        return buf.copy(), wall, timing.gpu_ms

    def peer_frame(
        self, scene: Scene, material: Material
    ) -> tuple[np.ndarray, float, float | None]:
        """(image, wall ms, gpu ms) of one peer frame, timed like vk_frame; sets last_cpu_ms."""
        p = self.peer
        buf = self._buffer("gl", scene.width, scene.height)
        c0 = cpu_ms()
        p.render(scene, material, out=buf)  # type: ignore[union-attr]
        self.last_cpu_ms = cpu_ms() - c0
        return buf.copy(), p.last_wall_ms, p.gpu_ms_if_reliable()  # type: ignore[union-attr]

    def peer_status(self, scene: Scene) -> str:
        """'ok' when the peer can draw this scene, else why not."""
        if not self.cfg.peer:
            return "off"
        if self.peer is None:
            return self.peer_reason
        if scene.shape != "quad":
            return f"n/a (--shape {scene.shape})"
        from .peer_glsl import unsupported

        why = unsupported(scene)
        return f"n/a ({why})" if why else "ok"

    # -- the reference ------------------------------------------------------------------------
    def reference_methods(self) -> list[str]:
        if self._reference_methods is None:
            from .. import reference

            self._reference_methods = list(reference.method_names())
        return self._reference_methods

    def exact_hits(self, scene: Scene, material: Material) -> Hits:
        """The exact hits of spec §1 for `scene` (cached per series)."""
        from .. import reference

        es = exact_scene(scene)
        key = (id(material), es)
        hits = self._exact.get(key)
        if hits is None:
            hits = self._exact[key] = reference.render(es, material, method="exact", progress=False)
            while len(self._exact) > 8:
                self._exact.pop(next(iter(self._exact)))
        return hits

    # -- a group of points ---------------------------------------------------------------------
    def measure_group(
        self,
        points: list[Point],
        out: list[PointResult],
        tick: Callable[[int], None] = lambda n: None,
    ) -> None:
        """Measure points that share material, view and size, frame by frame interleaved:
        each round renders every point once (Vulkan, then the peer), so all their ratios
        (step vs step, mode vs mode, Vulkan vs peer) see the same machine load. Results are
        appended to `out`; on Ctrl-C the frames timed so far are kept (without quality) and
        KeyboardInterrupt is raised again. tick(n): n more units of work done."""
        cfg = self.cfg
        runs = []
        for p in points:
            scene = p.scene(self.base(self.materials[p.material]))
            res = PointResult(p)
            res.peer = {"status": self.peer_status(scene)}
            runs.append(_Run(p, scene, self.materials[p.material], res))
        rounds: Rounds[int] = Rounds()
        cases = {id(r): self._point_frame(r) for r in runs}
        try:  # the first dispatch JIT-compiles on lavapipe: the warm-up rounds
            interleaved(cases, cfg.warmup, cfg.repeat, tick=tick, into=rounds)
        except KeyboardInterrupt:
            for r in runs:
                if rounds.values(id(r)):
                    r.finish_timing(rounds)
                    r.res.reference = {"status": "interrupted"}
                    out.append(r.res)
            raise
        for r in runs:
            r.finish_timing(rounds)
        for r in runs:
            r.res.reference = {"status": "interrupted"}
            out.append(r.res)
        for r in runs:
            if cfg.reference and cfg.reference_points:
                try:
                    r.res.reference = self.measure_reference(r.scene, r.mat, r.image)
                except UsageError as e:  # a scene feature the reference does not model
                    r.res.reference = {"status": "n/a", "reason": str(e)}
            else:
                r.res.reference = {"status": "off"}
            if cfg.quality:
                try:
                    r.res.quality, r.res.coverage = self.measure_quality(r.scene, r.mat)
                except UsageError as e:
                    r.res.quality = {"status": "n/a", "reason": str(e)}
            tick(1)

    def _point_frame(self, r: _Run) -> Callable[[], dict]:
        """One round of a point: a Vulkan frame, then (where it draws the scene) a peer
        frame; the last images kept for the PSNR and the quality."""

        def frame() -> dict:
            r.image, wall, gpu = self.vk_frame(r.scene, r.mat)
            got = {"wall": wall, "gpu": gpu, "cpu": self.last_cpu_ms}
            got["dispatch"] = self.last_dispatch_ms
            if r.use_peer:
                r.peer_image, pw, pg = self.peer_frame(r.scene, r.mat)
                got |= {"peer_wall": pw, "peer_gpu": pg, "peer_cpu": self.last_cpu_ms}
            return got

        return frame

    def measure_reference(self, scene: Scene, mat: Material, vk_image: np.ndarray | None) -> dict:
        """Wall time of the numpy reference rendering the same scene and method; each of its
        frames sits between two Vulkan frames, whose median the speed-up is taken against."""
        from .. import reference

        if scene.method not in self.reference_methods():
            return {"status": f"n/a (no reference {scene.method})"}
        reference_shapes(scene)
        got: dict = {}

        def numpy_frame() -> None:
            got["hits"] = reference.render(scene, mat, method=scene.method, progress=False)

        rounds = self.between_vulkan(scene, mat, numpy_frame)
        hits = got.get("hits")
        wall, vk = Stats.of(rounds.values("other")), Stats.of(adjacent(rounds))
        out: dict = {
            "status": "ok",
            "method": scene.method,
            "wall": wall,
            "vulkan_adjacent": vk,
            "speedup": speedup(wall, vk),
        }
        if vk_image is not None and hits is not None:
            out["psnr_vs_vulkan"] = reference.image_metrics(hits.image, vk_image).psnr
        return out

    def between_vulkan(self, scene: Scene, mat: Material, other: Case) -> Rounds[str]:
        """`other` timed (wall ms), each call between two Vulkan frames of `scene` (a load
        change hits both alike), reference_repeat rounds (at least one); see `adjacent`."""
        cases: dict[str, Case] = {
            "before": lambda: {"wall": self.vk_frame(scene, mat)[1]},
            "other": other,
            "after": lambda: {"wall": self.vk_frame(scene, mat)[1]},
        }
        return interleaved(cases, 0, max(1, self.cfg.reference_repeat))

    def measure_quality(self, scene: Scene, mat: Material) -> tuple[dict, float]:
        """Hit metrics of the Vulkan render against the exact hit, and the quad coverage."""
        from .. import reference

        reference_shapes(scene)
        qs = quality_scene(scene, self.cfg.quality_max_pixels)
        hits = self.renderer.render_hits(qs, mat)
        exact = self.exact_hits(qs, mat)
        hs = height_scale_of(qs, mat)
        m = reference.hit_metrics(hits, exact, mat, height_scale=hs, shape=qs.shape).as_dict()
        m["quality_size"] = f"{qs.width}x{qs.height}"
        return m, float(np.mean(hits.mask))
