"""What environment occlusion costs (BENCHMARKS.md, "Environment occlusion: what it costs"):
lab, pbr without occlusion and pbr with it, frames interleaved on one Renderer (a load
change on the shared machine hits all three alike), medians after a warm-up of the GPU
(timestamp) and the process's CPU milliseconds per frame, and the medians of the per-frame
ratios with occlusion over without.

    LP_NUM_THREADS=1 python -m tools.figures.occlusion_cost [--size 1920x1080] [--repeat 9]
        [--material bricks] [--environment studio]

bricks, mode 3, pom 8..32 (the spec's sample counts), the default camera, as the bench's
`--costs` pbr target. On lavapipe the CPU time is the figure to trust on a shared machine:
the GPU timestamps count the time the worker thread waited for a core. `interleave` is the
loop tools/figures/sharp_cost.py shares."""

from __future__ import annotations

import argparse
import resource
import statistics
from typing import Any


def _cpu_ms() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return (r.ru_utime + r.ru_stime) * 1000.0


Times = dict[str, list[float]]


def interleave(
    renderer: Any, scenes: dict[str, Any], material: Any, warmup: int, repeat: int
) -> tuple[Times, Times]:
    """(CPU ms, GPU ms) per frame of each scene, rounds of one frame of every scene in turn
    on one Renderer, the first `warmup` rounds left out."""
    gpu: Times = {k: [] for k in scenes}
    cpu: Times = {k: [] for k in scenes}
    for i in range(warmup + repeat):
        for k, s in scenes.items():
            c0 = _cpu_ms()
            renderer.render(s, material)
            if i >= warmup:
                cpu[k].append(_cpu_ms() - c0)
                gpu[k].append(renderer.last_timing.gpu_ms or float("nan"))
    return cpu, gpu


def per_frame(t: Times, a: str, b: str) -> float:
    """The median of the per-frame ratios a / b (frames of one round side by side)."""
    return statistics.median(x / y for x, y in zip(t[a], t[b], strict=True))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", default="1920x1080")
    p.add_argument("--repeat", type=int, default=9)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--material", default="bricks")
    p.add_argument("--environment", default="studio")
    a = p.parse_args()

    from vkparallax.render import Renderer
    from vkparallax.scene import resolve
    from vkparallax.textures import load_material

    w, h = (int(v) for v in a.size.split("x"))
    m = load_material(a.material)
    base = {"width": w, "height": h, "mode": 3, "method": "pom"}
    pbr = base | {"shading": "pbr", "environment": a.environment}
    scenes = {
        "lab": resolve(base, m),
        "off": resolve(pbr | {"environment_occlusion": "off"}, m),
        "on": resolve(pbr, m),
    }
    with Renderer() as r:
        print(f"device {r.device_name}, {a.material}, mode 3, pom 8..32, {w}x{h}, {a.environment}")
        cpu, gpu = interleave(r, scenes, m, a.warmup, a.repeat)
    for name, t in (("CPU", cpu), ("GPU", gpu)):
        med = {k: statistics.median(v) for k, v in t.items()}
        print(
            f"{name}: lab {med['lab']:.1f} ms, pbr without occlusion {med['off']:.1f} ms "
            f"({med['off'] / med['lab']:.2f}x lab), pbr with it {med['on']:.1f} ms "
            f"({med['on'] / med['lab']:.2f}x lab); with / without, per frame: "
            f"{per_frame(t, 'on', 'off'):.3f}"
        )


if __name__ == "__main__":
    main()
