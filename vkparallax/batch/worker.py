"""The one worker every executor runs (a local process or a Ray actor): one Vulkan context
for its life, materials loaded and uploaded once and reused across its jobs, and each job
rendered exactly as `vkparallax render` renders it -- `scene.resolve(given, material)`,
`backends.render_scenes`, `output.grid`, `imageio.write.image_writer` -- then encoded here.

Encoding in the worker (not shipping pixels back) keeps the parent out of the hot path (a
1080p PNG costs about as much CPU as its render) and makes every executor's files the same
bytes: the same code, the same Pillow, whatever carried the job. The file is written into the
output folder atomically (`output.Outputs`), or, with shipped inputs (no shared file system),
encoded into a local temp file and its bytes returned for the parent to write."""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
import time
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, TypeAlias

from .. import signals, status
from ..errors import ValidationError, VkParallaxError, VulkanError, one_line
from ..flags import material_of
from ..hits import Hits
from ..output import (
    Outputs,
    frame_writer,
    grid,
    row,
)
from ..passes import exr_channels, pass_paths, png_writer
from ..scene import FILE_FIELDS, height_scale_of, names_file, resolve
from .items import ChunkItem, Item, MaterialSpec, Outcome, Result, Shipped, WorkerInfo, WorkItem
from .lifeline import Orphaned

if TYPE_CHECKING:
    from ..animate.images import FolderSink
    from ..scene import Scene
    from ..textures.material import Material

MAX_MATERIALS = 8
"""Materials a worker keeps loaded (the Renderer keeps as many uploaded)."""
DEVICE_LOST = ("VkErrorDeviceLost",)


class _Pending(Protocol):
    """A job's files written but not in place yet: its Outputs, or a chunk's _ChunkFrames."""

    def commit(self) -> None: ...

    def abort(self) -> None: ...


_Rendered: TypeAlias = "tuple[float | None, float | None, dict[str, bytes] | None, _Pending | None]"
"""(gpu ms, wall ms, the shipped outputs' bytes or None, what is written but not committed)."""


class Worker:
    """Renders WorkItems on one device. `fetch` turns a shipped file's handle into bytes
    (identity for bytes; `ray.get` for object refs)."""

    def __init__(
        self,
        device: str = "auto",
        *,
        validate: bool | None = None,
        fetch: Callable[[Shipped], bytes] | None = None,
        alive: Callable[[], bool] | None = None,
    ) -> None:
        from ..render import Renderer

        self.renderer = Renderer(device, validate=validate)
        self._fetch = fetch or _held
        self._alive = alive  # the batch is still there (a local worker's lifeline)
        self._materials: OrderedDict[MaterialSpec, Material] = OrderedDict()
        self._store: Path | None = None  # shipped inputs, mirrored under their absolute paths
        self._tmp: Path | None = None

    def info(self) -> WorkerInfo:
        import socket

        return WorkerInfo(
            pid=os.getpid(),
            host=socket.gethostname(),
            device=self.renderer.device_name,
            threads=os.environ.get("LP_NUM_THREADS"),
            validate=bool(self.renderer.ctx.validate),
        )

    def close(self) -> None:
        self.renderer.close()
        for d in (self._store, self._tmp):
            if d is not None:
                shutil.rmtree(d, ignore_errors=True)

    # -- one job ---------------------------------------------------------------------------
    def run(self, item: Item, deliver: Callable[[Result], None] | None = None) -> Result:
        """Render one WorkItem; never raises for a job's own failure (KeyboardInterrupt and
        SIGTERM's Stopped do propagate: the temp files are removed on the way out).

        The outputs are committed only when the job is ok (validation clean too), and the
        commit and `deliver(result)` happen with stop signals held: a worker stopped there
        has both renamed its files and told its parent, or neither. With `alive` given and
        saying the batch is gone, nothing is committed and Orphaned is raised."""
        t0 = time.perf_counter()
        res = Result(job=item.job, status=Outcome.OK)
        status.take_warnings()  # (what an earlier job said was sent with it)
        out: _Pending | None = None
        try:
            try:
                self._receive(item.files)
                if isinstance(item, ChunkItem):
                    res.gpu_ms, res.wall_ms, res.files, out = self._render_chunk(item)
                else:
                    res.gpu_ms, res.wall_ms, res.files, out = self._render(item)
            except VulkanError as e:
                res.status = Outcome.LOST if e.result in DEVICE_LOST else Outcome.FAILED
                res.error = one_line(e)
                res.validation_errors += isinstance(e, ValidationError)
            except VkParallaxError as e:
                res.status, res.error = Outcome.FAILED, one_line(e)
            except (Exception, MemoryError) as e:
                res.status, res.error = Outcome.FAILED, one_line(e)
            res.validation_errors += self._validation_errors()
            if res.validation_errors and res.status == Outcome.OK:
                res.status = Outcome.FAILED
                res.error = f"validation layer: {res.validation_errors} error(s) in this job"
                res.files = None
            with signals.held():
                if out is not None and self._alive is not None and not self._alive():
                    out.abort()  # the batch is gone: publish nothing (lifeline)
                    out = None
                    raise Orphaned("the batch that started this worker is gone")
                if out is not None:
                    if res.status == Outcome.OK:
                        try:
                            out.commit()
                        except VkParallaxError as e:
                            res.status, res.error = Outcome.FAILED, one_line(e)
                    out.abort()  # nothing left to remove after a commit
                    out = None
                res.job_ms = (time.perf_counter() - t0) * 1e3
                res.warnings = status.take_warnings()
                if deliver is not None:
                    deliver(res)
        finally:
            if out is not None:
                out.abort()
        return res

    def _validation_errors(self) -> int:
        msgs = self.renderer.ctx.messages
        n = sum(1 for s, _ in msgs if s == "error")
        msgs.clear()
        return n

    def _render(self, item: WorkItem) -> _Rendered:
        """(gpu ms, wall ms, shipped bytes or None, Outputs written but not committed)."""
        from ..backends import image_of, render_scenes
        from ..imageio.encode import Encoding
        from ..imageio.write import depth_writer, image_writer, needs_radiance

        material = self._material(item.material, item.ship)
        if item.ship and self._store is not None:  # a shipped environment: its local copy
            item = dataclasses.replace(item, given=self._moved(item.given))
        scenes = job_scenes(item, material)
        scene = scenes[0]
        paths = [Path(p) for p in item.outputs]
        radiance = needs_radiance(paths[0], item.bit_depth)
        results, wall = [], 0.0
        gpu: float | None = 0.0
        for s in scenes:
            results += render_scenes(
                [s],
                material,
                backend=item.backend,
                hits=item.depth,
                renderer=self.renderer,
                radiance=radiance,
                passes=bool(item.passes),
            )
            t = self.renderer.last_timing if item.backend == "vulkan" else None
            if gpu is not None and t is not None and t.gpu_ms is not None:
                gpu += t.gpu_ms
            else:
                gpu = None
            wall += t.wall_ms if t is not None else 0.0
        writers: list[Callable[[Path], None]]
        first = results[0]
        enc = Encoding(item.png_level, item.quality)
        if item.preview:  # `vkparallax preview`'s labelled row
            from ..preview import labels, pass_rows

            name = getattr(material, "name", None) or Path(str(item.material.material)).stem
            thumb = row([image_of(r) for r in results], labels(name))
            writers = [image_writer(thumb, paths[0], enc)]
            if item.passes:  # (a row per pass beside it, as `vkparallax preview --passes`)
                tiles = [r.passes for r in results if isinstance(r, Hits) and r.passes]
                rows = pass_rows(scenes, tiles, item.passes, name, material)
                beside = zip(item.passes, paths[1:], strict=True)  # (no --depth-out: refused)
                writers += [image_writer(rows[n], p, enc) for n, p in beside]
        elif item.grid:
            cells = grid(dict(enumerate(image_of(r) for r in results)))
            writers = [image_writer(cells, paths[0], enc)]
        else:  # by extension: .exr the linear radiance, 16-bit PNG, else 8 bits
            bits, exr = item.bit_depth, item.exr_type
            layers = None
            if item.passes:
                assert isinstance(first, Hits)  # render_scenes(passes=True) gives Hits
                layers = exr_channels(first.passes, item.passes)
            writers = [
                frame_writer(
                    first,
                    scene,
                    paths[0],
                    bit_depth=bits,
                    exr_type=exr,
                    encoding=enc,
                    layers=layers,
                )
            ]
        hs = height_scale_of(scene, material)
        if item.depth:
            assert isinstance(first, Hits)  # render_scenes(hits=True) gives Hits
            writers.append(depth_writer(first.depth, hs, paths[1]))
        pbr = scene.shading_model.physical
        own = () if item.preview else item.passes  # (a preview's rows are written above)
        for name in pass_paths(paths[0], own):  # (the PNGs beside, in outputs' order)
            assert isinstance(first, Hits) and first.passes is not None  # (passes=True)
            writers.append(
                png_writer(
                    name,
                    first.passes,
                    pbr=pbr,
                    height_scale=hs,
                    bit_depth=item.bit_depth,
                    encoding=enc,
                )
            )
        timing = (gpu if item.backend == "vulkan" else None, wall or None)
        if item.ship:
            return (*timing, self._encode(paths, writers), None)
        out = Outputs()
        try:
            for p in paths:
                out.add(p, "output")
            for p, w in zip(paths, writers, strict=True):
                out.write(p, w)
        except BaseException:
            out.abort()
            raise
        return (*timing, None, out)

    def _render_chunk(self, item: ChunkItem) -> _Rendered:
        """A clip's frames, rendered and written as `vkparallax animate` renders and writes a
        frames folder (`animate.animate`: frames in flight, captions, each file atomic) --
        the clip's PNGs, or for a video raw .npy frames for the parent's join -- into the
        clip's folder, or with shipped inputs into a local one, their bytes sent back. A
        stop signal keeps the frames done and propagates."""
        from ..animate import animate
        from ..animate.images import FolderSink

        material = self._material(item.material, item.ship)
        part = item.part
        if item.ship and self._store is not None:
            scenes = tuple(
                s.replace(**self._moved({"environment": s.environment})) for s in part.scenes
            )
            part = dataclasses.replace(part, scenes=scenes)
        folder = Path(item.folder)
        if item.ship:
            if self._tmp is None:
                self._tmp = Path(tempfile.mkdtemp(prefix="vkparallax-batch-out-"))
            folder = Path(tempfile.mkdtemp(prefix="chunk-", dir=self._tmp))
        sink = FolderSink(folder, part.size, len(part), suffix=item.suffix)
        out = _ChunkFrames(sink)
        try:
            result = animate(
                part,
                material,
                folder,
                planned=(sink, list(item.frames)),
                renderer=self.renderer,
                backend=item.backend,
                workers=_threads(),
            )
            if result.stopped is not None:
                raise result.stopped
            if result.frames != len(item.frames):
                raise VkParallaxError(f"{result.frames} of {len(item.frames)} frames written")
            files = None
            if item.ship:
                files = {str(Path(item.folder) / p.name): p.read_bytes() for p in sink.written}
                out.abort()  # the local copies: the parent writes the frames
                shutil.rmtree(folder, ignore_errors=True)
        except BaseException as e:
            if item.ship:
                shutil.rmtree(folder, ignore_errors=True)
            elif not isinstance(e, KeyboardInterrupt):
                out.abort()
            raise
        return result.gpu_ms, result.frame_ms, files, out

    def _encode(self, paths: list[Path], writers: list[Callable[[Path], None]]) -> dict[str, bytes]:
        """Outputs as bytes, through the same writers (so the same bytes as on disk)."""
        if self._tmp is None:
            self._tmp = Path(tempfile.mkdtemp(prefix="vkparallax-batch-out-"))
        out = {}
        for p, w in zip(paths, writers, strict=True):
            tmp = self._tmp / f"out{p.suffix}"
            w(tmp)
            out[str(p)] = tmp.read_bytes()
            tmp.unlink()
        return out

    # -- inputs and materials --------------------------------------------------------------
    def _local(self, path: str) -> Path:
        assert self._store is not None
        return self._store / Path(path).relative_to(Path(path).anchor)

    def _moved(self, values: dict[str, object]) -> dict[str, object]:
        """Scene values with each file (an environment) replaced by its shipped copy."""

        out = dict(values)
        for k in FILE_FIELDS:
            v = out.get(k)
            if names_file(k, v) and Path(str(v)).is_absolute() and self._local(str(v)).exists():
                out[k] = str(self._local(str(v)))
        return out

    def _receive(self, files: dict[str, Shipped]) -> None:
        """Write shipped input files under the store, mirroring their absolute paths, so a
        manifest's relative paths still find their textures."""
        if not files:
            return
        if self._store is None:
            self._store = Path(tempfile.mkdtemp(prefix="vkparallax-batch-in-"))
        for path, handle in files.items():
            local = self._local(path)
            if not local.exists():
                local.parent.mkdir(parents=True, exist_ok=True)
                local.write_bytes(self._fetch(handle))

    def _material(self, spec: MaterialSpec, shipped: bool) -> Material:
        key = spec
        m = self._materials.get(key)
        if m is not None:
            self._materials.move_to_end(key)
            return m
        local = None
        if shipped and self._store is not None:

            def local(path: str) -> str | None:
                p = self._local(path)
                return str(p) if p.exists() else None

        m = job_material(spec, local)
        self._materials[key] = m
        while len(self._materials) > MAX_MATERIALS:
            self._materials.popitem(last=False)
        return m


class _ChunkFrames:
    """A chunk's frames as the Outputs of a job: already in place (each frame is atomic);
    `abort` before `commit` removes them (the chunk failed, e.g. a validation error)."""

    def __init__(self, sink: FolderSink) -> None:
        self.sink = sink
        self.committed = False

    def commit(self) -> None:
        self.committed = True

    def abort(self) -> None:
        if not self.committed:
            for p in self.sink.written:
                p.unlink(missing_ok=True)
            self.sink.written.clear()


def _held(handle: Shipped) -> bytes:
    """A shipped file's bytes as the local pool sends them (a Ray ref needs the actor's
    `ray.get`, its `fetch`)."""
    if not isinstance(handle, bytes):
        raise TypeError(f"a shipped input is {type(handle).__name__}, expected bytes")
    return handle


def _threads() -> int | None:
    """Threads preparing a chunk's frames (PNG compression): this worker's share of the
    cores (LP_NUM_THREADS, set per worker), else animate's default."""

    t = os.environ.get("LP_NUM_THREADS", "")
    return max(1, int(t)) if t.isdigit() else None


def job_material(spec: MaterialSpec, local: Callable[[str], str | None] | None = None) -> Material:
    """The Material of a job's material arguments, loaded as `render` loads it
    (flags.material_of, what flags.material_from_args calls); `local` maps a shipped
    input's path to its local copy."""

    if local is not None:

        def moved(v: str | None) -> str | None:
            return (local(v) or v) if isinstance(v, str) and Path(v).is_absolute() else v

        spec = dataclasses.replace(
            spec,
            material=moved(spec.material),
            color=moved(spec.color),
            normal=moved(spec.normal),
            height=moved(spec.height),
        )
    return material_of(**dataclasses.asdict(spec))


def job_scenes(item: WorkItem, material: Material) -> list[Scene]:
    """The scenes a job renders, merged as `render` merges them: scene.resolve(given,
    material), then the four modes for --grid, or `vkparallax preview`'s three tiles."""
    from ..preview import preview_scenes

    scene = resolve(item.given, material)
    if item.preview:
        return preview_scenes(scene)
    return [scene.replace(mode=m) for m in range(4)] if item.grid else [scene]
