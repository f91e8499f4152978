"""Batch throughput: jobs/s of `vkparallax batch` for several workers x lavapipe-threads
splits of the same cores, and the Ray executor against local workers (BENCHMARKS.md, "Batch").

Every configuration renders the same N jobs (1920x1080 by default, the default scene, mode 3,
pom, bricks; each job its own light direction, so consecutive jobs differ) into PNGs, as a
batch does (`--materials` cycles several: each worker then builds each material once).
Configurations run in interleaved rounds (A B C, A B C, ...), so a load change on a shared
machine hits all of them alike; the figure is the median over rounds. Throughput is
steady state: each worker's first job (process start, material build, shader JIT) is left
out -- jobs/s = jobs finished after every worker finished its first / the time they took;
the whole batch's wall time, start-up included, is printed next to it.

    # this machine (2 cores): 1 worker x 2 threads vs 2 x 1, and Ray 2 x 1 vs local 2 x 1
    python -m tools.figures.batch_scaling --configs 1x2,2x1 --ray-configs 2x1 --jobs 16
    # 16 cores (lavapipe carried along: tools/figures/device_bench.sh fetch):
    python -m tools.figures.batch_scaling --configs 1x16,4x4,16x1 --ray-configs 4x4 \\
        --jobs 64 --json batch_scaling.json

Ray configurations run on a local Ray cluster started once (loopback only, as `vkparallax
batch --ray local` starts it); each is compared with the local configuration of the same
split measured in the same rounds.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from vkparallax.batch import Options, load_jobs, run_batch
from vkparallax.batch.executor import cores
from vkparallax.bench.harness import Case, Metrics, Rounds, finite, interleaved
from vkparallax.bench.system import machine, machine_line


def jobs_file(folder: Path, n: int, size: str, materials: list[str], fmt: str) -> Path:
    """N jobs: the materials in turn, each job with its own light direction (so no two
    consecutive frames are the same scene); the default view, as BENCHMARKS.md's throughput
    figures. `fmt`: an extension, with `@LEVEL` a PNG level (`png@6`: Pillow's zlib 6, the
    old default)."""
    ext, _, level = fmt.partition("@")
    lines = [f'[defaults]\nsize = "{size}"\nmode = 3\nmethod = "pom"\n']
    if level:
        lines[0] += f'png_level = "{level}"\n'
    for i in range(n):
        a = 2 * math.pi * i / n
        light = [round(0.6 * math.cos(a), 4), 1.0, round(0.6 * math.sin(a), 4)]
        m = materials[i % len(materials)]
        lines.append(f'[[job]]\noutput = "{i:04d}.{ext}"\nmaterial = "{m}"')
        lines.append(f"light = {json.dumps(light)}")
    path = folder / f"jobs-{ext}-{level or 'default'}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def split(text: str) -> tuple[int, int]:
    w, t = (int(x) for x in text.lower().split("x"))
    return w, t


def measure(jobs: Path, workers: int, threads: int, ray: bool, device: str) -> dict:
    out = Path(tempfile.mkdtemp(prefix="vkparallax-scaling-"))
    done: list[tuple[float, int]] = []
    os.environ["LP_NUM_THREADS"] = str(threads)
    t0 = time.perf_counter()
    try:
        res = run_batch(
            load_jobs(jobs),
            Options(
                outdir=out,
                workers=workers,
                ray="" if ray else None,
                device=device,
                progress=False,
                on_event=lambda kind, **kw: (
                    done.append((time.perf_counter(), kw.get("slot"))) if kind == "done" else None
                ),
            ),
        )
    finally:
        shutil.rmtree(out, ignore_errors=True)
    wall = time.perf_counter() - t0
    if res.exit_code != 0:
        bad = next(r for r in res.records if r.status != "ok")
        raise SystemExit(f"batch failed ({workers}x{threads}, ray={ray}): {bad.job}: {bad.error}")
    first: dict[int, float] = {}
    for t, slot in done:
        first.setdefault(slot, t)
    start = max(first.values())  # every worker has finished its warm-up job
    after = [t for t, _ in done if t > start]
    steady = len(after) / (after[-1] - start) if after else float("nan")
    render = [r.wall_ms for r in res.records if r.wall_ms is not None]
    whole = [r.job_ms for r in res.records if r.job_ms is not None]
    return {
        "jobs_per_s": steady,
        "wall_s": wall,
        "jobs": len(done),
        "steady_jobs": len(after),
        "render_ms": statistics.median(render) if render else float("nan"),
        "job_ms": statistics.median(whole) if whole else float("nan"),
    }


KEYS = ("jobs_per_s", "wall_s", "jobs", "steady_jobs", "render_ms", "job_ms")
"""What `measure` returns for one run (and the JSON keeps per round). render_ms: a job's
render and readback in its worker, median over the batch's jobs; job_ms: the same job from
its start in the worker to its files committed -- with the output pipeline that includes
the time its files waited while the next job rendered."""


def _paired(results: Rounds, a: tuple, b: tuple) -> float:
    """Median over rounds of a's jobs/s / b's jobs/s, each ratio from one round (the two ran
    back to back, so a load change between rounds cancels)."""
    return results.ratio(a, b, "jobs_per_s") or float("nan")


def report(fmt: str, runs: list, results: Rounds, args: argparse.Namespace, c: int) -> None:
    med = {r: results.must(r, "jobs_per_s") for r in runs}
    print(
        f"\n{args.jobs} jobs of {args.size} pom to .{fmt} on {c} cores, {args.rounds} rounds "
        "(jobs/s: median and range over rounds; ratio: median of the per-round ratios)"
    )
    print(machine_line())
    print(f"{'executor':8} {'workers x threads':>18} {'jobs/s':>8} {'range':>15} {'vs first':>9}")
    for r in runs:
        _, w, t, ray = r
        per = finite(results.values(r, "jobs_per_s"))
        lo, hi = min(per), max(per)
        print(
            f"{'ray' if ray else 'local':8} {f'{w} x {t}':>18} {med[r]:8.2f} "
            f"{f'{lo:.2f}-{hi:.2f}':>15} {_paired(results, r, runs[0]):8.2f}x"
        )
    best = max((r for r in runs if not r[3]), key=lambda r: _paired(results, r, runs[0]))
    print(
        f"best local split {best[1]}x{best[2]}: {_paired(results, best, runs[0]):.2f}x the "
        f"single-process throughput ({runs[0][1]}x{runs[0][2]}); target >= 1.6x at 16 cores"
    )
    for r in runs:
        if r[3]:
            over = _paired(results, (r[0], r[1], r[2], False), r) - 1
            print(
                f"ray {r[1]}x{r[2]} vs local {r[1]}x{r[2]}: overhead {over * 100:+.1f}% "
                "(target <= 10%)"
            )


def main() -> int:
    c = cores()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    default = [f"1x{c}", *([f"{c // 4}x4"] if c >= 8 else []), f"{c}x1"]
    ap.add_argument("--configs", default=",".join(dict.fromkeys(default)), help="WxT,...")
    ap.add_argument("--ray-configs", default="", help="WxT,... also run on a local Ray cluster")
    ap.add_argument("--jobs", type=int, default=max(16, 4 * c), help="jobs per batch")
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds (median)")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--materials", default="bricks", help="NAME,... cycled over the jobs")
    ap.add_argument(
        "--formats",
        default="png,bmp",
        help="output formats, each a separate table: png (zlib: encoding costs more than a "
        "1080p render) and bmp (no compression: the render's own scaling)",
    )
    ap.add_argument("--json", type=Path, default=None, help="save the raw figures")
    args = ap.parse_args()
    local = [split(x) for x in args.configs.split(",") if x]
    rays = [split(x) for x in args.ray_configs.split(",") if x]
    if rays:
        try:
            import ray  # noqa: F401
        except ImportError:
            print("ray is not installed here: the Ray rows are skipped", file=sys.stderr)
            rays = []
    for w, t in rays:
        if (w, t) not in local:
            local.append((w, t))
    formats = [f.strip().lstrip(".") for f in args.formats.split(",") if f.strip()]
    runs = [(f, w, t, False) for f in formats for w, t in local]
    runs += [(f, w, t, True) for f in formats for w, t in rays]
    folder = Path(tempfile.mkdtemp(prefix="vkparallax-scaling-jobs-"))
    mats = args.materials.split(",")
    jobs = {f: jobs_file(folder, args.jobs, args.size, mats, f) for f in formats}
    connection = None
    if rays:
        from vkparallax.batch.cluster import connect

        connection = connect("local", num_cpus=c)
    saved = os.environ.get("LP_NUM_THREADS")
    results: Rounds[tuple] = Rounds()

    def run(r: tuple) -> Case:
        def one() -> Metrics:
            fmt, w, t, ray = r
            x = measure(jobs[fmt], w, t, ray, args.device)
            print(
                f"round {len(results.values(r)) + 1}: .{fmt} {'ray' if ray else 'local'} "
                f"{w}x{t}: {x['jobs_per_s']:.2f} jobs/s, batch {x['wall_s']:.1f} s, per job "
                f"render {x['render_ms']:.1f} ms of {x['job_ms']:.1f} ms",
                file=sys.stderr,
                flush=True,
            )
            return x

        return one

    try:  # rounds of every configuration in turn (each run's first jobs are its warm-up)
        interleaved({r: run(r) for r in runs}, 0, args.rounds, into=results)
    finally:
        if saved is None:
            os.environ.pop("LP_NUM_THREADS", None)
        else:
            os.environ["LP_NUM_THREADS"] = saved
        if connection is not None:
            from vkparallax.batch.cluster import disconnect

            disconnect(connection)
        shutil.rmtree(folder, ignore_errors=True)
    for fmt in formats:
        report(fmt, [r for r in runs if r[0] == fmt], results, args, c)
    if len(formats) > 1:  # each format against the last, config by config, round by round
        last = formats[-1]
        print(f"\nthroughput against .{last} (median of the per-round ratios, same config):")
        for fmt in formats[:-1]:
            for w, t in local:
                ratio = _paired(results, (fmt, w, t, False), (last, w, t, False))
                print(f"  .{fmt} {w}x{t}: {ratio:.2f}x .{last}")
    if args.json:
        raw = [
            {
                "format": f,
                "executor": "ray" if ray else "local",
                "workers": w,
                "threads": t,
                "rounds": [
                    {k: results.values((f, w, t, ray), k)[i] for k in KEYS}
                    for i in range(len(results.values((f, w, t, ray))))
                ],
            }
            for (f, w, t, ray) in runs
        ]
        meta = {"cores": c, "jobs": args.jobs, "size": args.size, "device": args.device}
        meta["machine"] = machine()
        meta["materials"] = args.materials
        args.json.write_text(json.dumps({**meta, "results": raw}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
