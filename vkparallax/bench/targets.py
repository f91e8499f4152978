"""The performance targets of the benchmark issue, each measured and judged PASS/MISS.

Frame time is the Vulkan wall time (parameter write -> submit -> fence -> readback), median
after warm-up; every ratio is of two things measured in this run, frame by frame interleaved.
Targets 1-5 get their own measurements (5 a log-log fit over sizes, interleaved); 6 is a
log-log fit over the sweep's points at its largest size."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from ..backends import Backend
from ..errors import UsageError
from ..scene import Scene
from ..textures import Material
from .harness import Case, Metrics, interleaved
from .measure import (
    PEER_EQUAL_PSNR,
    Bench,
    PointResult,
    Stats,
    adjacent,
    median,
    speedup,
)

HOST_OVERHEAD_MS = 0.3
POM_OVER_BUMP = 1.5
PEER_SPEEDUP = 1.5
REFERENCE_SPEEDUP = 30.0
PIXEL_EXPONENT_MAX = 1.1
STEPS_EXPONENT_MAX = 1.0


@dataclass
class Target:
    """One target: what is asked, what was measured, and the verdict (None: not measured)."""

    name: str
    goal: str
    measured: str
    value: float | None
    passed: bool | None
    detail: dict = field(default_factory=dict)
    info: bool = False  # reported, not judged

    @property
    def verdict(self) -> str:
        if self.info:
            return "info" if self.value is not None else "n/a"
        return "n/a" if self.passed is None else "PASS" if self.passed else "MISS"

    def as_dict(self) -> dict:
        d = asdict(self)
        d["verdict"] = self.verdict
        d["detail"] = {
            k: (asdict(v) if isinstance(v, Stats) else v) for k, v in d["detail"].items()
        }
        return d


def loglog_exponent(x: Sequence[float], y: Sequence[float | None]) -> float | None:
    """Slope of log y over log x (least squares); None with fewer than 2 distinct x."""
    pts = [(a, b) for a, b in zip(x, y, strict=True) if a > 0 and b is not None and b > 0]
    if len({a for a, _ in pts}) < 2:
        return None
    lx = np.log([a for a, _ in pts])
    ly = np.log([b for _, b in pts])
    return float(np.polyfit(lx, ly, 1)[0])


# -- targets 1-4: dedicated measurements -------------------------------------------------------
def host_overhead(bench: Bench, material: Material, frames: int) -> Target:
    """Wall - GPU per frame at 64x64, with where the host time goes."""
    r = bench.renderer
    scene = bench.base(material).replace(width=64, height=64)

    def frame() -> Metrics:
        _, w, g = bench.vk_frame(scene, material)
        assert r.last_timing is not None  # set by the frame vk_frame rendered
        return {"wall": w, "gpu": g, "inner": r.last_timing.wall_ms}

    rounds = interleaved({"frame": frame}, 3, frames)
    walls, gpus = rounds.values("frame", "wall"), rounds.values("frame", "gpu")
    inner = rounds.values("frame", "inner")

    def param_write() -> None:
        r.prepare(scene, material)

    packs = interleaved({"pack": param_write}, 0, frames).values("pack")
    if any(g is None for g in gpus):
        return Target(
            "host overhead (64x64)",
            f"wall - GPU <= {HOST_OVERHEAD_MS} ms",
            "n/a: no timestamps",
            None,
            None,
        )
    host = Stats.of(_minus(walls, gpus))
    pack = Stats.of(packs)
    copy = Stats.of(_minus(walls, inner))
    submit = Stats.of(_minus(inner, gpus))
    host_ms = median(host)
    return Target(
        "host overhead (64x64)",
        f"wall - GPU <= {HOST_OVERHEAD_MS} ms",
        f"{host_ms:.3f} ms (params {median(pack):.3f}, submit+fence+query "
        f"{median(submit) - median(pack):.3f}, readback copy {median(copy):.3f})",
        host_ms,
        host_ms <= HOST_OVERHEAD_MS,
        {
            "host": host,
            "param_write": pack,
            "renderer_wall_minus_gpu": submit,
            "readback_copy": copy,
            "wall": Stats.of(walls),
            "gpu": Stats.of(gpus),
        },
    )


def _minus(a: list[float | None], b: list[float | None]) -> list[float | None]:
    """a - b, round by round (None where either is missing)."""
    return [x - y if x is not None and y is not None else None for x, y in zip(a, b, strict=True)]


def _vk_wall(bench: Bench, scene: Scene, material: Material) -> Case:
    """A case of one Vulkan frame timed by Bench.vk_frame (wall and CPU ms)."""

    def frame() -> Metrics:
        return {"wall": bench.vk_frame(scene, material)[1], "cpu": bench.last_cpu_ms}

    return frame


def full_hd_targets(bench: Bench, material: Material, size: tuple[int, int]) -> list[Target]:
    """POM (32 max samples) vs bump only, vs the GL peer (peer_targets), vs the numpy
    reference."""
    cfg = bench.cfg
    w, h = size
    label = f"{w}x{h}"
    pom = _target_scene(bench.base(material), w, h)
    bump = pom.replace(mode=2)
    cases = {"pom": _vk_wall(bench, pom, material), "bump": _vk_wall(bench, bump, material)}
    rounds = interleaved(cases, cfg.warmup, cfg.repeat)
    s_pom, s_bump = Stats.of(rounds.values("pom")), Stats.of(rounds.values("bump"))
    ratio = median(s_pom) / median(s_bump)
    out = [
        Target(
            f"pom@32 vs bump only ({label})",
            f"frame(mode 3) <= {POM_OVER_BUMP}x frame(mode 2)",
            f"{ratio:.2f}x ({median(s_pom):.1f} vs {median(s_bump):.1f} ms)",
            ratio,
            ratio <= POM_OVER_BUMP,
            {"pom": s_pom, "bump": s_bump},
        )
    ]
    out += peer_targets(bench, material, size)
    goal = f"Vulkan >= {REFERENCE_SPEEDUP:g}x faster than the numpy reference"
    if cfg.reference:
        try:
            out.append(_reference_target(bench, material, pom, label, goal))
        except UsageError as e:  # a scene feature the reference does not model
            out.append(Target(f"vs numpy reference ({label})", goal, f"n/a: {e}", None, None))
    else:
        out.append(Target(f"vs numpy reference ({label})", goal, "off", None, None))
    return out


GRAZING_EYE = (0.0, 0.35, 2.2)
"""The grazing camera of the peer targets: the default camera (spec §1.5) lowered to ~81 degrees."""


def peer_cases(base: Scene, w: int, h: int) -> list[tuple[str, Scene]]:
    """The peer comparison's scenes: bump only (mode 2), pom at the default 8..32 samples and at
    8..128, each from the default camera (spec §1.5) and from the grazing one."""
    pom = _target_scene(base, w, h)
    out = []
    for cam, eye in (("default camera", pom.eye), ("grazing camera", GRAZING_EYE)):
        sc = pom.replace(eye=eye)
        out.append((f"mode 2, {cam}", sc.replace(mode=2)))
        out.append((f"pom 8..32, {cam}", sc))
        out.append((f"pom 8..128, {cam}", sc.replace(max_samples=128)))
    return out


def peer_targets(bench: Bench, material: Material, size: tuple[int, int]) -> list[Target]:
    """Vulkan vs the OpenGL peer in each of `peer_cases`: per case a warm-up, then `repeat`
    rounds of one Vulkan frame and one peer frame (the same readback into a preallocated
    array on both sides). PASS: wall-time ratio >= PEER_SPEEDUP and images >= PEER_EQUAL_PSNR
    dB apart. CPU-time ratios (all threads of the process) are reported beside the wall ratio:
    on a shared machine they move less."""
    from ..reference import image_metrics

    cfg = bench.cfg
    w, h = size
    goal = f"Vulkan >= {PEER_SPEEDUP}x faster, PSNR >= {PEER_EQUAL_PSNR:g} dB"
    out = []
    for label, sc in peer_cases(bench.base(material), w, h):
        name = f"vs OpenGL peer: {label} ({w}x{h})"
        status = bench.peer_status(sc)
        if status != "ok":
            out.append(Target(name, goal, status, None, None))
            continue
        images: dict[str, np.ndarray] = {}
        rounds = interleaved(_vk_and_peer(bench, sc, material, images), cfg.warmup, cfg.repeat)
        img, pimg = images["vk"], images["peer"]
        s_vw, s_pw = Stats.of(rounds.values("vk")), Stats.of(rounds.values("peer"))
        s_vc, s_pc = Stats.of(rounds.values("vk", "cpu")), Stats.of(rounds.values("peer", "cpu"))
        s_vg, s_pg = Stats.of(rounds.values("vk", "gpu")), Stats.of(rounds.values("peer", "gpu"))
        s_vd = Stats.of(rounds.values("vk", "dispatch"))
        sp, sp_cpu = speedup(s_pw, s_vw), speedup(s_pc, s_vc)
        # On a GPU (GL timer queries time the draw): the dispatch alone vs the GL draw
        gpu = ""
        if s_pg is not None and s_vd is not None:
            gpu = f"; GPU: GL draw {s_pg.median:.3f} vs dispatch {s_vd.median:.3f} ms"
        psnr = image_metrics(pimg, img).psnr
        equal = psnr >= PEER_EQUAL_PSNR
        out.append(
            Target(
                name,
                goal,
                f"{sp:.2f}x wall, {sp_cpu:.2f}x CPU (GL {median(s_pw):.1f} vs {median(s_vw):.1f}"
                f" ms; CPU {median(s_pc):.1f} vs {median(s_vc):.1f} ms{gpu}; PSNR {psnr:.1f} dB"
                + ("" if equal else f" < {PEER_EQUAL_PSNR:g}: images differ")
                + ")",
                sp,
                bool(sp is not None and sp >= PEER_SPEEDUP and equal),
                {
                    "peer": s_pw,
                    "vulkan": s_vw,
                    "peer_cpu": s_pc,
                    "vulkan_cpu": s_vc,
                    "cpu_speedup": sp_cpu,
                    "vulkan_gpu": s_vg,
                    "vulkan_dispatch": s_vd,
                    "peer_gpu": s_pg,
                    "gpu_speedup": speedup(s_pg, s_vd),
                    "psnr": psnr,
                    "eye": list(sc.eye),
                    "mode": sc.mode,
                    "max_samples": sc.max_samples,
                },
            )
        )
    return out


def _vk_and_peer(
    bench: Bench, scene: Scene, material: Material, images: dict[str, np.ndarray]
) -> dict[str, Case]:
    """The two cases of a peer comparison, a Vulkan frame then a peer frame (wall, CPU, GPU
    ms; the Vulkan dispatch too); each keeps its last image in `images`."""

    def vk() -> Metrics:
        images["vk"], wall, gpu = bench.vk_frame(scene, material)
        dispatch = bench.last_dispatch_ms
        return {"wall": wall, "cpu": bench.last_cpu_ms, "gpu": gpu, "dispatch": dispatch}

    def peer() -> Metrics:
        images["peer"], wall, gpu = bench.peer_frame(scene, material)
        return {"wall": wall, "cpu": bench.last_cpu_ms, "gpu": gpu}

    return {"vk": vk, "peer": peer}


def thread_scaling(
    bench: Bench, material: Material, size: tuple[int, int], threads: list[int]
) -> Target:
    """lavapipe's frame time (pom 8..32, the default camera) per LP_NUM_THREADS: one Renderer per
    thread count (llvmpipe reads it when a device is made), frames interleaved across them.
    Reported, not judged."""

    from ..render import Renderer

    name = "lavapipe thread scaling"
    goal = "frame time per LP_NUM_THREADS (reported)"
    dev = getattr(bench.renderer, "device_name", "")
    if "llvmpipe" not in dev:
        return Target(name, goal, f"n/a: not lavapipe ({dev})", None, None, info=True)
    threads = sorted(set(threads))
    if not threads:
        return Target(name, goal, "n/a: no thread counts", None, None, info=True)
    w, h = size
    sc = _target_scene(bench.base(material), w, h)
    old = os.environ.get("LP_NUM_THREADS")
    rs = {}
    try:
        for n in threads:
            os.environ["LP_NUM_THREADS"] = str(n)
            rs[n] = Renderer(bench.cfg.device)
    finally:
        if old is None:
            os.environ.pop("LP_NUM_THREADS", None)
        else:
            os.environ["LP_NUM_THREADS"] = old
    buf = np.empty((h, w, 4), np.uint8)

    def frame(r: Backend) -> Case:
        def run() -> Metrics:
            r.render(sc, material, out=buf)  # timed by the harness: render to the pixels
            assert r.last_timing is not None  # set by render()
            return {"dispatch": r.last_timing.dispatch_ms}

        return run

    try:
        cases = {n: frame(r) for n, r in rs.items()}
        rounds = interleaved(cases, max(1, bench.cfg.warmup), bench.cfg.repeat)
    finally:
        for r in rs.values():
            r.close()
    med = {n: median(Stats.of(rounds.values(n))) for n in threads}
    dmed = {n: rounds.median(n, "dispatch") for n in threads}
    one = med[threads[0]]
    text = ", ".join(f"{n}: {med[n]:.1f} ms (x{one / med[n]:.2f})" for n in threads)
    return Target(
        name,
        goal,
        f"pom@32 {w}x{h} wall per frame, speed-up vs {threads[0]} thread(s): {text}",
        one / med[threads[-1]],
        None,
        {
            "threads": threads,
            "frame_ms": [med[n] for n in threads],
            "dispatch_ms": [dmed[n] for n in threads],
        },
        info=True,
    )


def _reference_target(
    bench: Bench, material: Material, pom: Scene, label: str, goal: str
) -> Target:
    """The numpy reference on the target scene, each frame between two Vulkan frames."""
    from .. import reference

    # Each numpy frame between two Vulkan frames: a load change hits both alike.

    def numpy_frame() -> None:
        reference.render(pom, material, method="pom", progress=False)

    rounds = bench.between_vulkan(pom, material, numpy_frame)
    s_ref, s_adj = Stats.of(rounds.values("other")), Stats.of(adjacent(rounds))
    sp = speedup(s_ref, s_adj)
    return Target(
        f"vs numpy reference ({label})",
        goal,
        f"{sp:.1f}x ({median(s_ref):.0f} vs {median(s_adj):.1f} ms)",
        sp,
        sp is not None and sp >= REFERENCE_SPEEDUP,
        {"reference": s_ref, "vulkan": s_adj},
    )


# -- targets 5-6: fits over the sweep -----------------------------------------------------------
def _series(results: list[PointResult]) -> list[PointResult]:
    """The points of the representative series: first parallax mode, first method, first
    material, first shape, the 'default' view if swept."""
    done = [r for r in results if r.vk_wall is not None]
    par = [r for r in done if r.point.parallax]
    if not par:
        return []
    modes = {r.point.mode for r in par}
    mode = 3 if 3 in modes else par[0].point.mode
    first = next(r.point for r in par if r.point.mode == mode)
    views = {r.point.view for r in par}
    view = "default" if "default" in views else first.view
    return [
        r
        for r in par
        if r.point.mode == first.mode
        and r.point.method == first.method
        and r.point.material == first.material
        and r.point.shape == first.shape
        and r.point.view == view
    ]


def pixel_scaling(bench: Bench, material: Material, sizes: list[tuple[int, int]]) -> Target:
    """Frame time of the target scene (pom, 32 max samples, mode 3) at every size, frame by
    frame interleaved across sizes, and the exponent of a log-log fit over pixel count."""
    goal = f"frame time ~ pixels^k, k <= {PIXEL_EXPONENT_MAX}"
    sizes = sorted(set(sizes), key=lambda s: s[0] * s[1])
    if len({w * h for w, h in sizes}) < 2:
        return Target("linear in pixel count", goal, "n/a: needs >= 2 sizes", None, None)
    scenes = [_target_scene(bench.base(material), w, h) for w, h in sizes]
    cases = {i: _vk_wall(bench, sc, material) for i, sc in enumerate(scenes)}
    rounds = interleaved(cases, bench.cfg.warmup, bench.cfg.repeat)
    med = [median(Stats.of(rounds.values(i))) for i in range(len(scenes))]
    px = [w * h for w, h in sizes]
    k = loglog_exponent(px, med)
    per_mpx = ", ".join(
        f"{w}x{h} {m:.1f} ms ({m / (w * h / 1e6):.0f} ms/Mpx)"
        for (w, h), m in zip(sizes, med, strict=True)
    )
    return Target(
        "linear in pixel count",
        goal,
        f"k = {k:.2f} (pom@32 mode 3, {per_mpx})",
        k,
        k is not None and k <= PIXEL_EXPONENT_MAX,
        {"sizes": [f"{w}x{h}" for w, h in sizes], "frame_ms": med},
    )


def _target_scene(base: Scene, w: int, h: int) -> Scene:
    """The spec's default POM at size w x h: mode 3, pom, 8..32 samples by view angle."""
    return base.replace(
        width=w,
        height=h,
        mode=3,
        method="pom",
        step_size=None,
        max_samples=32,
        min_samples=min(Scene().min_samples, 32),
    )


def steps_scaling(results: list[PointResult]) -> Target:
    goal = f"frame time ~ samples^k, k < {STEPS_EXPONENT_MAX:g} (early exit)"
    series = _series(results)
    if not series:
        return Target("sub-linear in sample count", goal, "n/a: no parallax points", None, None)
    big = max(r.point.width * r.point.height for r in series)
    pts = sorted(
        (r for r in series if r.point.width * r.point.height == big),
        key=lambda r: r.point.march_samples,
    )
    n = [r.point.march_samples for r in pts]
    t = [median(r.vk_wall) for r in pts]
    k = loglog_exponent(n, t)
    if k is None:
        return Target("sub-linear in sample count", goal, "n/a: needs >= 2 --steps", None, None)
    p0 = pts[0].point
    # The march's own cost: minus the same view's frame without parallax, where measured.
    flat_mode = {1: 0, 3: 2}[p0.mode]
    flat = [
        r
        for r in results
        if r.vk_wall is not None
        and r.point.mode == flat_mode
        and (r.point.width, r.point.height, r.point.view, r.point.material, r.point.shape)
        == (p0.width, p0.height, p0.view, p0.material, p0.shape)
    ]
    march_k = None
    if flat:
        base = median(flat[0].vk_wall)
        march_k = loglog_exponent(n, [x - base for x in t])
    extra = ""
    if march_k is not None:
        extra = f"; march cost alone (minus mode {flat_mode}) k = {march_k:.2f}"
    return Target(
        "sub-linear in sample count",
        goal,
        f"k = {k:.2f} ({p0.step_mode} steps {n[0]}..{n[-1]}, {p0.size} {p0.view}{extra})",
        k,
        k < STEPS_EXPONENT_MAX,
        {"samples": n, "frame_ms": t, "march_exponent": march_k, "step_mode": p0.step_mode},
    )
