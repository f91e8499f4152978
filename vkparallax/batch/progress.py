"""Progress of a batch: on a terminal one bar over the jobs (ok / failed so far) with a status
line per worker under it (its pid and the job it renders); elsewhere (a log, CI) no bar,
only a line per failure or retry as it happens. The final counts are the command's to print."""

from __future__ import annotations

import sys


class Progress:
    """enabled None: a bar only when stderr is a terminal."""

    def __init__(self, total: int, slots: int, *, enabled: bool | None = None) -> None:
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.ok = self.failed = 0
        self._bar = None
        self._lines: list = []
        if not self.enabled:
            return
        from tqdm import tqdm

        self._bar = tqdm(total=total, desc="jobs", unit="job", file=sys.stderr, dynamic_ncols=True)
        self._lines = [
            tqdm(
                total=0,
                position=k + 1,
                bar_format="{desc}",
                file=sys.stderr,
                leave=False,
                dynamic_ncols=True,
            )
            for k in range(slots)
        ]
        for k in range(slots):
            self.worker(k, "starting")

    def worker(self, slot: int, text: str) -> None:
        """One worker's status line."""
        if self._bar is not None and slot < len(self._lines):
            self._lines[slot].set_description_str(f"  worker {slot}: {text}")

    def done(self, ok: bool) -> None:
        """One job finished (ok or failed)."""
        if ok:
            self.ok += 1
        else:
            self.failed += 1
        if self._bar is not None:
            self._bar.set_postfix_str(f"ok {self.ok}, failed {self.failed}", refresh=False)
            self._bar.update(1)

    def note(self, line: str) -> None:
        """A line that stays (a failure, a retry), above the bar on a terminal."""
        if self._bar is not None:
            self._bar.write(line, file=sys.stderr)
        else:
            print(line, file=sys.stderr, flush=True)

    def close(self) -> None:
        for b in self._lines:
            b.close()
        if self._bar is not None:
            self._bar.close()
        self._lines, self._bar = [], None
