"""Ray actors as batch workers (`vkparallax batch --ray [ADDRESS]`): the same Worker as the
local processes, one per actor, so the same code renders and encodes every file.

Each actor is stateful -- one Vulkan context and its uploaded materials for its life -- and
asks Ray for what it uses: on GPU clusters `num_gpus` (1 per actor by default), on lavapipe
the CPUs of its LP_NUM_THREADS. Its environment (LP_NUM_THREADS, the Vulkan driver and layer
variables, VKPARALLAX_VALIDATE) comes through `runtime_env`, so it is set when the actor's
process starts, before its Vulkan instance exists.

Address: none -> Ray's own rule (RAY_ADDRESS, else the cluster `ray start` made on this
machine, else a new local one); `local` -> always a new local cluster; anything else is
passed to `ray.init(address=...)`. A local cluster started here binds 127.0.0.1 only and
sends nothing off the machine (see `_local_cluster_env`)."""

from __future__ import annotations

import contextlib
import logging
import os
import site
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, TypeAlias, cast

from ..errors import VkParallaxError, one_line
from ..extras import require
from .executor import cores, input_bytes
from .items import Event, EventKind, Item, Result, Shipped, WorkerInfo
from .worker import Worker

if TYPE_CHECKING:
    from ray import ObjectRef
    from ray.actor import ActorHandle

FORWARDED_ENV = ("VK_", "LP_", "MESA_", "GALLIVM_", "VKPARALLAX_", "LD_LIBRARY_PATH")
"""Environment variables of this process that actors get too (a `ray start` cluster's
workers inherit the environment of `ray start`, not ours)."""


def ray_module() -> ModuleType:
    return require("ray", "vkparallax batch --ray")


def forwarded_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k.startswith(FORWARDED_ENV)}


LOCAL_ENV = {
    "RAY_USAGE_STATS_ENABLED": "0",
    "RAY_USAGE_STATS_REPORT_URL": "http://127.0.0.1:9/",
    "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",
}
"""Set while a local cluster starts (its processes inherit them): usage stats off (they are on
by default), any report sent to a closed loopback port, and Ray's single-machine mode, whose
node address is 127.0.0.1 -- Ray 2.x turns `_node_ip_address="127.0.0.1"` into the machine's
external address, binds its GCS on every interface and asks the kernel for a route to
8.8.8.8; this mode does none of that."""


def _ray_home() -> Path:
    """A private HOME for the local cluster's processes, holding ray_bootstrap_config.yaml
    with a local provider: Ray's dashboard process (started even with the dashboard off, for
    its usage-stats module) otherwise probes the cloud metadata address 169.254.169.254 and
    metadata.google.internal when that file is missing from $HOME -- the only switch Ray has
    for it. Kept under the user's cache folder (Ray's auth token is made there once)."""
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    home = cache / "vkparallax" / "ray-home"
    home.mkdir(parents=True, exist_ok=True)
    cfg = home / "ray_bootstrap_config.yaml"
    if not cfg.is_file():
        cfg.write_text("provider: {type: local}\n")
    return home


@contextlib.contextmanager
def _local_cluster_env() -> Iterator[None]:
    """LOCAL_ENV and the private HOME while ray.init starts a local cluster; XDG_CACHE_HOME
    and PYTHONUSERBASE keep pointing at the real home's (Mesa's shader cache, user
    site-packages). The single-machine switch is also set in an already imported Ray."""

    keys = ("HOME", "XDG_CACHE_HOME", "PYTHONUSERBASE", *LOCAL_ENV)
    saved = {k: os.environ.get(k) for k in keys}
    real = Path(saved["HOME"] or Path.home())
    os.environ["XDG_CACHE_HOME"] = saved["XDG_CACHE_HOME"] or str(real / ".cache")
    os.environ["PYTHONUSERBASE"] = saved["PYTHONUSERBASE"] or site.getuserbase()
    os.environ["HOME"] = str(_ray_home())
    os.environ.update(LOCAL_ENV)
    from ray._private import ray_constants

    single = ray_constants.ENABLE_RAY_CLUSTER
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    except BaseException:
        ray_constants.ENABLE_RAY_CLUSTER = single
        raise
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    _restore.append(lambda: setattr(ray_constants, "ENABLE_RAY_CLUSTER", single))


_restore: list = []


def _starts_local(address: str | None) -> bool:
    if address == "local":
        return True
    try:
        from ray._private.services import canonicalize_bootstrap_address
    except ImportError:
        return address is None
    try:
        # (ray annotates `addr: str` but takes None too: its docstring says so, it tests for it)
        canonical = cast("Callable[[str | None], str | None]", canonicalize_bootstrap_address)
        return canonical(address) is None
    except Exception:
        return address is None


def connect(address: str | None, num_cpus: int | None = None) -> str | None:
    """ray.init for `--ray [ADDRESS]`: "local" when it started a local cluster (stopped by
    `disconnect`), "remote" when it connected to one, None when this process was already
    connected (a caller's own ray.init: left as it is)."""
    ray = ray_module()
    if ray.is_initialized():
        return None
    local = _starts_local(address)
    quiet = {"logging_level": logging.WARNING, "log_to_driver": False}
    if local:
        with _local_cluster_env():
            ray.init(
                num_cpus=num_cpus or cores(),
                include_dashboard=False,
                _node_ip_address="127.0.0.1",
                **quiet,
            )
    else:
        try:
            ray.init(address=address, **quiet)
        except ConnectionError as e:
            raise VkParallaxError(f"cannot reach the Ray cluster at {address}: {e}") from None
    return "local" if local else "remote"


def disconnect(connection: str) -> None:
    """Undo `connect`: stop the local cluster it started, or leave the remote one."""
    ray = ray_module()
    if ray.is_initialized():
        ray.shutdown()
    if connection == "local":
        while _restore:
            _restore.pop()()


def gpu_device(k: int) -> str:
    """The Vulkan device of the k-th GPU Ray gave this actor (Vulkan enumerates GPUs in PCI
    order on the drivers we know, as nvidia-smi and Ray's GPU ids do)."""
    from ..vk.context import list_devices

    infos, _, _ = list_devices()
    gpus = [d for d in infos if d.type in ("discrete", "integrated", "virtual")]
    return str(gpus[k % len(gpus)].index) if gpus else "auto"


ActorInfo: TypeAlias = "tuple[EventKind, WorkerInfo | str | None]"
"""What `BatchActor.info` answers: (READY, the WorkerInfo), or (FATAL, the start-up error)."""


class BatchActor:
    """The actor: a Worker whose start-up error is reported by `info()`, not by a dead actor."""

    def __init__(self, device: str, validate: bool, env: dict[str, str]) -> None:
        os.environ.update(env)  # runtime_env set them at process start; this is a no-op then
        import ray

        self.worker: Worker | None = None
        self.fatal: str | None = None
        try:
            if device == "ray-gpu":
                ids = ray.get_gpu_ids()
                device = gpu_device(int(ids[0])) if ids else "auto"
            # (ray.get checks the handle: an ObjectRef, else ValueError)
            fetch = cast("Callable[[Shipped], bytes]", ray.get)
            self.worker = Worker(device, validate=validate, fetch=fetch)
        except VkParallaxError as e:
            self.fatal = one_line(e)

    def info(self) -> ActorInfo:
        if self.worker is None:
            return (EventKind.FATAL, self.fatal)
        return (EventKind.READY, self.worker.info())

    def run(self, item: Item) -> Result:
        assert self.worker is not None  # run only after info() answered READY
        return self.worker.run(item)

    def close(self) -> None:
        if self.worker is not None:
            self.worker.close()


class RayExecutor:
    """N BatchActors on a Ray cluster; resources per actor: {"num_gpus": g} or
    {"num_cpus": c} (fractions allowed, so N actors always fit the cluster)."""

    name = "ray"
    slots = 0

    def __init__(
        self,
        *,
        device: str,
        validate: bool,
        env: dict[str, str],
        resources: dict[str, float],
        ship: bool = False,
    ) -> None:
        self.ray = ray_module()
        self.device = device
        self.validate = validate
        self.env = env
        self.resources = resources
        self.ship = ship
        self._actors: dict[int, ActorHandle[BatchActor]] = {}
        self._pids: dict[int, int] = {}
        self._ready: set[int] = set()
        self._busy: dict[int, int] = {}
        # ref -> (what, slot)
        self._refs: dict[ObjectRef[ActorInfo] | ObjectRef[Result], tuple[str, int]] = {}
        self._sent: dict[int, set[str]] = {}
        self._objects: dict[str, ObjectRef[bytes]] = {}
        self._begun: list[Event] = []
        self._cls = self.ray.remote(BatchActor)

    def start(self, n: int) -> None:
        self.slots = n
        for slot in range(n):
            self._spawn(slot)

    def _spawn(self, slot: int) -> None:
        actor = self._cls.options(
            runtime_env={"env_vars": self.env},
            max_restarts=0,
            max_task_retries=0,
            **self.resources,
        ).remote(self.device, self.validate, self.env)
        self._actors[slot] = actor
        self._sent[slot] = set()
        self._ready.discard(slot)
        self._refs[actor.info.remote()] = ("info", slot)

    def restart(self, slot: int) -> None:
        old = self._actors.get(slot)
        if old is not None:
            with contextlib.suppress(Exception):
                self.ray.kill(old)
        self._spawn(slot)

    def pid(self, slot: int) -> int | None:
        return self._pids.get(slot)

    def idle(self) -> list[int]:
        return [s for s in sorted(self._ready) if s not in self._busy]

    def submit(self, slot: int, item: Item) -> None:
        if self.ship:
            files: dict[str, Shipped] = {}
            for path in item.inputs:
                if path not in self._sent[slot]:
                    files[path] = self._object(path)
                    self._sent[slot].add(path)
            item.files = files
            item.ship = True
        self._busy[slot] = item.job
        self._refs[self._actors[slot].run.remote(item)] = ("run", slot)
        self._begun.append(Event(EventKind.BEGUN, slot, job=item.job))

    def _object(self, path: str) -> ObjectRef[bytes]:
        ref = self._objects.get(path)
        if ref is None:
            ref = self._objects[path] = self.ray.put(input_bytes(path))
        return ref

    def poll(self, timeout: float) -> list[Event]:
        """Events of finished calls. A job is 'begun' once submitted (an actor call runs as
        soon as the actor is free, and the scheduler gives it only one at a time)."""
        events, self._begun = self._begun, []
        if not self._refs:
            return events
        wait = 0 if events else timeout
        ready, _ = self.ray.wait(list(self._refs), num_returns=1, timeout=wait)
        if ready:
            more, _ = self.ray.wait(list(self._refs), num_returns=len(self._refs), timeout=0)
            ready = list(dict.fromkeys([*ready, *more]))
        for ref in ready:
            what, slot = self._refs.pop(ref)
            try:
                value = self.ray.get(ref)
            except self.ray.exceptions.RayActorError as e:
                events.append(self._died(slot, e))
                continue
            if what == "info":
                kind, payload = value
                if kind == EventKind.READY:
                    self._ready.add(slot)
                    self._pids[slot] = payload.pid
                    events.append(Event(EventKind.READY, slot, info=payload))
                else:
                    events.append(Event(EventKind.FATAL, slot, error=payload))
            else:
                self._busy.pop(slot, None)
                events.append(Event(EventKind.DONE, slot, job=value.job, result=value))
        return events

    def _died(self, slot: int, e: Exception) -> Event:
        job = self._busy.pop(slot, None)
        self._ready.discard(slot)
        for ref, (_, s) in list(self._refs.items()):
            if s == slot:
                del self._refs[ref]
        text = " ".join(str(getattr(e, "error_msg", e)).split())[:200]
        pid = self._pids.get(slot)
        return Event(EventKind.DIED, slot, job=job, error=f"worker {slot} (pid {pid}) died: {text}")

    def drain(self) -> list[Event]:
        """The results already back (actors are killed by close, with SIGKILL)."""
        runs = [r for r, (what, _) in self._refs.items() if what == "run"]
        if not runs:
            return []
        ready, _ = self.ray.wait(runs, num_returns=len(runs), timeout=0)
        events = []
        for ref in ready:
            _, slot = self._refs.pop(ref)
            try:
                value = self.ray.get(ref, timeout=0)
            except Exception:
                continue
            self._busy.pop(slot, None)
            events.append(Event(EventKind.DONE, slot, job=value.job, result=value))
        return events

    def close(self, *, kill: bool = False) -> None:
        if not kill:
            closing = [a.close.remote() for a in self._actors.values()]
            with contextlib.suppress(Exception):
                self.ray.wait(closing, num_returns=len(closing), timeout=10)
        for a in self._actors.values():
            with contextlib.suppress(Exception):
                self.ray.kill(a)
        self._actors.clear()
        self._refs.clear()
