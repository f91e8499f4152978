"""Speed of the closed shapes against the quad (a benchmark, not a test): per surface pixel,
a shape's frame against the quad's, measured side by side in one run (medians of the
dispatch's GPU time after a warm-up, frames interleaved), and each method's error against
the exact march against its time, per shape (the frontier: cone should be the fastest way
to the exact hit).

    python tools/shapes_speed.py [--size 1920x1080] [--repeat 5] [--methods ...] [--steady]
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

from vkparallax.render import Renderer
from vkparallax.scene import Scene, resolve
from vkparallax.shapes import SHAPES
from vkparallax.textures import load_material

STEADY = False
"""--steady: time the second of two frames of a scene in a row (the view unchanged: the
quad's and the shapes' background fill and dispatch lists are kept, docs/performance.md §6);
else every frame follows another scene's on the same target and makes them again."""


def _ms(r: Renderer, scene: Scene, m: object, repeat: int) -> list[float]:
    """GPU ms of whole frames (fill, dispatches; the wall time without timestamps)."""
    out = []
    for _ in range(repeat):
        if STEADY:
            r.render(scene, m)  # type: ignore[arg-type]
        r.render(scene, m)  # type: ignore[arg-type]
        t = r.last_timing
        out.append(t.gpu_ms if t.gpu_ms is not None else t.wall_ms)  # type: ignore[union-attr]
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--material", default="bricks")
    ap.add_argument("--shapes", default=",".join(SHAPES[1:]))
    ap.add_argument("--methods", default="")
    ap.add_argument("--steady", action="store_true", help="time a scene's second frame in a row")
    args = ap.parse_args()
    global STEADY
    STEADY = args.steady
    w, h = (int(v) for v in args.size.split("x"))
    m = load_material(args.material)
    shapes = ["quad", *args.shapes.split(",")]
    with Renderer() as r:
        pom = {"width": w, "height": h, "method": "pom", "min_samples": 8, "max_samples": 32}
        scenes = {s: resolve({"shape": s, **pom}, m) for s in shapes}
        pixels = {s: int(r.render_hits(sc, m).mask.sum()) for s, sc in scenes.items()}
        for sc in scenes.values():  # warm-up (the JIT compiles at the first dispatch)
            r.render(sc, m)
        times: dict[str, list[float]] = {s: [] for s in shapes}
        for _ in range(args.repeat):  # interleaved: the machine's load hits all alike
            for s, sc in scenes.items():
                times[s] += _ms(r, sc, m, 1)
        quad = statistics.median(times["quad"]) / pixels["quad"]
        how = "steady: a scene's second frame in a row" if STEADY else "after another scene's"
        print(f"{w}x{h} {args.material} pom 8..32, frame GPU ms (median of {args.repeat}; {how})")
        print(f"{'shape':9} {'surface px':>10} {'ms':>8} {'ns/px':>7} {'x quad':>7}")
        for s in shapes:
            med = statistics.median(times[s])
            per = med / pixels[s]
            print(f"{s:9} {pixels[s]:10d} {med:8.1f} {1e6 * per:7.1f} {per / quad:7.2f}")
        if not args.methods:
            return
        print("\nerror vs time per shape (error: mean |depth - exact's| in units of R, on pixels")
        print("both hit; miss: pixels hit by one of the two only)")
        methods = args.methods.split(",")
        for s in shapes[1:]:
            base = scenes[s]
            ex = r.render_hits(base.replace(method="exact"), m)
            runs = {meth: base.replace(method=meth) for meth in methods}
            for sc in runs.values():
                r.render(sc, m)  # warm-up
            ms: dict[str, list[float]] = {meth: [] for meth in methods}
            for _ in range(args.repeat):  # interleaved, as the shapes above
                for meth, sc in runs.items():
                    ms[meth] += _ms(r, sc, m, 1)
            row = []
            for meth, sc in runs.items():
                hits = r.render_hits(sc, m)
                both = hits.mask & ex.mask
                err = float(np.mean(np.abs(hits.depth[both] - ex.depth[both])))
                miss = int((hits.mask != ex.mask).sum())
                t = statistics.median(ms[meth])
                row.append(f"{meth} {t:.1f}ms err {err:.2e} miss {miss}")
            print(f"  {s}: " + "; ".join(row))


if __name__ == "__main__":
    main()
