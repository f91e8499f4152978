"""`vkparallax render` ends with os._exit once its work is done (cli.entry): what it wrote
is whole -- the image, and the driver's shader cache, whose entries a cold run queues --
and its streams are flushed; other commands and failures exit as before."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from vkparallax import cli


def _run(args: list[str], env: dict, cwd: Path) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "vkparallax", *args]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd, timeout=600)


def _files(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()}


def test_a_render_s_files_and_the_shader_cache_are_whole(tmp_path):
    mesa = tmp_path / "mesa"
    env = dict(os.environ, VKPARALLAX_CACHE=str(tmp_path / "vkp"), MESA_SHADER_CACHE_DIR=str(mesa))
    args = ["render", "--shape", "sphere", "--size", "48x36", "-o", "a.png"]
    first = _run(args, env, tmp_path)
    assert first.returncode == 0 and first.stderr.startswith("wrote "), first.stderr
    cached = _files(mesa)
    assert cached, "the cold run's shaders never reached Mesa's cache"
    second = _run([*args[:-1], "b.png"], env, tmp_path)
    assert second.returncode == 0, second.stderr
    assert _files(mesa) == cached  # (every shader read back: nothing new to write)
    a = np.asarray(Image.open(tmp_path / "a.png"))
    assert a.shape == (36, 48, 4) and np.array_equal(a, np.asarray(Image.open(tmp_path / "b.png")))


def test_an_image_on_stdout_is_flushed_whole_and_failures_exit_as_before(tmp_path):
    env = dict(os.environ, VKPARALLAX_CACHE=str(tmp_path / "vkp"))
    cmd = [sys.executable, "-m", "vkparallax", "render", "--size", "32x24", "-o", "-"]
    out = subprocess.run(cmd, capture_output=True, env=env, cwd=tmp_path, timeout=600)
    assert out.returncode == 0, out.stderr
    (tmp_path / "out.png").write_bytes(out.stdout)
    assert np.asarray(Image.open(tmp_path / "out.png")).shape == (24, 32, 4)
    bad = _run(["render", "--size", "0x3", "-o", "x.png"], env, tmp_path)
    assert bad.returncode == 2 and bad.stderr.startswith("vkparallax: error: ")
    assert not (tmp_path / "x.png").exists()


def test_entry_ends_a_render_with_os_exit_and_the_rest_with_sys_exit(tmp_path, monkeypatch):

    ended = []
    monkeypatch.setattr(cli.os, "_exit", lambda code: ended.append(code) or sys.exit(code))
    # (a process of its own has no other thread by then; this test's worker may keep the pool
    # threads of tests that ran before it)
    monkeypatch.setattr(cli.threading, "active_count", lambda: 1)
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "vkp"))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(
        sys, "argv", ["vkparallax", "render", "--size", "16x12", "-q", "-o", "a.png"]
    )
    with pytest.raises(SystemExit) as done:
        cli.entry()
    assert done.value.code == 0 and ended == [0] and (tmp_path / "a.png").is_file()
    monkeypatch.setattr(sys, "argv", ["vkparallax", "--version"])
    with pytest.raises(SystemExit) as done:
        cli.entry()
    assert done.value.code == 0 and ended == [0]  # (sys.exit: not a device command)
