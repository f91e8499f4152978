"""pbr against lab under several sets of shaders in one process (BENCHMARKS.md, "pbr on
lavapipe: the constant terms and what is left"): one Renderer per SPIR-V folder (each made
while VKPARALLAX_SPIRV_DIR names its folder, so its kernels load those shaders), the lab and
pbr frames of every folder interleaved round by round, medians after a warm-up of the
process's CPU milliseconds per frame and of the per-frame ratios pbr / lab. On a machine
shared with other work this compares shader variants far better than one process each: a
load change hits every variant alike.

    LP_NUM_THREADS=1 python -m tools.figures.spirv_variants --spirv /path/to/main/spirv \\
        --spirv spirv [--spirv /tmp/variant/spirv ...] [--repeat 21] [--size 1920x1080]

bricks, mode 3, pom 8..32, the default camera, `--environment studio`, as the bench's
`--costs` pbr target. The host code is this checkout's for every folder: a folder's shaders
must take this checkout's parameter block (a flag bit a shader does not know is ignored).
Scratch variants are made by copying glsl/, editing the copy and compiling it as the
Makefile does (glslangValidator -V --target-env vulkan1.1 -I<copy> -o <folder>/render.spv
<copy>/render.comp, the other shaders copied)."""

from __future__ import annotations

import argparse
import os
from contextlib import ExitStack
from pathlib import Path

from vkparallax.bench.harness import Case, frame_case, interleaved
from vkparallax.bench.system import machine_line
from vkparallax.render import Renderer
from vkparallax.scene import resolve
from vkparallax.textures import load_material


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--spirv", action="append", required=True, help="a folder of .spv files")
    p.add_argument("--size", default="1920x1080")
    p.add_argument("--repeat", type=int, default=21)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--material", default="bricks")
    p.add_argument("--environment", default="studio")
    a = p.parse_args()

    w, h = (int(v) for v in a.size.split("x"))
    m = load_material(a.material)
    base = {"width": w, "height": h, "mode": 3, "method": "pom"}
    lab = resolve(base, m)
    pbr = resolve(base | {"shading": "pbr", "environment": a.environment}, m)
    names = [str(Path(s)) for s in a.spirv]
    cases: dict[str, Case] = {}
    with ExitStack() as stack:
        for i, folder in enumerate(names):
            os.environ["VKPARALLAX_SPIRV_DIR"] = folder
            r = stack.enter_context(Renderer())
            if i == 0:
                print(f"device {r.device_name}, {a.material}, mode 3, pom 8..32, {w}x{h}")
                print(machine_line(r.device_name))
            cases[f"{i}:lab"], cases[f"{i}:pbr"] = frame_case(r, lab, m), frame_case(r, pbr, m)
            cases[f"{i}:lab"]()  # (its pipelines built now, while the variable names it)
            cases[f"{i}:pbr"]()
        rounds = interleaved(cases, a.warmup, a.repeat)
    for i, folder in enumerate(names):
        lab_ms, pbr_ms = rounds.must(f"{i}:lab", "cpu"), rounds.must(f"{i}:pbr", "cpu")
        per = rounds.ratio(f"{i}:pbr", f"{i}:lab", "cpu")
        print(
            f"{folder}: CPU lab {lab_ms:.1f} ms, pbr {pbr_ms:.1f} ms, pbr / lab "
            f"{pbr_ms / lab_ms:.3f} (per frame {per:.3f})"
        )


if __name__ == "__main__":
    main()
