"""Two targets about speed that users feel: the quality-matched race and the tap ceiling.

**The race.** A user wants an image within some error of the exact hit (spec §1), as fast as
possible, not "pom at 32 steps". Per view (spec's camera and the grazing one, at the target
size): every candidate configuration of vkparallax (every marching method at several sample
counts) and of the GL peer (its POM at sample counts up to 1024, and relief-style binary
refinement after the same layer search, which a good GL programmer adds) is scored by one
metric against the numpy exact hit: the share of the pixels hit by both whose hit lies within
half a height-map texel of the exact one (every such pixel: where the texture is minified a
march samples a coarser mip level than the exact hit's level 0 and may land farther away, which
is what the user's image shows; both sides report their hits the same way, `render_hits`). Quality
is measured at the target size itself (a smaller image samples other mip levels, so its errors
would be another configuration's), and so is time, every candidate in
interleaved rounds so a load change hits them alike. For each error level (what pom 8..32
reaches, what pom 8..128 reaches, 99.9%) the least wall time of each side among its candidates
that reach the level: the ratio is the target (>= RACE_SPEEDUP).

**The ceiling** (vkparallax/bench/ceiling.py): the march's taps per second as a share of a
microbenchmark that does nothing but dependent bilinear taps of the same texture."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..hits import Hits
from ..scene import Scene
from ..textures import Material
from .ceiling import TapCeiling, march_rate
from .harness import Case, Metrics, interleaved
from .measure import Bench
from .targets import GRAZING_EYE, Target, _target_scene

RACE_SPEEDUP = 3.0
CEILING_SHARE = 0.6
TEXEL = 0.5
"""A hit within this many height-map texels of the exact one counts as right."""

VK_CANDIDATES: list[tuple[str, dict]] = (
    [(f"pom 8..{n}", {"method": "pom", "max_samples": n}) for n in (8, 16, 32, 64, 128, 256, 512)]
    + [(f"steep 8..{n}", {"method": "steep", "max_samples": n}) for n in (32, 128, 512)]
    + [
        (f"relief 8..{n} r{k}", {"method": "relief", "max_samples": n, "refine_steps": k})
        for n in (8, 16, 32, 64)
        for k in (2, 5)
    ]
    + [
        (f"secant 8..{n} r{k}", {"method": "secant", "max_samples": n, "refine_steps": k})
        for n in (8, 16, 32)
        for k in (2, 5)
    ]
    + [("cone", {"method": "cone"}), ("exact", {"method": "exact"})]
)
PEER_CANDIDATES: list[tuple[str, dict]] = [
    (f"GL pom 8..{n}", {"method": "pom", "max_samples": n})
    for n in (8, 16, 32, 64, 128, 256, 512, 1024)
] + [
    (f"GL relief 8..{n} r{k}", {"method": "relief", "max_samples": n, "refine_steps": k})
    for n in (8, 16, 32, 64, 128)
    for k in (2, 5)
]
VIEWS: tuple[tuple[str, dict], ...] = (("spec camera", {}), ("grazing", {"eye": GRAZING_EYE}))


def within(hits: Hits, exact: Hits, material: Material) -> float:
    """Share of the pixels hit by both whose uv is within TEXEL texels of the exact hit's."""
    both = hits.mask & exact.mask
    both &= np.isfinite(hits.uv).all(-1) & np.isfinite(exact.uv).all(-1)
    if not both.any():
        return 0.0
    wh = np.asarray(material.texture_levels()["height"].size, np.float64)
    d = (hits.uv[both].astype(np.float64) - exact.uv[both]) * wh
    return float(np.mean(np.sqrt((d**2).sum(-1)) <= TEXEL))


@dataclass
class _Entry:
    label: str
    side: str  # "vulkan" or "peer"
    scene: Scene
    share: float
    wall: float = 0.0  # median ms over the timed rounds
    cpu: float = 0.0


def _frame(bench: Bench, e: _Entry, material: Material) -> Case:
    def run() -> Metrics:
        frame = bench.vk_frame if e.side == "vulkan" else bench.peer_frame
        return {"wall": frame(e.scene, material)[1], "cpu": bench.last_cpu_ms}

    return run


def _race_view(bench: Bench, material: Material, scene: Scene) -> list[_Entry]:
    """Every candidate of both sides scored (share) and, if it reaches the lowest level
    anyone needs, timed."""
    qs = scene  # at the target size: a smaller image would sample other mip levels
    exact = bench.exact_hits(qs, material)
    entries = []
    sides = [("vulkan", VK_CANDIDATES)] + ([("peer", PEER_CANDIDATES)] if bench.peer else [])
    for side, cands in sides:
        for label, changes in cands:
            q = qs.replace(**changes)
            if side == "vulkan":
                hits = bench.renderer.render_hits(q, material)
            else:
                assert bench.peer is not None  # peer candidates only with a peer (sides)
                hits = bench.peer.render_hits(q, material)
            share = within(hits, exact, material)
            entries.append(_Entry(label, side, scene.replace(**changes), share))
    cases = {i: _frame(bench, e, material) for i, e in enumerate(entries)}
    rounds = interleaved(cases, bench.cfg.warmup, bench.cfg.repeat)
    for i, e in enumerate(entries):
        e.wall = rounds.median(i, "wall") or math.nan
        e.cpu = rounds.median(i, "cpu") or math.nan
    return entries


def _best(entries: list[_Entry], side: str, level: float) -> _Entry | None:
    ok = [e for e in entries if e.side == side and e.share >= level - 1e-12]
    return min(ok, key=lambda e: e.wall) if ok else None


def race_targets(bench: Bench, material: Material, size: tuple[int, int]) -> list[Target]:
    """The race's targets: per view and error level, fastest vkparallax vs fastest GL peer."""
    w, h = size
    out = []
    for view, changes in VIEWS:
        scene = _target_scene(bench.base(material), w, h).replace(**changes)
        entries = _race_view(bench, material, scene)
        share = {e.label: e.share for e in entries if e.side == "vulkan"}
        levels = [
            (f"as pom 8..32 ({share['pom 8..32']:.2%})", share["pom 8..32"]),
            (f"as pom 8..128 ({share['pom 8..128']:.2%})", share["pom 8..128"]),
            ("99.9%", 0.999),
        ]
        table = [
            {"label": e.label, "side": e.side, "share": e.share, "wall": e.wall, "cpu": e.cpu}
            for e in entries
        ]
        for name, level in levels:
            vk, gl = _best(entries, "vulkan", level), _best(entries, "peer", level)
            title = f"race {view} {w}x{h}: hits within {TEXEL} texel {name}"
            goal = f"fastest vkparallax >= {RACE_SPEEDUP:g}x faster than the fastest GL peer"
            detail = {"level": level, "candidates": table}
            if vk is None:
                out.append(Target(title, goal, "vkparallax never reaches it", None, False, detail))
                continue
            if gl is None:
                why = "no GL peer" if not bench.peer else "the GL peer never reaches it"
                measured = f"{why} (vkparallax: {vk.label} {vk.wall:.1f} ms)"
                out.append(
                    Target(title, goal, measured, None, None if not bench.peer else True, detail)
                )
                continue
            ratio, cpu_ratio = gl.wall / vk.wall, gl.cpu / vk.cpu
            measured = (
                f"{ratio:.2f}x by wall, {cpu_ratio:.2f}x by CPU ({vk.label} {vk.wall:.1f} ms, "
                f"{vk.share:.2%} vs {gl.label} {gl.wall:.1f} ms, {gl.share:.2%})"
            )
            detail |= {"vulkan": vk.label, "peer": gl.label, "cpu_ratio": cpu_ratio}
            out.append(Target(title, goal, measured, ratio, ratio >= RACE_SPEEDUP, detail))
    return out


CEILING_METHODS = ("pom", "steep", "relief", "secant", "cone", "exact")


def ceiling_targets(bench: Bench, material: Material, size: tuple[int, int]) -> list[Target]:
    """The march's taps/s as a share of the tap ceiling, per method at spec's camera, all
    measured in interleaved rounds (ceiling chains, each method, the bump-only frame)."""
    w, h = size
    base = _target_scene(bench.base(material), w, h)
    ceiling = TapCeiling(bench.renderer, material)
    scenes = {m: base.replace(method=m) for m in CEILING_METHODS}
    taps: dict[str, np.ndarray] = {}
    for m, s in scenes.items():
        t = bench.renderer.render_hits(s, material).taps
        assert t is not None  # the Vulkan renderer's hits count every pixel's taps
        taps[m] = t
    bump = base.replace(mode=2)
    lo, hi = 16, 80

    def chain(taps: int) -> Case:
        return lambda: {"wall": ceiling.seconds(w, h, taps, True, 1) * 1e3}

    def dispatch(s: Scene) -> Case:
        def run() -> Metrics:
            bench.vk_frame(s, material)
            return {"wall": bench.last_dispatch_ms}  # the dispatch's GPU time

        return run

    cases = {"lo": chain(lo), "hi": chain(hi)}
    cases |= {m: dispatch(s) for m, s in [*scenes.items(), ("bump", bump)]}
    rounds = interleaved(cases, bench.cfg.warmup, bench.cfg.repeat)
    med = {
        k: ms
        for k in cases
        if None not in rounds.values(k) and (ms := rounds.median(k)) is not None
    }
    if "pom" not in med or "bump" not in med:
        return [Target("tap ceiling", "", "n/a: no timestamps", None, None)]
    top = w * h * (hi - lo) / ((med["hi"] - med["lo"]) * 1e-3)
    out = []
    for m in CEILING_METHODS:
        whole = march_rate(taps[m], med[m]) / top
        own_ms = med[m] - med["bump"]
        own = march_rate(taps[m], own_ms) / top if own_ms > 0 else float("nan")
        per_px = float(taps[m][taps[m] > 0].mean()) if (taps[m] > 0).any() else 0.0
        name = f"tap ceiling {m} ({w}x{h}, spec camera)"
        measured = (
            f"{own:.0%} of {top / 1e9:.2f} G taps/s over the march's own time "
            f"(dispatch - bump-only dispatch), {whole:.0%} over the whole dispatch; "
            f"{per_px:.1f} taps per pixel"
        )
        detail = {
            "ceiling_taps_per_s": top,
            "taps": int(taps[m].sum()),
            "dispatch_ms": med[m],
            "bump_dispatch_ms": med["bump"],
            "share_whole": whole,
            "share_own": own,
        }
        if m == "pom":
            out.append(
                Target(
                    name,
                    f"march taps/s >= {CEILING_SHARE:.0%} of the ceiling",
                    measured,
                    own,
                    own >= CEILING_SHARE,
                    detail,
                )
            )
        else:
            out.append(Target(name, "reported", measured, own, None, detail, info=True))
    return out
