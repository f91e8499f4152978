"""Animate throughput: frames/s of `vkparallax animate` (render + readback + encode, frames in
flight) against the render-only loop on the same scene, side by side in one run
(BENCHMARKS.md, "Animate throughput"; the target: animate >= 0.9x render-only).

Per size, one Renderer and one clip: the orbit preset (every frame a new camera, so nothing
is cached between frames), `--frames N` frames, captions off unless --caption auto. After a
warm-up (pipeline JIT, targets, the encoder's first open), rounds interleave the modes so that
a load change on a shared machine hits them alike; each mode's figure is the median over
rounds, each ratio the median of the per-round ratios:

- `render-only`: `for frame in renderer.frames(clip, material): pass` -- the same two frames
  in flight and the copy out of the readback buffer, nothing stored (the baseline).
- `render() loop`: one `renderer.render(scene)` after another (what a script did before).
- `animate FORMAT`: vkparallax.animate.animate(clip, material, file, renderer=...) -- what
  the command runs, minus process start and device creation; FORMAT in mp4 (H.264
  ultrafast, the default; mp4@medium etc. for another x264 preset), frames (a PNG folder),
  webp, null (the threads and queues with a sink that drops each frame: their own cost).
- `encode-only FORMAT`: the same sink fed frames rendered beforehand (8 distinct, cycled):
  the encoder's ceiling without the renderer.

CPU ms/frame is the process's CPU time (getrusage: lavapipe's threads, the encoder's and
ours) per frame: on lavapipe renderer and encoder share the same cores, so that is where an
encoder's cost shows, and "x render-only by CPU" (render-only's CPU per frame over the
mode's) is the frames/s ratio a machine would see whose cores the renderer alone already
fills -- unlike wall-clock ratios it holds still while other jobs load a shared machine.

    python -m tools.figures.animate_bench           # lavapipe: 800x600 and 1920x1080
    python -m tools.figures.animate_bench --device gpu --sizes 1920x1080,3840x2160 --frames 240
    ... --formats mp4,mp4@veryfast,frames,null --rounds 5 --json animate_bench.json
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from vkparallax.animate import Encoding, animate, preset
from vkparallax.animate.pipeline import run
from vkparallax.animate.writers import Sink, make_sink
from vkparallax.bench.harness import Case, Metrics, finite, interleaved
from vkparallax.bench.system import machine, machine_line
from vkparallax.render import Renderer
from vkparallax.scene import resolve
from vkparallax.textures import load_material

NAMES = {"mp4": "clip.mp4", "webm": "clip.webm", "webp": "clip.webp", "frames": "frames"}


class NullSink(Sink[None]):
    """Takes every frame and stores nothing: the pipeline's threads and queues alone."""

    kind = "null"

    def prepare(self, rgba: np.ndarray, index: int, t: float | None = None) -> None:
        return None

    def run(self, items: Iterator[tuple[int, None]]) -> None:
        for _ in items:
            self.count += 1


def cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def timed(fn: Callable[[], object], frames: int) -> Metrics:
    """Wall frames/s and CPU ms/frame of fn()."""
    c0, t0 = cpu_s(), time.perf_counter()
    fn()
    wall, cpu = time.perf_counter() - t0, cpu_s() - c0
    return {"fps": frames / wall, "cpu_ms": cpu / frames * 1e3}


def split(fmt: str) -> tuple[str, Encoding]:
    """'mp4' or 'mp4@ultrafast' (an x264 preset) -> (format, encoding)."""
    name, _, speed = fmt.partition("@")
    return name, Encoding(encoder_preset=speed or None)


def sink_for(fmt: str, folder: Path, size: tuple[int, int], fps: float, total: int) -> Sink:
    name, enc = split(fmt)
    if name == "null":
        return NullSink(folder / "null", size)
    return make_sink(folder / NAMES[name], size, fps, enc, total=total)


def bench_size(
    r: Renderer, material: object, size: tuple[int, int], args: argparse.Namespace
) -> dict:
    w, h = size
    base = resolve({"width": w, "height": h}, material)
    clip = preset("orbit", base, fps=30, frames=args.frames)
    if args.caption == "none":
        clip = clip.with_captions(None)
    n = len(clip)
    # warm-up: the pipeline variant's JIT, the targets of both slots, each encoder once
    with tempfile.TemporaryDirectory(dir=args.tmp) as d:
        for _ in r.frames(list(clip)[:6], material):
            pass
        short = clip.__class__(clip.scenes[:6], clip.fps, clip.captions[:6])
        for fmt in args.formats:
            name, enc = split(fmt)
            if name != "null":
                animate(short, material, Path(d) / NAMES[name], renderer=r, encoding=enc)
        stills = [f for f in r.frames(list(clip)[:: max(1, n // 8)][:8], material)]

    def animate_case(fmt: str) -> Case:
        def one() -> Metrics:
            with tempfile.TemporaryDirectory(dir=args.tmp) as d:
                if fmt == "null":
                    sink = NullSink(Path(d) / "null", size)
                    frames = (
                        (k, f, clip.caption(k), None)
                        for k, f in enumerate(r.frames(clip, material))
                    )
                    return timed(lambda: run(frames, sink, total=n), n)
                name, enc = split(fmt)
                out = Path(d) / NAMES[name]
                return timed(lambda: animate(clip, material, out, renderer=r, encoding=enc), n)

        return one

    def encode_case(fmt: str) -> Case:
        def one() -> Metrics:
            with tempfile.TemporaryDirectory(dir=args.tmp) as d:
                sink = sink_for(fmt, Path(d), size, clip.fps, n)
                cycled = ((k, stills[k % len(stills)], clip.caption(k), None) for k in range(n))
                return timed(lambda: run(cycled, sink, total=n), n)

        return one

    cases: dict[str, Case] = {
        "render-only": lambda: timed(lambda: [None for _ in r.frames(clip, material)], n),
        "render() loop": lambda: timed(lambda: [r.render(s, material) for s in clip], n),
    }
    for fmt in args.formats:
        cases[f"animate {fmt}"] = animate_case(fmt)
        cases[f"encode-only {fmt}"] = encode_case(fmt)
    # rounds of every mode in turn (the warm-up above); each case times its own span
    rounds = interleaved(cases, 0, args.rounds)
    out: dict = {"size": f"{w}x{h}", "frames": n, "rounds": args.rounds, "modes": {}}
    for m in cases:
        out["modes"][m] = {
            "fps": rounds.must(m, "fps"),
            "cpu_ms": rounds.must(m, "cpu_ms"),
            "ratio": rounds.ratio(m, "render-only", "fps"),
            "cpu_ratio": rounds.ratio("render-only", m, "cpu_ms"),
            "fps_all": [round(x, 2) for x in finite(rounds.values(m, "fps"))],
        }
    t = r.last_timing
    out["gpu_ms_last"] = None if t is None else t.gpu_ms
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", default="800x600,1920x1080")
    p.add_argument("--frames", type=int, default=60)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--formats", default="mp4,frames,null")
    p.add_argument("--material", default="bricks")
    p.add_argument("--caption", choices=("none", "auto"), default="none")
    p.add_argument("--device", default="auto")
    p.add_argument("--tmp", default=None, help="folder for the outputs (default: the system's)")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    args.formats = [f for f in args.formats.split(",") if f]
    for f in args.formats:
        if split(f)[0] not in (*NAMES, "null"):
            p.error(f"unknown format {f!r}: expected {', '.join((*NAMES, 'null'))}")
    sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
    material = load_material(args.material)
    results = []
    with Renderer(args.device) as r:
        print(f"device: {r.device_name}; {os.cpu_count()} CPUs; {args.frames} frames per pass; "
              f"median of {args.rounds} interleaved rounds")  # fmt: skip
        print(machine_line(r.device_name))
        for size in sizes:
            res = bench_size(r, material, size, args)
            results.append(res)
            print(f"\n{res['size']}  (GPU ms/frame, last: {res['gpu_ms_last'] or 0:.2f})")
            print(
                f"  {'mode':<26} {'frames/s':>9} {'x render-only':>14} {'CPU ms/frame':>13} "
                f"{'x render-only by CPU':>21}"
            )
            for m, v in res["modes"].items():
                print(
                    f"  {m:<26} {v['fps']:>9.2f} {v['ratio']:>14.2f} {v['cpu_ms']:>13.1f} "
                    f"{v['cpu_ratio']:>21.2f}"
                )
            sys.stdout.flush()
        device = r.device_name
    if args.json is not None:
        doc = {"device": device, "machine": machine(device), "results": results}
        args.json.write_text(json.dumps(doc, indent=2))
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
