"""Every marching method of the Vulkan shader against the numpy reference's exact hit on
every closed shape, as the markdown table of docs/shapes.md.

Per shape and method: PSNR of the Vulkan image against the reference's exact image, the share
of pixels whose uv lies within half a height-map texel of the exact hit's (over the pixels
either render hits: a pixel only one of them hits counts as a miss), and the pixels on which
the two outlines disagree. Preview camera, mode 3, the material's height scale.

    python -m tools.figures.shapes_table [--material bricks] [--level 2] [--size 320x240]
"""

from __future__ import annotations

import argparse
import sys

from vkparallax import reference
from vkparallax.backends import Backend
from vkparallax.reference.metrics import shape_errors
from vkparallax.reference.synthetic import mip_level
from vkparallax.scene import METHODS, resolve
from vkparallax.shapes import CLOSED
from vkparallax.textures import Material, load_material


def measure(renderer: Backend, material: Material, shape: str, methods: list, size: tuple) -> dict:
    """Per method, the ShapeErrors of the Vulkan render against the reference's exact hit."""
    w, h = size
    scene = resolve({"shape": shape, "width": w, "height": h}, material)
    exact = reference.render(scene, material, method="exact", progress=False)
    out = {}
    for m in methods:
        got = renderer.render_hits(scene.replace(method=m), material)
        out[m] = shape_errors(got, exact, material, shape)
    return out


def table(results: dict, methods: list[str]) -> str:
    """Markdown: one row per method, per shape 'PSNR dB / % < 0.5 texel'."""
    shapes = list(next(iter(results.values())))
    head = "| method | " + " | ".join(shapes) + " |"
    rule = "|---|" + "---|" * len(shapes)
    rows = [head, rule]
    for m in methods:
        cells = []
        for s in shapes:
            r = results[m][s]
            cells.append(f"{r.psnr:.1f} dB / {100 * r.within:.1f}% ({r.outline})")
        rows.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--material", default="bricks")
    ap.add_argument("--size", default="320x240")
    ap.add_argument(
        "--level",
        type=int,
        default=2,
        help="use the material's mip LEVEL as its texture (default 2: bricks at 128x128, which "
        "a 320x240 preview samples at level 0 over most of each shape)",
    )
    ap.add_argument("--shapes", default=",".join(CLOSED))
    ap.add_argument("--methods", default=",".join(METHODS))
    args = ap.parse_args(argv)
    try:
        w, h = (int(x) for x in args.size.lower().split("x"))
    except ValueError:
        print(f"bad value --size {args.size!r}: expected WxH", file=sys.stderr)
        return 2
    from vkparallax.render import Renderer

    material = mip_level(load_material(args.material), args.level)
    methods = args.methods.split(",")
    results: dict = {m: {} for m in methods}
    with Renderer("auto") as r:
        for s in args.shapes.split(","):
            for m, errors in measure(r, material, s, methods, (w, h)).items():
                results[m][s] = errors
    print(table(results, methods))
    print(
        f"\n{material.name} ({args.material} at mip level {args.level}), {w}x{h}, preview "
        "camera, mode 3; each cell: PSNR of the image vs "
        "the reference's exact hit / share of pixels hit by either render whose uv is within "
        "0.5 height-map texel of the exact hit's (outline pixels that differ)."
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
