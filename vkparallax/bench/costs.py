"""What the 0.3 features cost, as benchmark targets (never tests): a closed shape's frame
against the quad's per surface pixel (spec §6), and PBR shading with an environment against
the lab's (spec §7), both at pom 8..32 and the target size, all frames interleaved after a
warm-up. Per surface pixel: each frame's wall time over the pixels its rays hit (render_hits'
mask), so a shape that covers fewer pixels than the quad is not charged for the ones it does
not shade; the closed shapes are seen by their preview camera (spec §6).

Interleaved, each frame follows another scene's on the same target: with its view unchanged
it fills the target with the background again and keeps its dispatch lists. What a new view
costs (the lists made again: the shapes' classification traces every pixel's ray and its
footprint, the quad's is a homography) is reported beside it for the sphere: the eye moves
by 1e-4 of its distance and back, frame by frame, as in an orbit.

Reported beside them on request: --costs-steady (each closed shape's second frame in a row
against the quad's), --costs-methods (per closed shape, each method's time and depth error
against the exact march) and --costs-steps (pbr against lab at fixed pom steps, by the
per-round ratios of the GPU time). --passes: what render passes cost (passes_target)."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..passes import PASSES, png_writer
from ..scene import Scene, height_scale_of
from ..shapes import SHAPES, preview_camera
from ..textures import Material
from .harness import Case, Metrics, interleaved
from .measure import Bench
from .targets import Target, _target_scene

SHAPE_OVER_QUAD = 1.3
"""A sphere frame at most this many times a quad frame with as many surface pixels."""
PBR_OVER_LAB = 1.3
"""pbr shading with an environment at most this many times lab shading."""


def moved(scene: Scene) -> Scene:
    """The scene with its eye moved by 1e-4 of its distance: a new view (the dispatch lists
    are made again), the same image to the eye."""
    return scene.replace(eye=tuple(e * (1.0 + 1e-4) for e in scene.eye))


FRAMES = ("after", "new-view", "steady")
"""How a cost frame follows the one before: after another scene's frame on the same target
(the view unchanged: the background filled again, the dispatch lists kept), with a new view
(the eye moved every other frame: the lists made again, as in an orbit), or steady (a
scene's second frame in a row, timed: no fill, no lists)."""


def _interleaved(
    bench: Bench, material: Material, scenes: dict[str, Scene], frames: str = "after"
) -> dict:
    """Median wall and CPU ms per scene (and GPU ms, None without timestamps), frames
    interleaved, each frame following the one before as `frames` says (FRAMES)."""
    other = {k: moved(s) for k, s in scenes.items()}
    turn = {k: 0 for k in scenes}

    def frame(k: str) -> Case:
        def run() -> Metrics:
            i, turn[k] = turn[k], turn[k] + 1
            scene = other[k] if frames == "new-view" and i % 2 else scenes[k]
            if frames == "steady":
                bench.vk_frame(scene, material)  # untimed: the timed frame is the second
            _, ms, gpu = bench.vk_frame(scene, material)
            return {"wall": ms, "cpu": bench.last_cpu_ms, "gpu": gpu}

        return run

    cases = {k: frame(k) for k in scenes}
    rounds = interleaved(cases, bench.cfg.warmup, bench.cfg.repeat)
    return {k: (rounds.median(k, "wall"), rounds.median(k, "cpu")) for k in scenes}


def _against_quad(shape: str, t: dict, pixels: dict[str, int], name: str, judged: bool) -> Target:
    """`shape`'s wall and CPU ms per surface pixel over the quad's, as a Target."""
    per = {k: (t[k][0] / max(pixels[k], 1), t[k][1] / max(pixels[k], 1)) for k in (shape, "quad")}
    ratio, cpu = per[shape][0] / per["quad"][0], per[shape][1] / per["quad"][1]
    measured = (
        f"{ratio:.2f}x by wall, {cpu:.2f}x by CPU per surface pixel ({shape} {t[shape][0]:.1f} "
        f"ms for {pixels[shape]} px, quad {t['quad'][0]:.1f} ms for {pixels['quad']} px)"
    )
    detail = {"pixels": pixels[shape], "quad_pixels": pixels["quad"], "cpu_ratio": cpu}
    if judged:
        goal = f"<= {SHAPE_OVER_QUAD:g}x the quad's cost per surface pixel"
        return Target(name, goal, measured, ratio, ratio <= SHAPE_OVER_QUAD, detail)
    return Target(name, "reported", measured, ratio, None, detail, info=True)


def shape_targets(bench: Bench, material: Material, size: tuple[int, int]) -> list[Target]:
    """Each closed shape against the quad per surface pixel (judged for the sphere), then
    the sphere with a new view every frame (reported)."""
    w, h = size
    quad = _target_scene(bench.base(material), w, h)
    scenes = {"quad": quad}
    for shape in SHAPES:
        if shape != "quad":
            scenes[shape] = quad.replace(shape=shape, **preview_camera(shape))
    pixels = {k: int(bench.renderer.render_hits(s, material).mask.sum()) for k, s in scenes.items()}
    t = _interleaved(bench, material, scenes)
    out = [
        _against_quad(
            s, t, pixels, f"{s} vs quad per surface pixel, pom 8..32 ({w}x{h})", s == "sphere"
        )
        for s in scenes
        if s != "quad"
    ]
    t = _interleaved(bench, material, {"quad": quad, "sphere": scenes["sphere"]}, "new-view")
    name = f"sphere vs quad per surface pixel, a new view every frame ({w}x{h})"
    out.append(_against_quad("sphere", t, pixels, name, False))
    if bench.cfg.costs_steady:
        t = _interleaved(bench, material, scenes, "steady")
        for s in scenes:
            if s != "quad":
                name = f"{s} vs quad per surface pixel, a scene's second frame in a row ({w}x{h})"
                out.append(_against_quad(s, t, pixels, name, False))
    if bench.cfg.costs_methods:
        out += [
            method_costs(bench, material, sc, bench.cfg.costs_methods, f"{s} ({w}x{h})")
            for s, sc in scenes.items()
            if s != "quad"
        ]
    return out


def method_costs(
    bench: Bench, material: Material, scene: Scene, methods: list[str], label: str
) -> Target:
    """Each method's frame time on `scene` (interleaved) and its error against the exact
    march: mean |depth - exact's| (units of the shape's size) over the pixels both hit, and
    how many pixels only one of the two hits. Reported: the frontier of time against error."""
    exact = bench.renderer.render_hits(scene.replace(method="exact"), material)
    runs = {m: scene.replace(method=m) for m in methods}
    cases = {m: _frame_metrics(bench, sc, material) for m, sc in runs.items()}
    rounds = interleaved(cases, bench.cfg.warmup, bench.cfg.repeat)
    rows: dict[str, dict] = {}
    for m, sc in runs.items():
        hits = bench.renderer.render_hits(sc, material)
        both = hits.mask & exact.mask
        err = float(np.mean(np.abs(hits.depth[both] - exact.depth[both]))) if both.any() else None
        rows[m] = {
            "wall_ms": rounds.median(m, "wall"),
            "cpu_ms": rounds.median(m, "cpu"),
            "gpu_ms": rounds.median(m, "gpu"),
            "depth_error": err,
            "miss": int((hits.mask != exact.mask).sum()),
        }
    measured = "; ".join(
        f"{m} {r['wall_ms']:.1f} ms, error {_num(r['depth_error'])}, miss {r['miss']}"
        for m, r in rows.items()
    )
    return Target(f"methods vs exact on {label}", "reported", measured, None, None, rows, info=True)


def _num(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.2e}"


def _frame_metrics(bench: Bench, scene: Scene, material: Material) -> Case:
    def run() -> Metrics:
        _, ms, gpu = bench.vk_frame(scene, material)
        return {"wall": ms, "cpu": bench.last_cpu_ms, "gpu": gpu}

    return run


def pbr_step_targets(
    bench: Bench, material: Material, size: tuple[int, int], steps: list[int]
) -> list[Target]:
    """pbr (studio environment) against lab at each fixed pom step 1/N: the two frames of a
    round side by side, the figure the median of the per-round ratios (by GPU time where
    the device has timestamps, else by wall), with the wall and CPU ratios beside it."""
    w, h = size
    out = []
    for n in steps:
        lab = _target_scene(bench.base(material), w, h).replace(shading="lab", step_size=1 / n)
        pbr = lab.replace(shading="pbr", environment="studio")
        cases = {"lab": _frame_metrics(bench, lab, material)}
        cases["pbr"] = _frame_metrics(bench, pbr, material)
        rounds = interleaved(cases, bench.cfg.warmup, bench.cfg.repeat)
        by = "gpu" if rounds.median("lab", "gpu") is not None else "wall"
        pairs = rounds.ratios("pbr", "lab", by)
        ratio = rounds.ratio("pbr", "lab", by)
        wall, cpu = rounds.ratio("pbr", "lab", "wall"), rounds.ratio("pbr", "lab", "cpu")
        measured = (
            f"{ratio:.2f}x by {by.upper() if by == 'gpu' else by} (per-frame pairs "
            f"{min(pairs):.2f}..{max(pairs):.2f}; lab {rounds.must('lab', by):.1f}, pbr "
            f"{rounds.must('pbr', by):.1f} ms); {wall:.2f}x by wall, {cpu:.2f}x by CPU"
        )
        detail = {"by": by, "pairs": pairs, "wall_ratio": wall, "cpu_ratio": cpu}
        name = f"pbr (studio environment) vs lab shading, pom step 1/{n} ({w}x{h})"
        out.append(Target(name, "reported", measured, ratio, None, detail, info=True))
    return out


def pbr_target(bench: Bench, material: Material, size: tuple[int, int]) -> Target:
    """pbr with the studio environment against lab shading, pom 8..32, the same view."""
    w, h = size
    lab = _target_scene(bench.base(material), w, h).replace(shading="lab")
    pbr = lab.replace(shading="pbr", environment="studio")
    # (pbr with --environment-occlusion off beside it: what the occlusion costs)
    off = pbr.replace(environment_occlusion="off")
    t = _interleaved(bench, material, {"lab": lab, "pbr": pbr, "off": off})
    ratio, cpu = t["pbr"][0] / t["lab"][0], t["pbr"][1] / t["lab"][1]
    measured = (
        f"{ratio:.2f}x by wall, {cpu:.2f}x by CPU (pbr {t['pbr'][0]:.1f} vs lab "
        f"{t['lab'][0]:.1f} ms; without environment occlusion {t['off'][0] / t['lab'][0]:.2f}x "
        f"by wall, {t['off'][1] / t['lab'][1]:.2f}x by CPU, {t['off'][0]:.1f} ms)"
    )
    return Target(
        f"pbr (studio environment) vs lab shading, pom 8..32 ({w}x{h})",
        f"frame(pbr) <= {PBR_OVER_LAB:g}x frame(lab)",
        measured,
        ratio,
        ratio <= PBR_OVER_LAB,
        {
            "cpu_ratio": cpu,
            "no_occlusion_ratio": t["off"][0] / t["lab"][0],
            "no_occlusion_cpu_ratio": t["off"][1] / t["lab"][1],
        },
    )


def passes_target(
    bench: Bench, material: Material, size: tuple[int, int], names: tuple[str, ...]
) -> Target:
    """What --passes `names` costs at the target size (the spec's default POM view), three
    frames interleaved: without the pass buffer (render_hits, as --depth-out renders), with
    it (render_hits(passes=True), the layers read back), and with it and the passes written
    as `render` writes them beside a PNG (passes.png_writer, into a temporary folder). The
    figure: the median of the per-round ratios with/without, by GPU time where the device has
    timestamps, else by wall; the wall ratios of both beside it. Reported, not judged."""
    w, h = size
    scene = _target_scene(bench.base(material), w, h)
    r = bench.renderer
    pbr, hs = scene.shading_model.physical, height_scale_of(scene, material)
    folder = Path(tempfile.mkdtemp(prefix="vkparallax-bench-passes-"))

    def frame(passes: bool, write: bool) -> Case:
        def run() -> Metrics:
            hits = r.render_hits(scene, material, passes=passes)
            gpu = r.last_timing.gpu_ms if r.last_timing is not None else None
            if write and hits.passes is not None:
                for n in names:
                    png_writer(n, hits.passes, pbr=pbr, height_scale=hs)(folder / f"{n}.png")
            return {"gpu": gpu}

        return run

    cases = {"without": frame(False, False), "with": frame(True, False)}
    cases["written"] = frame(True, True)
    try:
        rounds = interleaved(cases, bench.cfg.warmup, bench.cfg.repeat)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    by = "gpu" if rounds.median("without", "gpu") is not None else "wall"
    ratio = rounds.ratio("with", "without", by)
    wall = rounds.ratio("with", "without", "wall")
    written = rounds.ratio("written", "without", "wall")
    measured = (
        f"{_x(ratio)} by {by.upper() if by == 'gpu' else by} with the pass buffer (without "
        f"{_ms(rounds.median('without', by))}, with {_ms(rounds.median('with', by))}); "
        f"{_x(wall)} by wall; with {','.join(names)} written as PNGs {_x(written)} by wall "
        f"({_ms(rounds.median('written', 'wall'))})"
    )
    detail = {
        "by": by,
        "passes": list(names),
        "pairs": rounds.ratios("with", "without", by),
        "wall_ratio": wall,
        "written_wall_ratio": written,
        "medians_ms": {k: rounds.median(k, by) for k in cases},
        "written_wall_ms": rounds.median("written", "wall"),
    }
    given = "all" if tuple(names) == PASSES else ",".join(names)
    name = f"--passes {given}: frame with the pass buffer vs without ({w}x{h})"
    return Target(name, "reported", measured, ratio, None, detail, info=True)


def _x(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.2f}x"


def _ms(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.1f} ms"
