"""A Timeline rendered into an output: the Renderer's frames (two in flight) fed to a sink
(writers.py) through the threaded pipeline (pipeline.py), with the frame's measured time for
its caption, a progress bar, and --resume for folders of frames."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..backends import BACKENDS, Backend, open_backend
from ..errors import UsageError
from ..output import display16
from ..scene import height_scale_of
from .passes import FramePasses, PassImage, WithPasses, clip_sink, with_passes
from .pipeline import Result, progress_bar, run
from .timeline import Timeline, TimelinePart
from .writers import Encoding, FolderSink, FrameFormat, Sink, make_sink

if TYPE_CHECKING:
    from ..textures.material import Material


def plan(
    timeline: Timeline | TimelinePart,
    output: str | Path,
    encoding: Encoding | None = None,
    *,
    resume: bool = False,
    frames: FrameFormat | None = None,
    passes: tuple[str, ...] = (),
) -> tuple[Sink, list[int]]:
    """The sink for `output` and the frames still to render (all, or with `resume` those a
    frames folder lacks), every setting checked before any work. `frames`: a folder's EXR or
    16-bit PNG frames (FrameFormat); `passes`: render passes written with the frames
    (animate/passes.py)."""
    sink = make_sink(
        output, timeline.size, timeline.fps, encoding, total=len(timeline), frames=frames
    )
    sink = with_passes(sink, passes, timeline.fps, encoding or Encoding())
    todo = list(range(len(timeline)))
    if resume:
        folder = clip_sink(sink)
        if not isinstance(folder, FolderSink):
            raise UsageError(f"--resume continues a folder of frames, not a {sink.kind} file")
        have = folder.existing(len(timeline))
        todo = [k for k in todo if k not in have]
    return sink, todo


class _Times:
    """The rendered frames' GPU and host times, summed (Result.gpu_ms / frame_ms)."""

    def __init__(self) -> None:
        self.gpu: float | None = 0.0
        self.wall = 0.0

    def add(self, gpu: float | None, wall: float) -> None:
        self.gpu = None if gpu is None or self.gpu is None else self.gpu + gpu
        self.wall += wall

    def fill(self, result: Result) -> Result:
        result.gpu_ms = self.gpu if result.rendered else None
        result.frame_ms = self.wall if result.rendered else None
        return result


def _frames(
    timeline: Timeline | TimelinePart,
    todo: list[int],
    material: Material,
    renderer: Backend,
    times: _Times,
) -> Iterator[tuple[int, np.ndarray, str | None, None]]:
    """The frames of either backend, in order (the Vulkan Renderer has the next one already
    rendering while this one is handed on), each with its caption: GPU time where the
    backend measured one, else the wall time."""
    scenes = [timeline[k] for k in todo]
    with contextlib.closing(renderer.frames(scenes, material)) as frames:
        for k, rgba in zip(todo, frames, strict=True):
            timing = renderer.last_timing
            ms = None if timing is None else (timing.gpu_ms if timing.gpu_ms else timing.wall_ms)
            if timing is not None:
                times.add(timing.gpu_ms, timing.wall_ms)
            yield k, rgba, timeline.caption(k, ms), None


def _radiance_frames(
    timeline: Timeline | TimelinePart,
    todo: list[int],
    material: Material,
    renderer: Backend,
    fmt: FrameFormat,
    times: _Times,
) -> Iterator[tuple[int, np.ndarray, None, None]]:
    """EXR / 16-bit PNG frames: each scene rendered as `render -o x.exr` renders it (its
    radiance, the background filled in) -- one frame at a time, no caption -- and handed on
    as the float32 radiance or the uint16 display image (output.display16)."""

    for k in todo:
        s = timeline[k]
        t0 = time.perf_counter()
        hits = renderer.render_hits(s, material, radiance=True)
        timing = renderer.last_timing
        gpu = None if timing is None else timing.gpu_ms
        ms = (time.perf_counter() - t0) * 1e3
        times.add(gpu, ms)
        radiance = hits.radiance
        if radiance is None:
            raise RuntimeError("animate: the render returned no radiance")
        if fmt.kind == "exr":
            yield k, np.ascontiguousarray(radiance, np.float32), None, None
        else:
            yield k, display16(radiance, s), None, None


def _pass_frames(
    timeline: Timeline | TimelinePart,
    todo: list[int],
    material: Material,
    renderer: Backend,
    fmt: FrameFormat,
    times: _Times,
) -> Iterator[tuple[int, np.ndarray, str | None, None]]:
    """Frames with their render passes: each scene rendered as `render --passes` renders it
    (render_hits, one frame at a time), the frame as _frames (captioned) or _radiance_frames
    hand it on, carrying its passes (a PassImage)."""
    for k in todo:
        s = timeline[k]
        t0 = time.perf_counter()
        hits = renderer.render_hits(s, material, radiance=fmt.radiance, passes=True)
        timing = renderer.last_timing
        gpu = None if timing is None else timing.gpu_ms
        ms = (time.perf_counter() - t0) * 1e3
        times.add(gpu, ms)
        radiance = hits.radiance
        if hits.passes is None or (fmt.radiance and radiance is None):
            raise RuntimeError("animate: the render returned no passes")
        caption = None
        if fmt.kind == "exr":
            image = np.ascontiguousarray(radiance, np.float32)
        elif fmt.radiance and radiance is not None:
            image = display16(radiance, s)
        else:
            image = np.array(hits.image, np.uint8)  # (a copy the caption may draw into)
            caption = timeline.caption(k, gpu if gpu else ms)
        pbr, hs = s.shading_model.physical, height_scale_of(s, material)
        yield k, PassImage.of(image, FramePasses(hits.passes, pbr, hs)), caption, None


@contextlib.contextmanager
def _backend(
    renderer: Backend | None, backend: str, device: str, validate: bool | None
) -> Iterator[Backend]:
    """The renderer to draw with: `renderer` for backend 'vulkan' when given (the caller's,
    left open), else a new one of `backend` (closed after)."""
    if backend not in BACKENDS:
        raise UsageError(f"bad value --backend {backend!r}: expected vulkan or reference")
    if renderer is not None and backend == "vulkan":
        yield renderer
        return
    with open_backend(backend, device=device, validate=validate) as r:
        yield r


def animate(
    timeline: Timeline | TimelinePart,
    material: Material,
    output: str | Path,
    *,
    encoding: Encoding | None = None,
    renderer: Backend | None = None,
    device: str = "auto",
    validate: bool | None = None,
    backend: str = "vulkan",
    resume: bool = False,
    quiet: bool = True,
    workers: int | None = None,
    planned: tuple[Sink, list[int]] | None = None,
    frames: FrameFormat | None = None,
    passes: tuple[str, ...] = (),
) -> Result:
    """Render `timeline` with `material` into `output`. Uses `renderer` (an open Vulkan
    Renderer) for backend 'vulkan' if given, else opens a backend (backends.open_backend:
    'vulkan' on `device`, 'reference' the numpy renderer, no Vulkan). A stop signal
    finishes the file with the frames done (Result.stopped says which). A TimelinePart with
    `planned` renders frames of a clip that lie in the part (a batch chunk). `frames`: a
    folder's EXR or 16-bit PNG frames (FrameFormat; made from each frame's radiance, one
    frame at a time, without captions). `passes`: render passes written with the frames
    (animate/passes.py; one frame at a time)."""
    sink, todo = planned or plan(
        timeline, output, encoding, resume=resume, frames=frames, passes=passes
    )
    bar = progress_bar(len(timeline), quiet=quiet)
    if bar is not None and len(todo) < len(timeline):
        bar.update(len(timeline) - len(todo))
    update = bar.update if bar is not None else None
    times = _Times()
    try:
        if not todo:
            return Result(0, len(timeline), None, 0.0, 0)
        inner = clip_sink(sink)
        fmt = inner.frames if isinstance(inner, FolderSink) else FrameFormat()
        with _backend(renderer, backend, device, validate) as r:
            source: Iterator[tuple[int, np.ndarray, str | None, None]]
            if isinstance(sink, WithPasses):
                source = _pass_frames(timeline, todo, material, r, fmt, times)
            elif fmt.radiance:
                source = _radiance_frames(timeline, todo, material, r, fmt, times)
            else:
                source = _frames(timeline, todo, material, r, times)
            res = run(source, sink, total=len(timeline), progress=update, workers=workers)
            return times.fill(res)
    finally:
        if bar is not None:
            bar.close()
