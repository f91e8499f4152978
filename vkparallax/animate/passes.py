"""Render passes of a clip (`animate --passes`, docs/spec.md §7.7): what `render --passes`
writes, for every frame.

- a folder of PNG frames: each frame's pass PNGs beside it, named as `render` names them
  (frame_00042.normal.png, ...; at the frames' --bit-depth, depth as --depth-out's PNG), each
  written atomically after its frame, removed with them by a failed run;
- a folder of EXR frames: the passes are layers of each frame's .exr (albedo.R, ...);
- a video or animated image (clip.mp4): one more of the same kind per pass beside it
  (clip.normal.mp4, ...), its frames the pass as an opaque 8-bit picture (passes.pass_rgba8:
  off the surface the colour a pass PNG has under alpha 0; no caption), each planned and
  checked with the clip before any work, encoded on its own writer thread and renamed into
  place when it is complete. A failure of any one removes them all; a stop finishes every
  one with the frames done.

`WithPasses` is the sink that does this around the clip's own (writers.make_sink); the
frames reach it through the pipeline (pipeline.py) as `PassImage`s, arrays that carry their
passes."""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UsageError
from ..imageio.exr import exr_writer
from ..output import check_writable, target_of
from ..passes import exr_channels, pass_rgba8, png_writer
from .images import FRAME_ENCODING, FolderSink
from .sink import Encoding, NoFrames, Sink
from .writers import make_sink


@dataclass(frozen=True)
class FramePasses:
    """One frame's render passes: `layers` Hits.passes, and the frame's shading and height
    scale (the albedo's and depth's encodings; keyframes may change them)."""

    layers: dict[str, np.ndarray]
    pbr: bool
    height_scale: float


class PassImage(np.ndarray):
    """A frame (what the clip's sink takes: RGBA8, radiance or 16-bit display) that carries
    its passes through the pipeline, which hands frames on as arrays (a caption is drawn into
    it in place; np.asarray of it is the plain array)."""

    passes: FramePasses | None = None

    @classmethod
    def of(cls, image: np.ndarray, passes: FramePasses) -> PassImage:
        out = np.asarray(image).view(cls)
        out.passes = passes
        return out

    def __array_finalize__(self, obj: np.ndarray | None) -> None:
        self.passes = getattr(obj, "passes", None)


def beside_paths(output: Path, names: tuple[str, ...]) -> dict[str, Path]:
    """A clip file's pass files: clip.mp4 -> clip.normal.mp4, ... (its own extension)."""
    output = Path(output)
    return {n: output.with_name(f"{output.stem}.{n}{output.suffix}") for n in names}


class _Dropped(Exception):
    """The bundle gave up: a sink's run removes its output."""


_END = "end"
"""The end of a tee's items (a sink's run returns: its file is finished)."""


class WithPasses(Sink[Any]):
    """The clip's sink (`main`) and its passes `names`, fed PassImage frames: for a folder,
    written by the folder sink itself (FolderSink.passes: the pass PNGs beside each frame, or
    EXR layers); for a file, `beside` sinks of the same kind, one per pass (beside_paths), fed
    on their own threads. `prepare`'s result is the bundle of what each writes."""

    def __init__(self, main: Sink[Any], names: tuple[str, ...], beside: dict[str, Sink[Any]]):
        super().__init__(main.path, main.size)
        self.main, self.names, self.beside = main, names, beside
        self.kind = main.kind
        if isinstance(main, FolderSink):
            main.passes = () if main.suffix == ".exr" else names

    @property
    def description(self) -> str:
        return f"{self.main.description} with passes {','.join(self.names)}"

    def prepare(self, rgba: np.ndarray, index: int, t: float | None = None) -> Any:
        passes = getattr(rgba, "passes", None)
        if not isinstance(passes, FramePasses):
            raise ValueError(f"frame {index}: a clip with passes takes PassImage frames")
        frame, main = np.asarray(rgba), self.main
        if isinstance(main, FolderSink):
            if main.suffix == ".exr":
                a = main.check_radiance_frame(frame, index)
                return exr_writer(a, main.frames.exr_type, exr_channels(passes.layers, self.names))
            files = {
                path: png_writer(
                    name,
                    passes.layers,
                    pbr=passes.pbr,
                    height_scale=passes.height_scale,
                    bit_depth=main.frames.bit_depth,
                    encoding=FRAME_ENCODING,
                )
                for name, path in zip(self.names, main.beside(index), strict=True)
            }
            return main.prepare(frame, index, t), files
        parts = [main.prepare(frame, index, t)]
        for name, sink in self.beside.items():
            pic = pass_rgba8(name, passes.layers, pbr=passes.pbr, height_scale=passes.height_scale)
            pic[..., 3] = 255  # (opaque: a clip's pass is a picture; the mask is the PNGs')
            parts.append(sink.prepare(pic, index, t))
        return parts

    def run(self, items: Iterator[tuple[int, Any]]) -> None:
        try:
            if isinstance(self.main, FolderSink):
                self.main.run(items)
            else:
                _tee([self.main, *self.beside.values()], items)
        finally:
            self.count = self.main.count


def _tee(sinks: list[Sink[Any]], items: Iterator[tuple[int, list[Any]]]) -> None:
    """Each sink's part of every item to that sink's run, each on its own thread (encoders
    in parallel, each fed in order). Any failure -- of the items (the stream aborted) or of
    one sink -- drops every sink's output, those already renamed into place included; no
    frame at all is NoFrames."""
    queues: list[queue.Queue[Any]] = [queue.Queue(maxsize=4) for _ in sinks]
    errors: list[BaseException | None] = [None] * len(sinks)

    def fed(k: int) -> Iterator[tuple[int, Any]]:
        while True:
            item = queues[k].get()
            if item is _END:
                return
            if isinstance(item, BaseException):
                raise item
            yield item

    def work(k: int) -> None:
        try:
            sinks[k].run(fed(k))
        except BaseException as e:  # (reported below, on the bundle's thread)
            errors[k] = e

    threads = [
        threading.Thread(target=work, args=(k,), name=f"vkparallax-writer-{k}", daemon=True)
        for k in range(len(sinks))
    ]
    for th in threads:
        th.start()

    def put(k: int, item: Any) -> None:
        while threads[k].is_alive():
            try:
                queues[k].put(item, timeout=0.1)
                return
            except queue.Full:
                continue

    failure: BaseException | None = None
    try:
        for index, parts in items:
            if any(e is not None for e in errors):
                break
            for k, part in enumerate(parts):
                put(k, (index, part))
    except BaseException as e:  # the stream's abort (or its own failure)
        failure = e
    ending = _END if failure is None and not any(errors) else _Dropped()
    for k in range(len(sinks)):
        put(k, ending)
    for th in threads:
        th.join()
    bad = [e for e in errors if e is not None and not isinstance(e, (NoFrames, _Dropped))]
    if failure is not None or bad:
        for k, sink in enumerate(sinks):  # one failed: none of them is kept
            if errors[k] is None:
                Path(sink.path).unlink(missing_ok=True)
        raise failure if failure is not None else bad[0]
    if any(isinstance(e, NoFrames) for e in errors):
        raise NoFrames


def with_passes(
    sink: Sink[Any], names: tuple[str, ...], fps: float, encoding: Encoding
) -> Sink[Any]:
    """`sink` with the passes `names` (itself without any): for a clip file, a sink of the
    same kind per pass beside it, each checked now (writers.make_sink), before any work."""
    if not names:
        return sink
    beside: dict[str, Sink[Any]] = {}
    if not isinstance(sink, FolderSink):
        seen = {target_of(sink.path): "--output"}
        for name, path in beside_paths(sink.path, names).items():
            flag = f"--passes {name}"
            real = check_writable(path, flag)  # (a folder there: refused, not a frames folder)
            if real in seen:
                raise UsageError(f"bad value {flag} {path}: the same file as {seen[real]}")
            seen[real] = flag
            beside[name] = make_sink(path, sink.size, fps, encoding)
    return WithPasses(sink, names, beside)


def clip_sink(sink: Sink[Any]) -> Sink[Any]:
    """The clip's own sink (`sink`, or the one inside a WithPasses)."""
    return sink.main if isinstance(sink, WithPasses) else sink
