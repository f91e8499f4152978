"""What showing a render pass costs in `vkparallax view` (a benchmark, not a test), and that
frames of the image cost what they did: `view --no-vsync --max-frames N` processes under a
display (Xvfb here), each reporting its medians on its exit line (frame, GPU, record), round
by round, interleaved: this tree showing the image, --baseline SRC's tree showing the image
(the order alternating per round), this tree showing `--pass normal`.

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
    trees = {"this": HERE, "baseline": a.baseline.resolve()}
    print("| round | run | frame ms | GPU ms | record ms |\n|---|---|---:|---:|---:|")
    ratios = []
    for r in range(1, a.rounds + 1):
        order = ["baseline", "this"] if r % 2 else ["this", "baseline"]
        got = {name: one(trees[name], a.size, a.frames) for name in order}
        got["this --pass normal"] = one(HERE, a.size, a.frames, "--pass", "normal")
        for name, (f, g, rec) in got.items():
            print(f"| {r} | {name} | {f:.2f} | {g:.2f} | {rec:.2f} |")
        ratios.append(tuple(t / b for t, b in zip(got["this"], got["baseline"], strict=True)))
    for k, what in enumerate(("frame", "GPU", "record")):
        rs = sorted(x[k] for x in ratios)
        print(
            f"this / baseline, image frames, {what}: median {rs[len(rs) // 2]:.2f} "
            f"(rounds {', '.join(f'{x:.2f}' for x in (x[k] for x in ratios))})"
        )


if __name__ == "__main__":
    main()
