"""Batch clips vs `vkparallax animate`: wall and CPU time of one clip made by the command and
by `vkparallax batch` (an [[animate]] job split into chunks) on 1, 2, ... workers, for an
MP4 (chunks' frames joined in order by the parent) and a frames folder (chunks write their
PNGs directly) -- BENCHMARKS.md, "Batch clips".

Each configuration is a whole command run as a subprocess (start-up included, as a user
sees it); CPU time is the process tree's (the batch's workers included). Configurations run
in interleaved rounds (A B C, A B C, ...), so a load change on a shared machine hits all
alike; figures are medians over rounds, the first round (warm-up: Mesa's shader cache,
page cache) left out. Every batch file is checked against the command's (the MP4 byte for
byte, the frames folder file by file).

    # this machine (2 cores)
    python -m tools.figures.batch_animate_bench --frames 120 --size 800x600 --workers 1,2
    # 16 cores (lavapipe), or a GPU machine (--device gpu)
    python -m tools.figures.batch_animate_bench --frames 480 --size 1920x1080 \\
        --workers 1,2,4,8 --json batch_animate.json
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from vkparallax.bench.harness import Case, Metrics, interleaved
from vkparallax.bench.system import machine, machine_line

ROOT = Path(__file__).resolve().parents[2]


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed(argv: list[str]) -> tuple[float, float]:
    """(wall s, CPU s of the process tree) of one command."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if "PYTHONPATH" in env else "")
    c0, t0 = _children_cpu(), time.perf_counter()
    p = subprocess.run(argv, env=env, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if p.returncode != 0:
        sys.exit(f"failed ({p.returncode}): {' '.join(argv)}\n{p.stderr}")
    return wall, cpu


def same(a: Path, b: Path) -> bool:
    if a.is_dir():
        names = sorted(p.name for p in a.iterdir())
        if names != sorted(p.name for p in b.iterdir()):
            return False
        return all((a / n).read_bytes() == (b / n).read_bytes() for n in names)
    return a.read_bytes() == b.read_bytes()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--size", default="800x600")
    ap.add_argument("--preset", default="modes")
    ap.add_argument("--workers", default="1,2", help="batch worker counts, comma-separated")
    ap.add_argument("--formats", default="mp4,folder", help="mp4, folder (comma-separated)")
    ap.add_argument("--frames-per-chunk", type=int, default=None)
    ap.add_argument("--rounds", type=int, default=4, help="rounds, the first one warm-up")
    ap.add_argument("--device", default="auto")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    workers = [int(w) for w in a.workers.split(",")]
    formats = a.formats.split(",")
    py = [sys.executable, "-m", "vkparallax"]
    clip = ["--preset", a.preset, "--frames", str(a.frames), "--size", a.size]
    tmp = Path(tempfile.mkdtemp(prefix="vkparallax-bench-"))

    def animate_case(fmt: str) -> Case:
        def one() -> Metrics:
            name = "clip.mp4" if fmt == "mp4" else "frames/"
            ref = tmp / f"cli-{fmt}"
            shutil.rmtree(ref, ignore_errors=True)
            ref.mkdir()
            argv = [*py, "animate", "-o", f"{ref}/{name}", *clip, "--quiet"]
            wall, cpu = timed([*argv, "--device", a.device])
            return {"wall_s": wall, "cpu_s": cpu}

        return one

    def batch_case(fmt: str, w: int) -> Case:
        def one() -> Metrics:
            name = "clip.mp4" if fmt == "mp4" else "frames/"
            jobs = tmp / f"jobs-{fmt}.toml"
            jobs.write_text(f'[[animate]]\noutput = "{name}"\nflags = "{" ".join(clip)}"\n')
            out = tmp / f"batch-{fmt}-{w}"
            shutil.rmtree(out, ignore_errors=True)
            argv = [*py, "batch", str(jobs), "-o", str(out), "--workers", str(w)]
            argv += ["--no-progress", "--device", a.device]
            if a.frames_per_chunk:
                argv += ["--frames-per-chunk", str(a.frames_per_chunk)]
            wall, cpu = timed(argv)
            if not same(tmp / f"cli-{fmt}" / name.rstrip("/"), out / name.rstrip("/")):
                sys.exit(f"batch {fmt} with {w} worker(s) differs from animate's file")
            return {"wall_s": wall, "cpu_s": cpu}

        return one

    cases: dict[str, Case] = {}
    for fmt in formats:
        cases[f"{fmt} animate"] = animate_case(fmt)
        cases |= {f"{fmt} batch {w} worker(s)": batch_case(fmt, w) for w in workers}
    done = [0]

    def tick(n: int) -> None:
        done[0] += n
        if done[0] % len(cases) == 0:
            print(f"round {done[0] // len(cases)}/{a.rounds} done", file=sys.stderr)

    warmup = 1 if a.rounds > 1 else 0  # the first round (Mesa's shader cache, the OS's)
    try:
        rounds = interleaved(cases, warmup, a.rounds - warmup, tick=tick)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    rows = []
    load = os.getloadavg()
    print(
        f"{a.frames} frames {a.size} preset {a.preset}, {a.rounds - 1} rounds after warm-up, "
        f"load {load[0]:.1f}; every batch file identical to animate's"
    )
    print(machine_line())
    print(f"{'configuration':28} {'wall s':>8} {'CPU s':>8} {'frames/s':>9} {'vs animate':>11}")
    for key in cases:
        wall, cpu = rounds.must(key, "wall_s"), rounds.must(key, "cpu_s")
        base = rounds.must(f"{key.split()[0]} animate", "wall_s")
        rows.append({"config": key, "wall_s": wall, "cpu_s": cpu, "speedup": base / wall})
        print(f"{key:28} {wall:8.2f} {cpu:8.2f} {a.frames / wall:9.1f} {base / wall:10.2f}x")
    if a.json:
        doc = {"args": vars(a) | {"json": str(a.json)}, "machine": machine(), "rows": rows}
        a.json.write_text(json.dumps(doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
