"""What --passes costs (a benchmark, not a test): medians of the GPU time (timestamps) of
whole frames after a warm-up, interleaved in one run: `render()` (no passes: the variant
every other command renders), `render_hits()` (the aux buffer, as --depth-out) and
`render_hits(passes=True)`, for the quad (lab, pbr with an environment) and the sphere (pbr).

    python -m tools.figures.passes_cost [--size 1280x720] [--repeat 12]
        [--baseline SRC --rounds 3]

--baseline SRC also times `render()` and `render_hits()` of another source tree (e.g. a
`git archive` of the commit before --passes, unpacked into SRC), in its own process, round
by round with this tree's, so "frames without passes cost nothing extra" is a measurement.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

KINDS = ("plain", "hits", "passes")


HARNESS = Path(__file__).resolve().parents[2] / "vkparallax" / "bench" / "harness.py"


def harness() -> ModuleType:
    """This checkout's vkparallax.bench.harness, loaded from its file, so that a child timing
    another tree's vkparallax (--baseline, which may predate the harness) runs the same loop."""
    spec = importlib.util.spec_from_file_location("vkparallax.bench.harness", HARNESS)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def measure(size: str, repeat: int, passes: bool) -> dict[str, dict[str, float]]:
    """{scene: {kind: median GPU ms}} of this process's vkparallax."""
    from vkparallax.render import Renderer
    from vkparallax.scene import Scene
    from vkparallax.textures import load_material

    interleaved = harness().interleaved
    w, h = (int(v) for v in size.split("x"))
    m = load_material("bricks")
    pbr = dict(shading="pbr", environment="studio")
    scenes = {
        "quad lab": Scene(width=w, height=h),
        "quad pbr": Scene(width=w, height=h, **pbr),
        "sphere pbr": Scene(width=w, height=h, shape="sphere", **pbr),
    }
    out: dict[str, dict[str, float]] = {}
    with Renderer() as r:
        for name, s in scenes.items():
            calls = {
                "plain": lambda s=s: r.render(s, m),
                "hits": lambda s=s: r.render_hits(s, m),
            }
            if passes:
                calls["passes"] = lambda s=s: r.render_hits(s, m, passes=True)

            def timed(f: Callable[[], object]) -> Callable[[], dict]:
                def run() -> dict:
                    f()
                    return {"gpu": r.last_timing.gpu_ms}

                return run

            # two warm-up rounds (the pipelines' JIT, the targets), then `repeat` interleaved
            rounds = interleaved({k: timed(f) for k, f in calls.items()}, 2, repeat)
            out[name] = {k: rounds.must(k, "gpu") for k in calls}
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--repeat", type=int, default=12)
    ap.add_argument("--baseline", default=None, help="another source tree to time alongside")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        for scene, row in measure(a.size, a.repeat, passes=False).items():
            print(scene, *(f"{k}={v:.2f}" for k, v in row.items()), sep="\t", flush=True)
        return
    if a.baseline is None:
        rounds = [("this tree", measure(a.size, a.repeat, passes=True))]
    else:
        rounds = []

        def baseline() -> None:
            env = dict(os.environ, PYTHONPATH=a.baseline)
            argv = [sys.executable, __file__, "--child", "--size", a.size]
            argv += ["--repeat", str(a.repeat)]
            text = subprocess.run(
                argv, env=env, cwd=a.baseline, check=True, capture_output=True, text=True
            ).stdout
            base = {}
            for line in text.splitlines():
                scene, *cells = line.split("\t")
                base[scene] = {c.split("=")[0]: float(c.split("=")[1]) for c in cells}
            rounds.append(("baseline", base))

        def this_tree() -> None:
            rounds.append(("this tree", measure(a.size, a.repeat, passes=True)))

        # rounds of the two trees in turn, each round's figures printed
        harness().interleaved({"baseline": baseline, "this tree": this_tree}, 0, a.rounds)
    print(f"{a.size}, bricks, medians of {a.repeat} frames' GPU ms (timestamps)")
    print(f"{'tree':10s} {'scene':11s} " + " ".join(f"{k:>7s}" for k in KINDS))
    for tree, res in rounds:
        for scene, row in res.items():
            cells = " ".join(f"{row[k]:7.1f}" if k in row else f"{'-':>7s}" for k in KINDS)
            print(f"{tree:10s} {scene:11s} {cells}")


if __name__ == "__main__":
    main()
