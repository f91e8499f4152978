"""The on-disk VkPipelineCache (vk/pipeline_cache.py): the file is per device,
its header must name this device or it is ignored, a bad file is no error, the data is
written atomically when the context closes, and the switch turns it off."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vkparallax.render import Renderer
from vkparallax.scene import Scene
from vkparallax.vk import pipeline_cache as pc


@pytest.fixture
def cache_home(tmp_path, monkeypatch):
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path))
    monkeypatch.delenv(pc.ENV, raising=False)
    return tmp_path


def _header(vendor: int, device: int, uuid: bytes, version: int = 1) -> bytes:
    return struct.pack("<IIII16s", 32, version, vendor, device, uuid)


def test_the_header_must_name_this_device():
    u = bytes(range(16))
    good = _header(0x10DE, 0x2335, u) + b"payload"
    assert pc.valid_header(good, 0x10DE, 0x2335, u)
    assert not pc.valid_header(good, 0x10DE, 0x2336, u)  # another device
    assert not pc.valid_header(good, 0x1002, 0x2335, u)  # another vendor
    assert not pc.valid_header(good, 0x10DE, 0x2335, bytes(16))  # another driver build
    assert not pc.valid_header(_header(0x10DE, 0x2335, u, version=2), 0x10DE, 0x2335, u)
    assert not pc.valid_header(good[:31], 0x10DE, 0x2335, u)  # short
    assert not pc.valid_header(b"", 0x10DE, 0x2335, u)


def _render(materials) -> np.ndarray:
    with Renderer() as r:
        return r.render(Scene(width=32, height=24), materials["bricks"])


def test_a_bad_file_is_ignored(cache_home, materials):
    want = _render(materials)
    with Renderer() as r:
        path = pc.cache_file(r.ctx)
    path.parent.mkdir(parents=True)
    for junk in (b"", b"not a cache", _header(1, 2, bytes(16)) + b"x" * 100):
        path.write_bytes(junk)
        assert np.array_equal(_render(materials), want)


def test_the_data_is_saved_atomically_on_close(cache_home, materials, monkeypatch):
    with Renderer() as r:
        info, uuid = r.ctx.info, pc._uuid(r.ctx)
        path = pc.cache_file(r.ctx)
    blob = _header(info.vendor_id, info.device_id, uuid) + b"compiled" * 8
    monkeypatch.setattr(pc, "_data", lambda ctx, cache: blob)
    seen = []
    real_read = pc._read
    monkeypatch.setattr(pc, "_read", lambda p, ctx: seen.append(real_read(p, ctx)) or seen[-1])
    _render(materials)
    assert path.read_bytes() == blob and [p.name for p in path.parent.iterdir()] == [path.name]
    _render(materials)  # the next process (context) is seeded with it
    assert seen == [b"", blob]


def test_the_switch_turns_it_off(cache_home, monkeypatch):
    monkeypatch.setenv(pc.ENV, "0")
    with Renderer() as r:
        assert pc.pipeline_cache(r.ctx) is None
    assert not (cache_home / "pipelines").exists()


def _cli_render(tmp_path, env: dict, timeout: float = 120) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "vkparallax", "render", "--size", "32x24", "-o", "x.png"]
    return subprocess.run(
        cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=timeout
    )


def test_no_cache_folder_renders_without_a_file(tmp_path):
    """HOME=/nonexistent with neither cache variable: no cache folder (environment/cache.py),
    so no pipeline cache file -- a render, not `internal error: TypeError` (None / str)."""
    env = {k: v for k, v in os.environ.items() if k not in ("VKPARALLAX_CACHE", "XDG_CACHE_HOME")}
    env.pop(pc.ENV, None)
    env["HOME"] = "/nonexistent"
    res = _cli_render(tmp_path, env)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "x.png").is_file() and not Path("/nonexistent").exists()


@pytest.mark.parametrize("kind", ["fifo", "link to /dev/zero", "link to a cache"])
def test_a_planted_file_is_neither_waited_on_nor_followed(cache_home, tmp_path, kind):
    """A FIFO at the cache file used to hang every render in `read_bytes` (no writer); a
    link to /dev/zero would be read for ever. Neither is opened: the render goes on."""
    with Renderer() as r:
        path = pc.cache_file(r.ctx)
        head = _header(r.ctx.info.vendor_id, r.ctx.info.device_id, pc._uuid(r.ctx))
    path.parent.mkdir(parents=True)
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "link to /dev/zero":
        path.symlink_to("/dev/zero")
    else:
        (tmp_path / "real.bin").write_bytes(head + b"x" * 64)
        path.symlink_to(tmp_path / "real.bin")
        with Renderer() as r:
            assert pc._read(path, r.ctx) == b""
    env = {**os.environ, "VKPARALLAX_CACHE": str(cache_home)}
    env.pop(pc.ENV, None)
    try:
        res = _cli_render(tmp_path, env, timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail(f"a render hung on a {kind} at the pipeline cache file")
    assert res.returncode == 0, res.stderr
    assert res.stderr.strip() == "wrote x.png"


def test_a_link_planted_at_the_temp_name_is_not_written_through(cache_home, materials, monkeypatch):
    """The temp file was `.NAME.PID.tmp`, opened with O_CREAT following links: a link planted
    there (the pid is easy to guess) had the cache data written into its target."""
    with Renderer() as r:
        info, uuid = r.ctx.info, pc._uuid(r.ctx)
        path = pc.cache_file(r.ctx)
    path.parent.mkdir(parents=True)
    victim = cache_home / "victim.txt"
    victim.write_bytes(b"precious")
    (path.parent / f".{path.name}.{os.getpid()}.tmp").symlink_to(victim)
    blob = _header(info.vendor_id, info.device_id, uuid) + b"compiled" * 8
    monkeypatch.setattr(pc, "_data", lambda ctx, cache: blob)
    _render(materials)
    assert victim.read_bytes() == b"precious"
    assert path.read_bytes() == blob and not path.is_symlink()
