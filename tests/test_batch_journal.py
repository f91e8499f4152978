"""The --resume journal against hostile bytes: a line that is not UTF-8, a line claiming
10^9 frames, a torn last line. Each a reproduction that once failed."""

from __future__ import annotations

import json
import shutil

import pytest
from batchkit import run, write

from vkparallax.batch import summary
from vkparallax.batch.clips import frames_of
from vkparallax.batch.summary import Journal, Record
from vkparallax.cli import main

TINY = '[defaults]\nsize = "16x12"\nmax_samples = 8\n'


# -- the journal -----------------------------------------------------------------------------
def test_a_journal_line_that_is_not_utf8_is_skipped_and_counted(tmp_path):
    good = {"output": "a.png", "status": "ok", "params": "p"}
    (tmp_path / summary.JOURNAL).write_bytes(
        b'{"output": "\xff\xfe.png", "status": "ok"}\n' + json.dumps(good).encode() + b"\n[1]\n"
    )
    prev = summary.previous(tmp_path)
    assert prev.status == {"a.png": ("ok", "p")}
    assert prev.skipped == 2  # the bad bytes and a line that is not a record


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    """A finished two-job batch, to resume."""
    d = tmp_path_factory.mktemp("harden")
    jobs = write(d / "jobs.toml", TINY + '[[job]]\nname = "a"\n[[job]]\nname = "b"\nmode = 1\n')
    res = run(jobs, d / "out", workers=1)
    assert res.exit_code == 0, [r.error for r in res.records]
    return jobs, d / "out", res


def test_resume_with_a_non_utf8_journal_line_works_and_says_so(done, tmp_path, capsys):
    jobs, out1, res1 = done
    out = tmp_path / "out"
    shutil.copytree(out1, out)
    (out / "summary.json").unlink()
    lines = [
        json.dumps({"output": r.output, "status": "ok", "params": r.params}) for r in res1.records
    ]
    (out / summary.JOURNAL).write_bytes(b"\x80\x81 not text\n" + "\n".join(lines).encode() + b"\n")
    assert main(["batch", str(jobs), "-o", str(out), "--resume", "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "skipped 1 unreadable line(s)" in err and "internal error" not in err
    data = json.loads((out / "summary.json").read_text())
    assert [j["status"] for j in data["jobs"]] == ["skipped", "skipped"]


def test_frame_ranges_from_a_journal_are_clamped_to_the_clip():
    assert frames_of([[0, 1_000_000_000]], 12) == set(range(12))
    assert frames_of([[-5, 3], [10, 10**18], [True, 2], "x", [1]], 12) == {0, 1, 2, 10, 11}
    assert frames_of({"not": "a list"}, 12) == set()
    many = [[k, k + 1] for k in range(100_000)]
    assert len(frames_of(many, 5)) == 5


def test_a_record_after_a_torn_last_line_is_a_line_of_its_own(tmp_path):
    (tmp_path / summary.JOURNAL).write_text('{"output": "a.png", "status": "ok", "par')
    j = Journal(tmp_path, keep=True)
    j.add(Record(2, "b", "b.png", status="ok", params="q"))
    j.close(remove=False)
    prev = summary.previous(tmp_path)
    assert prev.status == {"b.png": ("ok", "q")} and prev.skipped == 1
    k = Journal(tmp_path, keep=True)  # a file that ends in a newline gets no empty line
    k.close(remove=False)
    assert not (tmp_path / summary.JOURNAL).read_text().endswith("\n\n")
