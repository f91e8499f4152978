"""What sharp reflections cost (BENCHMARKS.md, "Sharp reflections: what they cost"): lab,
pbr under the built-in studio (a 64-texel mirror layer: its 128x64 source) and pbr under a
large file HDRI (a 2048^2 mirror layer from 4096x2048), frames interleaved on one Renderer
(vkparallax.bench.harness, as tools/figures/occlusion_cost.py), medians after a warm-up
of the CPU and GPU milliseconds per frame and the medians of the per-frame ratios.
`--roughness 0` adds the worst case: the same two pbr scenes with every pixel a mirror (all
of layer 0's taps).

    python -m tools.figures.sharp_cost --make /tmp/detailed-4096.exr      # the file, once
    LP_NUM_THREADS=1 python -m tools.figures.sharp_cost --hdri /tmp/detailed-4096.exr [--repeat 9]
        [--size 1920x1080] [--material bricks] [--roughness 0] [--hdri another.exr ...]
        [--environment-occlusion off]

The file is accuracy.detailed_environment at 4096x2048 (a skyline with windows a fraction
of a degree wide, a checkered ground). Its directional light is set as the studio's (a file
environment turns the default light off), so the environment alone differs."""

from __future__ import annotations

import argparse
import math

from vkparallax.bench.harness import frame_case, interleaved
from vkparallax.bench.system import machine_line


def make(path: str, size: str) -> None:
    import numpy as np

    from vkparallax.environment.accuracy import detailed_environment
    from vkparallax.imageio.exr import exr_writer

    w, h = (int(v) for v in size.split("x"))
    img = detailed_environment(w, h)
    exr_writer(np.dstack([img, np.ones(img.shape[:2], np.float32)]), "half")(path)
    print(f"wrote {path} ({w}x{h})")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--make", metavar="PATH", help="write the HDRI (--make-size) and exit")
    p.add_argument("--make-size", default="4096x2048")
    p.add_argument("--hdri", action="append", help="a file HDRI (.exr or .hdr; repeatable)")
    p.add_argument("--environment-occlusion", choices=("on", "off"))
    p.add_argument("--size", default="1920x1080")
    p.add_argument("--repeat", type=int, default=9)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--material", default="bricks")
    p.add_argument("--roughness", type=float, help="also both pbr scenes at this roughness")
    a = p.parse_args()
    if a.make:
        make(a.make, a.make_size)
        return
    if not a.hdri:
        p.error("--hdri (or --make) is required")

    import vkparallax
    from vkparallax.render import Renderer
    from vkparallax.scene import resolve
    from vkparallax.textures import load_material

    w, h = (int(v) for v in a.size.split("x"))
    m = load_material(a.material)
    base = {"width": w, "height": h, "mode": 3, "method": "pom"}
    pbr = base | {"shading": "pbr", "light_intensity": math.pi}
    if a.environment_occlusion:  # (a tree older than the occlusion has no such field)
        pbr["environment_occlusion"] = a.environment_occlusion
    envs = {"studio": "studio"} | {f"file{i}": f for i, f in enumerate(a.hdri)}
    scenes = {"lab": resolve(base, m)}
    scenes |= {k: resolve(pbr | {"environment": e}, m) for k, e in envs.items()}
    if a.roughness is not None:
        scenes |= {k + "-r": scenes[k].replace(roughness=a.roughness) for k in envs}
    with Renderer() as r:
        print(
            f"vkparallax {vkparallax.__file__}\ndevice {r.device_name}, {a.material}, mode 3, "
            f"pom 8..32, {w}x{h}; " + ", ".join(f"{k} {e}" for k, e in envs.items())
        )
        print(machine_line(r.device_name))
        cases = {k: frame_case(r, s, m) for k, s in scenes.items()}
        rounds = interleaved(cases, a.warmup, a.repeat)
    for name, metric in (("CPU", "cpu"), ("GPU", "gpu")):
        med = {k: rounds.median(k, metric) or math.nan for k in scenes}

        def per_frame(a_: str, b_: str, metric: str = metric) -> float:
            return rounds.ratio(a_, b_, metric) or math.nan

        parts = [f"lab {med['lab']:.1f}"] + [
            f"{k} {med[k]:.1f} ({med[k] / med['lab']:.2f}x lab)" for k in scenes if k != "lab"
        ]
        ratios = [f"studio / lab {per_frame('studio', 'lab'):.3f}"]
        ratios += [f"{k} {per_frame(k, 'studio'):.3f}" for k in envs if k != "studio"]
        if a.roughness is not None:
            ratios += [
                f"{k}-r {per_frame(k + '-r', 'studio-r'):.3f}" for k in envs if k != "studio"
            ]
        print(f"{name} ms: " + ", ".join(parts))
        print(
            f"  {name} per frame over studio (-r: at roughness {a.roughness}): " + ", ".join(ratios)
        )


if __name__ == "__main__":
    main()
