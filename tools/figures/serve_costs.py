"""The static cost factors of `vkparallax serve`'s cost model (vkparallax/serve/costs.py,
FACTORS), measured: one dimension of the scene changed at a time from pom on the quad with lab
shading, a first (cold: pipeline compiles) frame and the median of --repeats warm ones each,
and the seconds per unit of work (`costs.work`) relative to the pom quad's.

    LP_NUM_THREADS=1 VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json \\
        .venv/bin/python -m tools.figures.serve_costs --size 320x240

The last lines compare two whole variants (the exact torus with pbr and soft shadows, the
probe's frame) with the product of their factors."""

from __future__ import annotations

import argparse
import sys

from vkparallax import textures
from vkparallax.bench.harness import frame_case, interleaved
from vkparallax.bench.system import machine_line
from vkparallax.render import Renderer
from vkparallax.scene import METHODS, SHADOWS, Scene, with_shape
from vkparallax.serve.costs import factor, work
from vkparallax.shapes import SHAPES


def variants(base: Scene) -> dict[str, Scene]:
    out = {f"method={m}": base.replace(method=m) for m in METHODS}
    out |= {f"shape={s}": with_shape(base, s) for s in SHAPES if s != "quad"}
    out["shading=pbr"] = base.replace(shading="pbr")
    out |= {f"shadows={s}": base.replace(shadows=s) for s in SHADOWS[1:]}
    out |= {f"mode={m}": base.replace(mode=m) for m in (0, 1, 2)}
    torus = with_shape(base, "torus").replace(method="exact", shading="pbr", shadows="soft")
    sphere = with_shape(base, "sphere").replace(method="cone", shading="pbr", shadows="soft")
    return out | {"torus+exact+pbr+soft": torus, "sphere+cone+pbr+soft": sphere}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--size", default="320x240", help="WxH of every frame")
    p.add_argument("--repeats", type=int, default=5, help="warm frames per variant")
    p.add_argument("--material", default="bricks", help="a built-in material")
    a = p.parse_args(argv)
    w, h = (int(x) for x in a.size.split("x"))
    base = Scene(width=w, height=h)
    m = textures.load_material(a.material)
    with Renderer() as r:
        print(f"{r.device_name}, {w}x{h}, {a.material}")
        print(machine_line(r.device_name))
        ref = None
        for name, s in variants(base).items():
            case = {name: frame_case(r, s, m)}
            first = interleaved(case, 0, 1).must(name) / 1e3  # cold: the variant's pipelines
            warm = interleaved(case, 0, a.repeats).must(name) / 1e3
            per_unit = warm / work(s)
            ref = per_unit if ref is None else ref  # (method=pom comes first: the reference)
            print(
                f"{name:22s} first {first * 1e3:7.0f} ms  warm {warm * 1e3:7.1f}"
                f" ms  relative {per_unit / ref:5.2f}  (model's factor {factor(s):5.2f})"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
