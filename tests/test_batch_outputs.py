"""Where batch jobs write, against hostile files: outputs that leave the -o folder (by `..`
or by a link already inside it), outputs that share a stem, a job whose scene is invalid.
Each a reproduction that once failed."""

from __future__ import annotations

import json
import os

import pytest
from batchkit import run, write

from vkparallax.batch import load_jobs
from vkparallax.batch.jobflags import JobError
from vkparallax.batch.prepare import prepare
from vkparallax.cli import main
from vkparallax.errors import UsageError

TINY = '[defaults]\nsize = "16x12"\nmax_samples = 8\n'


# -- outputs -----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "table",
    [
        'depth_out = "../x.npy"',
        'depth_out = "/tmp/x.npy"',
        'flags = "--depth-out ../x.npy"',
        'depth_out = "summary.json"',
    ],
)
def test_depth_out_leaving_the_folder_is_the_rule_of_output(tmp_path, table):
    """One rule for both: an output or depth file outside -o stops the file before it runs,
    as `output = "../x"` does."""
    p = write(tmp_path / "jobs.toml", f'[[job]]\noutput = "a.png"\n{table}\n')
    with pytest.raises(UsageError, match="bad value --depth-out") as e:
        load_jobs(p)
    assert not isinstance(e.value, JobError)
    q = write(tmp_path / "p.toml", '[[product]]\nmodes = [1, 2]\ndepth_out = "../d.npy"\n')
    with pytest.raises(UsageError, match="bad value --depth-out"):
        load_jobs(q)


def test_outputs_that_share_a_stem_are_named_with_their_extension(tmp_path):
    p = write(
        tmp_path / "jobs.toml",
        '[[animate]]\noutput = "clip.mp4"\n[[animate]]\noutput = "clip.gif"\n'
        '[[animate]]\noutput = "clip/"\n[[job]]\noutput = "still.png"\n',
    )
    assert [j.name for j in load_jobs(p).jobs] == ["still", "clip.mp4", "clip.gif", "clip"]
    q = write(tmp_path / "q.toml", '[[job]]\nname = "x"\n[[job]]\noutput = "y.png"\nname = "x"\n')
    with pytest.raises(UsageError, match="duplicate job name 'x'"):
        load_jobs(q)  # names the file gives still clash


def test_a_link_inside_the_output_folder_is_not_followed_out(tmp_path):
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / "link").symlink_to(elsewhere)
    (out / "file.png").symlink_to(elsewhere / "f.png")
    (out / "inner").mkdir()
    (out / "ok").symlink_to(out / "inner")  # a link that stays inside is fine
    p = write(
        tmp_path / "jobs.toml",
        '[[job]]\noutput = "link/a.png"\n[[job]]\noutput = "file.png"\n'
        '[[job]]\noutput = "ok/b.png"\ndepth_out = "link/d.npy"\n[[job]]\noutput = "ok/c.png"\n',
    )
    a, f, b, c = load_jobs(p).jobs
    with pytest.raises(JobError, match=r"link is a link out of the -o folder"):
        prepare(a, out)
    with pytest.raises(JobError, match=r"file.png is a link out of the -o folder"):
        prepare(f, out)
    with pytest.raises(JobError, match=r"link out of the -o folder"):
        prepare(b, out)
    assert prepare(c, out).outputs == (str(out / "inner" / "c.png"),)


def test_an_invalid_scene_or_an_escaping_link_fails_its_job_alone(tmp_path):
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / "link").symlink_to(elsewhere)
    p = write(
        tmp_path / "jobs.toml",
        TINY + '[[job]]\nname = "good"\n[[job]]\nname = "fov"\nfov = 0\n'
        '[[job]]\noutput = "link/a.png"\n[[animate]]\noutput = "c/"\nframes = 2\nfov = 0\n',
    )
    res = run(p, out, workers=1)
    assert res.exit_code == 1
    status = {r.job: (r.status, r.error) for r in res.records}
    assert status["good"] == ("ok", "")
    assert status["fov"][0] == "failed" and "fov" in status["fov"][1]
    assert status["c"][0] == "failed" and "fov" in status["c"][1]
    assert status["link/a"][0] == "failed" and "link out of the -o folder" in status["link/a"][1]
    assert os.listdir(elsewhere) == []
    assert (out / "good.png").is_file()


def test_cli_a_bad_scene_fails_its_job_with_exit_1(tmp_path, capsys):
    p = write(tmp_path / "jobs.toml", TINY + '[[job]]\nname = "fov"\nfov = 0\n')
    assert main(["batch", str(p), "-o", str(tmp_path / "out"), "--no-progress"]) == 1
    assert "Traceback" not in capsys.readouterr().err
    job = json.loads((tmp_path / "out" / "summary.json").read_text())["jobs"][0]
    assert job["status"] == "failed" and "fov" in job["error"] and "\n" not in job["error"]


def test_a_jobs_file_that_is_not_utf8_is_a_usage_error(tmp_path, capsys):
    """Found by the fuzzer: bad bytes are a bad file (exit 2), as invalid TOML is."""
    p = tmp_path / "jobs.toml"
    p.write_bytes(b'[[job]]\nname = "\x80"\n')
    assert main(["batch", str(p), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not UTF-8 text (byte 16" in err


def test_a_journal_link_planted_in_the_output_folder_is_refused(tmp_path, capsys):
    out, target = tmp_path / "out", tmp_path / "victim.txt"
    out.mkdir()
    target.write_text("keep me\n")
    (out / ".batch-journal.jsonl").symlink_to(target)
    p = write(tmp_path / "jobs.toml", TINY + '[[job]]\nname = "a"\n')
    for resume in ([], ["--resume"]):
        assert main(["batch", str(p), "-o", str(out), "--no-progress", *resume]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and ".batch-journal.jsonl is a link" in err
    assert target.read_text() == "keep me\n"
