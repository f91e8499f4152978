"""What pbr shading costs against lab, measured interleaved: for each pom step, lab and pbr
frames of one scene alternate on one Renderer (a load change on the shared machine hits both
alike), and the figure is the median of the per-pair GPU-time ratios (docs/pbr.md, "Cost").

    python tools/pbr_cost.py [--size 1920x1080] [--steps 8,16,32] [--repeat 9]
        [--environment studio] [--material bricks]

Prints one line per step (median lab and pbr GPU ms, the pair ratio's median, min and max)
and the process's CPU time beside its wall time."""

from __future__ import annotations

import argparse
import resource
import statistics
import time


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", default="1920x1080")
    p.add_argument("--steps", default="8,16,32")
    p.add_argument("--repeat", type=int, default=9)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--environment", default="studio")
    p.add_argument("--material", default="bricks")
    a = p.parse_args()

    from vkparallax.render import Renderer
    from vkparallax.scene import resolve
    from vkparallax.textures import load_material

    w, h = (int(v) for v in a.size.split("x"))
    m = load_material(a.material)
    t0 = time.perf_counter()
    with Renderer() as r:
        print(f"device {r.device_name}, {a.material}, mode 3, pom, {w}x{h}")
        for steps in (int(v) for v in a.steps.split(",")):
            base = {"width": w, "height": h, "mode": 3, "method": "pom", "step_size": 1 / steps}
            lab = resolve(base, m)
            pbr = resolve(base | {"shading": "pbr", "environment": a.environment}, m)
            for _ in range(a.warmup):
                r.render(lab, m)
                r.render(pbr, m)
            tl, tp = [], []
            for _ in range(a.repeat):
                r.render(lab, m)
                tl.append(r.last_timing.gpu_ms)
                r.render(pbr, m)
                tp.append(r.last_timing.gpu_ms)
            ratios = [b / x for x, b in zip(tl, tp, strict=True)]
            print(
                f"pom 1/{steps}: lab {statistics.median(tl):.1f} ms, pbr "
                f"{statistics.median(tp):.1f} ms, pbr / lab {statistics.median(ratios):.2f} "
                f"(pairs {min(ratios):.2f}..{max(ratios):.2f})",
                flush=True,
            )
    ru = resource.getrusage(resource.RUSAGE_SELF)
    print(f"wall {time.perf_counter() - t0:.1f} s, CPU {ru.ru_utime + ru.ru_stime:.1f} s")


if __name__ == "__main__":
    main()
