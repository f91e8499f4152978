"""`vkparallax batch` on local worker processes: the same bytes from 1 and 2 workers and from
`vkparallax render`, bad jobs failing alone, a SIGKILLed worker's job retried, --resume after
an interrupt, validation clean in the workers, shipped inputs, the contact sheet, and the
command line (exit codes, Ctrl-C)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from batchkit import JOBS, files, jobs_of, no_temps, run, write
from conftest import validation_on
from PIL import Image

from vkparallax.batch import load_jobs
from vkparallax.cli import main
from vkparallax.imageio.write import write_image


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory):
    """The reference run: every job through a single worker."""
    d = tmp_path_factory.mktemp("batch1")
    jobs = write(d / "jobs.toml", JOBS)
    res = run(jobs, d / "out", workers=1)
    assert res.exit_code == 0, [r.error for r in res.records if r.error]
    return jobs, d / "out", res


def test_two_workers_give_the_same_bytes_and_summary(one_worker, tmp_path):
    jobs, out1, res1 = one_worker
    res2 = run(jobs, tmp_path / "out", workers=2)
    assert res2.exit_code == 0
    assert res2.executor["workers"] == 2 and res2.executor["threads"]
    a, b = files(out1), files(tmp_path / "out")
    assert sorted(a) == sorted(b)
    assert len(a) == 2 + 8 + 1  # grid, cone + its depth, the 2 x 2 x 2 product
    assert all(a[k] == b[k] for k in a), [k for k in a if a[k] != b[k]]
    assert jobs_of(res1.summary) == jobs_of(res2.summary)
    pids = {r.worker for r in res2.records}
    assert len(pids) == 2, "both workers rendered"
    no_temps(tmp_path / "out")


def test_default_on_lavapipe_is_one_worker_per_core(one_worker, tmp_path, monkeypatch):
    # 2 x 1 thread beat 1 x 2 by 1.3-1.7x on 2 cores (BENCHMARKS.md, "Batch"); 0.1 ran one
    # worker per 4 cores, so 1 x 2 here.
    from vkparallax.batch import choose as batch_run
    from vkparallax.batch.executor import cores

    jobs, out1, _ = one_worker
    res = run(jobs, tmp_path / "out")
    want = min(batch_run.cpu_workers(cores()), len(res.records))
    assert res.executor["workers"] == want
    assert want == min(cores(), len(res.records))  # this machine has the memory for them
    assert res.executor["threads"] == str(max(1, cores() // res.executor["workers"]))
    assert files(out1) == files(tmp_path / "out")
    # memory bounds the default: room for one worker -> one worker with every core
    monkeypatch.setenv("VKPARALLAX_MEMORY_LIMIT_MB", "1500")
    assert batch_run.cpu_workers(16) == 1
    monkeypatch.setenv("VKPARALLAX_MEMORY_LIMIT_MB", "100000")
    assert batch_run.cpu_workers(16) == 16 and batch_run.cpu_workers(2) == 2


def test_a_batch_job_is_byte_for_byte_vkparallax_render(one_worker, tmp_path):
    _, out, res = one_worker
    for rec in res.records:
        if rec.output in ("grid.png", "cobbles_grazing_m2_pom.png"):
            mine = tmp_path / Path(rec.output).name
            assert main(["render", *rec.flags, "-o", str(mine)]) == 0
            assert mine.read_bytes() == (out / rec.output).read_bytes(), rec.output
    depth = np.load(out / "depth" / "cone-depth.npy")
    assert depth.shape == (48, 64) and np.isfinite(depth).any()


def test_the_summary_and_contact_sheet(one_worker, tmp_path):
    jobs, out, res = one_worker
    data = json.loads(res.summary.read_text())
    assert data["counts"] == {"ok": 10}
    assert data["executor"]["executor"] == "local"
    rows = (out / "summary.csv").read_text().splitlines()
    assert rows[0].split(",")[:3] == ["job", "status", "output"] and len(rows) == 11
    rec = data["jobs"][2]
    assert rec["job"] == "bricks_default_m2_pom" and rec["status"] == "ok"
    assert rec["gpu_ms"] > 0 and rec["wall_ms"] > 0 and rec["job_ms"] >= rec["wall_ms"]
    assert rec["attempts"] == 1 and rec["error"] == "" and rec["params"]


def test_bad_jobs_fail_alone_with_their_error(tmp_path, materials):
    write_image(tmp_path / "good.png", materials["cobbles"].color)
    (tmp_path / "corrupt.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0garbage" * 20)
    jobs = write(
        tmp_path / "jobs.toml",
        """
        [defaults]
        size = "48x32"
        [[job]]
        output = "ok.png"
        color = "good.png"
        [[job]]
        output = "missing.png"
        color = "nope.png"
        [[job]]
        output = "corrupt.png"
        normal = "corrupt.png"
        [[job]]
        output = "value.png"
        mode = 9
        [[job]]
        output = "unknown.png"
        material = "granite"
        [[job]]
        output = "ok2.png"
        material = "noise"
        """,
    )
    res = run(jobs, tmp_path / "out", workers=2, contact_sheet=tmp_path / "out" / "sheet.png")
    assert res.exit_code == 1
    status = {r.output: (r.status, r.error) for r in res.records}
    assert status["ok.png"] == ("ok", "") and status["ok2.png"] == ("ok", "")
    assert status["missing.png"][0] == "failed" and "nope.png" in status["missing.png"][1]
    assert "corrupt.png" in status["corrupt.png"][1]
    assert "invalid choice: 9" in status["value.png"][1]
    assert "unknown material 'granite'" in status["unknown.png"][1]
    for _, err in status.values():
        assert "\n" not in err and "Traceback" not in err
    made = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert made == ["ok.png", "ok2.png", "sheet.png", "summary.csv", "summary.json"]
    sheet = np.asarray(Image.open(tmp_path / "out" / "sheet.png"))
    assert sheet.shape[1] == 3 * (192 + 2 * 6)  # ceil(sqrt(6)) columns of 192 px + padding
    no_temps(tmp_path / "out")


def test_fail_fast_stops_at_the_first_failure(tmp_path):
    jobs = write(
        tmp_path / "jobs.toml",
        '[[job]]\noutput = "a.png"\nmode = 9\n[[job]]\noutput = "b.png"\nsize = "32x24"\n',
    )
    res = run(jobs, tmp_path / "out", workers=1, fail_fast=True)
    assert res.exit_code == 1
    assert [r.status for r in res.records] == ["failed", "not run"]
    assert "--fail-fast" in res.records[1].error
    assert not (tmp_path / "out" / "b.png").exists()


def test_a_worker_killed_mid_job_has_its_job_retried(one_worker, tmp_path):
    jobs, out1, _ = one_worker
    killed = []

    def kill_once(kind, **kw):
        if kind == "begun" and kw["job"] == "cobbles_default_m2_pom" and kw["attempt"] == 1:
            os.kill(kw["pid"], signal.SIGKILL)
            killed.append(kw["pid"])

    res = run(jobs, tmp_path / "out", workers=2, on_event=kill_once)
    assert killed, "the job never started"
    assert res.exit_code == 0
    rec = next(r for r in res.records if r.job == "cobbles_default_m2_pom")
    assert rec.status == "ok" and rec.attempts == 2
    assert len(rec.retried) == 1 and f"pid {killed[0]}) killed by SIGKILL" in rec.retried[0]
    assert f"pid {killed[0]}" not in rec.worker
    assert files(tmp_path / "out") == files(out1)
    summary = json.loads(res.summary.read_text())["jobs"]
    assert next(j for j in summary if j["job"] == rec.job)["retried"] == rec.retried
    no_temps(tmp_path / "out")


def test_a_job_that_kills_every_worker_gives_up_after_its_retries(tmp_path):
    jobs = write(tmp_path / "jobs.toml", '[[job]]\noutput = "a.png"\nsize = "32x24"\n')

    def kill(kind, **kw):
        if kind == "begun":
            os.kill(kw["pid"], signal.SIGKILL)

    res = run(jobs, tmp_path / "out", workers=1, retries=1, on_event=kill)
    assert res.exit_code == 1
    (rec,) = res.records
    assert rec.status == "failed" and rec.attempts == 2 and len(rec.retried) == 2
    assert "gave up after 2 attempts" in rec.error


def test_resume_after_an_interrupt_renders_only_what_is_missing(one_worker, tmp_path):
    jobs, out1, _ = one_worker
    out = tmp_path / "out"
    done = []

    def stop_after_three(kind, **kw):
        if kind == "done":
            done.append(kw["job"])
            if len(done) == 3:
                raise KeyboardInterrupt

    res = run(jobs, out, workers=1, on_event=stop_after_three)
    assert res.interrupted and res.exit_code == 130
    statuses = [r.status for r in res.records]
    assert statuses.count("ok") == 3 and statuses.count("not run") == 7
    assert not (out / ".batch-journal.jsonl").exists()
    no_temps(out)
    kept = {p: (out / p).stat().st_mtime_ns for p in files(out)}

    begun = []
    res2 = run(jobs, out, workers=2, resume=True, on_event=lambda k, **kw: begun.append(kw))
    assert res2.exit_code == 0
    started = {kw["job"] for kw in begun if "attempt" in kw}
    assert started == {r.job for r in res.records if r.status != "ok"}
    assert {r.job for r in res2.records if r.status == "skipped"} == set(done)
    assert all((out / p).stat().st_mtime_ns == t for p, t in kept.items())
    assert files(out) == files(out1)

    # everything current: nothing runs; a changed job and a deleted output run again
    changed = JOBS.replace("grid = true", "grid = true\nmax_samples = 12")
    write(jobs.parent / "changed.toml", changed)
    (out / "bricks_grazing_m3_pom.png").unlink()
    begun.clear()
    res3 = run(
        jobs.parent / "changed.toml",
        out,
        workers=1,
        resume=True,
        on_event=lambda k, **kw: begun.append(kw),
    )
    assert res3.exit_code == 0
    assert {kw["job"] for kw in begun if "attempt" in kw} == {"grid", "bricks_grazing_m3_pom"}


def test_resume_reads_the_journal_of_a_killed_run(one_worker, tmp_path):
    jobs, out1, res1 = one_worker
    out = tmp_path / "out"
    shutil.copytree(out1, out)
    (out / "summary.json").unlink()  # as if the batch had been SIGKILLed before writing it
    keep = ("grid.png", "bricks_default_m2_pom.png")
    with open(out / ".batch-journal.jsonl", "w") as f:
        for r in res1.records:
            if r.output in keep:
                f.write(json.dumps({"output": r.output, "status": "ok", "params": r.params}))
                f.write("\n")
        f.write('{"output": "cobbles_default_m2_po')  # the line the kill cut short
    begun = []
    run(jobs, out, workers=1, resume=True, on_event=lambda k, **kw: begun.append(kw))
    expected = {r.job for r in res1.records if r.output not in keep}
    assert {kw["job"] for kw in begun if "attempt" in kw} == expected


def test_validation_is_clean_in_the_workers(one_worker):
    if not validation_on():
        pytest.skip("validation off (VKPARALLAX_VALIDATE unset)")
    ex = one_worker[2].executor
    assert ex["validate"] is True and ex["validation_errors"] == 0
    assert ex["worker_info"] and all(w["validate"] for w in ex["worker_info"])


def test_shipped_inputs_give_the_same_bytes(tmp_path, materials):
    """Inputs sent to the workers as bytes and outputs sent back: the files `render` makes."""
    lib = tmp_path / "lib"
    (lib / "stone").mkdir(parents=True)
    m = materials["bricks"]
    write_image(lib / "stone" / "stone_color.png", m.color)
    write_image(lib / "stone" / "stone_height.png", (m.height * 65535).astype(np.uint16))
    write(
        lib / "stone" / "material.toml", 'color = "stone_color.png"\nheight = "stone_height.png"\n'
    )
    jobs = write(
        lib / "jobs.toml",
        '[defaults]\nsize = "48x32"\n[[product]]\nmaterials = ["stone"]\nmodes = [1, 3]\n'
        '[[job]]\noutput = "loose.png"\nheight = "stone/stone_height.png"\n',
    )
    res = run(jobs, tmp_path / "out", workers=1, ship_inputs=True)
    assert res.exit_code == 0
    made = files(tmp_path / "out")
    assert len(made) == 3
    cwd = os.getcwd()
    try:
        os.chdir(lib)  # the jobs' relative paths are the jobs file's
        for rec in res.records:
            mine = tmp_path / "render" / rec.output
            mine.parent.mkdir(exist_ok=True)
            assert main(["render", *rec.flags, "-o", str(mine)]) == 0
            assert mine.read_bytes() == made[rec.output], rec.output
    finally:
        os.chdir(cwd)


# -- the command line ---------------------------------------------------------------------
def test_cli_usage_errors(tmp_path, capsys):
    jobs = write(tmp_path / "jobs.toml", '[[job]]\noutput = "a.png"\n[[job]]\noutput = "a.png"\n')
    assert main(["batch", str(jobs), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "duplicate output a.png" in err
    assert not (tmp_path / "out").exists()
    ok = write(tmp_path / "ok.toml", '[[job]]\noutput = "summary.png"\n')
    sheet = ["--contact-sheet", str(tmp_path / "out" / "summary.png")]
    assert main(["batch", str(ok), "-o", str(tmp_path / "out"), *sheet]) == 2
    assert "duplicate output" in capsys.readouterr().err


def test_cli_ray_without_ray_says_how_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    jobs = write(tmp_path / "jobs.toml", '[[job]]\noutput = "a.png"\nsize = "16x16"\n')
    assert main(["batch", str(jobs), "-o", str(tmp_path / "out"), "--ray"]) == 1  # an extra
    assert "pip install 'vkparallax[cluster]'" in capsys.readouterr().err
    assert main(["batch", "--ray", str(jobs), "-o", str(tmp_path / "out")]) == 1  # --ray FILE
    assert "pip install 'vkparallax[cluster]'" in capsys.readouterr().err
    assert main(["batch", "-o", str(tmp_path / "out")]) == 2
    assert "required: JOBS" in capsys.readouterr().err


def test_cli_ctrl_c_keeps_what_finished(tmp_path):
    jobs = write(
        tmp_path / "jobs.toml",
        '[defaults]\nsize = "200x150"\n[[product]]\nmaterials = ["bricks"]\n'
        'views = ["default", "down", "grazing"]\nmodes = [0, 1, 2, 3]\n'
        'methods = ["pom", "relief", "secant", "exact"]\n',
    )
    out = tmp_path / "out"
    p = subprocess.Popen(
        [sys.executable, "-m", "vkparallax", "batch", str(jobs), "-o", str(out), "--workers", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # SIGINT may be inherited as ignored (a background job in CI): give the child the default
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 60
    # a finished job's file (pathlib's * also matches a job's hidden temp file)
    while time.time() < deadline and not [f for f in out.glob("*.png") if f.name[0] != "."]:
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 130, stderr
    said = stderr.splitlines()  # the summary line is status: stderr
    assert any(ln.startswith("interrupted: 48 jobs:") for ln in said), stderr
    data = json.loads((out / "summary.json").read_text())
    assert data["interrupted"] is True
    ok = [j for j in data["jobs"] if j["status"] == "ok"]
    assert 1 <= len(ok) < 48
    assert {p.name for p in out.glob("*.png")} == {j["output"] for j in ok}
    assert all(j["error"] == "interrupted" for j in data["jobs"] if j["status"] == "not run")
    no_temps(out)
    for w in data["executor"]["worker_info"]:
        with pytest.raises(ProcessLookupError):
            os.kill(w["pid"], 0)


# -- workers that cannot start ------------------------------------------------------------
def _schedule(tmp_path: Path, executor) -> None:
    from vkparallax.batch.prepare import prepare
    from vkparallax.batch.progress import Progress
    from vkparallax.batch.schedule import Scheduler
    from vkparallax.batch.summary import Journal, Record

    jobs = load_jobs(write(tmp_path / "jobs.toml", '[[job]]\noutput = "a.png"\nsize = "16x16"\n'))
    (tmp_path / "out").mkdir()
    items = [prepare(j, tmp_path / "out") for j in jobs.jobs]
    records = {j.index: Record(j.index, j.name, j.output) for j in jobs.jobs}
    journal = Journal(tmp_path / "out", keep=False)
    try:
        Scheduler(
            executor,
            items,
            records,
            retries=2,
            fail_fast=False,
            progress=Progress(1, 1, enabled=False),
            journal=journal,
        ).run(1)
    finally:
        executor.close(kill=True)
        journal.close(remove=True)


def test_a_worker_that_cannot_open_its_device_stops_the_batch(tmp_path):
    from vkparallax.batch.local import LocalExecutor
    from vkparallax.errors import DeviceError

    ex = LocalExecutor(devices=["9"], validate=False, env={})
    with pytest.raises(DeviceError, match=r"no worker could start: bad value --device 9"):
        _schedule(tmp_path, ex)


def test_a_worker_that_dies_while_starting_is_not_restarted_forever(tmp_path):
    from vkparallax.batch.local import LocalExecutor
    from vkparallax.errors import DeviceError

    ex = LocalExecutor(devices=["auto"], validate=False, env={"PYTHONHOME": str(tmp_path)})
    t0 = time.monotonic()
    with pytest.raises(DeviceError, match=r"no worker could start: worker 0 \(pid \d+\) exited"):
        _schedule(tmp_path, ex)
    assert time.monotonic() - t0 < 30
    assert ex._spawned == 2  # the first try and one restart
