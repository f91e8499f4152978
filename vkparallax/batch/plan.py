"""The plan stage of a batch: every job of a jobs file prepared (render jobs into WorkItems by
prepare, animate jobs into Clips by clips) and every output planned before anything runs --
a duplicate output, or one that is batch's own file or the contact sheet, is a usage error
for the whole file; a job whose own flags are bad fails alone (its Record says why). Then
`--resume` drops what is done (summary.resume_records), and the output folders are made.

The stages after it: schedule (vkparallax.batch.schedule), execute (executor: the local pool
or Ray), record (summary, sheet); vkparallax.batch.run runs them in order."""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import UsageError, one_line
from ..imageio.write import image_format
from ..output import check_writable
from . import summary
from .clips import Clip, frames_in_folder, frames_of, prepare_clip
from .items import DONE, MaterialSpec, Status, WorkItem
from .jobflags import JobError
from .prepare import prepare
from .spec import RESERVED, JobsFile
from .summary import Record
from .worker import job_material

if TYPE_CHECKING:
    from ..textures.material import Material


@dataclass
class Plan:
    """The records of every job (in file order) and the work still to do: render jobs'
    WorkItems and animate jobs' Clips."""

    records: list[Record]
    items: list[WorkItem] = field(default_factory=list)
    clips: list[Clip] = field(default_factory=list)


def plan(
    jobs: JobsFile,
    outdir: Path,
    *,
    contact_sheet: Path | None = None,
    load: Callable[[MaterialSpec], Material] | None = None,
) -> Plan:
    """Every job prepared and every output planned (UsageError for the whole file); `load`
    loads a clip's material (default: as a worker does), each once."""
    if outdir.exists() and not outdir.is_dir():
        raise UsageError(f"bad value -o {outdir}: it is a file, expected a folder")
    load = load or job_material
    out = Plan([])
    planned: dict[str, str] = {}
    reserved = {str((outdir / n).resolve()): n for n in RESERVED}
    if contact_sheet is not None:
        image_format(contact_sheet, "--contact-sheet")
        reserved[str(contact_sheet.resolve())] = "--contact-sheet"
    materials: dict[MaterialSpec, Material] = {}  # the clips' materials, loaded once

    def material(spec: MaterialSpec) -> Material:
        if spec not in materials:
            materials[spec] = load(spec)
        return materials[spec]

    for job in jobs.jobs:
        rec = Record(job.index, job.name, job.output, flags=list(job.argv), command=job.command)
        out.records.append(rec)
        item: WorkItem | Clip | None = None
        try:
            if job.command == "animate":
                item = prepare_clip(job, outdir, material)
            else:
                item = prepare(job, outdir)
        except JobError as e:
            rec.status, rec.error = Status.FAILED, one_line(e)
        if isinstance(item, Clip):
            paths: tuple[str, ...] = (str(item.path),)
        elif item is not None:
            paths = item.outputs
        else:
            paths = (str((outdir / job.output).resolve()),)
        for p in paths:
            other = planned.get(p) or reserved.get(p)
            if other is not None:
                raise UsageError(f"duplicate output {p}: job {job.name} and {other}")
            planned[p] = f"job {job.name}"
        if isinstance(item, Clip):
            rec.params, rec.frames = item.params, item.total
            out.clips.append(item)
        elif item is not None:
            rec.params = item.params
            out.items.append(item)
    return out


def resume(p: Plan, outdir: Path) -> Plan:
    """The plan minus what earlier runs into `outdir` finished with the same parameters
    (those records become `skipped`); a frames folder keeps the frames recorded and still
    whole. Unreadable journal lines are skipped, and their count said on stderr."""
    prev = summary.previous(outdir)
    if prev.skipped:
        print(
            f"vkparallax batch: --resume skipped {prev.skipped} unreadable line(s) of "
            f"{outdir / summary.JOURNAL}",
            file=sys.stderr,
            flush=True,
        )
    by_index = {r.index: r for r in p.records}
    left = Plan(p.records)
    for it in p.items:
        rec = by_index[it.job]
        if summary.is_current(prev.status, rec.output, it.params, list(it.outputs)):
            rec.status = Status.SKIPPED
        else:
            left.items.append(it)
    for c in p.clips:
        rec = by_index[c.index]
        if _resume_clip(c, rec, prev):
            rec.status = Status.SKIPPED
        else:
            left.clips.append(c)
    return left


def _resume_clip(clip: Clip, rec: Record, prev: summary.Previous) -> bool:
    """--resume of an animate job: True when it is done (skipped). A frames folder made by a
    run of the same parameters keeps the frames that run recorded and that are still whole
    (clip.kept); a video is done only as a whole."""
    if not clip.folder:
        return summary.is_current(prev.status, rec.output, clip.params, [str(clip.path)])
    have = frames_in_folder(clip)
    status, params = prev.status.get(rec.output, ("", ""))
    if status in DONE and params == clip.params and len(have) == clip.total:
        clip.kept = frozenset(have)
    else:
        params, ranges = prev.frames.get(rec.output, ("", []))
        if params == clip.params:
            clip.kept = frozenset(have & frames_of(ranges, clip.total))
    if len(clip.kept) == clip.total:
        rec.frames_done = clip.ranges()
        return True
    return False


def make_folders(outdir: Path, p: Plan, sheet: Path | None) -> None:
    """The output folders of the work left, each checked writable (UsageError)."""
    try:
        outdir.mkdir(parents=True, exist_ok=True)
        for it in p.items:
            for o in it.outputs:
                Path(o).parent.mkdir(parents=True, exist_ok=True)
        for c in p.clips:  # a frames folder is made here: its chunks all write into it
            c.made_folder = c.folder and not c.path.exists()
            (c.path if c.folder else c.path.parent).mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"cannot make the output folder {outdir}: {e.strerror or e}") from None
    check_writable(outdir / summary.SUMMARY_JSON, "-o")
    for c in p.clips:
        if not c.folder:
            check_writable(c.path, f"output of job {c.name}")
    if sheet is not None:
        check_writable(sheet, "--contact-sheet")
