"""Clips: presets and keyframes as Timelines, rendered with frames in flight, written as
MP4/WebM (PyAV), GIF/WebP (FFmpeg's muxers), APNG (Pillow) or a folder of PNGs.

    from vkparallax import Renderer, animate
    from vkparallax.scene import resolve
    from vkparallax.textures import load_material

    material = load_material("bricks")
    base = resolve({"width": 640, "height": 480}, material)   # what `render` would draw
    clip = animate.preset("orbit", base, fps=30, duration=4)   # a Timeline: Scenes + captions
    with Renderer() as r:
        frames = r.frames(clip, material)                      # numpy frames, two in flight
        animate.write("orbit.mp4", frames, clip.fps)

Modules: timeline (Timeline, frame counts, caption templates), presets, keyframes, captions,
writers (the sinks), pipeline (threads, interruption, `write`), clip (Timeline -> file)."""

from __future__ import annotations

from .clip import animate, plan
from .keyframes import Keyframes
from .keyframes import load as load_keyframes
from .keyframes import parse as parse_keyframes
from .keyframes import timeline as keyframe_timeline
from .pipeline import Result, write
from .presets import PRESETS, preset
from .timeline import Timeline
from .writers import Encoding

__all__ = [
    "PRESETS",
    "Encoding",
    "Keyframes",
    "Result",
    "Timeline",
    "animate",
    "keyframe_timeline",
    "load_keyframes",
    "parse_keyframes",
    "plan",
    "preset",
    "write",
]
