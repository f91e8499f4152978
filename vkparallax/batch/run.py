"""`run_batch`: a jobs file to outputs, a summary and a contact sheet, on local processes or
Ray actors. Order of work: every job is prepared and every output planned first (a duplicate
or unwritable output is a usage error before anything runs), `--resume` drops the jobs that
are done, the executor starts its workers, the scheduler runs the rest, and the summary is
written whatever happened -- also after Ctrl-C, with what finished."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__, signals
from ..budget import available
from ..errors import UsageError, one_line
from ..output import check_writable, image_format, save_image
from . import summary as summary_mod
from .clips import Clip, chunk_size, first_frame, frames_in_folder, frames_of, prepare_clip
from .executor import Executor, cores
from .jobflags import JobError
from .prepare import WorkItem, prepare
from .progress import Progress
from .schedule import Scheduler
from .sheet import THUMB, contact_sheet
from .spec import RESERVED, JobsFile
from .summary import Journal, Record
from .worker import job_material

WORKER_MEMORY = 1 << 30
"""Room a default lavapipe worker is given: its peak at 1080p with a built-in material is
~0.25 GB (a process of its own: device, JIT code, material, frame), 4x that for larger
textures."""


def cpu_workers(cpus: int, memory: float | None = None) -> int:
    """Default on lavapipe: one single-threaded worker per core, as many as memory has room
    for. On 2 cores 2 x 1 thread is 1.3-1.7x 1 x 2 threads (BENCHMARKS.md, "Batch"): a
    frame's host work (PNG encoding, the copy out) runs in parallel in separate processes,
    and lavapipe's split of one frame over threads is itself below linear. `memory`: the
    bytes the workers may use (default: what this machine has available)."""
    room = max(1, int((available()[0] if memory is None else memory) // WORKER_MEMORY))
    return max(1, min(cpus, room))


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
    records: list[Record]
    summary: Path
    exit_code: int
    interrupted: bool = False
    executor: dict = field(default_factory=dict)
    seconds: float = 0.0


# -- planning --------------------------------------------------------------------------------
def _plan(jobs: JobsFile, opts: Options) -> tuple[list[Record], list[WorkItem], list[Clip]]:
    outdir = opts.outdir
    if outdir.exists() and not outdir.is_dir():
        raise UsageError(f"bad value -o {outdir}: it is a file, expected a folder")
    records, items, clips, planned = [], [], [], {}
    reserved = {str((outdir / n).resolve()): n for n in RESERVED}
    if opts.contact_sheet is not None:
        image_format(opts.contact_sheet, "--contact-sheet")
        reserved[str(opts.contact_sheet.resolve())] = "--contact-sheet"
    materials: dict[tuple, object] = {}  # the clips' materials, loaded once while planning

    def load(spec: dict) -> object:
        key = tuple(sorted(spec.items()))
        if key not in materials:
            materials[key] = job_material(spec)
        return materials[key]

    for job in jobs.jobs:
        rec = Record(job.index, job.name, job.output, flags=list(job.argv), command=job.command)
        records.append(rec)
        item: WorkItem | Clip | None = None
        try:
            item = (
                prepare_clip(job, outdir, load)
                if job.command == "animate"
                else prepare(job, outdir)
            )
        except JobError as e:
            rec.status, rec.error = "failed", one_line(e)
        if isinstance(item, Clip):
            paths: tuple = (str(item.path),)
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
            clips.append(item)
        elif item is not None:
            rec.params = item.params
            items.append(item)
    return records, items, clips


def _resume_clip(clip: Clip, rec: Record, prev: summary_mod.Previous) -> bool:
    """--resume of an animate job: True when it is done (skipped). A frames folder made by a
    run of the same parameters keeps the frames that run recorded and that are still whole
    (clip.kept); a video is done only as a whole."""
    if not clip.folder:
        return summary_mod.is_current(prev.status, rec.output, clip.params, [str(clip.path)])
    have = frames_in_folder(clip)
    status, params = prev.status.get(rec.output, ("", ""))
    if status in summary_mod.DONE and params == clip.params and len(have) == clip.total:
        clip.kept = frozenset(have)
    else:
        params, ranges = prev.frames.get(rec.output, ("", []))
        if params == clip.params:
            clip.kept = frozenset(have & frames_of(ranges, clip.total))
    if len(clip.kept) == clip.total:
        rec.frames_done = clip.ranges()
        return True
    return False


def _make_folders(outdir: Path, items: list, clips: list[Clip], sheet: Path | None) -> None:
    try:
        outdir.mkdir(parents=True, exist_ok=True)
        for it in items:
            for p in it.outputs:
                Path(p).parent.mkdir(parents=True, exist_ok=True)
        for c in clips:  # a frames folder is made here: its chunks all write into it
            c.made_folder = c.folder and not c.path.exists()
            (c.path if c.folder else c.path.parent).mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"cannot make the output folder {outdir}: {e.strerror or e}") from None
    check_writable(outdir / summary_mod.SUMMARY_JSON, "-o")
    for c in clips:
        if not c.folder:
            check_writable(c.path, f"output of job {c.name}")
    if sheet is not None:
        check_writable(sheet, "--contact-sheet")


# -- executors -------------------------------------------------------------------------------
def _thread_env(n: int, total: int) -> tuple[dict[str, str], str]:
    """LP_NUM_THREADS = cores / workers, unless the user set it."""
    if "LP_NUM_THREADS" in os.environ:
        return {}, os.environ["LP_NUM_THREADS"]
    t = str(max(1, total // n))
    return {"LP_NUM_THREADS": t}, t


def _local(opts: Options, todo: int) -> tuple[Executor, int, dict]:
    from ..vk.context import choose_device, list_devices
    from .local import LocalExecutor

    infos, _, _ = list_devices()
    chosen, _ = choose_device(infos, opts.device)
    if chosen.type == "cpu":
        devices = [opts.device]
        n = opts.workers or cpu_workers(cores())
    else:
        same = [d for d in infos if d.type == chosen.type]
        pick = opts.device.strip().lower() in ("auto", "gpu")
        devices = [str(d.index) for d in same] if pick else [str(chosen.index)]
        n = opts.workers or len(devices)
    n = max(1, min(n, todo))
    env, threads = _thread_env(n, cores())
    ex = LocalExecutor(devices=devices, validate=opts.validate, env=env, ship=opts.ship_inputs)
    desc = {"executor": "local", "workers": n, "threads": threads, "devices": devices}
    desc["device"] = chosen.name
    return ex, n, desc


def _ray(opts: Options, todo: int, started: str | None) -> tuple[Executor, int, dict]:
    from .cluster import RayExecutor, forwarded_env, ray_module

    ray = ray_module()
    res = ray.cluster_resources()
    gpus, cpus = int(res.get("GPU", 0)), max(1, int(res.get("CPU", 1)))
    want_gpu = gpus > 0 and opts.device.strip().lower() in ("auto", "gpu")
    if want_gpu:
        n = max(1, min(opts.workers or gpus, todo))
        resources = {"num_gpus": min(1.0, gpus / n), "num_cpus": 0}
        device, threads, env = "ray-gpu", None, {}
    else:
        n = max(1, min(opts.workers or cpu_workers(cpus, res.get("memory")), todo))
        env, threads = _thread_env(n, cpus)
        t = int(threads) if threads.isdigit() else 1
        resources = {"num_cpus": min(float(t), cpus / n)}
        device = opts.device
    env = {**forwarded_env(), **env, "VKPARALLAX_VALIDATE": "1" if opts.validate else "0"}
    ex = RayExecutor(
        device=device, validate=opts.validate, env=env, resources=resources, ship=opts.ship_inputs
    )
    desc = {"executor": "ray", "workers": n, "threads": threads, "resources": resources}
    desc.update(cluster={"CPU": cpus, "GPU": gpus}, connection=started or "existing ray.init")
    return ex, n, desc


# -- the run ---------------------------------------------------------------------------------
def run_batch(jobs: JobsFile, opts: Options) -> BatchResult:
    """Run every job of `jobs` into opts.outdir; never raises for a job's failure (those
    are in the records and the exit code), raises UsageError/DeviceError for the batch."""
    t0 = time.time()
    outdir = opts.outdir
    if opts.ray is not None:
        from .cluster import ray_module

        ray_module()  # without Ray: say how to install it before anything is made
    records, items, clips = _plan(jobs, opts)
    by_index = {r.index: r for r in records}
    todo, clips_todo = items, clips
    if opts.resume:
        prev = summary_mod.previous(outdir)
        if prev.skipped:
            print(
                f"vkparallax batch: --resume skipped {prev.skipped} unreadable line(s) of "
                f"{outdir / summary_mod.JOURNAL}",
                file=sys.stderr,
                flush=True,
            )
        todo, clips_todo = [], []
        for it in items:
            rec = by_index[it.job]
            if summary_mod.is_current(prev.status, rec.output, it.params, list(it.outputs)):
                rec.status = "skipped"
            else:
                todo.append(it)
        for c in clips:
            if _resume_clip(c, by_index[c.index], prev):
                by_index[c.index].status = "skipped"
            else:
                clips_todo.append(c)
    _make_folders(outdir, todo, clips_todo, opts.contact_sheet)
    units = len(todo) + sum(len(c.todo()) for c in clips_todo)  # most items there can be
    failed_early = [r for r in records if r.status == "failed"]
    meta = {
        "vkparallax": __version__,
        "jobs_file": str(jobs.path),
        "outdir": str(outdir),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime(t0)),
    }
    journal = Journal(outdir, keep=opts.resume)
    progress = Progress(len(todo), 0, enabled=False)
    desc: dict = {"executor": "ray" if opts.ray is not None else "local", "workers": 0}
    interrupted: BaseException | None = None
    executor, started, sched = None, None, None
    try:
        for r in failed_early:
            journal.add(r)
        if units and not (opts.fail_fast and failed_early):
            if opts.ray is not None:
                from .cluster import connect

                started = connect(opts.ray or None)
                executor, n, desc = _ray(opts, units, started)
            else:
                executor, n, desc = _local(opts, units)
            work = _work_items(todo, clips_todo, n, opts.frames_per_chunk)
            progress = Progress(len(todo) + len(clips_todo), n, enabled=opts.progress)
            sched = Scheduler(
                executor,
                work,
                by_index,
                retries=opts.retries,
                fail_fast=opts.fail_fast,
                progress=progress,
                journal=journal,
                on_event=opts.on_event,
                clips={c.index: c for c in clips_todo},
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
        journal.close(remove=not any(r.status == "ok" for r in records))
        raise
    finally:
        progress.close()
        if executor is not None:
            executor.close(kill=interrupted is not None)
        if sched is not None:
            for item in sched.inflight.values():
                item.remove_temps()
        if started is not None:
            from .cluster import disconnect

            disconnect(started)
        _end_clips(clips_todo, by_index, journal)
    return _finish(jobs, opts, records, meta, desc, sched, journal, interrupted, t0, clips)


def _work_items(items: list[WorkItem], clips: list[Clip], workers: int, per_chunk: int | None):
    """Render jobs and clips' chunks, in job order; a video clip gets its temp folder."""
    by_job: dict[int, list] = {it.job: [it] for it in items}
    for c in clips:
        if not c.folder:
            c.make_temp()
        by_job[c.index] = c.chunks(chunk_size(len(c.todo()), workers, per_chunk))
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
                rec.status, rec.error, c.recorded = "ok", "", True
                journal.add(rec)
        if c.failed and not c.settled:
            c.discard()
        c.remove_temp()
        if c.folder and not c.recorded:
            rec.frames_done = c.ranges()


def _finish(
    jobs: JobsFile,
    opts: Options,
    records: list[Record],
    meta: dict,
    desc: dict,
    sched: Scheduler | None,
    journal: Journal,
    interrupted: BaseException | None,
    t0: float,
    clips: list[Clip],
) -> BatchResult:
    why = "interrupted" if interrupted is not None else (sched.stopped if sched else None)
    if opts.fail_fast and why is None and any(r.status == "failed" for r in records):
        why = "--fail-fast: a job failed before the batch started"
    for r in records:
        if r.status == "not run" and why:
            r.error = r.error or why
    if sched is not None:
        desc["validate"] = opts.validate
        desc["validation_errors"] = sched.validation_errors
        desc["worker_info"] = [
            {"slot": s, **vars(i)} for s, i in sorted(sched.infos.items()) if i is not None
        ]
    seconds = time.time() - t0
    meta = {**meta, "seconds": round(seconds, 3), "interrupted": interrupted is not None}
    meta["executor"] = desc
    jpath, _ = summary_mod.write(opts.outdir, meta, records)
    journal.close(remove=True)
    if opts.contact_sheet is not None and interrupted is None:
        by_clip = {c.index: c for c in clips}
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
        columns = opts.sheet_columns or jobs.columns
        save_image(contact_sheet(entries, columns=columns, thumb=opts.thumb), opts.contact_sheet)
    if interrupted is not None:
        code = signals.exit_code(interrupted)
    else:
        code = 0 if all(r.status in summary_mod.DONE for r in records) else 1
    return BatchResult(records, jpath, code, interrupted is not None, desc, seconds)
