"""The execute stage's choice, from the batch's options (plain values): which executor (the
local pool or Ray), how many workers, each one's threads (LP_NUM_THREADS) and device, and
the ExecutorInfo that summary.json records of it."""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field

from ..budget import available
from .executor import Executor, cores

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


GPU_JOBS_PER_WORKER = 32
"""A GPU worker's start (its process, device and pipelines: ~1-3 s on an H200 node) costs
about 100 1080p frames of one worker's steady rate: no more workers than one per this many
1080p frames' worth of jobs (a 4K job counts 4)."""
FRAME_1080P = 1920 * 1080


def work_of(items: list, default: tuple[int, int] = (800, 600)) -> float:
    """The jobs' pixels in 1080p frames (a job without a size renders Scene's default; a
    --grid job four cells)."""
    total = 0
    for it in items:
        g = getattr(it, "given", {}) or {}
        cells = 4 if getattr(it, "grid", False) else 1
        total += cells * int(g.get("width", default[0])) * int(g.get("height", default[1]))
    return total / FRAME_1080P


def gpu_workers(cpus: int, gpus: int, todo: float, memory: float | None = None) -> int:
    """Default on GPUs: the workers are the encoder pool. A GPU renders a 1080p frame in ~0.2
    ms and one core encodes it in ~25 ms (PNG fast; BMP's copy and write cost alike), so one
    worker per core keeps the GPU fed: measured on an H200 with 16 cores, 1080p PNG steady
    32 / 131 / 471 images/s with 1 / 4 / 16 workers (BENCHMARKS.md, "Images to disk per
    second"). At least one per GPU, at most one per GPU_JOBS_PER_WORKER 1080p frames of work
    (start-up) and what memory has room for (as on lavapipe). `todo`: the work in 1080p
    frames (work_of), or the job count."""
    room = max(1, int((available()[0] if memory is None else memory) // WORKER_MEMORY))
    by_jobs = max(1, int(todo // GPU_JOBS_PER_WORKER))
    return max(gpus, min(cpus, room, by_jobs))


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
        (validation, each worker's info) once workers ran; none started: only its kind."""
        if not self.workers:
            return {"executor": self.executor, "workers": 0}
        other: tuple[str, ...] = (
            ("resources", "cluster", "connection") if self.executor == "local" else ()
        )
        other += ("devices", "device") if self.executor == "ray" else ()
        if self.validate is None:
            other += ("validate", "validation_errors", "worker_info")
        return {k: v for k, v in asdict(self).items() if k not in other}


def _thread_env(n: int, total: int) -> tuple[dict[str, str], str]:
    """LP_NUM_THREADS = cores / workers, unless the user set it."""
    if "LP_NUM_THREADS" in os.environ:
        return {}, os.environ["LP_NUM_THREADS"]
    t = str(max(1, total // n))
    return {"LP_NUM_THREADS": t}, t


def local(
    device: str,
    workers: int | None,
    *,
    validate: bool,
    ship: bool,
    todo: int,
    work: float | None = None,
) -> tuple[Executor, int, ExecutorInfo]:
    """The local pool for `todo` items on `device` (--device), `workers` (--workers) or the
    default count; its slots and their description. `work`: the items' pixels in 1080p
    frames (work_of), which bounds a GPU's default count (default: `todo`)."""
    from ..vk.context import choose_device, list_devices
    from .local import LocalExecutor

    infos, _, _ = list_devices()
    chosen, _ = choose_device(infos, device)
    if chosen.type == "cpu":
        devices = [device]
        n = workers or cpu_workers(cores())
    else:
        same = [d for d in infos if d.type == chosen.type]
        pick = device.strip().lower() in ("auto", "gpu")
        devices = [str(d.index) for d in same] if pick else [str(chosen.index)]
        n = workers or gpu_workers(cores(), len(devices), todo if work is None else work)
    n = max(1, min(n, todo))
    env, threads = _thread_env(n, cores())
    ex = LocalExecutor(devices=devices, validate=validate, env=env, ship=ship)
    info = ExecutorInfo("local", n, threads, devices=devices, device=chosen.name)
    return ex, n, info


def ray(
    device: str,
    workers: int | None,
    *,
    validate: bool,
    ship: bool,
    todo: int,
    started: str | None,
) -> tuple[Executor, int, ExecutorInfo]:
    """Ray actors for `todo` items on the connected cluster (`started`: how, for the
    summary): per actor a GPU, or the CPUs of its threads."""
    from .cluster import RayExecutor, forwarded_env, ray_module

    res = ray_module().cluster_resources()
    gpus, cpus = int(res.get("GPU", 0)), max(1, int(res.get("CPU", 1)))
    want_gpu = gpus > 0 and device.strip().lower() in ("auto", "gpu")
    env: dict[str, str]
    if want_gpu:
        n = max(1, min(workers or gpus, todo))
        resources = {"num_gpus": min(1.0, gpus / n), "num_cpus": 0}
        device, threads, env = "ray-gpu", None, {}
    else:
        n = max(1, min(workers or cpu_workers(cpus, res.get("memory")), todo))
        env, threads = _thread_env(n, cpus)
        t = int(threads) if threads.isdigit() else 1
        resources = {"num_cpus": min(float(t), cpus / n)}
    env = {**forwarded_env(), **env, "VKPARALLAX_VALIDATE": "1" if validate else "0"}
    ex = RayExecutor(device=device, validate=validate, env=env, resources=resources, ship=ship)
    info = ExecutorInfo("ray", n, threads, resources=resources, cluster={"CPU": cpus, "GPU": gpus})
    info.connection = started or "existing ray.init"
    return ex, n, info
