"""One frame on many lavapipe threads: a 1080p pom frame's wall time, its whole
command buffer (background fill, list making, dispatch) and the march dispatch alone, by
LP_NUM_THREADS, and each one's speed-up over one thread. What does not shrink with threads
is where the frame stops scaling: the host's share is wall - command buffer.

    VK_DRIVER_FILES=.../lvp_icd.x86_64.json python -m tools.figures.thread_scaling \
        --threads 1,2,4,8,16

llvmpipe reads LP_NUM_THREADS when a device is made: one Renderer per count, frames of all
counts interleaved in rounds (a load change hits every count alike); medians.
"""

from __future__ import annotations

import argparse
import os

from vkparallax.bench.harness import Case, Metrics, interleaved
from vkparallax.bench.system import machine_line
from vkparallax.render import Renderer
from vkparallax.scene import resolve
from vkparallax.textures import load_material


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", default="1,2,4,8,16")
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--rounds", type=int, default=9)
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.lower().split("x"))
    counts = [int(t) for t in args.threads.split(",")]
    m = load_material("bricks")
    scene = resolve({"width": w, "height": h, "mode": 3, "method": "pom"}, m)
    rs: dict[int, Renderer] = {}
    for t in counts:
        os.environ["LP_NUM_THREADS"] = str(t)
        rs[t] = Renderer("cpu")
        for _ in range(2):  # warm-up: each Renderer's JIT
            rs[t].render_view(scene, m)

    def frame(r: Renderer) -> Case:
        def run() -> Metrics:
            r.render_view(scene, m)
            tm = r.last_timing
            return {"wall": tm.wall_ms, "gpu": tm.gpu_ms, "dispatch": tm.dispatch_ms}

        return run

    rounds = interleaved({t: frame(r) for t, r in rs.items()}, 0, args.rounds)
    nan = float("nan")
    med = {t: {k: rounds.median(t, k) or nan for k in ("wall", "gpu", "dispatch")} for t in rs}
    base = med[counts[0]]
    print(f"{w}x{h} pom 8..32 on {rs[counts[0]].device_name}, {os.cpu_count()} CPUs")
    print(machine_line(rs[counts[0]].device_name))
    print(f"{'threads':>7} {'wall ms':>8} {'cmd buf':>8} {'dispatch':>8} {'host':>6}  speed-up")
    for t in counts:
        x = med[t]
        print(
            f"{t:7d} {x['wall']:8.2f} {x['gpu']:8.2f} {x['dispatch']:8.2f} "
            f"{x['wall'] - x['gpu']:6.2f}  wall {base['wall'] / x['wall']:5.2f}x, "
            f"dispatch {base['dispatch'] / x['dispatch']:5.2f}x"
        )
    for r in rs.values():
        r.close()


if __name__ == "__main__":
    main()
