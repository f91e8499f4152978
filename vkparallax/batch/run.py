"""`run_batch`: a jobs file to outputs, a summary and a contact sheet, on local processes or
Ray actors, in four stages -- plan (vkparallax.batch.plan: every job prepared and every
output planned first, a duplicate or unwritable output a usage error before anything runs;
`--resume` drops the jobs that are done), schedule (schedule.Scheduler), execute (an
executor.Executor: the local pool or Ray, chosen here from Options), record (summary, the
journal, sheet) -- the summary written whatever happened, also after Ctrl-C, with what
finished. Below the command line everything is values: Options, Plan, typed items and
results (vkparallax.batch.items), no argparse Namespace."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .. import __version__, signals
from ..budget import available
from ..output import save_image
from . import summary as summary_mod
from .clips import Clip, chunk_size, first_frame
from .executor import Executor, cores
from .items import Item, Status
from .plan import Plan, make_folders, plan, resume
from .progress import Progress
from .schedule import Scheduler
from .sheet import THUMB, contact_sheet
from .spec import JobsFile
from .summary import Journal, Record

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
class ExecutorInfo:
    """The executor a batch ran on (summary.json's `executor`, `BatchResult.executor`)."""

    executor: str  # "local" or "ray"
    workers: int = 0
    threads: str | None = None
    devices: list[str] | None = None  # local: each slot's --device, round robin
    device: str | None = None  # local: the device's name
    resources: dict[str, float] | None = None  # ray: what each actor asks for
    cluster: dict[str, int] | None = None  # ray: the cluster's CPUs and GPUs
    connection: str | None = None  # ray: how it was reached
    validate: bool | None = None
    validation_errors: int | None = None
    worker_info: list[dict] = field(default_factory=list)

    def summary(self) -> dict:
        """As summary.json writes it: the fields of its kind of executor, and the run's
        (validation, each worker's info) once workers ran."""
        other = ("resources", "cluster", "connection") if self.executor == "local" else ()
        other += ("devices", "device") if self.executor == "ray" else ()
        if self.validate is None:
            other += ("validate", "validation_errors", "worker_info")
        return {k: v for k, v in asdict(self).items() if k not in other}


@dataclass
class BatchResult:
    """What a batch did. `executor`: summary.json's executor section (ExecutorInfo.summary)."""

    records: list[Record]
    summary: Path
    exit_code: int
    interrupted: bool = False
    executor: dict = field(default_factory=dict)
    seconds: float = 0.0


# -- executors -------------------------------------------------------------------------------
def _thread_env(n: int, total: int) -> tuple[dict[str, str], str]:
    """LP_NUM_THREADS = cores / workers, unless the user set it."""
    if "LP_NUM_THREADS" in os.environ:
        return {}, os.environ["LP_NUM_THREADS"]
    t = str(max(1, total // n))
    return {"LP_NUM_THREADS": t}, t


def _local(opts: Options, todo: int) -> tuple[Executor, int, ExecutorInfo]:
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
    info = ExecutorInfo("local", n, threads, devices=devices, device=chosen.name)
    return ex, n, info


def _ray(opts: Options, todo: int, started: str | None) -> tuple[Executor, int, ExecutorInfo]:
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
    info = ExecutorInfo("ray", n, threads, resources=resources, cluster={"CPU": cpus, "GPU": gpus})
    info.connection = started or "existing ray.init"
    return ex, n, info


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
        for r in failed_early:
            journal.add(r)
        if units and not (opts.fail_fast and failed_early):
            if opts.ray is not None:
                from .cluster import connect

                started = connect(opts.ray or None)
                executor, n, info = _ray(opts, units, started)
            else:
                executor, n, info = _local(opts, units)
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
            for item in sched.inflight.values():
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
    desc = info.summary() if info.workers else {"executor": info.executor, "workers": 0}
    meta = {**meta, "seconds": round(seconds, 3), "interrupted": interrupted is not None}
    jpath, _ = summary_mod.write(opts.outdir, {**meta, "executor": desc}, records)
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
        columns = opts.sheet_columns or jobs.columns
        save_image(contact_sheet(entries, columns=columns, thumb=opts.thumb), opts.contact_sheet)
    if interrupted is not None:
        code = signals.exit_code(interrupted)
    else:
        code = 0 if all(r.status in summary_mod.DONE for r in records) else 1
    return BatchResult(records, jpath, code, interrupted is not None, desc, seconds)
