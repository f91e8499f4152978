"""Preview jobs in `vkparallax batch`: a `[[preview]]` table (or a CSV row with command
preview, or JSON's "preview" list) makes `vkparallax preview`'s thumbnail of each of its
materials -- built-ins and the materials inside a folder -- byte for byte, into -o by its
template; a bad one fails alone, --resume skips what is done, the summary and the contact
sheet hold them, and what is wrong with the file's structure is one line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from batchkit import jobs_of, no_temps, run, write
from PIL import Image

from vkparallax.batch import load_jobs
from vkparallax.cli import main
from vkparallax.errors import UsageError

SIZE = "32x32"


@pytest.fixture
def library(tmp_path):
    """A folder of materials (not a material itself): one generated material inside."""
    from vkparallax.imageio.write import write_image

    lib = tmp_path / "lib"
    (lib / "speckle").mkdir(parents=True)
    rng = np.random.default_rng(7)
    color = rng.integers(0, 256, (32, 32, 4), dtype=np.uint8)
    color[..., 3] = 255
    write_image(lib / "speckle" / "speckle_color.png", color)
    return lib


def cli_thumbs(tmp_path, *materials: str) -> dict[str, bytes]:
    folder = tmp_path / "cli"
    assert main(["preview", *materials, "--size", SIZE, "-o", str(folder), "-q"]) == 0
    return {p.stem: p.read_bytes() for p in folder.iterdir()}


def test_a_preview_table_writes_what_vkparallax_preview_writes(tmp_path, library, capsys):
    jobs = write(
        tmp_path / "jobs.toml",
        f'[[preview]]\nmaterials = ["bricks", "cobbles", "lib/"]\nsize = "{SIZE}"\n',
    )
    out = tmp_path / "out"
    sheet = out / "sheet.png"
    res = run(jobs, out, workers=1, contact_sheet=sheet)
    assert res.exit_code == 0
    want = cli_thumbs(tmp_path, "bricks", "cobbles", str(library))
    assert sorted(want) == ["bricks", "cobbles", "speckle"]
    for name, data in want.items():
        assert (out / f"{name}_preview.png").read_bytes() == data
    recs = jobs_of(out / "summary.json")
    assert [(r["output"], r["command"], r["status"]) for r in recs] == [
        (f"{n}_preview.png", "preview", "ok") for n in ("bricks", "cobbles", "speckle")
    ]
    with Image.open(sheet) as im:
        assert im.width > 0 and im.height > 0
    no_temps(out)

    kept = {p: p.stat().st_mtime_ns for p in out.glob("*_preview.png")}
    again = run(jobs, out, workers=1, resume=True)
    assert [r.status for r in again.records] == ["skipped"] * 3
    assert all(p.stat().st_mtime_ns == t for p, t in kept.items())


def test_csv_and_json_preview_jobs(tmp_path, library):
    rows = f"command,material,size,output\npreview,bricks,{SIZE},\npreview,lib/,{SIZE},\n"
    csv = write(tmp_path / "jobs.csv", rows + "render,cobbles,16x16,c.png\n")
    jobs = load_jobs(csv).jobs
    assert [(j.index, j.command, j.output) for j in jobs] == [
        (1, "preview", "bricks_preview.png"),
        (2, "preview", "speckle_preview.png"),
        (3, "render", "c.png"),
    ]
    doc = {"preview": [{"materials": "bricks", "size": SIZE, "output": "t/{material}.png"}]}
    js = write(tmp_path / "jobs.json", json.dumps(doc))
    assert [j.output for j in load_jobs(js).jobs] == ["t/bricks.png"]
    out = tmp_path / "out"
    assert run(csv, out, workers=1).exit_code == 0
    want = cli_thumbs(tmp_path, "bricks", str(library))
    assert {n: (out / f"{n}_preview.png").read_bytes() for n in want} == want


def test_a_bad_preview_job_fails_alone(tmp_path):
    jobs = write(
        tmp_path / "jobs.toml",
        f'[defaults]\nsize = "{SIZE}"\n'
        '[[preview]]\nmaterials = ["bricks", "nosuch"]\n'
        '[[preview]]\nmaterials = "cobbles"\nshape = "cube"\noutput = "cube-{material}.png"\n',
    )
    out = tmp_path / "out"
    res = run(jobs, out, workers=1)
    assert res.exit_code == 1
    by = {r.output: r for r in res.records}
    assert by["bricks_preview.png"].status == "ok"
    for name, why in (("nosuch_preview.png", "nosuch"), ("cube-cobbles.png", "--shape")):
        assert by[name].status == "failed" and why in by[name].error
        assert len(by[name].error.splitlines()) == 1
        assert not (out / name).exists()


@pytest.mark.parametrize(
    "keys, why",
    [
        ('backend = "reference"', "--backend reference cannot apply"),
        ("grid = true", "--grid cannot apply"),
        ('depth_out = "d.npy"', "--depth-out cannot apply"),
        ("bit_depth = 16", "--bit-depth 16 cannot apply"),
        ('output = "t.exr"', "bad output t.exr"),
        ("fov = 40", "--fov cannot apply"),
    ],
)
def test_flags_a_preview_cannot_take_fail_its_job(tmp_path, keys, why):
    from vkparallax.batch.jobflags import JobError
    from vkparallax.batch.prepare import prepare

    text = f'[[preview]]\nmaterials = "bricks"\n{keys}\n'
    (job,) = load_jobs(write(tmp_path / "j.toml", text)).jobs
    with pytest.raises(JobError, match=why):
        prepare(job, tmp_path / "out")


@pytest.mark.parametrize(
    "table, why",
    [
        ('materials = "bricks"\noutput = "../{material}.png"', "inside the -o folder"),
        ('materials = "bricks"\noutput = "{view}.png"', "unknown field {view}"),
        ('output = "x.png"', "has no materials"),
        ('materials = "lib/*/"', "matches no folder"),
    ],
)
def test_a_bad_preview_table_is_one_usage_line(tmp_path, capsys, table, why):
    jobs = write(tmp_path / "jobs.toml", f"[[preview]]\n{table}\n")
    with pytest.raises(UsageError, match="preview 1 of"):
        load_jobs(jobs)
    assert main(["batch", str(jobs), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and why in err
    assert not (tmp_path / "out").exists()


def test_shipped_inputs_and_two_workers_give_the_same_thumbnails(tmp_path, library):
    jobs = write(
        tmp_path / "jobs.toml", f'[[preview]]\nmaterials = ["bricks", "lib/"]\nsize = "{SIZE}"\n'
    )
    out = tmp_path / "out"
    assert run(jobs, out, workers=2, ship_inputs=True).exit_code == 0
    want = cli_thumbs(tmp_path, "bricks", str(library))
    assert {n: (out / f"{n}_preview.png").read_bytes() for n in want} == want
