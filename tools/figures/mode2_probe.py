"""Why is mode 2 slower than pom on NVIDIA? (BENCHMARKS.md, "NVIDIA GPU": a 1.36 ms
dispatch for bump mapping against 0.09 ms for pom 8..32 at 1080p on an H200; on lavapipe
mode 2 is the cheaper one). Times each case's dispatch and whole command buffer (GPU
timestamps, medians of 15 after 3 warm-up frames) under renderer switches that differ
between mode 2 and mode 3: two pixels per invocation without a march (`pair_pixels`, by
render.options.pairs_pixels: on CPU devices only; the probe also forces it on), the
magnified split and the LOD bands (`split_magnified`, `split_bands`, off on GPUs). The last
line is the check of the device rule: mode 2's dispatch under the defaults against pom 8..32's.

    VK_DRIVER_FILES=/usr/share/vulkan/icd.d/nvidia_icd.json python -m tools.figures.mode2_probe
"""

from __future__ import annotations

from vkparallax.bench.harness import frame_case, interleaved
from vkparallax.bench.system import machine_line
from vkparallax.render import Renderer, RenderOptions
from vkparallax.scene import resolve
from vkparallax.textures import load_material

BASE = {"width": 1920, "height": 1080, "method": "pom", "min_samples": 8, "max_samples": 32}
CASES = {
    "mode 0": {"mode": 0},
    "mode 1": {"mode": 1},
    "mode 2": {"mode": 2},
    "mode 2, no specular": {"mode": 2, "specular": False},
    "mode 2, shading normal surface": {"mode": 2, "shading_normal": "surface"},
    "mode 3 offset": {"mode": 3, "method": "offset"},
    "mode 3 pom": {"mode": 3},
    "mode 3 pbr": {"mode": 3, "shading": "pbr", "environment": "studio"},
    "sphere mode 2": {"mode": 2, "shape": "sphere"},
    "sphere mode 3": {"mode": 3, "shape": "sphere"},
}
CONFIGS = [
    {},
    {"pair_pixels": True},
    {"pair_pixels": False},
    {"split_magnified": True},
    {"split_magnified": True, "split_bands": True},
]


def main() -> None:
    m = load_material("bricks")
    verdict = ""
    print(machine_line())
    for config in CONFIGS:
        with Renderer(options=RenderOptions(**config)) as r:
            print(f"{r.device_name}: {config or 'defaults'}", flush=True)
            found: dict[str, float] = {}
            for name, case in CASES.items():
                scene = resolve({**BASE, **case}, m)
                rounds = interleaved({name: frame_case(r, scene, m)}, 3, 15)
                d = rounds.median(name, "dispatch") or 0.0
                g = rounds.median(name, "gpu") or 0.0
                print(f"  {name:32s} dispatch {d:7.3f} ms  command buffer {g:7.3f} ms", flush=True)
                if not config:
                    found[name] = d
            if not config:
                ok = found["mode 2"] <= found["mode 3 pom"]
                verdict = (
                    f"defaults (pair_pixels={r.options.pair_pixels}): mode 2 dispatch "
                    f"{found['mode 2']:.3f} ms vs pom 8..32 {found['mode 3 pom']:.3f} ms: "
                    + ("PASS" if ok else "MISS")
                )
    print(verdict)


if __name__ == "__main__":
    main()
