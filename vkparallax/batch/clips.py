"""Animate jobs of a batch: a clip's frames split into chunks that run as ordinary work items
on any worker, and joined in order.

Planning happens in the parent, before anything runs: the job's keys are parsed with
`animate`'s own table and its Timeline is built by `animate`'s own `build_timeline`
(vkparallax.animate.args) over its material -- every frame's scene validated, so an unknown
preset or a bad keyframe fails the job alone, with animate's one line -- and its encoder
settings are checked against the output's kind, size and rate. The frames still to render
are then split into chunks (`split`); a ChunkItem carries only its frames' scenes and
captions (a TimelinePart) to a worker, which renders them with animate's own path
(`animate.animate`: Renderer.frames with frames in flight, the captions, the PNG folder
writer), so every frame is the frame `vkparallax animate` makes. The frames go to
- a frames folder output: the numbered PNGs themselves, each written atomically;
- a video or animated image output: a temp folder beside it, whose frames the parent's
  Joiner (join.py) encodes in order as soon as the chunks before them are done -- deleting
  each frame file once read, so memory and disk stay bounded -- with animate's writers,
  committing the file atomically once every frame is in.

A chunk lost with its worker is retried like any job; one that fails for good fails the
whole clip (its other chunks are dropped, the frames this run wrote removed)."""

from __future__ import annotations

import hashlib
import shutil
import tempfile
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
from PIL import Image

from ..errors import VkParallaxError, one_line
from ..scene import names_file
from .items import ChunkItem, MaterialSpec
from .jobflags import JobError, parse
from .prepare import absolute, digest, fingerprints, output_path, plain, scene_and_material
from .spec import Job

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from ..animate.sink import Encoding
    from ..animate.timeline import Timeline
    from ..textures.material import Material

FRAMES_PER_CHUNK = 30
"""Most frames of a chunk by default (--frames-per-chunk): small enough that a clip spreads
over the workers and its join can start early, large enough that a chunk's start (pipeline
threads, the first frame not overlapped) is noise. Short clips get smaller chunks, one per
worker (`chunk_size`)."""


def split(frames: list[int], per_chunk: int) -> list[tuple[int, ...]]:
    """The frames to render, in order, cut into chunks of at most `per_chunk`: each frame in
    exactly one chunk, the chunks in order."""
    if per_chunk < 1:
        raise ValueError(f"split: per_chunk {per_chunk} < 1")
    return [tuple(frames[i : i + per_chunk]) for i in range(0, len(frames), per_chunk)]


def chunk_size(frames: int, workers: int, asked: int | None = None) -> int:
    """`asked`, else FRAMES_PER_CHUNK, or fewer so that a short clip still has one chunk per
    worker."""
    if asked is not None:
        return asked
    return max(1, min(FRAMES_PER_CHUNK, -(-frames // max(1, workers))))


def runs(frames: set[int] | frozenset[int]) -> list[list[int]]:
    """Frame numbers as [start, stop) runs: {0, 1, 2, 7} -> [[0, 3], [7, 8]]."""
    out: list[list[int]] = []
    for k in sorted(frames):
        if out and out[-1][1] == k:
            out[-1][1] = k + 1
        else:
            out.append([k, k + 1])
    return out


def frames_of(ranges: object, total: int) -> set[int]:
    """The frames of [start, stop) runs, clamped to a clip's `total` frames: what a journal
    line claims is never more than the clip has (a bad entry is ignored: it came from a
    file)."""
    out: set[int] = set()
    if not isinstance(ranges, list | tuple):
        return out
    for r in ranges:
        if len(out) >= total:
            break
        if (
            isinstance(r, list | tuple)
            and len(r) == 2
            and all(isinstance(v, int) and not isinstance(v, bool) for v in r)
        ):
            out.update(range(max(0, r[0]), min(r[1], total)))
    return out


@runtime_checkable
class Join(Protocol):
    """What a clip and the scheduler use of the clip's join (join.Joiner, which imports this
    module: the join is declared here, at the clip, so the two do not import each other)."""

    @property
    def position(self) -> int: ...  # frames read from the temp folder so far

    @property
    def running(self) -> bool: ...

    @property
    def ok(self) -> bool: ...  # the file is complete and in place

    @property
    def error(self) -> BaseException | None: ...

    def add(self, frames: Iterable[int]) -> None: ...

    def cancel(self) -> None: ...

    def wait(self, timeout: float | None = None) -> None: ...


@dataclass
class Clip:
    """One animate job, planned (`prepare_clip`), and its progress while the batch runs."""

    index: int
    name: str
    output: str  # inside -o; a frames folder ends in '/'
    path: Path
    kind: str  # animate.writers.KINDS
    timeline: Timeline
    encoding: Encoding
    material: MaterialSpec
    backend: str
    inputs: tuple[str, ...]
    params: str
    kept: frozenset[int] = frozenset()  # frames a previous run left (folder, --resume)
    temp: Path | None = None  # video: the chunks' frames, until joined
    made_folder: bool = False  # the batch made the frames folder (a failure removes it)
    done: set[int] = field(default_factory=set)  # frames this run rendered
    lost: set[int] = field(default_factory=set)  # frames of chunks whose worker died
    started_ns: int = field(default_factory=time.time_ns)  # planned: before any frame of it
    chunks_total: int = 0
    chunks_done: int = 0
    per_chunk: int = 0
    running: int = 0  # its chunks on workers now
    failed: str | None = None
    recorded: bool = False  # its record is final (ok or failed)
    settled: bool = False  # after a failure: what this run wrote is gone
    joiner: Join | None = None
    gpu_ms: float | None = 0.0
    wall_ms: float = 0.0
    job_ms: float = 0.0
    workers: list[str] = field(default_factory=list)

    @property
    def folder(self) -> bool:
        return self.kind == "folder"

    @property
    def total(self) -> int:
        return len(self.timeline)

    @property
    def complete(self) -> bool:
        return self.failed is None and self.chunks_done == self.chunks_total

    def todo(self) -> list[int]:
        return [k for k in range(self.total) if k not in self.kept]

    def frames_dir(self) -> Path:
        if self.folder:
            return self.path
        assert self.temp is not None
        return self.temp

    def ranges(self) -> list[list[int]]:
        """The frames in place: kept from before and rendered now, as runs."""
        return runs(self.done | self.kept)

    def chunks(self, per_chunk: int) -> list[ChunkItem]:
        """The ChunkItems of the frames still to render."""
        out = []
        self.per_chunk = per_chunk
        for n, frames in enumerate(split(self.todo(), per_chunk)):
            part = self.timeline.part(frames[0], frames[-1] + 1)
            out.append(
                ChunkItem(
                    job=self.index,
                    name=self.name,
                    chunk=n,
                    frames=frames,
                    part=part,
                    folder=str(self.frames_dir()),
                    material=self.material,
                    backend=self.backend,
                    inputs=self.inputs,
                    params=self.params,
                    raw=not self.folder,
                )
            )
        self.chunks_total = len(out)
        return out

    def make_temp(self) -> None:
        """The private folder of a video's chunk frames, beside the output."""
        self.temp = Path(
            tempfile.mkdtemp(prefix=f".{self.path.name}-chunks-", dir=self.path.parent)
        )

    def add_timing(self, gpu: float | None, wall: float | None, job: float | None) -> None:
        self.gpu_ms = None if gpu is None or self.gpu_ms is None else self.gpu_ms + gpu
        self.wall_ms += wall or 0.0
        self.job_ms += job or 0.0

    def discard(self) -> None:
        """After a failure: the frames this run wrote and the temp folder go (a frames
        folder keeps the frames of earlier runs, and the folder) -- also the frames a chunk
        whose worker was killed wrote before it died (newer than the plan)."""
        self.stop_joiner()
        if self.folder:
            from ..animate.images import frame_name

            for k in self.done:
                (self.path / frame_name(k, self.total)).unlink(missing_ok=True)
            self.done.clear()
            for k in self.lost - self.kept:  # what a worker wrote before it was killed
                p = self.path / frame_name(k, self.total)
                try:
                    if p.stat().st_mtime_ns >= self.started_ns:  # not an earlier run's
                        p.unlink()
                except OSError:
                    pass
            self.lost.clear()
            if self.made_folder:
                try:
                    self.path.rmdir()  # only if empty: never a file this run did not write
                except OSError:
                    pass
        self.remove_temp()
        self.settled = True

    def stop_joiner(self) -> None:
        if self.joiner is not None:
            self.joiner.cancel()
            self.joiner.wait()

    def remove_temp(self) -> None:
        if self.temp is not None:
            shutil.rmtree(self.temp, ignore_errors=True)


def timeline_digest(timeline: Timeline) -> str:
    """What every frame shows: the scenes, the captions and the rate."""
    tl = timeline
    text = repr((tl.scenes, tl.captions, tl.fps))
    return hashlib.sha256(text.encode()).hexdigest()


def prepare_clip(job: Job, outdir: Path, load: Callable[[MaterialSpec], Material]) -> Clip:
    """The Clip of an animate job: flags parsed and Timeline built as `vkparallax animate`
    does (its material through `load`), settings checked; JobError (one line) otherwise."""
    from ..animate.args import build_timeline, encoding_of
    from ..animate.timeline import check_fps
    from ..animate.writers import check_encoding, kind_of

    if job.error:
        raise JobError(job.error)
    args = parse(job.argv, "animate")
    given, material, inputs = scene_and_material(args, job.base)
    if args.keyframes is not None:
        args.keyframes = Path(absolute(args.keyframes, job.base))
    path = Path(output_path(outdir, job.output))
    try:
        kind = "folder" if job.output.endswith("/") else kind_of(path)
        if kind == "folder" and not job.output.endswith("/"):
            raise JobError(f"bad output {job.output}: {path} is a folder, expected a file")
        check_fps(args.fps)
        encoding = encoding_of(args)
        timeline = build_timeline(args, load(material))
        check_encoding(kind, encoding, timeline.size, timeline.fps)
    except JobError:
        raise
    except VkParallaxError as e:
        raise JobError(one_line(e)) from None
    files = [str(args.keyframes)] if args.keyframes is not None else []
    files += sorted(
        {s.environment for s in timeline.scenes if names_file("environment", s.environment)}
    )
    inputs = list(dict.fromkeys([*inputs, *files]))  # (a keyframe's environment too)
    record = {
        "command": "animate",
        "given": {k: plain(v) for k, v in sorted(given.items())},
        "timeline": timeline_digest(timeline),
        "encoding": [kind, encoding.crf, encoding.quality, encoding.encoder_preset],
        "material": material.record(),
        "backend": args.backend,
        "output": job.output,
        "inputs": fingerprints(inputs),
    }
    return Clip(
        index=job.index,
        name=job.name,
        output=job.output,
        path=path,
        kind=kind,
        timeline=timeline,
        encoding=encoding,
        material=material,
        backend=args.backend,
        inputs=tuple(inputs),
        params=digest(record),
    )


def frames_in_folder(clip: Clip) -> set[int]:
    """Frames of the clip that a frames folder holds whole (PNGs of the clip's size)."""
    from ..animate.images import FolderSink

    if not clip.path.is_dir():
        return set()
    sink = FolderSink(clip.path, clip.timeline.size, clip.total)
    return sink.existing(clip.total)


def first_frame(clip: Clip) -> NDArray[np.uint8] | None:
    """Frame 0 of a finished clip as (H, W, 4) uint8, for the contact sheet (None if it
    cannot be read)."""

    try:
        if clip.folder:
            from ..animate.images import frame_name

            src: Path = clip.path / frame_name(0, clip.total)
        elif clip.kind in ("mp4", "webm"):
            import av

            with av.open(str(clip.path)) as c:
                for f in c.decode(video=0):
                    return np.asarray(f.to_ndarray(format="rgba"), dtype=np.uint8)
            return None
        else:
            src = clip.path
        with Image.open(src) as im:
            return np.asarray(im.convert("RGBA"), dtype=np.uint8)
    except Exception:
        return None
