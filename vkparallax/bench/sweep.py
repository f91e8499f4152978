"""Running a benchmark: open the backends, measure every point with a progress bar, then
the targets; Ctrl-C stops the sweep and keeps what was measured. The result is one
`BenchRun` that the report and the files are made from."""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field

from .. import signals
from ..extras import hint
from ..render import Renderer
from ..scene import Scene, resolve
from ..textures import Material
from . import system
from .config import VIEWS, Point, SweepConfig, expand
from .measure import Bench, PointResult, groups
from .suite import measure_targets
from .targets import Target


@dataclass
class BenchRun:
    """Everything one `vkparallax bench` measured and where."""

    cfg: SweepConfig
    given: dict
    base: Scene  # the scene of the first material (the JSON's base_scene)
    points: list[Point]
    results: list[PointResult] = field(default_factory=list)
    targets: list[Target] = field(default_factory=list)
    machine: dict = field(default_factory=dict)
    device: dict = field(default_factory=dict)
    peer: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    interrupted: bool = False
    exit_code: int = 0  # 130/143/129 when a signal stopped the sweep (signals.exit_code)
    command: str = ""

    def document(self) -> dict:
        """The JSON document (see docs/bench.md for the fields)."""
        from .files import SCHEMA

        base = dict(vars(self.base))
        return {
            "schema": SCHEMA,
            "command": self.command,
            "interrupted": self.interrupted,
            "points_measured": len(self.results),
            "points_planned": len(self.points),
            "machine": self.machine,
            "device": self.device,
            "peer": self.peer,
            "parameters": {
                "sweep": self.cfg.as_dict(),
                "given": self.given,
                "base_scene": base,
                "views": {v: {**_camera(self.base), **VIEWS[v]} for v in self.cfg.views},
            },
            "warnings": self.warnings,
            "points": [r.as_dict() for r in self.results],
            "targets": [t.as_dict() for t in self.targets],
        }


def _camera(s: Scene) -> dict:
    return {"eye": s.eye, "target": s.target, "fov": s.fov}


def run(
    cfg: SweepConfig,
    given: dict,
    materials: dict[str, Material],
    *,
    target_material: Material,
    target_size: tuple[int, int],
    validate: bool,
    on_row: Callable[[PointResult, list[PointResult]], None] = lambda r, rs: None,
    progress: bool | None = None,
    command: str = "",
) -> BenchRun:
    """Measure the sweep (and the targets) on cfg.device. Never raises KeyboardInterrupt:
    an interrupted run comes back with `interrupted` set and the points measured so far."""
    from tqdm import tqdm

    from .peer_gl import open_peer

    base = resolve(given, next(iter(materials.values())))
    run = BenchRun(cfg, given, base, expand(cfg), machine=system.environment(), command=command)
    renderer = Renderer(cfg.device, validate=validate)
    peer = None
    try:
        run.device = system.vulkan_device(renderer)
        if validate:
            run.warnings.append(
                "validation layer on: timings include its checks and are not representative"
            )
        if cfg.peer:
            peer, reason = open_peer()
            run.peer = {"status": "ok" if peer else reason}
            if reason == "not installed":
                run.warnings.append(hint("moderngl", "the GL peer"))
            if peer is not None:
                run.peer.update(
                    renderer=peer.renderer,
                    gl_version=peer.version,
                    moderngl=peer.module_version,
                    timer_reliable=peer.timer_reliable,
                )
                if not peer.timer_reliable:
                    run.warnings.append(
                        f"GL peer on {peer.renderer}: timer queries do not cover the "
                        "rasterisation, so the peer has wall times only"
                    )
        else:
            reason = "off"
            run.peer = {"status": "off"}
        bench = Bench(cfg, given, materials, renderer, peer, reason)
        per_point = cfg.warmup + cfg.repeat + 1
        total = len(run.points) * per_point + (1 if cfg.targets else 0)
        bar = tqdm(
            total=total,
            unit="frame",
            file=sys.stderr,
            disable=(not progress) if progress is not None else None,
            leave=False,
            dynamic_ncols=True,
        )
        try:
            with bar:
                for group in groups(run.points):
                    p = group[0]
                    bar.set_description(f"{p.size} {p.material} {p.view}", refresh=False)
                    n = len(run.results)
                    try:
                        bench.measure_group(group, run.results, bar.update)
                    finally:
                        for r in run.results[n:]:
                            on_row(r, run.results)

                if cfg.targets:
                    run.targets = measure_targets(
                        bench, target_material, target_size, run.results, bar.set_description
                    )
                    bar.update()
        except KeyboardInterrupt as e:
            run.interrupted = True
            run.exit_code = signals.exit_code(e)
    finally:
        if peer is not None:
            peer.close()
        renderer.close()
    return run
