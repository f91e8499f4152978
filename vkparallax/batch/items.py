"""The values that travel between the stages of a batch -- plan -> schedule -> execute ->
record -- and between the parent and its workers: what a worker is sent (a WorkItem, or a
clip's ChunkItem, with its MaterialSpec), what it answers (a Result, a WorkerInfo), what an
executor reports (an Event), and the enums of their states. All plain, picklable dataclasses;
this module imports nothing of the batch package, so every stage can use them and none has
to import another stage for its types (no import circle)."""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, TypeAlias

if TYPE_CHECKING:  # for the hints only, never imported at run time
    from ray import ObjectRef

    from ..animate.timeline import TimelinePart


class _Text(str, Enum):
    """An enum whose members are their text: equal to it, hashed as it, written as it (in
    summary.json, summary.csv and the journal)."""

    def __str__(self) -> str:
        return str(self.value)

    def __format__(self, spec: str) -> str:
        return format(str(self.value), spec)


class Status(_Text):
    """A job's state in the summary: ok, failed, skipped (--resume: already done), not run
    (interrupted, or --fail-fast stopped the batch); partial: a journal line of a clip's
    frames folder, frames so far."""

    OK = "ok"
    FAILED = "failed"
    SKIPPED = "skipped"
    NOT_RUN = "not run"
    PARTIAL = "partial"


DONE = (Status.OK, Status.SKIPPED)
"""Statuses whose output is there and current."""


class Outcome(_Text):
    """What a worker says of one item: ok, failed (its own fault: the one-line error), or
    lost (the device was lost: the worker exits and the item is retried elsewhere)."""

    OK = "ok"
    FAILED = "failed"
    LOST = "lost"


class EventKind(_Text):
    """ready: a slot's worker started (info); fatal: it could not start (error); begun: it
    started a job; done: a job's Result; died: the worker is gone (error says how)."""

    READY = "ready"
    FATAL = "fatal"
    BEGUN = "begun"
    DONE = "done"
    DIED = "died"


@dataclass(frozen=True)
class MaterialSpec:
    """A job's material arguments, as `render`'s flags give them (paths absolute): a name or
    folder or manifest (`material`), or texture files. Hashable: the key under which the
    parent and each worker keep a material loaded once."""

    material: str | None = None
    color: str | None = None
    normal: str | None = None
    height: str | None = None
    normal_convention: str | None = None
    invert_height: bool = False
    height_scale: float | None = None

    def record(self) -> dict:
        """As JSON, for the --resume digest."""
        return asdict(self)

    def __getitem__(self, key: str) -> str | bool | float | None:
        """Read by argument name too (`spec["color"]`), as the dict it replaced was."""
        if key not in self.__dataclass_fields__:
            raise KeyError(key)
        return getattr(self, key)


Shipped: TypeAlias = "bytes | ObjectRef[bytes]"
"""A shipped input file as an item carries it: its bytes (the local pool), or the Ray object
ref of its bytes (`ray.put` once per file; the actor's `ray.get` reads it)."""


@dataclass
class WorkItem:
    """One render job as sent to a worker. `outputs` are absolute: the image, then the depth
    file if any, then the PNG of each pass of `passes` beside an image that is not an .exr.
    `files` is filled per dispatch with the bytes (or Ray object refs) of
    shipped inputs the worker does not hold yet."""

    job: int
    name: str
    outputs: tuple[str, ...]
    given: dict[str, object]
    material: MaterialSpec
    grid: bool = False
    backend: str = "vulkan"
    depth: bool = False
    bit_depth: int = 8  # --bit-depth 16: a 16-bit PNG (spec §7)
    exr_type: str = "half"  # an .exr output's channels
    png_level: str = "fast"  # --png-level (imageio/encode.py)
    quality: int | None = None  # --quality of .jpg/.webp/.avif outputs
    preview: bool = False  # `vkparallax preview`'s thumbnail: three tiles in a labelled row
    passes: tuple[str, ...] = ()  # --passes (vkparallax.passes): .exr layers or PNGs beside
    inputs: tuple[str, ...] = ()
    params: str = ""
    ship: bool = False
    attempt: int = 1
    files: dict[str, Shipped] = field(default_factory=dict)

    @property
    def label(self) -> str:
        return self.name

    def remove_temps(self) -> None:
        """Remove what a killed worker left of this job: its outputs' temp files."""
        for p in self.outputs:
            remove_temps(p)


@dataclass
class ChunkItem:
    """Frames of one clip as sent to a worker: render `frames` of `part` into `folder` as
    numbered PNGs (or .npy frames for a video's join, `raw`). The fields a scheduler and an
    executor read are a WorkItem's."""

    job: int
    name: str
    chunk: int
    frames: tuple[int, ...]
    part: TimelinePart
    folder: str
    material: MaterialSpec
    backend: str = "vulkan"
    inputs: tuple[str, ...] = ()
    params: str = ""
    ship: bool = False
    attempt: int = 1
    files: dict[str, Shipped] = field(default_factory=dict)
    outputs: tuple[str, ...] = ()
    raw: bool = False

    @property
    def suffix(self) -> str:
        return ".npy" if self.raw else ".png"

    @property
    def span(self) -> str:
        return span(self.frames)

    @property
    def label(self) -> str:
        return f"{self.name} frames {self.span}"

    def paths(self) -> list[Path]:
        from ..animate.images import frame_name

        total = len(self.part)
        return [Path(self.folder) / frame_name(k, total, self.suffix) for k in self.frames]

    def remove_temps(self) -> None:
        """Remove the temp files a killed worker left of this chunk's frames (atomic_write's
        .frame_NNNNN-XXXXXXXX.png beside each); its finished frames stay."""
        stems = {p.stem for p in self.paths()}
        pattern = re.compile(rf"\.(frame_\d+)-[a-z0-9_]{{8}}{re.escape(self.suffix)}")
        try:
            for t in Path(self.folder).iterdir():
                m = pattern.fullmatch(t.name)
                if m and m.group(1) in stems and t.is_file():
                    t.unlink(missing_ok=True)
        except OSError:
            pass


Item = WorkItem | ChunkItem
"""What a scheduler hands an executor."""


@dataclass
class Result:
    """An item's outcome and timings. `files`: output bytes when inputs are shipped."""

    job: int
    status: Outcome
    error: str | None = None
    gpu_ms: float | None = None
    wall_ms: float | None = None
    job_ms: float | None = None
    files: dict[str, bytes] | None = None
    validation_errors: int = 0
    warnings: list[str] = field(default_factory=list)
    """The warning lines the job said (an environment's clamped negatives): the batch says
    each once, as `render` would."""


@dataclass
class WorkerInfo:
    """What a worker reports once started (the summary's executor section)."""

    pid: int
    host: str
    device: str
    threads: str | None
    validate: bool
    encoders: int = 1
    """Threads writing its jobs' files: a local worker holds as many jobs besides the one it
    renders (proc.serve)."""


@dataclass
class Event:
    """What an executor reports of a slot: see EventKind; `job` the item it held, if any."""

    kind: EventKind
    slot: int
    job: int | None = None
    result: Result | None = None
    info: WorkerInfo | None = None
    error: str | None = None


def span(frames: tuple[int, ...]) -> str:
    a, b = frames[0], frames[-1]
    return f"{a}-{b}" if b > a else str(a)


def remove_temps(path: str) -> None:
    """Remove the temp files a killed worker left beside an output: output's temp files are
    .STEM-XXXXXXXX.SUFFIX (tempfile's 8 random characters) in the output's folder, a pattern
    no other output's temp file matches. The output itself is untouched."""
    p = Path(path)
    pattern = re.compile(rf"\.{re.escape(p.stem)}-[a-z0-9_]{{8}}{re.escape(p.suffix)}")
    try:
        for t in p.parent.iterdir():
            if pattern.fullmatch(t.name) and t.is_file():
                t.unlink(missing_ok=True)
    except OSError:
        pass
