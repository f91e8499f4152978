"""The preset clips of `vkparallax animate --preset NAME`: each one sweeps one thing over the
scene the flags describe and leaves every other field as given, so presets combine with any
flag (`--preset orbit --material cobbles --method cone`).

Frame k of an N-frame clip is at phase p = k / N (0 <= p < 1; a loop's last frame is one step
before its first). Frame 0 is always the flags' scene, except the field a sweep starts from its
own first value (modes: mode 0; height: height scale 0; steps: the coarsest step); an orbit
starts at --eye, the light circle at --light, `methods` at --method, `shapes` at --shape (the
flags' scene; each later shape is seen by its own preview camera).

| preset  | sweeps                                                                      |
|---------|-----------------------------------------------------------------------------|
| modes   | the seed's bpModes clip: mode 0, 1, 2, 3 in four equal segments, the camera |
|         | orbiting `turns` (0.25) of a turn about the target over the clip            |
| orbit   | the camera `turns` (1) times about the target (a turntable)                 |
| light   | the light direction `turns` (1) times about +Y                              |
| height  | height scale 0 -> the scene's -> 0 (linear), `turns` (1) times: question 2  |
| steps   | fixed step 1/n for n in STEP_COUNTS, coarse to fine, one segment each       |
| methods | each marching method in turn (METHODS, from --method on), one segment each  |
| shapes  | the five shapes of spec §6 in turn (from --shape on), one segment each, the |
|         | later ones by their preview camera (the quad by spec §1's), orbiting        |
|         | `turns` (0.25) of a turn over the clip                                      |
| environment | the environment `turns` (1) times about +Y (--shading pbr: spec §7; a lab |
|         | scene is shaded pbr, where the environment lights it)                        |

Rotations are about +Y, right-handed (a positive angle turns +z toward +x): the default eye
(0, 1.2, 2.2) is at (2.2, 1.2, 0) a quarter turn later."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import UsageError
from ..output import MODE_LABELS
from ..scene import METHODS, MaterialDefaults, Scene, Vec3, height_scale_of, with_shape
from ..shading_model import PBR
from ..shapes import SHAPES
from .timeline import Timeline, frame_count

STEP_COUNTS = (2, 4, 8, 16, 32, 64, 128)
"""`steps`: the fixed step 1/n, coarse to fine."""


def rotate_y(v: Vec3, angle: float) -> Vec3:
    """v turned by `angle` radians about +Y (right-handed: +z toward +x)."""
    c, s = math.cos(angle), math.sin(angle)
    x, y, z = v
    return (x * c + z * s, y, -x * s + z * c)


def orbit_eye(scene: Scene, angle: float) -> Vec3:
    """The eye turned by `angle` about the vertical line through the target (distance and
    height kept). Angle 0 is the eye itself, exactly."""
    if angle == 0:
        return scene.eye
    t = scene.target
    e = scene.eye
    r = rotate_y((e[0] - t[0], e[1] - t[1], e[2] - t[2]), angle)
    return (t[0] + r[0], t[1] + r[1], t[2] + r[2])


def segment(k: int, n: int, parts: int) -> int:
    """Which of `parts` equal segments frame k of n falls in."""
    return min(parts - 1, k * parts // n)


Frames = tuple[list[Scene], list[str | None]]


def _modes(base: Scene, n: int, turns: float, height_scale: float) -> Frames:
    scenes: list[Scene] = []
    caps: list[str | None] = []
    for k in range(n):
        mode = segment(k, n, 4)
        scenes.append(base.replace(mode=mode, eye=orbit_eye(base, 2 * math.pi * turns * k / n)))
        caps.append("mode " + MODE_LABELS[mode])
    return scenes, caps


def _orbit(base: Scene, n: int, turns: float, height_scale: float) -> Frames:
    scenes: list[Scene] = []
    caps: list[str | None] = []
    for k in range(n):
        angle = 2 * math.pi * turns * k / n
        scenes.append(base.replace(eye=orbit_eye(base, angle)))
        caps.append(f"orbit {math.degrees(angle):.0f}\N{DEGREE SIGN}")
    return scenes, caps


def _light(base: Scene, n: int, turns: float, height_scale: float) -> Frames:
    scenes: list[Scene] = []
    caps: list[str | None] = []
    for k in range(n):
        angle = 2 * math.pi * turns * k / n
        light = base.light if k == 0 else rotate_y(base.light, angle)
        scenes.append(base.replace(light=light))
        caps.append(f"light {math.degrees(angle):.0f}\N{DEGREE SIGN}")
    return scenes, caps


def height_at(k: int, n: int, turns: float, top: float) -> float:
    """`height`: 0 -> top -> 0 linearly, `turns` times over n frames."""
    p = (turns * k / n) % 1.0
    return top * (1.0 - abs(1.0 - 2.0 * p))


def _height(base: Scene, n: int, turns: float, height_scale: float) -> Frames:
    scenes: list[Scene] = []
    caps: list[str | None] = []
    for k in range(n):
        hs = height_at(k, n, turns, height_scale)
        scenes.append(base.replace(height_scale=hs))
        caps.append(f"height scale {hs:.3f}")
    return scenes, caps


def _steps(base: Scene, n: int, turns: float, height_scale: float) -> Frames:
    scenes: list[Scene] = []
    caps: list[str | None] = []
    for k in range(n):
        count = STEP_COUNTS[segment(k, n, len(STEP_COUNTS))]
        scenes.append(base.replace(step_size=1.0 / count))
        caps.append(f"step 1/{count} \N{MIDDLE DOT} {{ms:.1f}} ms")
    return scenes, caps


def _environment(base: Scene, n: int, turns: float, height_scale: float) -> Frames:
    scenes: list[Scene] = []
    caps: list[str | None] = []
    start = base.environment_rotation
    for k in range(n):
        deg = start + 360.0 * turns * k / n
        scenes.append(base.replace(shading=PBR.name, environment_rotation=deg))
        caps.append(f"environment {deg % 360:.0f}\N{DEGREE SIGN}")
    return scenes, caps


def method_order(first: str) -> tuple[str, ...]:
    """METHODS starting at `first` (the flags' method), then the rest in their order."""
    i = METHODS.index(first)
    return METHODS[i:] + METHODS[:i]


def _methods(base: Scene, n: int, turns: float, height_scale: float) -> Frames:
    order = method_order(base.method)
    scenes: list[Scene] = []
    caps: list[str | None] = []
    for k in range(n):
        m = order[segment(k, n, len(order))]
        scenes.append(base.replace(method=m))
        caps.append(f"method {m} \N{MIDDLE DOT} {{ms:.1f}} ms")
    return scenes, caps


def shape_order(first: str) -> tuple[str, ...]:
    """SHAPES starting at `first` (the flags' shape), then the rest in their order."""
    i = SHAPES.index(first)
    return SHAPES[i:] + SHAPES[:i]


def _shapes(base: Scene, n: int, turns: float, height_scale: float) -> Frames:
    order = shape_order(base.shape)
    scenes: list[Scene] = []
    caps: list[str | None] = []
    for k in range(n):
        shape = order[segment(k, n, len(order))]
        view = base if shape == base.shape else with_shape(base, shape)
        scenes.append(view.replace(eye=orbit_eye(view, 2 * math.pi * turns * k / n)))
        caps.append(f"shape {shape}")
    return scenes, caps


@dataclass(frozen=True)
class Preset:
    """A preset: its sweep, default duration (s) and default turns (None: takes none)."""

    name: str
    help: str
    duration: float
    turns: float | None
    build: Callable[[Scene, int, float, float], Frames]


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset("modes", "the seed's bpModes clip: modes 0-3, camera orbiting", 8.0, 0.25, _modes),
        Preset("orbit", "the camera around the target (a turntable)", 6.0, 1.0, _orbit),
        Preset("light", "the light circling about +Y", 6.0, 1.0, _light),
        Preset("height", "height scale 0 -> the scene's -> 0 (lab question 2)", 4.0, 1.0, _height),
        Preset(
            "steps",
            "step size coarse to fine (" + ", ".join(f"1/{c}" for c in STEP_COUNTS) + ")",
            float(len(STEP_COUNTS)),
            None,
            _steps,
        ),
        Preset("methods", "each marching method in turn", float(len(METHODS)), None, _methods),
        Preset("shapes", "the five shapes in turn, orbiting", float(len(SHAPES)), 0.25, _shapes),
        Preset(
            "environment",
            "the environment turning about +Y (pbr shading)",
            6.0,
            1.0,
            _environment,
        ),
    )
}


def preset(
    name: str,
    base: Scene,
    *,
    fps: float = 30.0,
    frames: int | None = None,
    duration: float | None = None,
    turns: float | None = None,
    material: MaterialDefaults | None = None,
) -> Timeline:
    """The Timeline of preset `name` over `base` (the flags' scene: `scene.resolve`), its
    captions the preset's own (`Timeline.with_captions` changes them). `material` gives the
    height scale when the scene has none."""
    p = PRESETS.get(name)
    if p is None:
        raise UsageError(f"bad value --preset {name!r}: expected one of {', '.join(PRESETS)}")
    if turns is not None and p.turns is None:
        raise UsageError(
            f"--turns: preset {name} sweeps no angle (it applies to modes, orbit, light, height "
            "environment and shapes)"
        )
    t = p.turns if turns is None else turns
    if t is not None and not (isinstance(t, int | float) and math.isfinite(t)):
        raise UsageError(f"bad value --turns {t!r}: expected a finite number")
    n = frame_count(fps, frames=frames, duration=duration, default=p.duration)
    if base.height_scale is not None:
        hs = base.height_scale
    elif material is not None:
        hs = height_scale_of(base, material)
    elif name == "height":
        raise UsageError("preset height needs the scene's height scale (or the material)")
    else:
        hs = 0.0
    scenes, caps = p.build(base, n, t or 0.0, hs)
    return Timeline(tuple(scenes), fps, tuple(caps), name)
