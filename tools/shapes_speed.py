"""Speed of the closed shapes against the quad (a benchmark, not a test): per surface pixel,
a shape's frame against the quad's, measured side by side in one run (medians of the
dispatch's GPU time after a warm-up, frames interleaved), and each method's error against
the exact march against its time, per shape (the frontier: cone should be the fastest way
to the exact hit).

    python tools/shapes_speed.py [--size 1920x1080] [--repeat 5] [--methods ...]
        [--steady | --new-view]

Three kinds of frame: by default each follows another scene's on the same target (the view
unchanged: the target is filled with the background again, the shape keeps its dispatch
lists, the quad its own); --steady times a scene's second frame in a row (no fill, no
lists); --new-view moves the eye by 1e-4 of its distance every frame, so every frame makes
its lists again (the classification: what an orbit or a dragged view costs).
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

from vkparallax.bench.costs import moved
from vkparallax.render import Renderer
from vkparallax.scene import Scene, resolve
from vkparallax.shapes import SHAPES
from vkparallax.textures import load_material

MODE = "after"
"""after (another scene's frame), steady or new-view: see the module docstring."""
_TURN: dict[int, bool] = {}  # new-view: per scene, whether its next frame takes the moved eye


def _ms(r: Renderer, scene: Scene, m: object, repeat: int) -> list[float]:
    """GPU ms of whole frames (fill, dispatches; the wall time without timestamps)."""
    out = []
    for _ in range(repeat):
        frame = scene
        if MODE == "steady":
            r.render(scene, m)  # type: ignore[arg-type]
        elif MODE == "new-view":
            turn = _TURN[id(scene)] = not _TURN.get(id(scene), False)
            if turn:
                frame = moved(scene)
        r.render(frame, m)  # type: ignore[arg-type]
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
    kind = ap.add_mutually_exclusive_group()
    kind.add_argument("--steady", action="store_true", help="time a scene's second frame in a row")
    kind.add_argument("--new-view", action="store_true", help="a new view every frame")
    args = ap.parse_args()
    global MODE
    MODE = "steady" if args.steady else "new-view" if args.new_view else "after"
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
        how = {
            "steady": "steady: a scene's second frame in a row",
            "new-view": "a new view every frame",
            "after": "after another scene's, the same view",
        }[MODE]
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
