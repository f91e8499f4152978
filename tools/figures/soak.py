"""The long soak behind docs/performance.md ("The leak"): RSS at the start, after the warm-up
pass and at the end, and MB per 1,000 frames, for

  python -m tools.figures.soak --frames 10000        # the API: every variant/size/material/method
  python -m tools.figures.soak --view --frames 3000  # `vkparallax view --grid` under a private
                                                     # Xvfb with scripted keys (modes, M, G, steps)

Exit status 1 when growth after warm-up exceeds --max-growth MB (default 5)."""

from __future__ import annotations

import argparse
import os
import random
import shutil
import subprocess
import sys
import time

from vkparallax.soak import rss_mb, soak

KEYS = ["1", "3", "0", "2", "m", "g", "Right", "Left", "Up", "Down", "s", "n", "Tab"]


def api(frames: int) -> tuple[float, float, float]:
    def tick(k: int, mb: float) -> None:
        print(f"  frame {k:6d}: RSS {mb:7.1f} MB", flush=True)

    r = soak(frames, every=max(500, frames // 20), tick=tick)
    return r.start_mb, r.warm_mb, r.end_mb


def _xvfb() -> tuple[subprocess.Popen, dict]:
    n = random.randrange(300, 3000)
    proc = subprocess.Popen(
        ["Xvfb", f":{n}", "-screen", "0", "1280x720x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    env = dict(os.environ, DISPLAY=f":{n}")
    for _ in range(200):
        if (
            subprocess.run(
                ["xdotool", "getdisplaygeometry"], env=env, capture_output=True
            ).returncode
            == 0
        ):
            return proc, env
        time.sleep(0.05)
    proc.kill()
    raise SystemExit("could not start Xvfb")


def view(frames: int) -> tuple[float, float, float]:
    if not (shutil.which("Xvfb") and shutil.which("xdotool")):
        raise SystemExit("needs Xvfb and xdotool (apt-get install xvfb xdotool)")
    xvfb, env = _xvfb()
    cmd = [sys.executable, "-m", "vkparallax", "view", "--grid", "--size", "400x300"]
    cmd += ["--no-vsync", "--max-frames", str(frames)]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, text=True)
    try:
        time.sleep(1.0)
        start = rss_mb(proc.pid)  # the window is up, nothing compiled yet
        time.sleep(8)  # every pipeline of the grid built and JIT-compiled
        warm = end = rss_mb(proc.pid)
        rng = random.Random(7)
        while proc.poll() is None:
            subprocess.run(
                [
                    "xdotool",
                    "search",
                    "--name",
                    "vkparallax view",
                    "windowactivate",
                    "--sync",
                    "key",
                    rng.choice(KEYS),
                ],
                env=env,
                capture_output=True,
            )
            try:
                end = rss_mb(proc.pid)
            except (OSError, RuntimeError):
                break
            print(f"  RSS {end:7.1f} MB", flush=True)
            time.sleep(0.3)
        proc.wait(60)
        print(proc.stdout.read().strip().splitlines()[-1])
        return start, warm, end
    finally:
        if proc.poll() is None:
            proc.kill()
        xvfb.terminate()


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--frames", type=int, default=10000)
    p.add_argument("--view", action="store_true", help="soak `vkparallax view` instead of the API")
    p.add_argument("--max-growth", type=float, default=5.0, metavar="MB")
    args = p.parse_args()
    t0 = time.perf_counter()
    start, warm, end = (view if args.view else api)(args.frames)
    grown = end - warm
    what = "view --grid" if args.view else "API"
    print(
        f"soak ({what}, {args.frames} frames, {time.perf_counter() - t0:.0f} s): RSS start "
        f"{start:.1f} MB, after warm-up {warm:.1f} MB, end {end:.1f} MB: {grown:+.1f} MB, "
        f"{1000 * grown / args.frames:+.2f} MB per 1000 frames"
    )
    return 0 if grown <= args.max_growth else 1


if __name__ == "__main__":
    sys.exit(main())
