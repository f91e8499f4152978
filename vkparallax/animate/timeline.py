"""A clip as data: one validated Scene per frame plus an optional caption per frame, at a frame
rate. Presets (presets.py) and keyframe files (keyframes.py) both build one; the Renderer
renders it (`Renderer.frames(timeline, material)`: a Timeline is an iterable of Scenes) and the
writers store it. Building the whole timeline first means a bad value anywhere (frame 900's
min_samples above its max_samples, say) is one line before any frame is rendered or written.

Frame k shows time k / fps; a clip of N frames lasts N / fps seconds."""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from ..errors import SceneError, UsageError
from ..scene import DEFAULTS, Scene
from .captions import fill_template

FPS_MAX = 1000.0
FRAMES_MAX = 1_000_000


class _Missing:
    """Formats as '-' whatever the spec: a caption's {ms:.1f} before the frame was measured."""

    def __format__(self, spec: str) -> str:
        return "-"


def caption_fields(scene: Scene, k: int, count: int, fps: float, ms: float | None) -> dict:
    """The names a caption template may use: frame (0-based), frames, time (s), ms (the
    frame's measured time), step (1/n as n, or 'auto'), and every Scene field."""
    fields: dict[str, object] = {name: getattr(scene, name) for name in DEFAULTS}
    for name, v in fields.items():
        if v is None:  # step_size of the view-angle count: '-' whatever the format spec
            fields[name] = _Missing()
    fields.update(
        frame=k,
        frames=count,
        time=k / fps,
        ms=_Missing() if ms is None else ms,
        step=math.ceil(1 / scene.step_size - 1e-9) if scene.step_size else "auto",
    )
    return fields


def check_template(text: str, flag: str = "--caption") -> str:
    """The caption template, or UsageError naming an unknown {field} or a bad format
    (captions.fill_template: the documented fields, plain bounded format specs only)."""

    try:
        fill_template(text, caption_fields(Scene(), 0, 1, 30.0, 1.0))
    except ValueError as e:
        known = "frame, frames, time, ms, step and the scene fields (mode, method, ...)"
        hint = f"; known: {known}" if "unknown field" in str(e) else ""
        raise UsageError(f"bad value {flag} {text!r}: {e}{hint}") from None
    return text


def frame_count(
    fps: float, *, frames: int | None = None, duration: float | None = None, default: float
) -> int:
    """Frames of a clip: `frames` as given, else round(duration * fps), else the default
    duration's; at least 1."""
    check_fps(fps)
    if frames is not None and duration is not None:
        raise UsageError("give --frames or --duration, not both")
    if frames is not None:
        if isinstance(frames, bool) or not isinstance(frames, int) or not 1 <= frames:
            raise UsageError(f"bad value --frames {frames!r}: expected an integer >= 1")
        n = frames
    else:
        d = default if duration is None else duration
        if not (isinstance(d, int | float) and math.isfinite(d) and d > 0):
            raise UsageError(f"bad value --duration {d!r}: expected a number of seconds > 0")
        n = max(1, round(d * fps))
    if n > FRAMES_MAX:
        raise UsageError(f"a clip of {n} frames: expected at most {FRAMES_MAX}")
    return n


def check_fps(fps: float) -> float:
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not math.isfinite(fps):
        raise UsageError(f"bad value --fps {fps!r}: expected a number > 0")
    if not 0 < fps <= FPS_MAX:
        raise UsageError(f"bad value --fps {fps:g}: expected a number > 0 and <= {FPS_MAX:g}")
    return float(fps)


@dataclass(frozen=True)
class Timeline:
    """The frames of a clip: `scenes[k]` is frame k (all one size), `captions[k]` its caption
    template (None: no caption), at `fps`. `name` says where it came from (a preset's name,
    'keyframes', ...). Iterating yields the scenes."""

    scenes: tuple[Scene, ...]
    fps: float
    captions: tuple[str | None, ...] = ()
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "scenes", tuple(self.scenes))
        object.__setattr__(self, "fps", check_fps(self.fps))
        caps = tuple(self.captions) if self.captions else (None,) * len(self.scenes)
        object.__setattr__(self, "captions", caps)
        if not self.scenes:
            raise UsageError("a clip needs at least one frame")
        if len(caps) != len(self.scenes):
            raise ValueError(f"Timeline: {len(caps)} captions for {len(self.scenes)} frames")
        size = (self.scenes[0].width, self.scenes[0].height)
        for k, s in enumerate(self.scenes):
            if not isinstance(s, Scene):
                raise TypeError(f"Timeline: frame {k} is {type(s).__name__}, not a Scene")
            if (s.width, s.height) != size:
                raise SceneError(
                    f"frame {k} is {s.width}x{s.height}, frame 0 {size[0]}x{size[1]}: a clip "
                    "has one size (--size)"
                )
        for text in {c for c in caps if c is not None}:
            check_template(text)
        for k, c in enumerate(caps):  # every frame's text, before any frame is rendered
            if c is not None:
                try:
                    self.caption(k, 1.0)
                except (ValueError, TypeError, IndexError, AttributeError, KeyError) as e:
                    raise UsageError(f"bad value caption {c!r}: frame {k}: {e}") from None

    @classmethod
    def still(cls, scene: Scene, count: int, fps: float, caption: str | None = None) -> Timeline:
        """`count` frames of one scene."""
        return cls((scene,) * count, fps, (caption,) * count, "still")

    def __iter__(self) -> Iterator[Scene]:
        return iter(self.scenes)

    def __len__(self) -> int:
        return len(self.scenes)

    def __getitem__(self, k: int) -> Scene:
        return self.scenes[k]

    @property
    def size(self) -> tuple[int, int]:
        return self.scenes[0].width, self.scenes[0].height

    @property
    def duration(self) -> float:
        """Seconds the clip lasts: frames / fps."""
        return len(self.scenes) / self.fps

    def time(self, k: int) -> float:
        return k / self.fps

    def with_captions(self, caption: str | Sequence[str | None] | None) -> Timeline:
        """The same frames with other captions: None (none), one template for every frame,
        or one per frame."""
        if caption is None or isinstance(caption, str):
            caps: tuple = (caption,) * len(self.scenes)
        else:
            caps = tuple(caption)
        return Timeline(self.scenes, self.fps, caps, self.name)

    def caption(self, k: int, ms: float | None = None) -> str | None:
        """Frame k's caption text, its template filled in (ms: the frame's measured time)."""
        return _caption(self.captions[k], self.scenes[k], k, len(self.scenes), self.fps, ms)

    @property
    def has_captions(self) -> bool:
        return any(c is not None for c in self.captions)

    def part(self, start: int, stop: int) -> TimelinePart:
        """Frames [start, stop) of the clip, keeping their place in it (see TimelinePart)."""
        if not 0 <= start < stop <= len(self.scenes):
            raise ValueError(f"Timeline.part({start}, {stop}) of a clip of {len(self)} frames")
        return TimelinePart(
            self.scenes[start:stop],
            self.captions[start:stop],
            self.fps,
            start,
            len(self),
            self.name,
        )


def _caption(
    template: str | None, scene: Scene, k: int, count: int, fps: float, ms: float | None
) -> str | None:
    if template is None:
        return None

    return fill_template(template, caption_fields(scene, k, count, fps, ms))


@dataclass(frozen=True)
class TimelinePart:
    """Frames [start, start + len(scenes)) of a clip of `total` frames: what one chunk of a
    batch animate job renders (vkparallax.batch), small to ship to a worker. It answers as
    the whole Timeline does for its own frames -- `part[k]` and `part.caption(k, ms)` take
    the clip's frame number k, `len(part)` is the clip's length, so a caption's {frame} and
    {frames} are the clip's -- so `animate.animate(part, ..., planned=(sink, ks))` renders
    exactly the frames ks of the whole clip."""

    scenes: tuple[Scene, ...]
    captions: tuple[str | None, ...]
    fps: float
    start: int
    total: int
    name: str = ""

    @property
    def stop(self) -> int:
        return self.start + len(self.scenes)

    def __len__(self) -> int:
        return self.total

    def __getitem__(self, k: int) -> Scene:
        if not self.start <= k < self.stop:
            raise IndexError(
                f"frame {k} is not in this part (frames {self.start}..{self.stop - 1})"
            )
        return self.scenes[k - self.start]

    @property
    def size(self) -> tuple[int, int]:
        return self.scenes[0].width, self.scenes[0].height

    @property
    def duration(self) -> float:
        return self.total / self.fps

    def caption(self, k: int, ms: float | None = None) -> str | None:
        i = k - self.start
        if not 0 <= i < len(self.scenes):
            raise IndexError(
                f"frame {k} is not in this part (frames {self.start}..{self.stop - 1})"
            )
        return _caption(self.captions[i], self.scenes[i], k, self.total, self.fps, ms)
