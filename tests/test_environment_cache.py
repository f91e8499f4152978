"""The on-disk environment cache (issue 29.7, 29.8; docs/hardening.md round 4): a truncated,
empty, corrupt or non-finite entry is rebuilt with one line (never an internal error, never
rendered); temp names are random and links planted at any name are never followed; a missing
$HOME is never created; no temp file is left when an entry cannot be written."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vkparallax import diskcache
from vkparallax.cli import main
from vkparallax.environment import cache, environment_stack, load, rgb9e5
from vkparallax.environment.irradiance import N_TERMS

ROOT = Path(__file__).resolve().parents[1]


def fake_prefilter(img: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A stack of the right shape made in microseconds (the cache is what is tested here)."""
    texels = np.ones(cache.TEXELS, np.float32)
    ramp = np.float32(img.mean()) * np.linspace(0.5, 1.5, cache.TEXELS[1])[:, None]
    texels[..., :3] = rgb9e5.round_trip(np.broadcast_to(ramp, (*cache.TEXELS[:2], 3)))
    return texels, np.full((N_TERMS, 3), float(img.mean()))


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(load, "_MEMORY", {})
    monkeypatch.setattr(load, "_WARNED", set())
    monkeypatch.setattr(load, "prefilter", fake_prefilter)


def _entry(name: str = "sky") -> Path:
    return cache.entry_path(load._key(name))


def _fresh() -> None:
    """As a new process: nothing in memory."""
    load._MEMORY.clear()


def _err(capsys) -> list[str]:
    return [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]


def _render(tmp_path: Path) -> int:
    out = tmp_path / "x.png"
    argv = ["render", "--shading", "pbr", "--environment", "sky", "--size", "24x16"]
    return main([*argv, "-o", str(out)])


def _bad_entries(good: bytes) -> dict[str, bytes]:
    nan = cache.decode(good)
    irr = nan.irradiance.copy()
    irr[3, 1] = np.nan  # (the texels are RGB9E5: a NaN cannot be written as one)
    return {
        "empty": b"",
        "truncated": good[: len(good) // 2],
        "checksum": good[:-9] + bytes([good[-9] ^ 1]) + good[-8:],
        "not finite": cache.encode(cache.Entry(nan.texels, irr)),
        "too long": good + b"\0",
    }


@pytest.mark.parametrize("kind", ["empty", "truncated", "checksum", "not finite", "too long"])
def test_a_bad_entry_is_rebuilt_with_one_line(tmp_path, capsys, kind):
    first = environment_stack("sky")
    file = _entry()
    good = file.read_bytes()
    assert len(good) == cache.SIZE
    file.write_bytes(_bad_entries(good)[kind])
    _fresh()
    capsys.readouterr()
    assert _render(tmp_path) == 0
    err = _err(capsys)
    assert len(err) == 2 and "cache entry" in err[0] and "prefiltering again" in err[0], err
    assert err[1].startswith("wrote ")
    assert file.read_bytes() == good  # rebuilt, the same bytes
    _fresh()
    again = environment_stack("sky")
    assert np.array_equal(again.texels, first.texels) and _err(capsys) == []


def test_a_nan_entry_is_never_rendered(tmp_path):
    good = environment_stack("sky")
    file = _entry()
    irr = good.irradiance.copy()
    irr[:] = np.nan
    file.write_bytes(cache.encode(cache.Entry(good.texels, irr)))
    _fresh()
    stack = environment_stack("sky")
    assert np.isfinite(stack.irradiance).all() and np.array_equal(stack.texels, good.texels)


def test_a_link_planted_at_the_old_temp_name_or_the_entry_is_not_followed(tmp_path):
    key = load._key("sky")
    folder = tmp_path / "cache" / "environments"
    folder.mkdir(parents=True)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    old = folder / f".{key}-{os.getpid()}.npz"  # the name 0.3.2 wrote to
    old.symlink_to(victim)
    environment_stack("sky")
    assert victim.read_text() == "precious" and old.is_symlink()
    _fresh()
    entry = folder / f"{key}.env"  # a link at the entry itself: not read, replaced
    entry.unlink()
    entry.symlink_to(victim)
    assert environment_stack("sky") is not None
    assert victim.read_text() == "precious" and not entry.is_symlink()
    assert len(entry.read_bytes()) == cache.SIZE
    assert sorted(p.name for p in folder.iterdir()) == sorted([old.name, entry.name])


def test_temp_names_are_random_and_exclusive(tmp_path, monkeypatch):
    made = []
    real = diskcache.tempfile.mkstemp
    monkeypatch.setattr(
        diskcache.tempfile, "mkstemp", lambda **k: made.append(real(**k)) or made[-1]
    )
    environment_stack("sky")
    ((fd, name),) = made
    assert Path(name).name.startswith(f".{load._key('sky')}-") and str(os.getpid()) not in name
    assert not Path(name).exists()


def test_a_missing_home_is_never_created(tmp_path, monkeypatch):
    home = tmp_path / "nonexistent"
    monkeypatch.delenv("VKPARALLAX_CACHE")
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    for value in (str(home), "", "relative/home"):
        monkeypatch.setenv("HOME", value)
        monkeypatch.chdir(tmp_path)
        _fresh()
        assert cache.cache_dir() is None
        assert environment_stack("sky") is not None
        assert not home.exists() and sorted(os.listdir(tmp_path)) == []
    home.mkdir()  # an existing $HOME: ~/.cache/vkparallax below it
    monkeypatch.setenv("HOME", str(home))
    _fresh()
    environment_stack("sky")
    assert (home / ".cache" / "vkparallax" / "environments" / f"{load._key('sky')}.env").exists()


def test_no_temp_file_is_left_on_a_full_disk(tmp_path):
    # a file size limit makes the write fail part way (EFBIG), as a full disk does (ENOSPC)
    code = (
        "import resource, signal, sys\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (100_000, 100_000))\n"
        "from vkparallax.environment import environment_stack, load\n"
        "from test_environment_cache import fake_prefilter\n"
        "load.prefilter = fake_prefilter\n"
        "s = environment_stack('sky')\n"
        "print(s.texels.shape)\n"
    )
    path = os.pathsep.join([str(ROOT), str(ROOT / "tests")])
    env = dict(os.environ, VKPARALLAX_CACHE=str(tmp_path / "cache"), PYTHONPATH=path)
    p = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert p.returncode == 0 and p.stderr == "", p.stderr
    assert list((tmp_path / "cache" / "environments").iterdir()) == []


def test_no_temp_file_is_left_when_the_entry_cannot_be_replaced(tmp_path, capsys):
    folder = tmp_path / "cache" / "environments"
    folder.mkdir(parents=True)
    (folder / f"{load._key('sky')}.env").mkdir()  # a folder where the entry should be
    for _ in range(2):
        _fresh()
        assert _render(tmp_path) == 0
        assert [p.name for p in folder.iterdir()] == [f"{load._key('sky')}.env"]
        assert list((folder / f"{load._key('sky')}.env").iterdir()) == []
    assert all("internal error" not in ln for ln in _err(capsys))


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
def test_no_temp_file_is_left_in_a_read_only_cache(tmp_path):
    folder = tmp_path / "cache" / "environments"
    folder.mkdir(parents=True)
    folder.chmod(0o500)
    try:
        assert environment_stack("sky") is not None
        assert list(folder.iterdir()) == []
    finally:
        folder.chmod(0o700)


def test_a_fifo_at_the_entry_does_not_hang(tmp_path):
    folder = tmp_path / "cache" / "environments"
    folder.mkdir(parents=True)
    os.mkfifo(folder / f"{load._key('sky')}.env")
    assert environment_stack("sky") is not None  # rebuilt (not read), the FIFO replaced
    assert len(_entry().read_bytes()) == cache.SIZE
