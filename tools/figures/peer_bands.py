"""CPU ms per frame against the OpenGL peer, with and without the LOD-band dispatches, side by
side in one run (docs/performance.md §4, BENCHMARKS.md "vs the OpenGL peer").

Per case (the six of `vkparallax bench`'s peer targets: mode 2, pom 8..32 and pom 8..128, at
the default camera and at the grazing eye 0,0.35,2.2): a warm-up, then `--repeat` rounds of one
frame each of Vulkan with bands, Vulkan without (`RenderOptions(split_bands=False)`: the magnified
dispatch and the general one, the renderer before the bands) and the GL peer, interleaved so
that a load change on a shared machine hits all three alike. Figures are medians of the CPU
time of the process per frame (getrusage: every lavapipe / llvmpipe thread), the measure that
holds still on a shared machine; GL/VK > 1 means vkparallax is faster. Each frame is copied
into a fresh array (as `render()` returns it) unless --prealloc (both sides read into a
preallocated array, as `vkparallax bench` does).

    python -m tools.figures.peer_bands                  # 1920x1080, bricks, 15 rounds
    python -m tools.figures.peer_bands --cases "m2 grazing,pom32 grazing" --repeat 31
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import numpy as np

from vkparallax import Renderer, Scene
from vkparallax.bench.harness import Case, interleaved
from vkparallax.bench.peer_gl import open_peer
from vkparallax.bench.system import machine_line
from vkparallax.reference import image_metrics
from vkparallax.render import RenderOptions
from vkparallax.textures import Material, load_material

GRAZING = (0.0, 0.35, 2.2)
CASES = {
    "m2 default": dict(mode=2),
    "m2 grazing": dict(mode=2, eye=GRAZING),
    "pom32 default": {},
    "pom32 grazing": dict(eye=GRAZING),
    "pom128 default": dict(max_samples=128),
    "pom128 grazing": dict(eye=GRAZING, max_samples=128),
}


def _side(
    f: Callable[..., np.ndarray],
    scene: Scene,
    material: Material,
    imgs: list[np.ndarray | None],
    i: int,
    out: np.ndarray | None,
) -> Case:
    """One side's frame as a case (its CPU ms taken by the harness), its image kept."""

    def run() -> None:
        imgs[i] = f(scene, material) if out is None else f(scene, material, out=out)

    return run


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--material", default="bricks")
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--prealloc", action="store_true", help="read into preallocated arrays")
    args = ap.parse_args(argv)

    names = [c.strip() for c in args.cases.split(",") if c.strip()]
    unknown = [n for n in names if n not in CASES]
    if unknown:
        print(f"unknown case {unknown[0]!r}: expected one of {', '.join(CASES)}", file=sys.stderr)
        return 2
    w, h = (int(v) for v in args.size.lower().split("x"))
    material = load_material(args.material)
    peer, why = open_peer()
    if peer is None:
        print(f"no GL peer: {why}", file=sys.stderr)
        return 1
    print(f"{w}x{h} {args.material}, CPU ms/frame, median of {args.repeat} (GL/VK > 1: faster)")
    print(machine_line())
    print(f"{'case':15} {'bands':>7} {'no bands':>9} {'GL':>7}  {'GL/VK':>6} {'before':>7}  same")
    with Renderer() as bands, Renderer(options=RenderOptions(split_bands=False)) as plain:
        bufs = [np.empty((h, w, 4), np.uint8) for _ in range(3)]

        sides = (bands.render, plain.render, peer.render)
        for name in names:
            scene = Scene(width=w, height=h, **CASES[name])
            imgs: list[np.ndarray | None] = [None, None, None]

            cases = {
                i: _side(f, scene, material, imgs, i, bufs[i] if args.prealloc else None)
                for i, f in enumerate(sides)
            }
            rounds = interleaved(cases, args.warmup, args.repeat)
            vb, vp, gl = (rounds.must(i, "cpu") for i in range(3))
            same = "yes" if np.array_equal(imgs[0], imgs[1]) else "NO"
            psnr = image_metrics(imgs[2], imgs[0]).psnr
            print(
                f"{name:15} {vb:7.1f} {vp:9.1f} {gl:7.1f}  {gl / vb:6.2f} {gl / vp:7.2f}  "
                f"{same} (vs GL {psnr:.1f} dB)",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
