"""SIGINT, SIGTERM and SIGHUP -- Ctrl-C, `timeout`, `kill`, systemd, `docker stop` -- stop every
long-running command cleanly (SPEC §4): exit 128 + the signal (130, 143, 129), nothing partial
left (no hidden temp file, no half-written output), and bench keeps the points it measured.
Each command runs in a subprocess and gets the signal at a chosen moment: while it starts,
and while it writes its output (the moment its temp file appears)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

SIGNALS = [signal.SIGINT, signal.SIGTERM, signal.SIGHUP]
IDS = [s.name for s in SIGNALS]


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    # SIGINT may be inherited as ignored (a background job in CI): give the child the default.
    return subprocess.Popen(
        [sys.executable, "-m", "vkparallax", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _wait_for(pred, timeout: float = 60.0, proc: subprocess.Popen | None = None) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        if proc is not None and proc.poll() is not None:
            return False
        time.sleep(0.002)
    return False


def _status_bit(pid: int, field: str, sig: int) -> bool:
    """Whether signal `sig` is in the process's SigCgt/SigIgn/SigBlk mask (/proc/PID/status)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return bool(int(line.split()[1], 16) >> (sig - 1) & 1)
    except OSError:
        pass
    return False


def _handling(proc: subprocess.Popen, sig: int) -> bool:
    """True once the child catches `sig` (vkparallax installed its handler), however slowly a
    loaded machine starts Python. (Not for SIGINT: Python catches it from its start-up on.)"""
    return _wait_for(lambda: _status_bit(proc.pid, "SigCgt", sig), proc=proc)


def _temps(folder: Path) -> list[Path]:
    return [p for p in folder.iterdir() if p.name.startswith(".")]


def _finish(proc: subprocess.Popen, sig: int) -> tuple[int, str]:
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    return proc.returncode, err


BIG_RENDER = [
    "render",
    "--size",
    "2400x2400",
    "--material",
    "noise",
    "-o",
    "big.png",
    "--png-level",
    "9",
]
"""(zlib level 9: a write of ~1 s to stop in; the default fpng writes this in ~30 ms)"""


@pytest.mark.parametrize("sig", SIGNALS, ids=IDS)
def test_render_stopped_while_writing_leaves_nothing(sig, tmp_path):
    proc = _start(BIG_RENDER, tmp_path)
    assert _wait_for(lambda: _temps(tmp_path), proc=proc), "the PNG write never started"
    code, err = _finish(proc, sig)
    assert code == 128 + sig, err  # the PNG write of this size takes ~1 s
    assert err.strip().splitlines()[-1].startswith("vkparallax: "), err
    assert "Traceback" not in err
    assert not (tmp_path / "big.png").exists() and not _temps(tmp_path), list(tmp_path.iterdir())


@pytest.mark.parametrize("sig", SIGNALS, ids=IDS)
def test_render_stopped_while_starting(sig, tmp_path):
    proc = _start(BIG_RENDER, tmp_path)
    # Once its handlers are installed (SIGHUP's is the second of three, SIGINT's follows at
    # once) it is importing and opening the device. Not after a fixed sleep: on a loaded
    # machine Python itself may not have started by then, and the kernel's default ends it.
    assert _handling(proc, signal.SIGHUP), proc.communicate()
    time.sleep(0.05)
    code, err = _finish(proc, sig)
    assert code == 128 + sig, err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_bake_stopped_while_writing_leaves_nothing(sig, tmp_path):
    import numpy as np
    from PIL import Image

    rng = np.random.default_rng(3)
    Image.fromarray(rng.integers(0, 65535, (1536, 1536), dtype=np.uint16)).save(tmp_path / "h.png")
    proc = _start(["bake", "h.png", "-o", "nh.png", "--height-out", "hh.png"], tmp_path)
    assert _wait_for(lambda: _temps(tmp_path), proc=proc), "the bake never started writing"
    code, err = _finish(proc, sig)
    assert code == 128 + sig, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["h.png"]  # both outputs or neither


@pytest.mark.parametrize("sig", SIGNALS, ids=IDS)
def test_bench_stopped_keeps_its_points(sig, tmp_path):
    args = [
        "bench", "--sizes", "64x48,1600x1200", "--steps", "4,8,16,32", "--methods", "pom",
        "--modes", "3", "--views", "down", "--repeat", "30", "--warmup", "1", "--no-peer",
        "--no-reference", "--no-quality", "--no-targets", "--no-progress", "--out", "bo",
    ]  # fmt: skip
    proc = _start(args, tmp_path)
    first_row = []

    def a_row_printed() -> bool:
        line = proc.stdout.readline()
        first_row.append(line)
        return line.startswith("64x48")

    assert _wait_for(a_row_printed, proc=proc), "".join(first_row)
    code, err = _finish(proc, sig)
    assert code == 128 + sig, err
    doc = json.loads((tmp_path / "bo" / "bench.json").read_text())
    assert doc["interrupted"] and 1 <= doc["points_measured"] < doc["points_planned"]
    rows = (tmp_path / "bo" / "bench.csv").read_text().splitlines()
    assert len(rows) == 1 + doc["points_measured"]
    assert not [p for p in (tmp_path / "bo").iterdir() if p.name.startswith(".")]


def test_nohup_keeps_sighup_ignored(tmp_path):
    """A parent that ignores SIGHUP (nohup) is obeyed: the hang-up does not stop the render."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "vkparallax", "render", "--size", "64x48", "-o", "a.png"],
        cwd=tmp_path,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGHUP, signal.SIG_IGN),
    )
    time.sleep(0.3)
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGHUP)
    assert proc.wait(timeout=60) == 0, proc.stderr.read()
    assert (tmp_path / "a.png").exists()


def test_a_sigterm_inherited_as_ignored_still_stops_the_command(tmp_path):
    """A parent that ignores SIGTERM (say one that was itself stopped once, ignoring further
    stops during its clean-up) must not make the command unstoppable by `kill`."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "vkparallax", *BIG_RENDER],
        cwd=tmp_path,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGTERM, signal.SIG_IGN),
    )
    try:
        assert _handling(proc, signal.SIGTERM), "SIGTERM stayed ignored"
        code, err = _finish(proc, signal.SIGTERM)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert code == 143, err
    assert list(tmp_path.iterdir()) == []


_DISPOSITION = "import signal as s; print(int(s.getsignal(s.SIGTERM)), int(s.getsignal(s.SIGHUP)))"


def test_after_a_stop_children_get_the_default_signals():
    """A first stop silences further ones with a Python handler, not SIG_IGN, which a child
    started during the clean-up would inherit (and keep: it could not be stopped)."""
    from vkparallax import signals

    signals.install()
    try:
        with pytest.raises(signals.Stopped):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1)
        assert signal.getsignal(signal.SIGTERM) is not signal.SIG_IGN
        os.kill(os.getpid(), signal.SIGTERM)  # a second stop: ignored
        time.sleep(0.05)
        child = subprocess.run(
            [sys.executable, "-c", _DISPOSITION], capture_output=True, text=True, timeout=60
        )
        assert child.stdout.split() == [str(int(signal.SIG_DFL))] * 2, child.stdout
    finally:
        signals.install()  # re-arm


def test_a_stop_lost_in_a_callback_is_raised_by_the_next_held_block():
    """CPython cannot raise a handler's exception inside a C callback (or a __del__): it
    reports it as unraisable and goes on. That stop is kept and raised before any output."""
    cffi = pytest.importorskip("cffi")
    from vkparallax import signals

    ffi = cffi.FFI()

    @ffi.callback("int(int)")
    def callback(x: int) -> int:
        os.kill(os.getpid(), signal.SIGTERM)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 1:  # the handler runs in here; its raise is swallowed
            pass
        return x

    signals.install()
    try:
        assert callback(7) == 0  # cffi's default result: the exception did not get out
        with pytest.raises(signals.Stopped) as e:
            with signals.held():
                pytest.fail("the block ran after a stop")
        assert e.value.signum == signal.SIGTERM
    finally:
        signals.install()


def test_a_signal_inside_held_is_raised_at_its_end():
    """signals.held() defers a stop to the end of its block (a Python-level deferral: the
    kernel may deliver the signal to any thread, see signals.py)."""
    from vkparallax import signals

    signals.install()
    order = []
    with pytest.raises(signals.Stopped) as e:
        with signals.held():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)  # the handler has run by now: it only recorded the signal
            order.append("block finished")
    assert order == ["block finished"] and e.value.signum == signal.SIGTERM
    signals.install()  # re-arm (one stop silences further TERM/HUP)


# A Ctrl-C while the subcommands' modules are imported: numpy's C import turns the
# KeyboardInterrupt into an ImportError (seen as exit 1, "internal error: ImportError ...
# PyCapsule_Import could not import module 'datetime'", in 1 of 60 runs). The stand-in below
# does what such an import does, deterministically.
_IMPORT_SWALLOWS_INTERRUPT = """
import os, signal, sys
import vkparallax.cli as cli
real = cli.build_parser
def build_parser(*a):
    try:
        os.kill(os.getpid(), signal.SIGINT)  # the handler's exception lands in here
    except KeyboardInterrupt:
        raise ImportError("could not import module 'datetime'") from None
    return real(*a)
cli.build_parser = build_parser
sys.exit(cli.main(["materials"]))
"""


def test_interrupt_while_importing_is_an_interrupt(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-c", _IMPORT_SWALLOWS_INTERRUPT],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert proc.returncode == 130, proc.stderr
    assert proc.stderr.strip() == "vkparallax: interrupted", proc.stderr
    assert proc.stdout == ""  # the command did not run
