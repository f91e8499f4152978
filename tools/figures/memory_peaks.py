"""Peak memory of texture loading, baking and big renders, next to vkparallax.budget's
estimate for the same job (the figures of docs/textures.md, "Large textures and memory").

    python -m tools.figures.memory_peaks --size 4096x2048 [--size 16384x8192] [--keep DIR]

For each size it writes random-noise PNGs (RGB colour, grey height, an RGBA normal+height
map baked from the height; noise, so they do not compress to nothing), then runs each
command in a child process and reads that child's own peak RSS (os.wait4). Prints one row
per command: wall seconds, peak RSS, the estimate, estimate / peak.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from unittest import mock

import numpy as np

ROOT = Path(__file__).resolve().parents[2]

_CHILD = """import sys
from vkparallax.cli import main
rc = main(sys.argv[1:])
hwm = next(ln for ln in open("/proc/self/status") if ln.startswith("VmHWM:"))
sys.stderr.write("\\n" + hwm)
sys.exit(rc)
"""


def peak_of(cmd: list[str]) -> tuple[float, int, int, str]:
    """(wall s, peak RSS bytes, exit code, last stderr line) of `vkparallax cmd` in a child
    process. The peak is the child's own VmHWM: its rusage would include the forked copy
    of the parent (Linux keeps the pre-exec high-water mark)."""
    t0 = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run(
        [sys.executable, "-c", _CHILD, *cmd], capture_output=True, text=True, env=env
    )
    lines = r.stderr.strip().splitlines() or ["VmHWM: 0 kB"]
    hwm = int(lines[-1].split()[1]) * 1024 if lines[-1].startswith("VmHWM") else 0
    msg = next((ln for ln in reversed(lines) if not ln.startswith("VmHWM")), "")
    return time.perf_counter() - t0, hwm, r.returncode, msg


def noise_png(path: Path, w: int, h: int, channels: int, seed: int = 1) -> None:
    """Random 8-bit texels, zlib level 1 (noise does not compress anyway)."""
    from PIL import Image

    a = np.random.default_rng(seed).integers(0, 256, size=(h, w, channels), dtype=np.uint8)
    Image.fromarray(a[..., 0] if channels == 1 else a).save(path, compress_level=1)


def estimate_of(cmd: list[str]) -> int:
    """vkparallax.budget's estimate for a render/bake command line."""
    from vkparallax import budget
    from vkparallax.cli import bake as cli_bake
    from vkparallax.cli import build_parser
    from vkparallax.cli import render as cli_render

    args = build_parser().parse_args(cmd)
    seen: list[budget.Estimate] = []
    with mock.patch.object(budget, "check", seen.append):
        if cmd[0] == "render":
            cli_render.check_size(args)
        else:
            out = args.output or args.input.with_name(f"{args.input.stem}_normal_height.png")
            cli_bake.check_size(args, out, None if args.source == "auto" else args.source)
    return seen[-1].total


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", action="append", default=[], help="WxH of the texture files")
    ap.add_argument("--keep", type=Path, default=None, help="folder for the files (kept)")
    ap.add_argument("--grid", action="append", default=[], help="also render --grid at WxH")
    args = ap.parse_args()
    sizes = args.size or ["4096x2048"]
    folder = args.keep or Path(tempfile.mkdtemp(prefix="vkp-mem-"))
    folder.mkdir(parents=True, exist_ok=True)
    py = [sys.executable, "-m", "vkparallax"]
    print(f"{'command':70s} {'wall s':>7s} {'peak':>9s} {'estimate':>9s} {'est/peak':>8s}")
    jobs: list[list[str]] = [["render", "--size", "64x64", "-o", str(folder / "o.png")]]
    for s in sizes:
        w, h = (int(v) for v in s.split("x"))
        c, g, n = (folder / f"{k}_{s}.png" for k in ("color", "height", "nh"))
        if not c.exists():
            noise_png(c, w, h, 3)
        if not g.exists():
            noise_png(g, w, h, 1, seed=2)
        if not n.exists():
            subprocess.run([*py, "bake", str(g), "-o", str(n)], check=True, capture_output=True)
        o = str(folder / "o.png")
        jobs += [
            ["render", "--color", str(c), "--size", "64x64", "-o", o],
            ["render", "--height", str(g), "--size", "64x64", "-o", o],
            ["render", "--normal", str(n), "--size", "64x64", "-o", o],
            ["bake", str(g), "-o", str(folder / "b.png")],
            ["bake", str(c), "--from", "color", "-o", str(folder / "b.png")],
            ["bake", str(n), "--from", "normal", "-o", str(folder / "b.png")],
        ]
    for s in args.grid:
        jobs.append(["render", "--grid", "--size", s, "-o", str(folder / "g.png")])
    for cmd in jobs:
        wall, peak, rc, err = peak_of(cmd)
        est = estimate_of(cmd)
        shown = " ".join(Path(a).name if "/" in a else a for a in cmd)
        status = "" if rc == 0 else f"  exit {rc}: {err}"
        ratio = est / peak if peak else float("nan")
        print(
            f"{shown:70s} {wall:7.1f} {peak / 1e9:7.2f}GB {est / 1e9:7.2f}GB {ratio:8.2f}{status}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
