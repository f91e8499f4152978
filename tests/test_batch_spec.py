"""Jobs files without rendering: product expansion, output templates, job flags parsed with
render's own table, and the structural errors that stop a batch before it starts."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vkparallax.batch import load_jobs
from vkparallax.batch.jobflags import JobError, parse, table_argv
from vkparallax.batch.prepare import prepare
from vkparallax.bench.config import VIEWS
from vkparallax.errors import UsageError
from vkparallax.textures import builtin_names

ROOT = Path(__file__).resolve().parents[1]


def write(tmp_path: Path, text: str, name: str = "jobs.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_the_documented_library_expands_to_materials_x_views_x_modes():
    jobs = load_jobs(ROOT / "docs" / "examples" / "library.toml")
    assert len(jobs.jobs) == len(builtin_names()) * 3 * 4 == 48
    expected = [
        f"{m}_{v}_m{mode}_pom.png"
        for m in builtin_names()
        for v in ("default", "down", "grazing")
        for mode in range(4)
    ]
    assert [j.output for j in jobs.jobs] == expected
    assert [j.index for j in jobs.jobs] == list(range(1, 49))
    assert jobs.columns == 4  # one row per material x view, one column per mode
    down = next(j for j in jobs.jobs if j.output == "cobbles_down_m2_pom.png")
    args = parse(down.argv)
    assert args.material == "cobbles" and args.mode == 2 and args.size == (480, 360)
    assert (args.eye, args.target, args.fov) == (
        VIEWS["down"]["eye"],
        VIEWS["down"]["target"],
        VIEWS["down"]["fov"],
    )
    default = next(j for j in jobs.jobs if j.output == "bricks_default_m3_pom.png")
    assert parse(default.argv).eye is None  # the default view leaves the camera alone


def test_docs_show_the_example_file_as_it_is():
    doc = (ROOT / "docs" / "batch.md").read_text()
    example = (ROOT / "docs" / "examples" / "library.toml").read_text()
    assert example.strip() in doc


def test_product_axes_order_templates_and_view_tables(tmp_path):
    p = write(
        tmp_path,
        """
        template = "{index}-{material}-{view}-{size}-{mode}-{method}.png"
        [defaults]
        max_samples = 40
        [[product]]
        materials = ["shapes"]
        views = ["grazing", {name = "low", eye = [0, 0.4, 2], fov = 30}]
        methods = ["pom", "cone"]
        sizes = ["64x48", [32, 24]]
        specular = false
        """,
    )
    jobs = load_jobs(p).jobs
    assert [j.output for j in jobs] == [
        "1-shapes-grazing-64x48-3-pom.png",
        "2-shapes-grazing-32x24-3-pom.png",
        "3-shapes-grazing-64x48-3-cone.png",
        "4-shapes-grazing-32x24-3-cone.png",
        "5-shapes-low-64x48-3-pom.png",
        "6-shapes-low-32x24-3-pom.png",
        "7-shapes-low-64x48-3-cone.png",
        "8-shapes-low-32x24-3-cone.png",
    ]
    low = parse(jobs[5].argv)
    assert low.eye == (0.0, 0.4, 2.0) and low.fov == 30.0 and low.size == (32, 24)
    assert low.max_samples == 40 and low.specular is False


def test_explicit_jobs_keys_become_render_flags(tmp_path):
    p = write(
        tmp_path,
        """
        [defaults]
        size = "64x48"
        [[job]]
        output = "sub/a.png"
        material = "bricks"
        mode = 2
        light = [-1, 1, 0]
        background = "#102030"
        specular = false
        grid = true
        [[job]]
        name = "b"
        flags = "--method cone --eye 0,0.35,2 --no-specular"
        max-samples = 64
        """,
    )
    a, b = load_jobs(p).jobs
    assert (a.name, a.output, b.name, b.output) == ("sub/a", "sub/a.png", "b", "b.png")
    pa, pb = parse(a.argv), parse(b.argv)
    assert pa.size == (64, 48) and pa.mode == 2 and pa.light == (-1.0, 1.0, 0.0)
    assert pa.specular is False and pa.grid is True
    assert pa.background == pytest.approx((16 / 255, 32 / 255, 48 / 255))
    assert pb.method == "cone" and pb.eye == (0.0, 0.35, 2.0) and pb.max_samples == 64


def test_json_and_csv_files(tmp_path):
    j = write(
        tmp_path,
        json.dumps({"product": {"materials": ["noise"], "modes": [1, 3], "output": "{mode}.png"}}),
        "jobs.json",
    )
    assert [x.output for x in load_jobs(j).jobs] == ["1.png", "3.png"]
    c = write(
        tmp_path,
        "# a comment\noutput,material,mode,specular,eye\n"
        'x.png,cobbles,2,false,"0,1,2"\ny.png,,1,,\n',
        "jobs.csv",
    )
    x, y = load_jobs(c).jobs
    px, py = parse(x.argv), parse(y.argv)
    assert px.material == "cobbles" and px.mode == 2 and px.specular is False
    assert px.eye == (0.0, 1.0, 2.0)
    assert py.material is None and py.mode == 1 and py.specular is None  # empty: not given


def test_a_duplicate_output_is_a_usage_error(tmp_path):
    p = write(
        tmp_path,
        """
        [[product]]
        materials = ["bricks"]
        modes = [2, 3]
        sizes = ["64x48", "32x24"]
        """,
    )
    with pytest.raises(UsageError, match=r"duplicate output bricks_default_m2_pom.png.*\{size\}"):
        load_jobs(p)
    q = write(tmp_path, '[[job]]\noutput = "a.png"\n[[job]]\noutput = "./a.png"\n', "q.toml")
    with pytest.raises(UsageError, match="duplicate output a.png"):
        load_jobs(q)


@pytest.mark.parametrize(
    "text, message",
    [
        ("[[product]]\nmodes = [4]\n", "bad modes entry 4"),
        ('[[product]]\nmethods = ["fast"]\n', "bad methods entry 'fast'"),
        ('[[product]]\nviews = ["side"]\n', "unknown view 'side'"),
        ('[[product]]\nsizes = ["64"]\n', "bad sizes entry '64'"),
        ('[[product]]\nmaterials = ["nope/*/"]\n', "matches no folder"),
        ('[[product]]\nmaterial = ["bricks"]\n', "the axis materials"),
        ('[[product]]\noutput = "{colour}.png"\n', r"unknown field \{colour\}"),
        ("[[product]]\nmdoe = 2\n", "unknown key 'mdoe'"),
        ('[[job]]\noutput = "../a.png"\n', "inside the -o folder"),
        ('[[job]]\noutput = "a.txt"\n', "image name"),
        ('[[job]]\noutput = "summary.json"\n', "batch writes summary.json"),
        ("[[job]]\nmode = 1\n", "neither output nor name"),
        ("[defaults]\nmode = 7\n", "bad defaults"),
        ("[jobs2]\n", "unknown key 'jobs2'"),
        ("job = [", "not valid TOML"),
        ("", "has no jobs"),
    ],
)
def test_structural_errors_stop_the_batch(tmp_path, text, message):
    with pytest.raises(UsageError, match=message):
        load_jobs(write(tmp_path, text))


def test_a_missing_or_unknown_jobs_file(tmp_path):
    with pytest.raises(UsageError, match="no such file"):
        load_jobs(tmp_path / "missing.toml")
    with pytest.raises(UsageError, match=r"\.toml, \.json or \.csv"):
        load_jobs(write(tmp_path, "x", "jobs.yaml"))


@pytest.mark.parametrize(
    "table, message",
    [
        ({"mode": 9}, "invalid choice"),
        ({"eye": [0, 1]}, "not X,Y,Z"),
        ({"fov": "wide"}, "not a number"),
        ({"specular": "maybe"}, "expected true or false"),
        ({"mode": True}, "not true/false"),
        ({"device": "gpu"}, "whole batch"),
        ({"flags": "--mode 2 -o x.png"}, "inside the batch's -o folder"),
        ({"flags": "--frobnicate"}, "unrecognised flags: --frobnicate"),
        ({"material": "bricks", "color": "c.png"}, None),
    ],
)
def test_a_jobs_own_bad_flags_fail_that_job_only(tmp_path, table, message):
    """The file loads; the job carries its error and prepare() raises it (one line)."""
    lines = ['[[job]]\noutput = "ok.png"', '[[job]]\noutput = "bad.png"']
    for k, v in table.items():
        lines.append(f"{k} = {json.dumps(v)}")
    jobs = load_jobs(write(tmp_path, "\n".join(lines))).jobs
    prepare(jobs[0], tmp_path)
    if message is None:  # both given: the worker's material_from_args says so, as render does
        (tmp_path / "c.png").write_bytes(b"")  # (a missing file would fail it when planned)
        prepare(jobs[1], tmp_path)
        return
    with pytest.raises(JobError, match=message) as e:
        prepare(jobs[1], tmp_path)
    assert "\n" not in str(e.value)


def test_scene_ranges_are_checked_before_a_job_runs(tmp_path):
    jobs = load_jobs(write(tmp_path, '[[job]]\noutput = "a.png"\nfov = 200\n')).jobs
    with pytest.raises(UsageError, match=r"bad value fov 200.0 \(--fov\)"):
        prepare(jobs[0], tmp_path)


def test_relative_paths_are_read_from_the_jobs_files_folder(tmp_path, materials):
    from vkparallax.imageio.write import write_image

    lib = tmp_path / "lib"
    (lib / "stone").mkdir(parents=True)
    write_image(lib / "stone" / "stone_color.png", materials["bricks"].color)
    (lib / "slate.toml").write_text('color = "stone/stone_color.png"\n')
    p = write(
        lib,
        '[[job]]\noutput = "a.png"\ncolor = "stone/stone_color.png"\n'
        '[[product]]\nmaterials = ["*/", "slate.toml"]\n',
    )
    a, stone, slate = load_jobs(p).jobs
    assert (stone.output, slate.output) == ("stone_default_m3_pom.png", "slate_default_m3_pom.png")
    items = [prepare(j, tmp_path / "out") for j in (a, stone, slate)]
    assert items[0].material["color"] == str(lib / "stone" / "stone_color.png")
    assert items[1].material["material"] == str(lib / "stone")
    assert str(lib / "stone" / "stone_color.png") in items[1].inputs
    assert items[2].inputs == (str(lib / "slate.toml"), str(lib / "stone" / "stone_color.png"))


def test_params_digest_follows_flags_and_input_files(tmp_path, materials):
    from vkparallax.imageio.write import write_image

    write_image(tmp_path / "c.png", materials["bricks"].color)
    p = write(tmp_path, '[[job]]\noutput = "a.png"\ncolor = "c.png"\n[[job]]\nname = "b"\n')
    a, b = load_jobs(p).jobs
    first = prepare(a, tmp_path).params
    assert prepare(a, tmp_path).params == first
    write_image(tmp_path / "c.png", materials["cobbles"].color)
    assert prepare(a, tmp_path).params != first  # the input changed
    q = write(tmp_path, '[[job]]\noutput = "a.png"\ncolor = "c.png"\nmode = 3\n', "q.toml")
    assert prepare(load_jobs(q).jobs[0], tmp_path).params != prepare(a, tmp_path).params


def test_table_argv_spellings():
    assert table_argv({"max_samples": 8, "--min-samples": 4, "invert_height": False}) == [
        "--max-samples",
        "8",
        "--min-samples",
        "4",
    ]
