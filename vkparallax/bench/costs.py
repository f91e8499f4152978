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

from ..scene import Scene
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


def _interleaved(
    bench: Bench, material: Material, scenes: dict[str, Scene], new_view: bool = False
) -> dict:
    """Median wall and CPU ms per scene, frames interleaved; `new_view`: every other frame
    of a scene with its eye moved (so each frame's view is new)."""
    other = {k: moved(s) for k, s in scenes.items()}
    turn = {k: 0 for k in scenes}

    def frame(k: str) -> Case:
        def run() -> Metrics:
            i, turn[k] = turn[k], turn[k] + 1
            ms = bench.vk_frame(other[k] if new_view and i % 2 else scenes[k], material)[1]
            return {"wall": ms, "cpu": bench.last_cpu_ms}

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
    t = _interleaved(bench, material, {"quad": quad, "sphere": scenes["sphere"]}, new_view=True)
    name = f"sphere vs quad per surface pixel, a new view every frame ({w}x{h})"
    out.append(_against_quad("sphere", t, pixels, name, False))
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
