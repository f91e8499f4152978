"""What environment occlusion costs (BENCHMARKS.md, "Environment occlusion: what it costs"):
lab, pbr without occlusion and pbr with it, frames interleaved on one Renderer (a load
change on the shared machine hits all three alike), medians after a warm-up of the GPU
(timestamp) and the process's CPU milliseconds per frame, and the medians of the per-frame
ratios with occlusion over without.

    LP_NUM_THREADS=1 python -m tools.figures.occlusion_cost [--size 1920x1080] [--repeat 9]
        [--material bricks] [--environment studio]

bricks, mode 3, pom 8..32 (the spec's sample counts), the default camera, as the bench's
`--costs` pbr target. On lavapipe the CPU time is the figure to trust on a shared machine:
the GPU timestamps count the time the worker thread waited for a core. The loop is
vkparallax.bench.harness's, as tools/figures/sharp_cost.py's."""

from __future__ import annotations

import argparse
import math

from vkparallax.bench.harness import frame_case, interleaved
from vkparallax.bench.system import machine_line
from vkparallax.render import Renderer
from vkparallax.scene import resolve
from vkparallax.textures import load_material


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", default="1920x1080")
    p.add_argument("--repeat", type=int, default=9)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--material", default="bricks")
    p.add_argument("--environment", default="studio")
    a = p.parse_args()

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
        print(machine_line(r.device_name))
        cases = {k: frame_case(r, s, m) for k, s in scenes.items()}
        rounds = interleaved(cases, a.warmup, a.repeat)
    for name, metric in (("CPU", "cpu"), ("GPU", "gpu")):
        med = {k: rounds.median(k, metric) or math.nan for k in scenes}
        print(
            f"{name}: lab {med['lab']:.1f} ms, pbr without occlusion {med['off']:.1f} ms "
            f"({med['off'] / med['lab']:.2f}x lab), pbr with it {med['on']:.1f} ms "
            f"({med['on'] / med['lab']:.2f}x lab); with / without, per frame: "
            f"{rounds.ratio('on', 'off', metric) or math.nan:.3f}"
        )


if __name__ == "__main__":
    main()
