"""Where a command's words go (docs/cli.md): results meant to be piped or read by a program
(a devices list, compare's figures, bench's tables, the materials list, an image written to
`-o -`) go to stdout; status -- "wrote x.png", what is being read, progress -- goes to stderr,
so that `vkparallax render -o - | display` and `vkparallax compare a b > figures.txt` stay
clean. -q drops the status lines, -v adds detail lines (the device chosen, timings).

One process runs one command, so the level is module state, set once by the CLI's main (a
low module: the view and the library parts that print status use it too)."""

from __future__ import annotations

import sys

_level = 1
"""0: -q (errors only), 1: status lines (the default), 2+: -v detail."""


def configure(quiet: bool = False, verbose: int = 0) -> None:
    """Set the level from -q/-v (-q wins over -v)."""
    global _level
    _level = 0 if quiet else 1 + max(0, int(verbose))


def level() -> int:
    """0 with -q, 1 by default, 2 or more with -v."""
    return _level


def quiet() -> bool:
    return _level == 0


def status(text: str) -> None:
    """A status line on stderr ("wrote x.png"), unless -q."""
    if _level >= 1:
        print(text, file=sys.stderr, flush=True)


_warnings: list[str] = []


def warning(text: str) -> None:
    """A warning line on stderr (a status line: not with -q), also kept for `take_warnings`:
    a batch worker sends its job's warnings to the batch, which says each once."""
    _warnings.append(text)
    status(text)


def take_warnings() -> list[str]:
    """The warnings said since the last call (and forget them)."""
    out = list(_warnings)
    _warnings.clear()
    return out


def detail(text: str) -> None:
    """A detail line on stderr, only with -v."""
    if _level >= 2:
        print(text, file=sys.stderr, flush=True)


def result(text: str = "") -> None:
    """A line of the command's result, on stdout (never silenced: it is what was asked)."""
    print(text, file=sys.stdout)
