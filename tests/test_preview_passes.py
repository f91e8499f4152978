"""`vkparallax preview --passes` (spec §7.7): beside each thumbnail a row per pass of the three
tiles' pass pictures, labelled the same, each tile's cell what `vkparallax render --passes`
writes for that tile's scene; the thumbnail itself unchanged; batch `[[preview]]` jobs write
the same bytes; bad input one line; a failure leaves nothing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from vkparallax.cli import build_parser, main
from vkparallax.errors import VkParallaxError
from vkparallax.output import row
from vkparallax.passes import PASSES
from vkparallax.preview import labels
from vkparallax.scene import command_flags, resolve
from vkparallax.textures import load_material

T = 64
FLAGS = ["--size", f"{T}x{T}", "--shading", "pbr", "--environment", "studio"]


def load(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im)


def tile_scenes(flags: list[str]) -> list:
    """The three tiles' scenes `vkparallax preview bricks FLAGS` renders."""
    from vkparallax.cli.common import given_scene
    from vkparallax.preview import preview_scenes

    args = build_parser().parse_args(["preview", "bricks", "-o", "x.png", *flags])
    return preview_scenes(resolve(given_scene(args), load_material("bricks")))


def test_a_row_per_pass_holds_what_render_writes_per_tile(tmp_path):
    out = tmp_path / "t.png"
    assert main(["preview", "-q", "bricks", *FLAGS, "--passes", "all", "-o", str(out)]) == 0
    assert {p.name for p in tmp_path.iterdir()} == {"t.png", *(f"t.{n}.png" for n in PASSES)}
    plain = tmp_path / "plain" / "t.png"
    plain.parent.mkdir()
    assert main(["preview", "-q", "bricks", *FLAGS, "-o", str(plain)]) == 0
    assert out.read_bytes() == plain.read_bytes()  # the thumbnail as without passes
    rows = {n: load(tmp_path / f"t.{n}.png") for n in PASSES}
    refs = []
    for i, scene in enumerate(tile_scenes(FLAGS)):
        ref = tmp_path / f"r{i}.png"
        assert main(["render", "-q", "--passes", "all", "-o", str(ref), *command_flags(scene)]) == 0
        refs.append(ref)
    for n in ("albedo", "normal", "ao", "occlusion"):  # the row of render's PNGs, labelled
        cells = [load(ref.with_suffix(f".{n}.png")) for ref in refs]
        assert np.array_equal(rows[n], row(cells, labels("bricks"))), n
    below = slice(T // 2, T)  # (depth: 8 bits of the 16-bit PNG, under the label boxes)
    for i, ref in enumerate(refs):
        cell = rows["depth"][below, i * T : (i + 1) * T]
        want = load(ref.with_suffix(".depth.png"))[below]
        hit = want != 65535  # (the 16-bit depth PNG's mark off the surface)
        assert hit.any() and np.array_equal(cell[..., 3] == 255, hit)
        g = np.floor(want.astype(np.float64) / 65534.0 * 255 + 0.5)
        assert np.abs(cell[..., 0][hit] - g[hit]).max() <= 1, i


def test_a_folder_of_previews_gets_rows_beside_each(tmp_path):
    out = tmp_path / "lib"
    argv = ["preview", "-q", "bricks", "cobbles", *FLAGS, "--passes", "normal", "-o", str(out)]
    assert main(argv) == 0
    assert {p.name for p in out.iterdir()} == {
        "bricks.png",
        "bricks.normal.png",
        "cobbles.png",
        "cobbles.normal.png",
    }


def test_batch_preview_jobs_write_the_same_rows(tmp_path):
    solo = tmp_path / "solo"
    solo.mkdir()
    argv = ["preview", "-q", "bricks", *FLAGS, "--passes", "albedo,depth"]
    assert main([*argv, "-o", str(solo / "bricks_preview.png")]) == 0
    spec = tmp_path / "jobs.toml"
    spec.write_text(
        '[[preview]]\nmaterials = "bricks"\nsize = "64x64"\nshading = "pbr"\n'
        'environment = "studio"\npasses = "albedo,depth"\n'
    )
    out = tmp_path / "out"
    assert main(["batch", "-q", str(spec), "-o", str(out)]) == 0
    for n in ("bricks_preview.png", "bricks_preview.albedo.png", "bricks_preview.depth.png"):
        assert (out / n).read_bytes() == (solo / n).read_bytes(), n
    job = json.loads((out / "summary.json").read_text())["jobs"][0]
    assert job["status"] == "ok"


def _one_line(capsys, code: int, *words: str) -> None:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert all(w in err for w in words), err


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--passes", "norml"], ["--passes", "albedo, normal"]),
        (["--passes", "all", "-o", "-"], ["-o -"]),
    ],
)
def test_bad_passes_are_one_line_and_leave_nothing(tmp_path, capsys, monkeypatch, extra, words):
    monkeypatch.setattr("sys.stdout.isatty", lambda: False, raising=False)
    argv = ["preview", "bricks", *FLAGS, *extra]
    if "-o" not in argv:
        argv += ["-o", str(tmp_path / "t.png")]
    assert main(argv) == 2
    _one_line(capsys, 2, *words)
    assert not list(tmp_path.iterdir())


def test_a_pass_file_in_the_way_is_refused_before_work(tmp_path, capsys):
    (tmp_path / "t.ao.png").mkdir()
    assert main(["preview", "bricks", *FLAGS, "--passes", "ao", "-o", str(tmp_path / "t.png")]) == 2
    _one_line(capsys, 2, "t.ao.png")
    assert [p.name for p in tmp_path.iterdir()] == ["t.ao.png"]


def test_a_failure_leaves_nothing(tmp_path, capsys, monkeypatch):
    """The second material's rows fail: neither material's thumbnail nor rows are left, nor
    the folder the command made."""
    import vkparallax.cli.preview as cli_preview

    real, calls = cli_preview.pass_rows, []

    def failing(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise VkParallaxError("cannot make the pass rows: (test)")
        return real(*a, **k)

    monkeypatch.setattr(cli_preview, "pass_rows", failing)
    out = tmp_path / "lib"
    argv = ["preview", "bricks", "cobbles", *FLAGS, "--passes", "normal", "-o", str(out)]
    assert main(argv) == 1
    _one_line(capsys, 1, "cannot make the pass rows")
    assert not list(tmp_path.iterdir())
