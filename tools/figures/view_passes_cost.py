"""What showing a render pass costs in `vkparallax view` (a benchmark, not a test), and that
frames of the image cost what they did: `view --no-vsync --max-frames N` processes under a
display (Xvfb here), each reporting its medians on its exit line (frame, GPU, record), round
by round, interleaved (bench/harness.py): this tree showing the image, --baseline SRC's tree
showing the image, this tree showing `--pass normal`.

    DISPLAY=:N python -m tools.figures.view_passes_cost --baseline SRC [--rounds 5]
        [--size 320x240] [--frames 200]

SRC is another source tree (e.g. `git archive COMMIT vkparallax spirv | tar -x -C SRC`),
imported in its own process from PYTHONPATH (run this from a folder holding no vkparallax).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

from vkparallax.bench.harness import Case, Metrics, interleaved

LINE = re.compile(r"view: \d+ frames; median ms: frame ([\d.]+), GPU ([\d.]+).* record ([\d.]+)")
HERE = Path(__file__).resolve().parents[2]


def one(tree: Path, size: str, frames: int, *flags: str) -> tuple[float, float, float]:
    """(frame, GPU, record) median ms of one `view` process importing vkparallax from tree."""
    code = (
        "import sys, vkparallax; "
        f"assert vkparallax.__file__.startswith({str(tree)!r}), vkparallax.__file__; "
        "from vkparallax.cli import main; sys.exit(main(sys.argv[1:]))"
    )
    argv = ["view", "--no-vsync", "--size", size, "--max-frames", str(frames), *flags]
    env = dict(os.environ, PYTHONPATH=str(tree))
    r = subprocess.run(
        [sys.executable, "-c", code, *argv], env=env, capture_output=True, text=True, cwd="/"
    )
    m = LINE.search(r.stderr)
    if r.returncode != 0 or m is None:
        raise SystemExit(f"view under {tree} failed ({r.returncode}): {r.stderr.strip()[-300:]}")
    return float(m[1]), float(m[2]), float(m[3])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--baseline", type=Path, required=True, metavar="SRC")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--size", default="320x240")
    p.add_argument("--frames", type=int, default=200)
    a = p.parse_args()
    base = a.baseline.resolve()

    def case(tree: Path, *flags: str) -> Case:
        def run() -> Metrics:
            f, g, rec = one(tree, a.size, a.frames, *flags)
            return {"frame": f, "gpu": g, "record": rec}

        return run

    cases = {
        "this": case(HERE),
        "baseline": case(base),
        "this --pass normal": case(HERE, "--pass", "normal"),
    }
    rounds = interleaved(cases, 0, a.rounds)
    print("| round | run | frame ms | GPU ms | record ms |\n|---|---|---:|---:|---:|")
    for name in cases:
        per_round = zip(*(rounds.values(name, m) for m in ("frame", "gpu", "record")), strict=True)
        for r, (f, g, rec) in enumerate(per_round, 1):
            print(f"| {r} | {name} | {f:.2f} | {g:.2f} | {rec:.2f} |")
    for what in ("frame", "gpu", "record"):
        print(
            f"this / baseline, image frames, {what}: median of the per-round ratios "
            f"{rounds.ratio('this', 'baseline', what):.2f}"
        )


if __name__ == "__main__":
    main()
