"""PNG (and web preview) encoders side by side on one rendered frame (docs/performance.md,
"Encoding"): each candidate's median wall time over interleaved repeats and its size.

    python -m tools.figures.png_encoders [--size 1920x1080] [--repeat 7] [--json out.json]
    python -m tools.figures.png_encoders --pool 1,4,16 --only "fpng,pillow level 1"   # images/s

The frame is the default scene (bricks, pom 8..32) rendered by the default device; the 16-bit
rows encode the same frame scaled to 16 bits. Candidates whose package is missing are skipped
with a note (imagecodecs, fpng are optional: pip install imagecodecs fpng). `--pool N,...`
also encodes 4*N frames on a pool of N threads per candidate (the encoders release the GIL, or
their images/s stays flat: the pool's point).
"""

from __future__ import annotations

import argparse
import io
import json
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from PIL import Image

from vkparallax.bench.harness import Case, interleaved
from vkparallax.bench.system import machine, machine_line
from vkparallax.imageio import png
from vkparallax.render import Renderer
from vkparallax.scene import resolve
from vkparallax.textures import load_material


def _pillow(level: int) -> Callable[[np.ndarray], bytes]:
    def enc(a: np.ndarray) -> bytes:
        b = io.BytesIO()
        Image.fromarray(a, "RGBA").save(b, format="PNG", compress_level=level)
        return b.getvalue()

    return enc


def _pillow_fmt(fmt: str, **kw: object) -> Callable[[np.ndarray], bytes]:
    def enc(a: np.ndarray) -> bytes:
        b = io.BytesIO()
        im = Image.fromarray(a, "RGBA")
        if fmt == "JPEG":
            im = im.convert("RGB")
        im.save(b, format=fmt, **kw)
        return b.getvalue()

    return enc


def candidates() -> dict[str, Callable[[np.ndarray], bytes]]:
    out: dict[str, Callable[[np.ndarray], bytes]] = {}
    for level in (0, 1, 2, 3, 6, 9):
        out[f"pillow level {level}"] = _pillow(level)
    out["imageio/png.py (Up, zlib 6)"] = png.encode_png
    try:
        import imagecodecs

        for level in (1, 3, 6):
            out[f"imagecodecs png level {level}"] = lambda a, v=level: imagecodecs.png_encode(
                a, level=v
            )
        out["imagecodecs png 1 rle sub"] = lambda a: imagecodecs.png_encode(
            a, level=1, strategy=3, filter=16
        )
        out["imagecodecs spng level 1"] = lambda a: imagecodecs.spng_encode(a, level=1)
    except ImportError:
        print("(imagecodecs not installed: skipped)")
    try:
        import fpng

        out["fpng"] = fpng.from_ndarray
    except ImportError:
        print("(fpng not installed: skipped)")
    out["webp q80"] = _pillow_fmt("WEBP", quality=80)
    out["webp q80 method 0"] = _pillow_fmt("WEBP", quality=80, method=0)
    out["jpeg q90"] = _pillow_fmt("JPEG", quality=90)
    out["avif q60 speed 8"] = _pillow_fmt("AVIF", quality=60, speed=8)
    out["bmp"] = _pillow_fmt("BMP")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--device", default="auto")
    ap.add_argument("--json", default=None)
    ap.add_argument("--only", default=None, help="comma-separated name prefixes")
    ap.add_argument("--pool", default="", help="thread counts N,...: images/s on N threads")
    ap.add_argument("--pool-only", default="fpng,pillow level 1,pillow level 6,jpeg,webp q80 m")
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.lower().split("x"))
    m = load_material("bricks")
    with Renderer(args.device) as r:
        frame = r.render(resolve({"width": w, "height": h}, m), m)
        device = r.device_name
    frame16 = frame.astype(np.uint16) * 257
    cands = candidates()
    if args.only:
        keep = tuple(args.only.split(","))
        cands = {k: v for k, v in cands.items() if k.startswith(keep)}
    sizes: dict[str, int] = {}

    def encode(name: str, enc: Callable[[np.ndarray], bytes]) -> Case:
        def run() -> None:
            sizes[name] = len(enc(frame))

        return run

    # one warm-up round, then `repeat` rounds of every encoder in turn
    rounds = interleaved({k: encode(k, e) for k, e in cands.items()}, 1, args.repeat)
    t0 = time.perf_counter()
    size16 = len(png.encode_png(frame16))
    t16 = (time.perf_counter() - t0) * 1e3
    rows = []
    print(f"{w}x{h} frame from {device}; medians of {args.repeat} after a warm-up round")
    print(machine_line(device))
    for name in cands:
        med = rounds.must(name)
        rows.append({"encoder": name, "ms": med, "bytes": sizes[name]})
        print(f"  {name:32s} {med:8.1f} ms  {sizes[name] / 1e6:7.2f} MB")
    print(f"  {'16-bit imageio/png.py':32s} {t16:8.1f} ms  {size16 / 1e6:7.2f} MB (one run)")
    pools = []
    pooled = {k: v for k, v in cands.items() if k.startswith(tuple(args.pool_only.split(",")))}
    for n in (int(v) for v in args.pool.split(",") if v):
        with ThreadPoolExecutor(n) as ex:
            list(ex.map(lambda _: None, range(n)))  # threads started
            for name, enc in pooled.items():
                t0 = time.perf_counter()
                list(ex.map(lambda _, e=enc: e(frame), range(4 * n)))
                rate = 4 * n / (time.perf_counter() - t0)
                pools.append({"encoder": name, "threads": n, "images_per_s": rate})
                print(f"  pool of {n:2d} threads: {name:32s} {rate:8.1f} images/s", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            doc = {"size": args.size, "device": device, "machine": machine(device)}
            doc |= {"rows": rows, "pools": pools}
            json.dump(doc, f, indent=1)


if __name__ == "__main__":
    main()
