"""The README's examples run as written: its Python blocks are executed, its shell blocks run
in a scratch folder (with `docs/` of this repository beside them, as from a checkout), and its
console transcripts must print what they show. A block that cannot run here (it needs a
display, the network or a cluster, or it is the suite itself) is marked
`<!-- norun: why -->` on the line before it; only those are left out."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"

_BLOCK = re.compile(r"^```(\w*)\n(.*?)^```$", re.M | re.S)
_NORUN = re.compile(r"<!-- norun: (\S[^>]*?) -->\s*$")


def blocks() -> list[tuple[int, str, str, str | None]]:
    """(line, language, code, why not run or None) of every fenced block of the README."""
    text = README.read_text(encoding="utf-8")
    out = []
    for m in _BLOCK.finditer(text):
        line = text.count("\n", 0, m.start()) + 1
        before = text[: m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        why = _NORUN.search(before)
        out.append((line, m.group(1), m.group(2), why.group(1) if why else None))
    return out


def _cases(*languages: str) -> list:
    """The blocks in `languages` that are not marked norun (those are not collected)."""
    return [
        pytest.param(code, id=f"line{line}")
        for line, lang, code, why in blocks()
        if lang in languages and why is None
    ]


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    """A scratch folder with the repository's docs/, a `vkparallax` command on PATH that runs
    this checkout, and it as the working directory."""
    (tmp_path / "docs").symlink_to(ROOT / "docs")
    bin_dir = tmp_path / ".bin"
    bin_dir.mkdir()
    shim = bin_dir / "vkparallax"
    shim.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m vkparallax "$@"\n')
    shim.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_runnable_blocks_are_collected():
    runnable = [b for b in blocks() if b[3] is None and b[1] in ("sh", "python", "console")]
    assert len(runnable) >= 6 and {b[1] for b in runnable} == {"sh", "python", "console"}


def test_readme_opens_with_the_two_commands():
    line, lang, code, _ = blocks()[0]
    assert lang == "sh"
    assert [c.split("#")[0].strip() for c in code.splitlines()] == ["make demo", "make test"]


def test_every_norun_block_says_why():
    marked = [(line, why) for line, _, _, why in blocks() if why is not None]
    text = README.read_text(encoding="utf-8")
    markers = re.findall(r"^<!-- norun:", text, re.M)
    assert len(marked) == len(markers), "a norun marker not right before a block"
    assert all(len(why) >= 10 for _, why in marked), marked


@pytest.mark.parametrize("code", _cases("python"))
def test_python_block_runs(scratch, code):
    exec(compile(code, str(README), "exec"), {"__name__": "readme"})


@pytest.mark.parametrize("code", _cases("sh"))
def test_shell_block_runs(scratch, code):
    r = subprocess.run(
        ["bash", "-e", "-o", "pipefail", "-c", code],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, f"{code}\n-> exit {r.returncode}\n{r.stderr[-2000:]}"


def _transcript(code: str) -> list[tuple[str, list[str]]]:
    """A console block as (command, the lines it prints)."""
    out: list[tuple[str, list[str]]] = []
    for line in code.splitlines():
        if line.startswith("$ "):
            out.append((line[2:], []))
        else:
            out[-1][1].append(line)
    return out


@pytest.mark.parametrize("code", _cases("console"))
def test_console_block_prints_what_it_shows(scratch, code):
    steps = _transcript(code)
    script = "".join(
        f'{cmd} 2>&1; __rc=$?; echo "@@@ {i}"; (exit $__rc)\n' for i, (cmd, _) in enumerate(steps)
    )
    r = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=600)
    printed = re.split(r"^@@@ \d+\n", r.stdout, flags=re.M)[: len(steps)]
    for (cmd, want), got in zip(steps, printed, strict=True):
        assert got.splitlines() == want, f"$ {cmd}"
