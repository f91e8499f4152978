"""One frame on many lavapipe threads: a pom frame's wall time, its whole command buffer
(background fill, list making, dispatch) and the march dispatch alone, by LP_NUM_THREADS, and
each one's speed-up over one thread. What does not shrink with threads is where the frame stops
scaling: the host's share is wall - command buffer.

    VK_DRIVER_FILES=.../lvp_icd.x86_64.json python -m tools.figures.thread_scaling \
        --threads 1,2,4,8,16 [--sizes 1920x1080,3840x2160] [--modes 3,0] [--control]

llvmpipe reads LP_NUM_THREADS when a device is made: one Renderer per count, frames of all
counts, sizes and modes interleaved in rounds (a load change hits every case alike); medians.
`--control` also times the tap ceiling's dispatch (bench/ceiling.py: the same work in every
invocation, one dispatch, no lists) at each count: what the driver and the machine reach with
perfectly even work, the line the frame's speed-up is read against.
"""

from __future__ import annotations

import argparse
import os

from vkparallax.bench.ceiling import CHAIN, TapCeiling
from vkparallax.bench.harness import Case, Metrics, interleaved
from vkparallax.bench.system import machine_line
from vkparallax.render import Renderer
from vkparallax.scene import Scene, resolve
from vkparallax.textures import load_material


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", default="1,2,4,8,16")
    ap.add_argument("--sizes", "--size", default="1920x1080", help="comma list of WxH")
    ap.add_argument("--modes", default="3", help="comma list of modes (3: pom 8..32, 0: bump)")
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--control", action="store_true", help="also the tap ceiling's dispatch")
    args = ap.parse_args()
    sizes = [tuple(int(v) for v in s.lower().split("x")) for s in args.sizes.split(",")]
    modes = [int(x) for x in args.modes.split(",")]
    counts = [int(t) for t in args.threads.split(",")]
    m = load_material("bricks")
    scenes = {
        (w, h, mode): resolve({"width": w, "height": h, "mode": mode, "method": "pom"}, m)
        for w, h in sizes
        for mode in modes
    }
    rs: dict[int, Renderer] = {}
    for t in counts:
        os.environ["LP_NUM_THREADS"] = str(t)
        rs[t] = Renderer("cpu")
        for s in scenes.values():
            for _ in range(2):  # warm-up: each Renderer's JIT
                rs[t].render_view(s, m)

    def frame(r: Renderer, s: Scene) -> Case:
        def run() -> Metrics:
            r.render_view(s, m)
            tm = r.last_timing
            return {"wall": tm.wall_ms, "gpu": tm.gpu_ms, "dispatch": tm.dispatch_ms}

        return run

    cases = {(t, k): frame(r, s) for t, r in rs.items() for k, s in scenes.items()}
    rounds = interleaved(cases, 0, args.rounds)
    nan = float("nan")
    med = {c: {k: rounds.median(c, k) or nan for k in ("wall", "gpu", "dispatch")} for c in cases}
    first = counts[0]
    print(f"pom 8..32 / bump on {rs[first].device_name}, {os.cpu_count()} CPUs")
    print(machine_line(rs[first].device_name))
    print(f"{'case':>16} {'threads':>7} {'wall ms':>8} {'cmd buf':>8} {'dispatch':>8} {'host':>6}")
    for k in scenes:
        base = med[first, k]
        for t in counts:
            x = med[t, k]
            print(
                f"{k[0]:>6}x{k[1]:<4} mode {k[2]} {t:7d} {x['wall']:8.2f} {x['gpu']:8.2f} "
                f"{x['dispatch']:8.2f} {x['wall'] - x['gpu']:6.2f}  "
                f"wall {base['wall'] / x['wall']:5.2f}x, "
                f"dispatch {base['dispatch'] / x['dispatch']:5.2f}x"
            )
    if args.control:
        w, h = sizes[0]
        ms = {}
        for t in counts:  # (each count's dispatches timed together: TapCeiling interleaves)
            c = TapCeiling(rs[t], m)
            ms[t] = [c.seconds(w, h, taps, True, args.rounds) * 1e3 for taps in CHAIN]
        for t in counts:
            print(
                f"tap ceiling {w}x{h} {t:3d} threads: "
                + ", ".join(
                    f"{taps} taps {v:8.2f} ms ({ms[first][i] / v:5.2f}x)"
                    for i, (taps, v) in enumerate(zip(CHAIN, ms[t], strict=True))
                )
            )
    for r in rs.values():
        r.close()


if __name__ == "__main__":
    main()
