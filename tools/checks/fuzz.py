"""Run the fuzz tests (tests/test_fuzz_*.py): as `make test` does (the bounded `ci` profile),
or with `--long` for a given time, round after round, each round a fresh random seed and
VKPARALLAX_FUZZ_EXAMPLES examples per target (the `long` profile, tests/fuzzprofile.py).

    python -m tools.checks.fuzz                      # the ci profile, once
    python -m tools.checks.fuzz --long --minutes 10  # the long profile for 10 minutes

Each round's seed, outcome and time is printed; the first failing round stops the run (its
seed reproduces it: `--seed N --rounds 1`). Run with LP_NUM_THREADS=1 on a shared machine."""

from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TARGETS = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "tests").glob("test_fuzz_*.py"))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--long", action="store_true", help="the long profile (random seeds)")
    p.add_argument("--minutes", type=float, default=10.0, help="with --long: run this long")
    p.add_argument("--rounds", type=int, default=0, help="with --long: at most this many rounds")
    p.add_argument("--examples", type=int, default=300, help="with --long: examples a target")
    p.add_argument("--seed", type=int, default=None, help="the first round's seed")
    p.add_argument("targets", nargs="*", default=TARGETS, help="test files (default: all)")
    args = p.parse_args(argv)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args.targets]
    if not args.long:
        return subprocess.call(cmd, cwd=ROOT, env=env)
    env.update(VKPARALLAX_FUZZ="long", VKPARALLAX_FUZZ_EXAMPLES=str(args.examples))
    seed = random.randrange(2**32) if args.seed is None else args.seed
    t0, rounds = time.monotonic(), 0
    while time.monotonic() - t0 < args.minutes * 60 and (not args.rounds or rounds < args.rounds):
        start = time.monotonic()
        rc = subprocess.call([*cmd, f"--hypothesis-seed={seed}"], cwd=ROOT, env=env)
        rounds += 1
        print(
            f"fuzz: round {rounds} seed {seed}: {'ok' if rc == 0 else f'FAILED (rc {rc})'} "
            f"in {time.monotonic() - start:.0f} s ({(time.monotonic() - t0) / 60:.1f} min total)",
            flush=True,
        )
        if rc != 0:
            return rc
        seed = random.randrange(2**32)
    return 0


if __name__ == "__main__":
    sys.exit(main())
