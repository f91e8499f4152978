"""`run_batch`: a jobs file to outputs, a summary and a contact sheet, on local processes or
Ray actors, in four stages -- plan (vkparallax.batch.plan: every job prepared and every
output planned first, a duplicate or unwritable output a usage error before anything runs;
`--resume` drops the jobs that are done), schedule (schedule.Scheduler), execute (an
executor.Executor: the local pool or Ray, chosen here from Options), record (summary, the
journal, sheet) -- the summary written whatever happened, also after Ctrl-C, with what
finished. Below the command line everything is values: Options, Plan, typed items and
results (vkparallax.batch.items), no argparse Namespace."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .. import __version__, signals
from ..output import save_image
from . import choose
from . import summary as summary_mod
from .choose import ExecutorInfo
from .clips import Clip, chunk_size, first_frame
from .items import Item, Status
from .plan import Plan, make_folders, plan, resume
from .progress import Progress
from .schedule import Scheduler
from .sheet import THUMB, contact_sheet
from .spec import JobsFile
from .summary import Journal, Record


@dataclass
class Options:
    """What `vkparallax batch` takes besides the jobs file (see its --help)."""

    outdir: Path
    workers: int | None = None
    ray: str | None = None  # None: local processes; "" : Ray's default address; else ADDRESS
    device: str = "auto"
    validate: bool = False
    retries: int = 2
    fail_fast: bool = False
    resume: bool = False
    ship_inputs: bool = False
    contact_sheet: Path | None = None
    sheet_columns: int | None = None
    thumb: int = THUMB
    progress: bool | None = None
    frames_per_chunk: int | None = None  # animate jobs; None: clips.chunk_size
    on_event: Callable[..., None] | None = field(default=None, repr=False)


@dataclass
class BatchResult:
    """What a batch did: every job's Record, the summary's path, the exit code, and the
    executor it ran on."""

    records: list[Record]
    summary: Path
    exit_code: int
    interrupted: bool = False
    info: ExecutorInfo = field(default_factory=lambda: ExecutorInfo("local"))
    seconds: float = 0.0

    @property
    def executor(self) -> dict:
        """summary.json's executor section (ExecutorInfo.summary)."""
        return self.info.summary()


# -- the run ---------------------------------------------------------------------------------
def run_batch(jobs: JobsFile, opts: Options) -> BatchResult:
    """Run every job of `jobs` into opts.outdir; never raises for a job's failure (those
    are in the records and the exit code), raises UsageError/DeviceError for the batch."""
    t0 = time.time()
    outdir = opts.outdir
    if opts.ray is not None:
        from .cluster import ray_module

        ray_module()  # without Ray: say how to install it before anything is made
    everything = plan(jobs, outdir, contact_sheet=opts.contact_sheet)
    records = everything.records
    by_index = {r.index: r for r in records}
    todo = resume(everything, outdir) if opts.resume else everything
    make_folders(outdir, todo, opts.contact_sheet)
    units = len(todo.items) + sum(len(c.todo()) for c in todo.clips)  # most items there can be
    failed_early = [r for r in records if r.status == Status.FAILED]
    meta = {
        "vkparallax": __version__,
        "jobs_file": str(jobs.path),
        "outdir": str(outdir),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime(t0)),
    }
    journal = Journal(outdir, keep=opts.resume)
    progress = Progress(len(todo.items), 0, enabled=False)
    info = ExecutorInfo("ray" if opts.ray is not None else "local")
    interrupted: BaseException | None = None
    executor, started, sched = None, None, None
    try:
        for r in failed_early:  # (said as a worker's failure is: errors stay under -q)
            journal.add(r)
            progress.note(f"failed: {r.job}: {r.error}")
        if units and not (opts.fail_fast and failed_early):
            how = {"validate": opts.validate, "ship": opts.ship_inputs}
            if opts.ray is not None:
                from .cluster import connect

                started = connect(opts.ray or None)
                executor, n, info = choose.ray(
                    opts.device, opts.workers, started=started, todo=units, **how
                )
            else:
                frames = choose.work_of(todo.items) + units - len(todo.items)  # clips: 1 a frame
                executor, n, info = choose.local(
                    opts.device, opts.workers, todo=units, work=frames, **how
                )
            work = _work_items(todo, n, opts.frames_per_chunk)
            progress = Progress(len(todo.items) + len(todo.clips), n, enabled=opts.progress)
            sched = Scheduler(
                executor,
                work,
                by_index,
                retries=opts.retries,
                fail_fast=opts.fail_fast,
                progress=progress,
                journal=journal,
                on_event=opts.on_event,
                clips={c.index: c for c in todo.clips},
            )
            sched.run(n)
    except KeyboardInterrupt as e:
        interrupted = e
        if executor is not None and sched is not None:
            try:
                sched.late(executor.drain())
            except KeyboardInterrupt:
                pass
    except BaseException:
        # a batch-level error (no worker could start, a cluster unreachable): no summary; the
        # journal stays only if it holds finished jobs (for --resume)
        journal.close(remove=not any(r.status == Status.OK for r in records))
        raise
    finally:
        progress.close()
        if executor is not None:
            executor.close(kill=interrupted is not None)
        if sched is not None:
            for held in sched.inflight.values():
                for item in held:
                    item.remove_temps()
        if started is not None:
            from .cluster import disconnect

            disconnect(started)
        _end_clips(todo.clips, by_index, journal)
    return _finish(jobs, opts, everything, meta, info, sched, journal, interrupted, t0)


def _work_items(todo: Plan, workers: int, per_chunk: int | None) -> list[Item]:
    """Render jobs and clips' chunks, in job order; a video clip gets its temp folder."""
    by_job: dict[int, list[Item]] = {it.job: [it] for it in todo.items}
    for c in todo.clips:
        if not c.folder:
            c.make_temp()
        by_job[c.index] = list(c.chunks(chunk_size(len(c.todo()), workers, per_chunk)))
    return [it for job in sorted(by_job) for it in by_job[job]]


def _end_clips(clips: list[Clip], records: dict[int, Record], journal: Journal) -> None:
    """Whatever stopped the batch: a clip whose join finished is ok; an unfinished video
    leaves nothing (its join and temp folder go); an unfinished frames folder keeps the
    frames done, recorded for --resume; a failed clip's frames of this run go."""
    for c in clips:
        rec = records[c.index]
        if c.joiner is not None and not c.recorded:
            c.stop_joiner()
            if c.joiner.ok:
                rec.status, rec.error, c.recorded = Status.OK, "", True
                journal.add(rec)
        if c.failed and not c.settled:
            c.discard()
        c.remove_temp()
        if c.folder and not c.recorded:
            rec.frames_done = c.ranges()


def _finish(
    jobs: JobsFile,
    opts: Options,
    everything: Plan,
    meta: dict,
    info: ExecutorInfo,
    sched: Scheduler | None,
    journal: Journal,
    interrupted: BaseException | None,
    t0: float,
) -> BatchResult:
    records = everything.records
    why = "interrupted" if interrupted is not None else (sched.stopped if sched else None)
    if opts.fail_fast and why is None and any(r.status == Status.FAILED for r in records):
        why = "--fail-fast: a job failed before the batch started"
    for r in records:
        if r.status == Status.NOT_RUN and why:
            r.error = r.error or why
    if sched is not None:
        info.validate = opts.validate
        info.validation_errors = sched.validation_errors
        info.worker_info = [
            {"slot": s, **asdict(i)} for s, i in sorted(sched.infos.items()) if i is not None
        ]
    seconds = time.time() - t0
    meta = {**meta, "seconds": round(seconds, 3), "interrupted": interrupted is not None}
    jpath, _ = summary_mod.write(opts.outdir, {**meta, "executor": info.summary()}, records)
    journal.close(remove=True)
    if opts.contact_sheet is not None and interrupted is None:
        by_clip = {c.index: c for c in everything.clips}
        entries = [
            (
                r.job,
                None
                if r.status not in summary_mod.DONE
                else first_frame(by_clip[r.index])
                if r.index in by_clip
                else opts.outdir / r.output,
            )
            for r in records
        ]
        columns = opts.sheet_columns  # (None: near-square, ceil(sqrt(n)) columns)
        save_image(contact_sheet(entries, columns=columns, thumb=opts.thumb), opts.contact_sheet)
    if interrupted is not None:
        code = signals.exit_code(interrupted)
    else:
        code = 0 if all(r.status in summary_mod.DONE for r in records) else 1
    return BatchResult(records, jpath, code, interrupted is not None, info, seconds)
