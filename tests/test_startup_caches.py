"""What a process keeps for the next (docs/performance.md §7, start-up): the shipped DFG table,
the built-in materials and the relief's horizons on disk. Each gives the very bits it stands
for (arrays and renders bit-identical to the uncached ones); a bad entry (empty, truncated,
corrupt, not finite, foreign, a FIFO or a link) is rebuilt with one warning line; the cache
folder's rules (VKPARALLAX_CACHE, XDG_CACHE_HOME, a missing $HOME never created) hold; and a
command line naming its command imports no other command's module."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import vkparallax.environment
from vkparallax import diskcache
from vkparallax.environment import dfg, dfg_data
from vkparallax.reference.synthetic import make_material
from vkparallax.render import Renderer
from vkparallax.render.fields import HORIZON_MAGIC, HeightFields
from vkparallax.scene import Scene
from vkparallax.textures import cache as mcache
from vkparallax.textures import procedural

ROOT = Path(__file__).resolve().parents[1]
PBR = Scene(width=40, height=28, shading="pbr", environment="uniform", shape="sphere")


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv(mcache.ENV, raising=False)


def _err(capsys) -> list[str]:
    return [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]


def _same(a, b) -> None:
    assert a.name == b.name and a.height_scale == b.height_scale
    assert (a.description, a.defaults, a.orm_maps, a.tiles) == (
        b.description,
        b.defaults,
        b.orm_maps,
        b.tiles,
    )
    for k in ("color", "normal", "height", "orm"):
        x, y = getattr(a, k), getattr(b, k)
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), k
    ta = a.texture_levels() | {"orm": a.orm_texture()}
    tb = b.texture_levels() | {"orm": b.orm_texture()}
    for k, t in ta.items():  # the textures with their mips, as uploaded
        assert t.format == tb[k].format and len(t.levels) == len(tb[k].levels), k
        for x, y in zip(t.levels, tb[k].levels, strict=True):
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), k


# -- the DFG table -------------------------------------------------------------------------
def test_the_shipped_dfg_table_is_the_integration():
    assert dfg.computed_table().tobytes() == dfg.base64.b64decode(dfg_data.TEXELS)
    t = dfg.dfg_table()
    want = np.ones_like(t)
    want[..., :3] = dfg.computed_table() / 255.0  # (float64, rounded once to float32)
    assert t.dtype == np.float32 and t.tobytes() == want.tobytes()


def test_dfg_data_is_what_the_tool_writes():
    spec = importlib.util.spec_from_file_location("dfg_table", ROOT / "tools/checks/dfg_table.py")
    dfg_table = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(dfg_table)
    assert dfg_table.source() == (ROOT / "vkparallax/environment/dfg_data.py").read_text()


def test_a_render_with_the_shipped_table_is_the_integrated_ones(monkeypatch, materials):
    m = materials["shapes"]
    with Renderer("auto") as r:
        shipped = r.render(PBR, m)
    integrated = np.ones((dfg.DFG_SIZE, dfg.DFG_SIZE, 4), np.float32)
    integrated[..., :3] = np.rint(np.clip(dfg.integrate(*_grid()), 0, 1) * 255) / 255
    monkeypatch.setattr(vkparallax.environment, "dfg_table", lambda: integrated)
    with Renderer("auto") as r:
        again = r.render(PBR, m)
    assert np.array_equal(shipped, again)


def _grid() -> tuple[np.ndarray, np.ndarray]:
    c = np.arange(dfg.DFG_SIZE) / (dfg.DFG_SIZE - 1)
    return tuple(np.meshgrid(c, c))


# -- built-in materials ----------------------------------------------------------------------
def _disk_bricks():
    return procedural.bricks.__wrapped__()  # (under functools.cache: the disk-cached maker)


def test_a_cached_material_is_the_built_one_and_renders_the_same(renderer, capsys):
    built = procedural.bricks.__wrapped__.__wrapped__()  # (the maker itself)
    first = _disk_bricks()  # builds and writes
    assert mcache.entry_path("bricks").is_file()
    cached = _disk_bricks()  # reads
    assert _err(capsys) == []  # (a bad entry would be rebuilt, with a line)
    _same(built, first)
    _same(built, cached)
    scene = PBR.replace(environment="studio")
    assert np.array_equal(renderer.render(scene, built), renderer.render(scene, cached))


def _bad_material_entries(good: bytes) -> dict[str, bytes]:
    payload = diskcache.unseal(mcache.MAGIC, good)
    arrays = {k: np.array(v) for k, v in diskcache.unpack_arrays(payload).items()}
    arrays["height"][3, 4] = np.nan
    nan = diskcache.seal(mcache.MAGIC, diskcache.pack_arrays(arrays))
    arrays["height"][3, 4] = 0.5
    del arrays["normal.1"]  # (a texture short of a mip level)
    short = diskcache.seal(mcache.MAGIC, diskcache.pack_arrays(arrays))
    del arrays["color"]
    nocolor = diskcache.seal(mcache.MAGIC, diskcache.pack_arrays(arrays))
    return {
        "empty": b"",
        "truncated": good[: len(good) // 2],
        "checksum": good[:-9] + bytes([good[-9] ^ 1]) + good[-8:],
        "not finite": nan,
        "not a material": nocolor,
        "a level short": short,
        "foreign": b"VKPENV4\n" + good[8:],
        "too long": good + b"\0" * 8,
    }


@pytest.mark.parametrize(
    "kind",
    ["empty", "truncated", "too long", "checksum", "not finite", "not a material", "a level short"]
    + ["foreign"],
)
def test_a_bad_material_entry_is_rebuilt_with_one_line(kind, capsys):
    good_m = _disk_bricks()
    file = mcache.entry_path("bricks")
    good = file.read_bytes()
    capsys.readouterr()
    file.write_bytes(_bad_material_entries(good)[kind])
    m = _disk_bricks()
    lines = _err(capsys)
    assert len(lines) == 1 and lines[0].startswith("vkparallax: warning: material cache entry")
    assert "building again" in lines[0] and "Traceback" not in lines[0]
    _same(good_m, m)
    assert file.read_bytes() == good  # written again, whole
    _disk_bricks()
    assert _err(capsys) == []  # and read without a word next time


def test_a_fifo_or_a_link_at_the_entry_is_never_followed(tmp_path, capsys):
    file = mcache.entry_path("bricks")
    file.parent.mkdir(parents=True)
    os.mkfifo(file)
    _disk_bricks()  # a FIFO: not waited on
    assert len(_err(capsys)) == 1 and file.is_file() and not file.is_symlink()
    target = tmp_path / "elsewhere"
    target.write_bytes(b"keep")
    file.unlink()
    file.symlink_to(target)
    _disk_bricks()
    assert len(_err(capsys)) == 1 and target.read_bytes() == b"keep" and not file.is_symlink()


def test_an_entry_of_other_sources_is_removed_when_the_new_one_is_written(monkeypatch):
    _disk_bricks()
    old = mcache.entry_path("bricks")
    monkeypatch.setattr(mcache, "_sources", lambda: b"another source")
    _disk_bricks()
    new = mcache.entry_path("bricks")
    assert new != old and new.is_file() and not old.exists()
    assert [p.name for p in new.parent.iterdir()] == [new.name]


def test_the_material_key_follows_the_sources(monkeypatch):
    k = mcache.key("bricks")
    monkeypatch.setattr(mcache, "_sources", lambda: b"another source")
    assert mcache.key("bricks") != k and mcache.key("cobbles") != mcache.key("bricks")


def test_the_material_cache_follows_the_folder_rules(tmp_path, monkeypatch):
    monkeypatch.delenv("VKPARALLAX_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    _disk_bricks()
    assert mcache.entry_path("bricks").parent == tmp_path / "xdg" / "vkparallax" / "materials"
    assert mcache.entry_path("bricks").is_file()
    monkeypatch.delenv("XDG_CACHE_HOME")
    home = tmp_path / "nonexistent"
    monkeypatch.chdir(tmp_path)
    for value in (str(home), "", "relative/home"):
        monkeypatch.setenv("HOME", value)
        assert diskcache.cache_dir() is None and mcache.entry_path("bricks") is None
        _same(_disk_bricks(), procedural.bricks())
        assert not home.exists() and sorted(os.listdir(tmp_path)) == ["xdg"]
    monkeypatch.setenv(mcache.ENV, "0")
    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "off"))
    _disk_bricks()
    assert not (tmp_path / "off").exists()


# -- horizons ----------------------------------------------------------------------------------
def _relief(n: int = 48):
    x = (np.arange(n) + 0.5) / n
    c = np.cos(2 * np.pi * 3 * x)
    h = (0.5 + 0.25 * (c[None, :] + c[:, None])).astype(np.float32)
    return make_material(h, color=(160, 150, 140), height_scale=0.1, name="relief")


def _horizons(renderer, material) -> tuple[np.ndarray, Path]:
    """The horizons as a fresh HeightFields (a new process's) gets them, and their file."""
    fields = HeightFields(renderer.ctx)
    f = fields.acquire(material.texture_levels()["height"])
    try:
        return fields.horizon_slopes(f).copy(), fields.horizon_file(f)
    finally:
        fields.release(f)


def test_cached_horizons_are_the_computed_ones_and_render_the_same(monkeypatch):
    m = _relief()
    scene = PBR.replace(shape="quad", eye=(0.0, 2.0, 1.2))
    monkeypatch.setenv("VKPARALLAX_HORIZON_CACHE", "0")
    with Renderer("auto") as r:
        uncached_img = r.render(scene, m)
        computed, nofile = _horizons(r, m)
    assert nofile is None
    monkeypatch.delenv("VKPARALLAX_HORIZON_CACHE")
    with Renderer("auto") as r:
        first_img = r.render(scene, m)  # computes and writes
        read, file = _horizons(r, m)  # reads
        assert file.is_file()
    with Renderer("auto") as r:
        cached_img = r.render(scene, m)  # a new process: reads
    assert computed.tobytes() == read.tobytes()
    assert np.array_equal(uncached_img, first_img) and np.array_equal(uncached_img, cached_img)


@pytest.mark.parametrize("kind", ["empty", "truncated", "checksum", "another map"])
def test_a_bad_horizon_entry_is_computed_again_with_one_line(renderer, kind, capsys):
    m = _relief()
    good_slopes, file = _horizons(renderer, m)
    good = file.read_bytes()
    other = diskcache.pack_arrays({"raw": np.zeros((8, 8, 4), np.uint32)})
    bad = {
        "empty": b"",
        "truncated": good[: len(good) // 2],
        "checksum": good[:-9] + bytes([good[-9] ^ 1]) + good[-8:],
        "another map": diskcache.seal(HORIZON_MAGIC, other),
    }[kind]
    file.write_bytes(bad)
    capsys.readouterr()
    slopes, _ = _horizons(renderer, m)
    lines = _err(capsys)
    assert len(lines) == 1 and lines[0].startswith("vkparallax: warning: horizon cache entry")
    assert slopes.tobytes() == good_slopes.tobytes() and file.read_bytes() == good


# -- the command line's imports ----------------------------------------------------------------
def test_a_render_imports_no_other_commands_module(tmp_path):
    code = (
        "import sys\n"
        "from vkparallax.cli import main\n"
        "code = main(['render', '--size', '16x12', '-q', '-o', 'x.png'])\n"
        "print(code, sorted(m for m in sys.modules if m.startswith(('vkparallax.cli.', "
        "'asyncio', 'vkparallax.animate', 'vkparallax.serve', 'pycparser'))))\n"
    )
    env = dict(os.environ, VKPARALLAX_CACHE=str(tmp_path / "cache"))
    p = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert p.returncode == 0, p.stderr
    assert p.stdout.split(None, 1) == ["0", "['vkparallax.cli.common', 'vkparallax.cli.render']\n"]
    assert (tmp_path / "x.png").is_file()


def test_the_top_level_help_and_a_mistyped_command_still_know_every_command(capsys):
    from vkparallax.cli import SUBCOMMANDS, main

    with pytest.raises(SystemExit):  # (argparse's --help exits 0)
        main(["--help"])
    out = capsys.readouterr().out
    assert all(name in out for name in SUBCOMMANDS)
    assert main(["rendr"]) == 2
    err = capsys.readouterr().err
    assert "did you mean 'render'?" in err and all(f"'{n}'" in err for n in SUBCOMMANDS)


def test_the_horizon_cache_keeps_the_last_maps_only(renderer):
    from vkparallax.render.fields import HORIZON_CACHE_KEEP

    folder = Path(os.environ["VKPARALLAX_CACHE"]) / "horizons"
    folder.mkdir(parents=True)
    for i in range(HORIZON_CACHE_KEEP + 4):  # older entries (of other maps)
        (folder / f"{i:040d}.hzn").write_bytes(b"old")
        os.utime(folder / f"{i:040d}.hzn", (1e9 + i, 1e9 + i))
    _, file = _horizons(renderer, _relief())
    left = sorted(p.name for p in folder.iterdir())
    assert len(left) == HORIZON_CACHE_KEEP and file.name in left
    assert f"{0:040d}.hzn" not in left and f"{HORIZON_CACHE_KEEP + 3:040d}.hzn" in left
