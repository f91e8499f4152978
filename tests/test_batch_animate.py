"""Animate jobs in `vkparallax batch`: a clip's frames split into chunks (each frame once, in
order), rendered on any worker and joined in order -- the same files as `vkparallax animate`
with the same flags from 1 worker, 2 workers, shipped inputs and Ray actors; a chunk whose
worker is SIGKILLed retried; a chunk that fails for good failing its clip alone; bad clips
failing alone with animate's own line; and --resume / interrupts (a video leaves nothing, a
frames folder keeps its frames and resumes)."""

from __future__ import annotations

import json
import os
import random
import re
import shutil
import signal
from pathlib import Path

import numpy as np
import pytest
from batchkit import files, jobs_of, no_temps, run, write
from conftest import validation_on

from vkparallax.batch import load_jobs
from vkparallax.batch.clips import Clip, chunk_size, split
from vkparallax.batch.jobflags import parse
from vkparallax.cli import main
from vkparallax.errors import UsageError

FLAGS = ["--size", "64x48", "--max-samples", "24"]
CLIPS = {
    "modes.mp4": ["--preset", "modes", "--frames", "12"],
    "orbit/": [
        "--material",
        "cobbles",
        "--frames",
        "10",
        "--caption",
        "frame {frame} of {frames} at {time:.2f} s",
    ],
    "light.png": ["--preset", "light", "--frames", "7", "--caption", "none", "--shadows", "soft"],
    "height.webp": ["--preset", "height", "--frames", "6", "--eye", "0,0.6,2"],
}
"""Each clip of JOBS as `vkparallax animate` flags (with FLAGS, the file's defaults)."""

JOBS = """
[defaults]
size = "64x48"
max_samples = 24
grid = true                    # render's own flag: the clips leave it out
[[job]]
output = "still.png"
material = "shapes"
[[animate]]
output = "modes.mp4"
preset = "modes"
frames = 12
[[animate]]
output = "orbit/"
material = "cobbles"
frames = 10
caption = "frame {frame} of {frames} at {time:.2f} s"
[[animate]]
output = "light.png"
flags = "--preset light --frames 7 --caption none --shadows soft"
[[animate]]
output = "height.webp"
preset = "height"
frames = 6
eye = [0, 0.6, 2]
"""

TIMING = ("gpu_ms", "wall_ms", "job_ms", "worker")


def cli_clip(out: Path, name: str) -> None:
    target = str(out / name) + ("/" if name.endswith("/") else "")
    assert main(["animate", "-o", target, *FLAGS, *CLIPS[name], "--quiet"]) == 0


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """What `vkparallax animate` makes of each clip."""
    d = tmp_path_factory.mktemp("animate-cli")
    for name in CLIPS:
        cli_clip(d, name)
    return d


def assert_same_as_cli(out: Path, ref: Path, names=tuple(CLIPS)) -> None:
    """Every clip byte for byte: the frames folder's PNGs, and the MP4 (x264 is deterministic
    for one input and one setting on one machine), APNG and WebP files."""
    for name in names:
        if name.endswith("/"):
            want = sorted(p.name for p in (ref / name).iterdir())
            assert sorted(p.name for p in (out / name).iterdir()) == want, name
            for f in want:
                assert (out / name / f).read_bytes() == (ref / name / f).read_bytes(), f
        else:
            assert (out / name).read_bytes() == (ref / name).read_bytes(), name


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory, reference):
    d = tmp_path_factory.mktemp("batch-anim1")
    jobs = write(d / "jobs.toml", JOBS)
    res = run(jobs, d / "out", workers=1, frames_per_chunk=4)
    assert res.exit_code == 0, [r.error for r in res.records if r.error]
    return jobs, d / "out", res


def begun_frames(events: list[dict], job: str) -> set[int]:
    out: set[int] = set()
    for kw in events:
        if kw.get("job") == job and "frames" in kw:
            a, _, b = kw["frames"].partition("-")
            out.update(range(int(a), int(b or a) + 1))
    return out


# -- the split -------------------------------------------------------------------------------
def test_chunks_cover_every_frame_once_in_order():
    rng = random.Random(13)
    for _ in range(300):
        total = rng.randint(1, 80)
        frames = sorted(rng.sample(range(total), rng.randint(1, total)))
        per = rng.randint(1, 12)
        chunks = split(frames, per)
        assert [k for c in chunks for k in c] == frames  # each once, in order
        assert all(1 <= len(c) <= per for c in chunks)
        assert all(len(c) == per for c in chunks[:-1])  # only the last is short
    with pytest.raises(ValueError):
        split([0, 1], 0)
    assert chunk_size(240, 1) == 30 and chunk_size(240, 4) == 30 and chunk_size(8, 2) == 4
    assert chunk_size(3, 8) == 1 and chunk_size(240, 4, asked=7) == 7


def test_a_clips_chunks_are_its_frames_with_their_captions(one_worker, tmp_path):
    """A chunk's TimelinePart answers for its frames as the whole Timeline does: the same
    scenes and the same caption text ({frame} and {frames} are the clip's)."""
    from vkparallax.batch.clips import prepare_clip
    from vkparallax.batch.worker import job_material

    jobs, _, _ = one_worker
    job = next(j for j in load_jobs(jobs).jobs if j.output == "orbit/")
    clip = prepare_clip(job, tmp_path, job_material)
    clip.kept = frozenset({0, 4, 5})
    chunks = clip.chunks(3)
    assert [c.frames for c in chunks] == [(1, 2, 3), (6, 7, 8), (9,)]
    tl = clip.timeline
    for c in chunks:
        assert len(c.part) == len(tl) == 10
        for k in c.frames:
            assert c.part[k] == tl[k]
            assert (
                c.part.caption(k, 2.0)
                == tl.caption(k, 2.0)
                == f"frame {k} of 10 at " + (f"{k / 30:.2f} s")
            )
        with pytest.raises(IndexError):
            c.part[c.frames[-1] + 1]


# -- the same files from every executor ------------------------------------------------------
def test_one_worker_makes_the_files_of_vkparallax_animate(one_worker, reference):
    _, out, res = one_worker
    assert_same_as_cli(out, reference)
    assert main(["render", *res.records[0].flags, "-o", str(out.parent / "still.png")]) == 0
    assert (out / "still.png").read_bytes() == (out.parent / "still.png").read_bytes()
    recs = {r.output: r for r in res.records}
    assert recs["orbit/"].frames == 10 and recs["orbit/"].frames_done == [[0, 10]]
    assert recs["modes.mp4"].command == "animate" and recs["modes.mp4"].frames_done is None
    assert all(r.gpu_ms > 0 and r.wall_ms > 0 for r in res.records)
    assert not (out / ".batch-journal.jsonl").exists()
    no_temps(out)
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temp folders


@pytest.mark.parametrize(
    "how",
    [{"workers": 2, "frames_per_chunk": 3}, {"workers": 2, "ship_inputs": True}],
    ids=["2-workers", "2-workers-shipped"],
)
def test_two_workers_make_the_same_files(one_worker, tmp_path, how):
    jobs, out1, res1 = one_worker
    sheet = tmp_path / "sheet.png"
    res = run(jobs, tmp_path / "out", contact_sheet=sheet, **how)
    assert res.exit_code == 0, [r.error for r in res.records if r.error]
    assert files(tmp_path / "out") == files(out1)
    assert jobs_of(res.summary) == jobs_of(res1.summary)
    assert len({w for r in res.records for w in r.worker.split(", ")}) == 2
    no_temps(tmp_path / "out")
    from PIL import Image

    cells = np.asarray(Image.open(sheet).convert("RGBA"))
    grey = np.all(cells == (70, 70, 70, 255), axis=-1).sum()
    assert grey < 500, "a clip's cell on the contact sheet is the grey of a failed job"


def test_ray_actors_make_the_same_files(cluster, one_worker, tmp_path):
    jobs, out1, res1 = one_worker
    res = run(jobs, tmp_path / "out", ray="", workers=2, frames_per_chunk=5)
    assert res.exit_code == 0, [r.error for r in res.records if r.error]
    assert res.executor["executor"] == "ray"
    assert files(tmp_path / "out") == files(out1)
    assert jobs_of(res.summary) == jobs_of(res1.summary)
    no_temps(tmp_path / "out")


# -- faults ----------------------------------------------------------------------------------
def test_a_chunk_whose_worker_is_killed_is_retried(one_worker, tmp_path, reference):
    jobs, out1, _ = one_worker
    killed = []

    def kill(kind, **kw):
        if kind == "begun" and kw.get("chunk") == 1 and kw["attempt"] == 1:
            os.kill(kw["pid"], signal.SIGKILL)
            killed.append((kw["job"], kw["pid"], kw["frames"]))

    res = run(jobs, tmp_path / "out", workers=2, frames_per_chunk=4, on_event=kill)
    assert res.exit_code == 0, [r.error for r in res.records if r.error]
    assert {k[0] for k in killed} == {"modes", "orbit", "light", "height"}
    for job, pid, frames in killed:
        rec = next(r for r in res.records if r.job == job)
        assert rec.status == "ok" and rec.attempts == 2
        assert len(rec.retried) == 1 and rec.retried[0].startswith(f"frames {frames}: worker ")
        assert f"(pid {pid}) killed by SIGKILL" in rec.retried[0]
    assert files(tmp_path / "out") == files(out1)
    no_temps(tmp_path / "out")
    assert not [p for p in (tmp_path / "out").iterdir() if p.name.startswith(".")]


def test_a_chunk_that_fails_for_good_fails_its_clip_alone(tmp_path):
    jobs = write(tmp_path / "jobs.toml", JOBS)
    out = tmp_path / "out"

    def kill(kind, **kw):
        if kind == "begun" and kw["job"] in ("modes", "orbit") and kw.get("chunk") == 1:
            os.kill(kw["pid"], signal.SIGKILL)

    res = run(jobs, out, workers=2, frames_per_chunk=4, retries=0, on_event=kill)
    assert res.exit_code == 1
    status = {r.job: r.status for r in res.records}
    assert status == {
        "still": "ok",
        "modes": "failed",
        "orbit": "failed",
        "light": "ok",
        "height": "ok",
    }
    for r in res.records:
        if r.status == "failed":
            # chunk 1 (4-7), or a later one where the kill came after it (a busy machine)
            assert re.match(r"frames (4-7|8-9|8-11): worker ", r.error), r.error
            assert "killed by SIGKILL (gave up after 1 attempts)" in r.error
            assert "\n" not in r.error
    # nothing of the failed clips is left: no video, no frames, no temp folder or file
    assert sorted(p.name for p in out.iterdir()) == [
        "height.webp",
        "light.png",
        "still.png",
        "summary.csv",
        "summary.json",
    ]
    data = json.loads((out / "summary.json").read_text())
    assert next(j for j in data["jobs"] if j["job"] == "orbit")["frames_done"] == []


def _cli_error(capsys, *argv: str) -> str:
    assert main(["animate", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    return err.removeprefix("vkparallax: error: ")


def test_bad_clips_fail_alone_with_animates_line(tmp_path, capsys):
    (tmp_path / "fly.toml").write_text(
        "[[keyframes]]\ntime = 0\nmode = 0\n[[keyframes]]\ntime = 1\nmode = 7\n"
    )
    jobs = write(
        tmp_path / "jobs.toml",
        '[defaults]\nsize = "64x48"\n'
        '[[animate]]\noutput = "spin.mp4"\npreset = "spin"\n'
        '[[animate]]\noutput = "fly.mp4"\nkeyframes = "fly.toml"\n'
        '[[animate]]\noutput = "odd.mp4"\nsize = "63x48"\nframes = 2\n'
        '[[animate]]\noutput = "grid.mp4"\ngrid = true\n'
        '[[animate]]\noutput = "resume/"\nresume = true\n'
        '[[animate]]\noutput = "good/"\nframes = 2\n',
    )
    res = run(jobs, tmp_path / "out", workers=1)
    assert res.exit_code == 1
    err = {r.job: r.error for r in res.records}
    assert [r.status for r in res.records] == ["failed"] * 5 + ["ok"]
    said = capsys.readouterr().err  # the batch says why each failed
    assert all(f"failed: {job}: {why}" in said for job, why in err.items() if why)
    x = str(tmp_path / "x.mp4")
    assert _cli_error(capsys, "-o", x, "--preset", "spin").endswith(err["spin"])
    assert err["spin"].startswith("argument --preset: invalid choice: 'spin'")
    fly = str(tmp_path / "fly.toml")
    assert err["fly"] == _cli_error(capsys, "-o", x, "--size", "64x48", "--keyframes", fly)
    assert "keyframe 2 (time 1): bad value mode 7 (--mode)" in err["fly"]
    assert err["odd"] == _cli_error(capsys, "-o", x, "--size", "63x48", "--frames", "2")
    assert err["grid"] == "bad key 'grid': --grid is a render flag, not an animate one"
    assert "vkparallax batch --resume" in err["resume"]
    out = tmp_path / "out"
    assert sorted(p.name for p in out.iterdir()) == ["good", "summary.csv", "summary.json"]
    assert len(list((out / "good").iterdir())) == 2


def test_structural_errors_stop_the_batch_before_it_starts(tmp_path):
    def load(text: str, name: str = "jobs.toml"):
        return load_jobs(write(tmp_path / name, text))

    with pytest.raises(UsageError, match=r"bad output 'clip.avi' in animate job 1 .*\.mp4"):
        load('[[animate]]\noutput = "clip.avi"\n')
    with pytest.raises(UsageError, match=r"animate job 1 of .* has no output"):
        load('[[animate]]\npreset = "orbit"\n')
    with pytest.raises(UsageError, match=r"frames/x.png of job 1 .* inside the frames folder"):
        load('[[job]]\noutput = "frames/x.png"\n[[animate]]\noutput = "frames/"\n')
    with pytest.raises(UsageError, match=r"bad command 'anim' in row 2"):
        load("command,output\nanim,a.mp4\n", "jobs.csv")


def test_csv_rows_can_be_clips(tmp_path):
    jobs = load_jobs(
        write(
            tmp_path / "jobs.csv",
            "command,output,preset,frames,mode,size\n"
            "animate,clip.mp4,modes,4,,64x48\n"
            ",still.png,,,2,\n"
            "render,bad.png,modes,,,\n",
        )
    )
    clip, still, bad = jobs.jobs
    assert (clip.command, still.command, bad.command) == ("animate", "render", "render")
    args = parse(clip.argv, "animate")
    assert (args.preset, args.frames, args.size) == ("modes", 4, (64, 48))
    assert parse(still.argv).mode == 2
    assert bad.error.startswith("unknown key 'preset': expected a render flag")


# -- resume and interrupts -------------------------------------------------------------------
ORBIT = """
[[job]]
output = "still.png"
size = "64x48"
[[animate]]
output = "orbit/"
flags = "--size 64x48 --max-samples 24"
material = "cobbles"
frames = 10
caption = "frame {frame} of {frames} at {time:.2f} s"
"""


def test_an_interrupted_frames_folder_keeps_its_frames_and_resumes(tmp_path, reference):
    jobs = write(tmp_path / "jobs.toml", ORBIT)
    out = tmp_path / "out"

    def stop_at_chunk_2(kind, **kw):
        if kind == "begun" and kw.get("chunk") == 2:
            raise KeyboardInterrupt

    res = run(jobs, out, workers=1, frames_per_chunk=3, on_event=stop_at_chunk_2)
    assert res.interrupted and res.exit_code == 130
    rec = res.records[1]
    assert rec.status == "not run" and rec.error == "interrupted"
    assert rec.frames_done == [[0, 6]]
    assert json.loads(res.summary.read_text())["jobs"][1]["frames_done"] == [[0, 6]]
    no_temps(out)
    ref = reference / "orbit"
    for k in range(6):
        name = f"frame_{k:05d}.png"
        assert (out / "orbit" / name).read_bytes() == (ref / name).read_bytes()
    kept = {k: (out / "orbit" / f"frame_{k:05d}.png").stat().st_mtime_ns for k in range(6)}

    events: list[dict] = []
    res2 = run(jobs, out, workers=1, resume=True, on_event=lambda k, **kw: events.append(kw))
    assert res2.exit_code == 0
    assert [r.status for r in res2.records] == ["skipped", "ok"]
    assert begun_frames(events, "orbit") == set(range(6, 10))
    assert {k: (out / "orbit" / f"frame_{k:05d}.png").stat().st_mtime_ns for k in kept} == kept
    assert_same_as_cli(out, reference, ["orbit/"])

    # done: nothing runs again; another caption (other parameters): every frame again
    events.clear()
    run(jobs, out, workers=1, resume=True, on_event=lambda k, **kw: events.append(kw))
    assert begun_frames(events, "orbit") == set()
    write(jobs, ORBIT.replace("at {time:.2f} s", "at {time:.3f} s"))
    run(jobs, out, workers=1, resume=True, on_event=lambda k, **kw: events.append(kw))
    assert begun_frames(events, "orbit") == set(range(10))


def test_resume_reads_the_frames_a_killed_batch_journalled(one_worker, tmp_path, reference):
    jobs, out1, res1 = one_worker
    out = tmp_path / "out"
    shutil.copytree(out1, out)
    (out / "summary.json").unlink()  # as if the batch had been SIGKILLed mid-clip
    rec = next(r for r in res1.records if r.output == "orbit/")
    line = {"output": "orbit/", "status": "partial", "params": rec.params}
    with open(out / ".batch-journal.jsonl", "w") as f:
        f.write(json.dumps({**line, "frames_done": [[0, 3]]}) + "\n")
        f.write(json.dumps({**line, "frames_done": [[0, 3], [8, 10]]}) + "\n")
        f.write('{"output": "orbit/", "status": "partial", "par')  # cut short by the kill
    events: list[dict] = []
    res = run(jobs, out, workers=1, resume=True, on_event=lambda k, **kw: events.append(kw))
    assert res.exit_code == 0
    assert begun_frames(events, "orbit") == set(range(3, 8))
    assert begun_frames(events, "modes") == set(range(12))  # no record: every frame
    assert files(out) == files(out1)


def test_an_interrupted_video_leaves_nothing_and_resume_renders_it(tmp_path, reference):
    jobs = write(tmp_path / "jobs.toml", JOBS)
    out = tmp_path / "out"

    def stop(kind, **kw):
        if kind == "begun" and kw["job"] == "modes" and kw.get("chunk") == 2:
            raise KeyboardInterrupt

    res = run(jobs, out, workers=1, frames_per_chunk=4, on_event=stop)
    assert res.interrupted
    status = {r.job: r.status for r in res.records}
    assert status["still"] == "ok" and status["modes"] == "not run"
    assert not (out / "modes.mp4").exists()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temp folder or file
    no_temps(out)

    events: list[dict] = []
    res2 = run(jobs, out, workers=1, resume=True, on_event=lambda k, **kw: events.append(kw))
    assert res2.exit_code == 0
    assert {r.job: r.status for r in res2.records}["still"] == "skipped"
    assert begun_frames(events, "modes") == set(range(12))
    assert_same_as_cli(out, reference)
    events.clear()
    res3 = run(jobs, out, workers=1, resume=True, on_event=lambda k, **kw: events.append(kw))
    assert [r.status for r in res3.records] == ["skipped"] * 5 and not events


def test_validation_is_clean_for_clips(one_worker):
    if not validation_on():
        pytest.skip("validation off (VKPARALLAX_VALIDATE unset)")
    ex = one_worker[2].executor
    assert ex["validate"] is True and ex["validation_errors"] == 0


def test_prepare_refuses_a_folder_where_a_clip_file_goes(tmp_path):
    from vkparallax.batch.clips import prepare_clip
    from vkparallax.batch.jobflags import JobError
    from vkparallax.batch.worker import job_material

    (tmp_path / "out" / "clip.mp4").mkdir(parents=True)
    job = load_jobs(write(tmp_path / "j.toml", '[[animate]]\noutput = "clip.mp4"\n')).jobs[0]
    with pytest.raises(JobError, match=r"clip.mp4 is a folder"):
        prepare_clip(job, tmp_path / "out", job_material)
    assert isinstance(prepare_clip(job, tmp_path / "other", job_material), Clip)


def test_the_documented_clips_file(tmp_path):
    from vkparallax.batch.clips import prepare_clip
    from vkparallax.batch.worker import job_material

    path = Path(__file__).resolve().parents[1] / "docs" / "examples" / "clips.toml"
    assert path.read_text().strip() in (path.parents[1] / "batch.md").read_text()
    clips = [prepare_clip(j, tmp_path, job_material) for j in load_jobs(path).jobs]
    assert [(c.output, c.kind, c.total) for c in clips] == [
        ("bpmodes.mp4", "mp4", 240),
        ("turntable/", "folder", 240),
    ]
    assert [s.mode for s in clips[0].timeline][::60] == [0, 1, 2, 3]
    assert clips[1].timeline.caption(7) == "frame 7 of 240"


def test_a_slow_join_holds_back_the_chunks_ahead_of_it(tmp_path, reference, monkeypatch):
    """While the encoder is the slow part, a video's chunks start only JOIN_AHEAD chunks per
    worker ahead of its join: the frames waiting in the temp folder stay bounded."""
    import time as _time

    from vkparallax.batch import join, schedule

    load = join.np.load

    def slow_load(*a, **kw):
        _time.sleep(0.1)
        return load(*a, **kw)

    monkeypatch.setattr(join.np, "load", slow_load)
    jobs = write(
        tmp_path / "jobs.toml",
        '[defaults]\nsize = "64x48"\nmax_samples = 24\n'
        '[[animate]]\noutput = "modes.mp4"\npreset = "modes"\nframes = 12\n',
    )
    out = tmp_path / "out"
    waiting = []

    def count(kind, **kw):
        if kind == "begun":
            waiting.append(sum(len(list(d.glob("*.npy"))) for d in out.glob(".modes.mp4-*")))

    res = run(jobs, out, workers=1, frames_per_chunk=2, on_event=count)
    assert res.exit_code == 0
    window = schedule.JOIN_AHEAD * 1 * 2
    assert len(waiting) == 6 and max(waiting) <= window, waiting
    assert_same_as_cli(out, reference, ["modes.mp4"])


def test_json_jobs_files_hold_clips_too(tmp_path):
    data = {
        "defaults": {"size": [64, 48], "grid": True},
        "job": [{"output": "a.png"}],
        "animate": [{"output": "b.mp4", "preset": "light", "turns": 0.5}],
    }
    a, b = load_jobs(write(tmp_path / "jobs.json", json.dumps(data))).jobs
    assert (a.command, b.command, b.output) == ("render", "animate", "b.mp4")
    assert parse(a.argv).grid is True
    args = parse(b.argv, "animate")
    assert (args.preset, args.turns, args.size) == ("light", 0.5, (64, 48))


def test_cli_ctrl_c_mid_clip(tmp_path):
    """A real SIGINT: the workers are stopped mid-chunk; the video leaves nothing, the frames
    folder keeps whole frames and records them; `--resume` finishes it."""
    import subprocess
    import sys
    import time

    jobs = write(
        tmp_path / "jobs.toml",
        '[defaults]\nsize = "96x72"\n'
        '[[animate]]\noutput = "clip.mp4"\npreset = "modes"\nframes = 300\n'
        '[[animate]]\noutput = "frames/"\nframes = 100\n',
    )
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "vkparallax", "batch", str(jobs), "-o", str(out)]
    argv += ["--workers", "2", "--frames-per-chunk", "5"]
    p = subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 60  # the video held back by its join, the folder's chunks run
    while time.time() < deadline and not (
        list(out.glob(".clip.mp4-chunks-*")) and len(list(out.glob("frames/frame_*.png"))) >= 5
    ):
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 130, stderr
    said = stderr.splitlines()  # the summary line is status: stderr
    assert any(ln.startswith("interrupted: 2 jobs:") for ln in said), stderr
    data = json.loads((out / "summary.json").read_text())
    clip, frames = data["jobs"]
    assert clip["status"] == frames["status"] == "not run"
    assert not (out / "clip.mp4").exists()
    assert not [q for q in out.iterdir() if q.name.startswith(".")]
    no_temps(out)
    done = {k for a, b in frames["frames_done"] for k in range(a, b)}
    assert len(done) % 5 == 0  # whole chunks
    have = {int(q.stem.split("_")[1]) for q in (out / "frames").glob("frame_*.png")}
    assert done <= have
    for w in data["executor"]["worker_info"]:
        with pytest.raises(ProcessLookupError):
            os.kill(w["pid"], 0)
    p2 = subprocess.run([*argv, "--resume"], capture_output=True, text=True, timeout=120)
    assert p2.returncode == 0, p2.stderr
    assert len(list((out / "frames").glob("frame_*.png"))) == 100
    assert (out / "clip.mp4").is_file()
