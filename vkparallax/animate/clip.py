"""A Timeline rendered into an output: the Renderer's frames (two in flight) fed to a sink
(writers.py) through the threaded pipeline (pipeline.py), with the frame's measured time for
its caption, a progress bar, and --resume for folders of frames."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import UsageError
from ..output import display16
from .pipeline import Result, progress_bar, run
from .timeline import Timeline, TimelinePart
from .writers import Encoding, FolderSink, FrameFormat, Sink, make_sink

if TYPE_CHECKING:
    from ..render import Renderer
    from ..textures.material import Material


def plan(
    timeline: Timeline,
    output: str | Path,
    encoding: Encoding | None = None,
    *,
    resume: bool = False,
    frames: FrameFormat | None = None,
) -> tuple[Sink, list[int]]:
    """The sink for `output` and the frames still to render (all, or with `resume` those a
    frames folder lacks), every setting checked before any work. `frames`: a folder's EXR or
    16-bit PNG frames (FrameFormat)."""
    sink = make_sink(
        output, timeline.size, timeline.fps, encoding, total=len(timeline), frames=frames
    )
    todo = list(range(len(timeline)))
    if resume:
        if not isinstance(sink, FolderSink):
            raise UsageError(f"--resume continues a folder of frames, not a {sink.kind} file")
        have = sink.existing(len(timeline))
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


def _vulkan_frames(
    timeline: Timeline, todo: list[int], material: Material, renderer: Renderer, times: _Times
) -> Iterator[tuple[int, np.ndarray, str | None, None]]:
    scenes = [timeline[k] for k in todo]
    with contextlib.closing(renderer.frames(scenes, material)) as frames:
        for k, rgba in zip(todo, frames, strict=True):
            timing = renderer.last_timing
            ms = None if timing is None else (timing.gpu_ms if timing.gpu_ms else timing.wall_ms)
            if timing is not None:
                times.add(timing.gpu_ms, timing.wall_ms)
            yield k, rgba, timeline.caption(k, ms), None


def _reference_frames(
    timeline: Timeline, todo: list[int], material: Material, times: _Times
) -> Iterator[tuple[int, np.ndarray, str | None, None]]:
    from .. import reference

    for k in todo:
        s = timeline[k]
        t0 = time.perf_counter()
        rgba = reference.render(s, material, method=s.method, progress=None).image
        ms = (time.perf_counter() - t0) * 1e3
        times.add(None, ms)
        yield k, rgba, timeline.caption(k, ms), None


def _radiance_frames(
    timeline: Timeline,
    todo: list[int],
    material: Material,
    renderer: Renderer | None,
    fmt: FrameFormat,
    times: _Times,
) -> Iterator[tuple[int, np.ndarray, None, None]]:
    """EXR / 16-bit PNG frames: each scene rendered as `render -o x.exr` renders it (its
    radiance, the background filled in) -- one frame at a time, no caption -- and handed on
    as the float32 radiance or the uint16 display image (output.display16)."""
    from .. import reference

    for k in todo:
        s = timeline[k]
        t0 = time.perf_counter()
        if renderer is None:
            hits = reference.render(s, material, method=s.method, progress=None)
            gpu = None
        else:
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


def animate(
    timeline: Timeline | TimelinePart,
    material: Material,
    output: str | Path,
    *,
    encoding: Encoding | None = None,
    renderer: Renderer | None = None,
    device: str = "auto",
    validate: bool | None = None,
    backend: str = "vulkan",
    resume: bool = False,
    quiet: bool = True,
    workers: int | None = None,
    planned: tuple[Sink, list[int]] | None = None,
    frames: FrameFormat | None = None,
) -> Result:
    """Render `timeline` with `material` into `output`. Uses `renderer` if given, else opens
    one on `device` (backend 'reference': the numpy renderer, no Vulkan). A stop signal
    finishes the file with the frames done (Result.stopped says which). A TimelinePart with
    `planned` renders frames of a clip that lie in the part (a batch chunk). `frames`: a
    folder's EXR or 16-bit PNG frames (FrameFormat; made from each frame's radiance, one
    frame at a time, without captions)."""
    sink, todo = planned or plan(timeline, output, encoding, resume=resume, frames=frames)
    bar = progress_bar(len(timeline), quiet=quiet)
    if bar is not None and len(todo) < len(timeline):
        bar.update(len(timeline) - len(todo))
    update = bar.update if bar is not None else None
    times = _Times()
    try:
        if not todo:
            return Result(0, len(timeline), None, 0.0, 0)
        fmt = sink.frames if isinstance(sink, FolderSink) else FrameFormat()
        if fmt.radiance:
            return times.fill(
                _run_radiance(
                    timeline,
                    todo,
                    material,
                    sink,
                    fmt,
                    times,
                    update,
                    workers,
                    renderer=renderer,
                    backend=backend,
                    device=device,
                    validate=validate,
                )
            )
        if backend == "reference":
            return times.fill(
                run(
                    _reference_frames(timeline, todo, material, times),
                    sink,
                    total=len(timeline),
                    progress=update,
                    workers=workers,
                )
            )
        if backend != "vulkan":
            raise UsageError(f"bad value --backend {backend!r}: expected vulkan or reference")
        if renderer is not None:
            frames = _vulkan_frames(timeline, todo, material, renderer, times)
            res = run(frames, sink, total=len(timeline), progress=update, workers=workers)
            return times.fill(res)
        from ..render import Renderer

        with Renderer(device, validate=validate) as r:
            frames = _vulkan_frames(timeline, todo, material, r, times)
            res = run(frames, sink, total=len(timeline), progress=update, workers=workers)
            return times.fill(res)
    finally:
        if bar is not None:
            bar.close()


def _run_radiance(
    timeline: Timeline,
    todo: list[int],
    material: Material,
    sink: Sink,
    fmt: FrameFormat,
    times: _Times,
    update: Callable[[int], None] | None,
    workers: int | None,
    *,
    renderer: Renderer | None,
    backend: str,
    device: str,
    validate: bool | None,
) -> Result:
    total = len(timeline)
    if backend == "reference":
        frames = _radiance_frames(timeline, todo, material, None, fmt, times)
        return run(frames, sink, total=total, progress=update, workers=workers)
    if backend != "vulkan":
        raise UsageError(f"bad value --backend {backend!r}: expected vulkan or reference")
    if renderer is not None:
        frames = _radiance_frames(timeline, todo, material, renderer, fmt, times)
        return run(frames, sink, total=total, progress=update, workers=workers)
    from ..render import Renderer

    with Renderer(device, validate=validate) as r:
        frames = _radiance_frames(timeline, todo, material, r, fmt, times)
        return run(frames, sink, total=total, progress=update, workers=workers)
