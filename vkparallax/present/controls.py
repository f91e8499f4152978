"""Keyboard and mouse state of `vkparallax view`, kept apart from GLFW and Vulkan so it can be
unit-tested: the window turns GLFW events into key *names* ("1", "LEFT", "Q", "F1") and
pointer positions; `Controls` turns those into changes of the scene and into actions.

The scene a frame shows is `base_for(material) + overrides`: the base is what `vkparallax
render` would use with the same flags for that material (flags, then the material's defaults),
and the overrides are only the fields the user changed, so that switching material keeps what
the user touched and takes the new material's defaults for the rest. With no input, the first
frame is exactly the `render` scene.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ..passes import SHOWN
from ..scene import ENVIRONMENTS, MODES, Scene, check_field, with_shape
from ..shading_model import LAB, PBR
from ..shapes import SHAPES

MATERIAL_KEYS = ("Q", "W", "E", "T", "Y", "U", "I", "O")
"""Texture set keys: the seed's Q/W/E first, then the next letters of that row (R resets,
P saves a screenshot)."""

STEP_COUNTS = (1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512, 1024)
"""Left/Right walk the fixed step 1/n through these n (the seed's fStepSize)."""

HEIGHT_STEP = 0.01
"""Up/Down change --height-scale by this (Shift: a tenth); Down stops at exactly 0."""
HEIGHT_MAX = 10.0

ORBIT_RAD_PER_PX = 0.008
PITCH_LIMITS = (math.radians(1.0), math.radians(89.0))
ZOOM_PER_NOTCH = 0.9
DISTANCE_LIMITS = (0.2, 50.0)
LIGHT_ELEVATION_LIMITS = (0.0, math.radians(90.0))
EXPOSURE_STEP = 0.5
"""Z / X change --exposure by this many stops (pbr shading)."""
PBR_STEP = 0.1
"""C / D change --roughness, B / F --metallic by this (pbr shading), within 0..1."""

KEY_HELP: tuple[tuple[str, str], ...] = (
    ("0 1 2 3", "mode: 0 flat, 1 parallax only, 2 bump only, 3 bump + parallax"),
    ("Left / Right", "step size 1/n: fewer / more samples (fixed step; R returns to auto)"),
    ("Up / Down", f"height scale +/- {HEIGHT_STEP} (Shift: {HEIGHT_STEP / 10:g}); down to 0"),
    ("Q W E T Y U I O", "texture sets 1-8 (Q W E the first three); Tab cycles them"),
    ("S", "specular on / off"),
    ("N", "shading normal: bumped / surface (0,0,1)"),
    ("M", "next marching method"),
    ("J", "next shape: " + ", ".join(SHAPES) + " (each with its preview camera)"),
    ("G", "2x2 grid of the four modes"),
    ("A", "show: " + " / ".join(SHOWN) + " (render passes; Shift: back)"),
    ("L", "shading: lab (spec §2) / pbr (metallic-roughness BRDF, spec §7)"),
    ("K", "pbr: next environment (" + ", ".join(ENVIRONMENTS) + ", and the flags' file)"),
    ("Z / X", f"pbr: exposure -/+ {EXPOSURE_STEP:g} EV"),
    ("C / D", f"pbr: roughness -/+ {PBR_STEP:g}"),
    ("B / F", f"pbr: metallic -/+ {PBR_STEP:g}"),
    ("P", "save a screenshot PNG of what is shown"),
    ("V", "start / stop recording what is shown to an MP4 (title shows REC)"),
    ("R", "reset everything to the start (flags)"),
    ("H / F1", "print this help"),
    ("Esc", "quit"),
    ("left drag", "orbit the camera around the target"),
    ("scroll", "zoom (camera distance)"),
    ("right drag / Shift+drag", "move the light"),
)

MODE_NAMES = {0: "flat", 1: "parallax", 2: "bump", 3: "bump+parallax"}


def help_text() -> str:
    """The key table as plain text (printed by H / F1)."""
    w = max(len(k) for k, _ in KEY_HELP)
    return "\n".join(f"  {k:<{w}}  {v}" for k, v in KEY_HELP)


def _orbit(eye: Sequence[float], target: Sequence[float]) -> tuple[float, float, float]:
    """(distance, yaw, pitch) of eye around target; yaw about +Y from +Z, pitch above y=0."""
    dx, dy, dz = (e - t for e, t in zip(eye, target, strict=True))
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    if r < 1e-12:
        return 1.0, 0.0, PITCH_LIMITS[1]
    return r, math.atan2(dx, dz), math.asin(max(-1.0, min(1.0, dy / r)))


def _from_orbit(
    target: Sequence[float], r: float, yaw: float, pitch: float
) -> tuple[float, float, float]:
    c = math.cos(pitch)
    return (
        target[0] + r * c * math.sin(yaw),
        target[1] + r * math.sin(pitch),
        target[2] + r * c * math.cos(yaw),
    )


def _clamp(v: float, lo_hi: tuple[float, float]) -> float:
    return max(lo_hi[0], min(lo_hi[1], v))


@dataclass
class Drag:
    """A mouse drag in progress: what it moves and where the pointer was last."""

    kind: str  # "orbit" | "light"
    x: float
    y: float


class Controls:
    """The interactive state. `base_for(i)` is the render scene for material i (without the
    window size); `base_for_shape(i, shape)` the same with --shape `shape` (the camera flags
    not given become that shape's preview camera: `scene.resolve`; without it, K shows a
    shape by its preview camera: `scene.with_shape`); `methods` the marching methods M
    cycles through.

    key()/mouse_button()/cursor()/scroll() return an action: None (nothing to do), "changed"
    (the scene changed), "material" (the material changed), "screenshot", "record" (start or
    stop recording), "help", "quit".

    `shown` is what a frame shows: "image" (the shaded image) or a render pass of
    vkparallax.passes (A cycles; a pass is one render's, so showing one leaves the grid and
    the grid shows the image).
    """

    def __init__(
        self,
        base_for: Callable[[int], Scene],
        materials: Sequence[str],
        methods: Sequence[str],
        *,
        material: int = 0,
        grid: bool = False,
        base_for_shape: Callable[[int, str], Scene] | None = None,
        shown: str = "image",
    ) -> None:
        self._base_for = base_for
        self._base_for_shape = base_for_shape
        self.materials = list(materials)
        self.methods = list(methods)
        if shown not in SHOWN:
            raise ValueError(f"Controls: shown {shown!r} is not one of {SHOWN}")
        self._start = (material, grid and shown == "image", shown)
        self.reset()

    # -- state ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the start: the flags' scene, the first material, no drag."""
        self.material, self.grid, self.shown = self._start
        self.overrides: dict[str, object] = {}
        self.drag: Drag | None = None
        self.shape: str | None = None  # None: the flags' shape
        self._rebase()

    def _base_of(self, index: int, shape: str | None = None) -> Scene:
        shape = shape or self.shape
        if shape is None:
            return self._base_for(index)
        if self._base_for_shape is not None:
            return self._base_for_shape(index, shape)
        return with_shape(self._base_for(index), shape)

    def _rebase(self) -> None:
        self.base = self._base_of(self.material)
        self.scene = self.base.replace(**self.overrides) if self.overrides else self.base

    def set_shape(self, shape: str) -> str | None:
        """Show `shape` (what K does): the camera the user moved goes back to the one the
        flags give for that shape (their camera, else its preview camera). "changed", or None
        if it is the current one; SceneError, with nothing changed, if the scene cannot take
        it (a non-integer tiling, a shell too deep)."""
        shape = str(check_field("shape", shape))
        if shape == self.scene.shape:
            return None
        base = self._base_of(self.material, shape)
        moved = ("eye", "target", "fov", "silhouette", "shape")
        overrides = {k: v for k, v in self.overrides.items() if k not in moved}
        scene = base.replace(**overrides) if overrides else base
        self.shape, self.base, self.overrides, self.scene = shape, base, overrides, scene
        return "changed"

    def _set(self, **fields: object) -> str:
        self.overrides.update(fields)
        self.scene = self.base.replace(**self.overrides)
        return "changed"

    def set(self, **fields: object) -> str:
        """Change scene fields as the user would (kept across material switches), e.g. from
        the sliders of `vkparallax serve`'s page. SceneError, with nothing changed, when the
        result is not a valid scene."""
        if "shape" in fields:
            fields = dict(fields)
            old = (self.shape, self.base, dict(self.overrides), self.scene)
            self.set_shape(str(fields.pop("shape")))  # check_field refuses what is no shape
            try:
                return self.set(**fields) if fields else "changed"
            except Exception:
                self.shape, self.base, self.overrides, self.scene = old
                raise
        scene = self.base.replace(**{**self.overrides, **fields})
        self.overrides.update(fields)
        self.scene = scene
        return "changed"

    def show(self, name: str) -> str | None:
        """Show `name` of passes.SHOWN (what A steps through; a pass leaves the grid):
        "changed", or None if it is shown already. ValueError for another name."""
        if name not in SHOWN:
            raise ValueError(f"Controls.show: {name!r} is not one of {', '.join(SHOWN)}")
        if name == self.shown:
            return None
        self.shown = name
        if name != "image":
            self.grid = False
        return "changed"

    def set_grid(self, on: bool) -> str | None:
        """The 2x2 grid on or off (G; it shows the image): "changed", or None if so already."""
        if on == self.grid:
            return None
        self.grid = on
        if on:
            self.shown = "image"
        return "changed"

    def choose(self, index: int) -> str | None:
        """Switch to material `index` (what Q/W/E... do): "material", or None if it is the
        current one or there is none. SceneError, with nothing changed, if what the user
        touched does not fit the new material's defaults (say min samples over its max)."""
        return self._choose(index)

    @property
    def material_name(self) -> str:
        return self.materials[self.material]

    def scenes(self, width: int, height: int) -> list[Scene]:
        """The scene(s) of one frame at a window size: one, or the four modes at half size."""
        if not self.grid:
            return [self.scene.replace(width=width, height=height)]
        cw, ch = max(1, width // 2), max(1, height // 2)
        return [self.scene.replace(width=cw, height=ch, mode=m) for m in sorted(MODES)]

    # -- keys ----------------------------------------------------------------------------------
    def key(self, name: str, *, shift: bool = False, repeat: bool = False) -> str | None:
        """A key press (repeat: held down). Names are GLFW's without KEY_: "1", "LEFT", "Q"."""
        name = name.upper()
        if name.startswith("KP_") and name[3:].isdigit():
            name = name[3:]
        if repeat and name not in ("LEFT", "RIGHT", "UP", "DOWN"):
            return None
        s = self.scene
        if name in ("0", "1", "2", "3"):
            return self._set(mode=int(name))
        if name in ("LEFT", "RIGHT"):
            return self._step(+1 if name == "RIGHT" else -1)
        if name in ("UP", "DOWN"):
            d = HEIGHT_STEP / 10 if shift else HEIGHT_STEP
            hs = round((s.height_scale or 0.0) + (d if name == "UP" else -d), 6)
            return self._set(height_scale=min(HEIGHT_MAX, max(0.0, hs)))
        if name in MATERIAL_KEYS:
            return self._choose(MATERIAL_KEYS.index(name))
        if name == "TAB":
            return self._choose((self.material + (-1 if shift else 1)) % len(self.materials))
        if name == "S":
            return self._set(specular=not s.specular)
        if name == "N":
            return self._set(shading_normal="surface" if s.shading_normal == "bumped" else "bumped")
        if name == "M":
            i = self.methods.index(s.method) if s.method in self.methods else -1
            return self._set(method=self.methods[(i + 1) % len(self.methods)])
        if name == "J":
            return self.set_shape(SHAPES[(SHAPES.index(s.shape) + 1) % len(SHAPES)])
        if name == "G":
            return self.set_grid(not self.grid)
        if name == "A":
            i = SHOWN.index(self.shown) + (-1 if shift else 1)
            return self.show(SHOWN[i % len(SHOWN)])
        if name in ("L", "K", "Z", "X", "C", "D", "B", "F"):
            return self._pbr_key(name)
        if name == "R":
            self.reset()
            return "material"
        if name == "P":
            return "screenshot"
        if name == "V":
            return "record"
        if name in ("H", "F1"):
            return "help"
        if name == "ESCAPE":
            return "quit"
        return None

    def environments(self) -> list[str]:
        """What K cycles through: the built-ins, and the flags' environment file if any."""
        out = list(ENVIRONMENTS)
        if self.base.environment not in out:
            out.append(self.base.environment)
        return out

    def _pbr_key(self, name: str) -> str:
        s = self.scene
        if name == "L":
            return self._set(shading=(LAB if s.shading_model.physical else PBR).name)
        if name == "K":
            envs = self.environments()
            i = envs.index(s.environment) if s.environment in envs else -1
            return self._set(environment=envs[(i + 1) % len(envs)])
        if name in ("Z", "X"):
            ev = s.exposure + (EXPOSURE_STEP if name == "X" else -EXPOSURE_STEP)
            return self._set(exposure=max(-64.0, min(64.0, ev)))
        field = "roughness" if name in ("C", "D") else "metallic"
        value = getattr(s, field)
        if value is None:  # the material's map, or the constant, until the user touches it
            value = 0.5 if field == "roughness" else 0.0
        value += PBR_STEP if name in ("D", "F") else -PBR_STEP
        return self._set(**{field: round(max(0.0, min(1.0, value)), 6)})

    def _step(self, direction: int) -> str:
        """Right: more samples (smaller step), Left: fewer. From auto, start at max_samples."""
        s = self.scene
        n = math.ceil(1 / s.step_size - 1e-9) if s.step_size else s.max_samples
        if direction > 0:
            bigger = [c for c in STEP_COUNTS if c > n]
            n = bigger[0] if bigger else STEP_COUNTS[-1]
        else:
            smaller = [c for c in STEP_COUNTS if c < n]
            n = smaller[-1] if smaller else STEP_COUNTS[0]
        return self._set(step_size=1.0 / n)

    def _choose(self, index: int) -> str | None:
        if not 0 <= index < len(self.materials) or index == self.material:
            return None
        base = self._base_of(index)
        scene = base.replace(**self.overrides) if self.overrides else base
        self.material, self.base, self.scene = index, base, scene
        return "material"

    # -- mouse ---------------------------------------------------------------------------------
    def mouse_button(
        self, button: str, pressed: bool, x: float, y: float, *, shift: bool = False
    ) -> str | None:
        """button: "left" | "right". Left drags orbit (Shift: light), right drags the light."""
        if not pressed:
            self.drag = None
            return None
        if button == "right" or (button == "left" and shift):
            self.drag = Drag("light", x, y)
        elif button == "left":
            self.drag = Drag("orbit", x, y)
        return None

    def cursor(self, x: float, y: float) -> str | None:
        """Pointer moved to (x, y) window pixels."""
        d = self.drag
        if d is None:
            return None
        dx, dy = x - d.x, y - d.y
        d.x, d.y = x, y
        if dx == 0 and dy == 0:
            return None
        s = self.scene
        if d.kind == "orbit":
            r, yaw, pitch = _orbit(s.eye, s.target)
            yaw -= dx * ORBIT_RAD_PER_PX
            pitch = _clamp(pitch + dy * ORBIT_RAD_PER_PX, PITCH_LIMITS)
            return self._set(eye=_from_orbit(s.target, r, yaw, pitch))
        r, yaw, pitch = _orbit(s.light, (0.0, 0.0, 0.0))
        yaw += dx * ORBIT_RAD_PER_PX
        pitch = _clamp(pitch - dy * ORBIT_RAD_PER_PX, LIGHT_ELEVATION_LIMITS)
        return self._set(light=_from_orbit((0.0, 0.0, 0.0), r, yaw, pitch))

    def scroll(self, dy: float) -> str | None:
        """Scroll up (dy > 0) moves the camera closer to the target."""
        if dy == 0:
            return None
        s = self.scene
        r, yaw, pitch = _orbit(s.eye, s.target)
        r = _clamp(r * ZOOM_PER_NOTCH**dy, DISTANCE_LIMITS)
        return self._set(eye=_from_orbit(s.target, r, yaw, pitch))

    # -- display -------------------------------------------------------------------------------
    def step_label(self) -> str:
        s = self.scene
        if s.step_size:
            return f"step 1/{math.ceil(1 / s.step_size - 1e-9)}"
        return f"step auto 1/{s.min_samples}..1/{s.max_samples}"

    def title(
        self, gpu_ms: float | None = None, frame_ms: float | None = None, *, recording: bool = False
    ) -> str:
        """The window title: REC while recording, the pass shown, mode, method, step size,
        height scale, material, frame time."""
        s = self.scene
        mode = "grid 0-3" if self.grid else f"mode {s.mode} {MODE_NAMES[s.mode]}"
        parts = ["REC"] if recording else []
        if self.shown != "image":
            parts.append(f"pass {self.shown}")
        parts += [
            mode,
            *([s.shape] if s.shape != "quad" else []),
            s.method,
            self.step_label(),
            f"height {s.height_scale or 0.0:.3f}",
            self.material_name,
        ]
        if not s.specular:
            parts.append("no specular")
        if s.shading_normal != "bumped":
            parts.append(f"{s.shading_normal} normal")
        if s.shading_model.physical:
            pbr = f"pbr {s.environment} {s.exposure:+g} EV"
            if s.roughness is not None:
                pbr += f" rough {s.roughness:g}"
            if s.metallic is not None:
                pbr += f" metal {s.metallic:g}"
            parts.append(pbr)
        if frame_ms is not None:
            gpu = "-" if gpu_ms is None else f"{gpu_ms:.1f}"
            parts.append(f"GPU {gpu} ms / frame {frame_ms:.1f} ms")
        return "vkparallax view | " + " | ".join(parts)
