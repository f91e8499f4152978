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
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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
    times: dict[str, list[tuple[float, float]]] = {}
    try:
        for r in range(a.rounds):
            for fmt in formats:
                name = "clip.mp4" if fmt == "mp4" else "frames/"
                ref = tmp / f"cli-{fmt}"
                shutil.rmtree(ref, ignore_errors=True)
                ref.mkdir()
                argv = [*py, "animate", "-o", f"{ref}/{name}", *clip, "--quiet"]
                times.setdefault(f"{fmt} animate", []).append(timed([*argv, "--device", a.device]))
                jobs = tmp / f"jobs-{fmt}.toml"
                jobs.write_text(f'[[animate]]\noutput = "{name}"\nflags = "{" ".join(clip)}"\n')
                for w in workers:
                    out = tmp / f"batch-{fmt}-{w}"
                    shutil.rmtree(out, ignore_errors=True)
                    argv = [*py, "batch", str(jobs), "-o", str(out), "--workers", str(w)]
                    argv += ["--no-progress", "--device", a.device]
                    if a.frames_per_chunk:
                        argv += ["--frames-per-chunk", str(a.frames_per_chunk)]
                    times.setdefault(f"{fmt} batch {w} worker(s)", []).append(timed(argv))
                    if not same(ref / name.rstrip("/"), out / name.rstrip("/")):
                        sys.exit(f"batch {fmt} with {w} worker(s) differs from animate's file")
            print(f"round {r + 1}/{a.rounds} done", file=sys.stderr)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    rows = []
    load = os.getloadavg()
    print(
        f"{a.frames} frames {a.size} preset {a.preset}, {a.rounds - 1} rounds after warm-up, "
        f"load {load[0]:.1f}; every batch file identical to animate's"
    )
    print(f"{'configuration':28} {'wall s':>8} {'CPU s':>8} {'frames/s':>9} {'vs animate':>11}")
    for key, vals in times.items():
        kept = vals[1:] if len(vals) > 1 else vals
        wall = statistics.median(v[0] for v in kept)
        cpu = statistics.median(v[1] for v in kept)
        base = statistics.median(v[0] for v in times[f"{key.split()[0]} animate"][1:] or vals)
        rows.append({"config": key, "wall_s": wall, "cpu_s": cpu, "speedup": base / wall})
        print(f"{key:28} {wall:8.2f} {cpu:8.2f} {a.frames / wall:9.1f} {base / wall:10.2f}x")
    if a.json:
        a.json.write_text(json.dumps({"args": vars(a) | {"json": str(a.json)}, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
