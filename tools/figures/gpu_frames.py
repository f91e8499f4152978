"""Frame time at large sizes, split the way a GPU user feels it: the march dispatch alone
(timestamps), the whole command buffer, and the host wall time per frame with
`Renderer.render(out=)` (one copy out of the mapped buffer into the caller's array) and with
`Renderer.render_view` (no copy: a read-only view of the mapped buffer).

The three ways are measured interleaved (render(out=), render_view, render(out=), ...) after a
warm-up, so a load change hits them alike; medians over the repeats. On a GPU the readback is
most of a 4K frame's wall time; render_view is the way to avoid it.

    python -m tools.figures.gpu_frames --device gpu --sizes 1920x1080,3840x2160 --json f.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from vkparallax import Scene
from vkparallax.bench.harness import Metrics, frame_case, interleaved
from vkparallax.bench.system import machine_line
from vkparallax.render import Renderer
from vkparallax.textures import Material, load_material

KEYS = ("out", "view", "gpu", "dispatch")


def _size(text: str) -> tuple[int, int]:
    w, h = text.lower().split("x")
    return int(w), int(h)


def measure(r: Renderer, scene: Scene, material: Material, repeat: int, warmup: int) -> dict:
    """Median ms: `render(out=)` and `render_view` wall, interleaved, and the GPU and dispatch
    times of the render_view frame."""
    out = np.empty((scene.height, scene.width, 4), np.uint8)

    def view() -> Metrics:
        r.render_view(scene, material)
        return {"gpu": r.last_timing.gpu_ms, "dispatch": r.last_timing.dispatch_ms}

    rounds = interleaved({"out": frame_case(r, scene, material, out), "view": view}, warmup, repeat)
    got = {
        "out": rounds.median("out"),
        "view": rounds.median("view"),
        "gpu": rounds.median("view", "gpu"),
        "dispatch": rounds.median("view", "dispatch"),
    }
    return {k: v for k, v in got.items() if v is not None}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="auto")
    ap.add_argument("--sizes", default="1920x1080,3840x2160")
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--material", default="bricks")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    material = load_material(a.material)
    cases = {
        "pom 8..32": {},
        "pom 8..128": {"max_samples": 128},
        "bump (mode 2)": {"mode": 2},
    }
    doc: dict = {"rows": []}
    with Renderer(device=a.device) as r:
        doc["device"] = r.device_name
        print(f"device: {r.device_name}")
        print(machine_line(r.device_name))
        heads = ("out= ms", "view ms", "gpu ms", "disp ms")
        print(f"{'case':16} {'size':>10} " + " ".join(f"{k:>8}" for k in heads))
        for size in a.sizes.split(","):
            w, h = _size(size)
            for name, changes in cases.items():
                scene = Scene(width=w, height=h, height_scale=0.05, **changes)
                m = measure(r, scene, material, a.repeat, a.warmup)
                doc["rows"].append({"case": name, "size": size, **m})
                cells = (f"{m[k]:8.3f}" if k in m else f"{'-':>8}" for k in KEYS)
                print(f"{name:16} {size:>10} " + " ".join(cells))
    if a.json:
        a.json.write_text(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
