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
by 1e-4 of its distance and back, frame by frame, as in an orbit."""

from __future__ import annotations

import statistics

from ..scene import Scene
from ..shapes import SHAPES, preview_camera
from ..textures import Material
from .measure import Bench
from .targets import Target, _target_scene

SHAPE_OVER_QUAD = 1.3
"""A sphere frame at most this many times a quad frame with as many surface pixels."""
PBR_OVER_LAB = 1.3
"""pbr shading with an environment at most this many times lab shading."""


def _interleaved(
    bench: Bench, material: Material, scenes: dict[str, Scene], new_view: bool = False
) -> dict:
    """Median wall and CPU ms per scene, frames interleaved; `new_view`: every other frame
    of a scene with its eye moved (so each frame's view is new)."""
    moved = {k: s.replace(eye=tuple(e * (1.0 + 1e-4) for e in s.eye)) for k, s in scenes.items()}
    for i in range(bench.cfg.warmup):
        for k, s in scenes.items():
            bench.vk_frame(moved[k] if new_view and i % 2 else s, material)
    walls: dict[str, list[float]] = {k: [] for k in scenes}
    cpus: dict[str, list[float]] = {k: [] for k in scenes}
    for i in range(bench.cfg.repeat):
        for k, s in scenes.items():
            frame = moved[k] if new_view and (bench.cfg.warmup + i) % 2 else s
            walls[k].append(bench.vk_frame(frame, material)[1])
            cpus[k].append(bench.last_cpu_ms)
    return {k: (statistics.median(walls[k]), statistics.median(cpus[k])) for k in scenes}


def shape_targets(bench: Bench, material: Material, size: tuple[int, int]) -> list[Target]:
    """Each closed shape against the quad per surface pixel; judged for the sphere."""
    w, h = size
    quad = _target_scene(bench.base(material), w, h)
    scenes = {"quad": quad}
    for shape in SHAPES:
        if shape != "quad":
            scenes[shape] = quad.replace(shape=shape, **preview_camera(shape))
    pixels = {k: int(bench.renderer.render_hits(s, material).mask.sum()) for k, s in scenes.items()}
    t = _interleaved(bench, material, scenes)
    per = {k: (t[k][0] / max(pixels[k], 1), t[k][1] / max(pixels[k], 1)) for k in scenes}
    out = []
    for shape in scenes:
        if shape == "quad":
            continue
        ratio, cpu = per[shape][0] / per["quad"][0], per[shape][1] / per["quad"][1]
        measured = (
            f"{ratio:.2f}x by wall, {cpu:.2f}x by CPU per surface pixel ({shape} {t[shape][0]:.1f} "
            f"ms for {pixels[shape]} px, quad {t['quad'][0]:.1f} ms for {pixels['quad']} px)"
        )
        detail = {"pixels": pixels[shape], "quad_pixels": pixels["quad"], "cpu_ratio": cpu}
        name = f"{shape} vs quad per surface pixel, pom 8..32 ({w}x{h})"
        goal = f"<= {SHAPE_OVER_QUAD:g}x the quad's cost per surface pixel"
        if shape == "sphere":
            out.append(Target(name, goal, measured, ratio, ratio <= SHAPE_OVER_QUAD, detail))
        else:
            out.append(Target(name, "reported", measured, ratio, None, detail, info=True))
    pair = {"quad": quad, "sphere": scenes["sphere"]}
    t = _interleaved(bench, material, pair, new_view=True)
    ratio = t["sphere"][0] / max(pixels["sphere"], 1) / (t["quad"][0] / max(pixels["quad"], 1))
    cpu = t["sphere"][1] / max(pixels["sphere"], 1) / (t["quad"][1] / max(pixels["quad"], 1))
    measured = (
        f"{ratio:.2f}x by wall, {cpu:.2f}x by CPU per surface pixel (sphere "
        f"{t['sphere'][0]:.1f} ms, quad {t['quad'][0]:.1f} ms)"
    )
    out.append(
        Target(
            f"sphere vs quad per surface pixel, a new view every frame ({w}x{h})",
            "reported",
            measured,
            ratio,
            None,
            {"pixels": pixels["sphere"], "quad_pixels": pixels["quad"], "cpu_ratio": cpu},
            info=True,
        )
    )
    return out


def pbr_target(bench: Bench, material: Material, size: tuple[int, int]) -> Target:
    """pbr with the studio environment against lab shading, pom 8..32, the same view."""
    w, h = size
    lab = _target_scene(bench.base(material), w, h).replace(shading="lab")
    pbr = lab.replace(shading="pbr", environment="studio")
    t = _interleaved(bench, material, {"lab": lab, "pbr": pbr})
    ratio, cpu = t["pbr"][0] / t["lab"][0], t["pbr"][1] / t["lab"][1]
    measured = (
        f"{ratio:.2f}x by wall, {cpu:.2f}x by CPU (pbr {t['pbr'][0]:.1f} vs lab "
        f"{t['lab'][0]:.1f} ms)"
    )
    return Target(
        f"pbr (studio environment) vs lab shading, pom 8..32 ({w}x{h})",
        f"frame(pbr) <= {PBR_OVER_LAB:g}x frame(lab)",
        measured,
        ratio,
        ratio <= PBR_OVER_LAB,
        {"cpu_ratio": cpu},
    )
