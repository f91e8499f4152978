"""Hardening, round 4: batch workers die with their batch and publish nothing after
it is gone; --resume keys a job on the content of every file it reads; paths in jobs and
keyframe files resolve from that file's folder, never from the working directory.

Waits are deadlines (poll until a condition or a time limit), never fixed sleeps: the suite
must hold with busy loops beside it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from batchkit import run, write

DEADLINE_S = 8.0
"""How long a worker may outlive its killed batch (the fix: well under a second)."""


def _wait_for(cond, timeout: float, step: float = 0.02) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(step)
    return bool(cond())


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if int(fields[1]) == pid:
            out.append(int(d.name))
    return out


def _gone(pid: int) -> bool:
    """No such process, or a zombie (dead, waiting for whoever adopted it to reap it)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat[stat.rindex(")") + 2] in "ZX"


def _kill_all(pids: list[int]) -> None:
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


# -- 1. workers die with their batch --------------------------------------------------------
LONG = (
    'size = "3072x3072"\nmethod = "relief"\nmin_samples = 4096\nmax_samples = 4096\n'
    'shadows = "soft"\neye = [0, 0.3, 2]\n'
)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_kill_9_of_the_batch_takes_its_workers_and_nothing_is_written_after(tmp_path):
    jobs = write(
        tmp_path / "jobs.toml",
        '[[job]]\noutput = "a-first.png"\nsize = "16x16"\n'
        f'[[job]]\noutput = "b-long.png"\n{LONG}[[job]]\noutput = "c-long.png"\n{LONG}',
    )
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "vkparallax", "batch", str(jobs), "-o", str(out)]
    p = subprocess.Popen(
        [*cmd, "--workers", "2", "-q"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    workers: list[int] = []
    try:
        # the first job's file: one worker is now on a long job, the other has started one
        assert _wait_for(lambda: (out / "a-first.png").exists() or p.poll() is not None, 120)
        assert p.poll() is None, p.stderr.read().decode()
        workers = [c for c in _children(p.pid) if "batch.proc" in _cmdline(c)]
        assert len(workers) == 2, workers
        p.kill()
        p.wait(timeout=30)
        assert _wait_for(lambda: all(_gone(w) for w in workers), DEADLINE_S), (
            f"workers {[w for w in workers if not _gone(w)]} outlived the batch"
        )
        # nothing after the batch: the long jobs' files never appear (their workers are dead)
        assert not (out / "b-long.png").exists() and not (out / "c-long.png").exists()
        # a later batch to the same name keeps its file
        res = run(
            write(tmp_path / "again.toml", '[[job]]\noutput = "b-long.png"\nsize = "8x8"\n'), out
        )
        assert res.exit_code == 0
        from PIL import Image

        with Image.open(out / "b-long.png") as im:
            assert im.size == (8, 8)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        _kill_all([w for w in workers if not _gone(w)])


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def test_workers_started_from_a_thread_that_ends_live_on():
    """PR_SET_PDEATHSIG fires when the parent *thread* ends: workers are started from the one
    spawning thread, so a batch run from a short-lived thread keeps them."""
    from vkparallax.batch.items import EventKind
    from vkparallax.batch.local import LocalExecutor

    ex = LocalExecutor(devices=["auto"], validate=False, env={})
    release = threading.Event()

    def start_then_end() -> None:
        ex.start(1)
        release.wait(60)

    t = threading.Thread(target=start_then_end)
    t.start()
    try:
        events: list = []
        assert _wait_for(lambda: t.is_alive() and ex.pid(0) is not None, 30)
        assert _wait_for(
            lambda: events.extend(ex.poll(0.1)) or any(e.kind == EventKind.READY for e in events),
            60,
        ), events
        pid = ex.pid(0)
        release.set()
        t.join()
        # the thread is gone: the worker must still be there a while later
        assert not _wait_for(lambda: _gone(pid), 1.5), "the worker died with the thread"
        assert not [e for e in ex.poll(0.1) if e.kind == EventKind.DIED]
    finally:
        release.set()
        t.join()
        ex.close()


def test_the_watchdog_alone_kills_an_orphan(tmp_path):
    """Where there is no death signal (not Linux), the parent-pid watchdog does it."""
    pidfile = tmp_path / "child.pid"
    child = (
        "import os, sys, time\n"
        "import vkparallax.batch.lifeline as l\n"
        "l.set_death_signal = lambda *a: False\n"
        "l.bind(os.getppid())\n"
        f"open({str(pidfile)!r}, 'w').write(str(os.getpid()))\n"
        "time.sleep(120)\n"
    )
    parent = (
        "import subprocess, sys, time\n"
        f"subprocess.Popen([sys.executable, '-c', {child!r}], start_new_session=True)\n"
        "time.sleep(120)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", parent])
    pid = None
    try:
        assert _wait_for(lambda: pidfile.exists() and pidfile.read_text().strip(), 60)
        pid = int(pidfile.read_text())
        p.kill()
        p.wait()
        assert _wait_for(lambda: _gone(pid), DEADLINE_S), "the orphan outlived its parent"
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        if pid is not None:
            _kill_all([pid])


def test_bind_to_a_parent_already_gone_dies_at_once():
    code = "import vkparallax.batch.lifeline as l, time; l.bind(1 << 22); time.sleep(60)"
    p = subprocess.run([sys.executable, "-c", code], timeout=60)
    assert p.returncode == -signal.SIGKILL


def test_a_worker_whose_batch_is_gone_publishes_nothing(tmp_path):
    from vkparallax.batch.lifeline import Orphaned
    from vkparallax.batch.prepare import prepare
    from vkparallax.batch.spec import load
    from vkparallax.batch.worker import Worker

    jobs = load(write(tmp_path / "jobs.toml", '[[job]]\noutput = "a.png"\nsize = "16x16"\n'))
    out = tmp_path / "out"
    out.mkdir()
    item = prepare(jobs.jobs[0], out)
    told = []
    w = Worker("auto", alive=lambda: False)
    try:
        with pytest.raises(Orphaned):
            w.run(item, deliver=told.append)
    finally:
        w.close()
    assert not told and list(out.iterdir()) == []  # no file, no temp file


# -- 2. --resume keys a job on the content of every file it reads ----------------------------
def _hdr(path: Path, value_exponent: int = 129, w: int = 16) -> Path:
    """A flat equirect .hdr (w x w/2): every texel 2^(exponent - 129), as RGBE."""
    h = w // 2
    head = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + f"-Y {h} +X {w}\n".encode()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(head + bytes([128, 128, 128, value_exponent]) * (w * h))
    return path


PBR_JOB = 'shading = "pbr"\nenvironment = "env/e.hdr"\nsize = "24x16"\n'


def _begun(events: list) -> set[str]:
    return {kw["job"] for kw in events if "attempt" in kw}


def test_resume_renders_again_a_job_whose_environment_changed(tmp_path):
    env = _hdr(tmp_path / "env" / "e.hdr")
    jobs = write(
        tmp_path / "jobs.toml",
        f'[[job]]\noutput = "lit.png"\n{PBR_JOB.replace("env/e.hdr", str(env))}'
        '[[job]]\noutput = "plain.png"\nsize = "24x16"\n',
    )
    out = tmp_path / "out"
    assert run(jobs, out, workers=1).exit_code == 0
    first = (out / "lit.png").read_bytes()
    # the same size and the same time, another content: a change all the same
    st = env.stat()
    _hdr(env, 127)
    os.utime(env, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert env.stat().st_size == st.st_size
    begun: list = []
    res = run(jobs, out, workers=1, resume=True, on_event=lambda k, **kw: begun.append(kw))
    assert res.exit_code == 0 and _begun(begun) == {"lit"}
    assert {r.job: r.status for r in res.records} == {"lit": "ok", "plain": "skipped"}
    assert (out / "lit.png").read_bytes() != first
    begun.clear()  # nothing changed since: everything skips
    res = run(jobs, out, workers=1, resume=True, on_event=lambda k, **kw: begun.append(kw))
    assert not _begun(begun) and {r.status for r in res.records} == {"skipped"}


def test_the_inputs_of_a_job_are_every_file_it_reads(tmp_path):
    from vkparallax.batch.prepare import prepare
    from vkparallax.batch.spec import load

    _hdr(tmp_path / "env" / "e.hdr")
    mat = tmp_path / "mat"
    mat.mkdir()
    from PIL import Image

    Image.new("RGB", (8, 8), (200, 100, 50)).save(mat / "c.png")
    Image.new("L", (8, 8), 128).save(mat / "h.png")
    write(mat / "m.toml", 'color = "c.png"\nheight = "h.png"\n[defaults]\nmethod = "cone"\n')
    jobs = load(
        write(
            tmp_path / "jobs.toml", f'[[job]]\noutput = "a.png"\nmaterial = "mat/m.toml"\n{PBR_JOB}'
        )
    )
    item = prepare(jobs.jobs[0], tmp_path / "out")
    names = sorted(Path(p).relative_to(tmp_path).as_posix() for p in item.inputs)
    assert names == ["env/e.hdr", "mat/c.png", "mat/h.png", "mat/m.toml"]


# -- 3. paths resolve from the file that names them --------------------------------------------
@pytest.fixture
def elsewhere(tmp_path, monkeypatch):
    """A working directory away from the jobs file, holding same-named decoys that must never
    be read: a broken env/e.hdr, a material folder and a colour map."""
    cwd = tmp_path / "cwd"
    (cwd / "env").mkdir(parents=True)
    (cwd / "env" / "e.hdr").write_bytes(b"a decoy: not an image")
    (cwd / "keys").mkdir()
    (cwd / "keys" / "sky.hdr").write_bytes(b"a decoy: not an image")
    (cwd / "decoymat").mkdir()
    (cwd / "c.png").write_bytes(b"a decoy: not an image")
    monkeypatch.chdir(cwd)
    return cwd


def test_a_jobs_file_environment_is_read_from_its_folder(tmp_path, elsewhere):
    d = tmp_path / "jobs"
    _hdr(d / "env" / "e.hdr")
    jobs = write(d / "jobs.toml", f'[defaults]\n{PBR_JOB}[[job]]\noutput = "a.png"\n')
    res = run(jobs, tmp_path / "out", workers=1)
    assert res.exit_code == 0, [r.error for r in res.records]
    assert (tmp_path / "out" / "a.png").is_file()


def test_every_path_of_a_job_is_checked_before_any_work(tmp_path, elsewhere):
    d = tmp_path / "jobs"  # none of these files is there; each is in the working directory
    jobs = write(
        d / "jobs.toml",
        f'[[job]]\noutput = "env.png"\n{PBR_JOB}'
        '[[job]]\noutput = "mat.png"\nmaterial = "decoymat"\n'
        '[[job]]\noutput = "col.png"\ncolor = "c.png"\n'
        '[[job]]\noutput = "ok.png"\nsize = "8x8"\n',
    )
    begun: list = []
    res = run(jobs, tmp_path / "out", workers=1, on_event=lambda k, **kw: begun.append(kw))
    errors = {r.job: r.error for r in res.records}
    assert _begun(begun) == {"ok"}  # the others failed when planned: no worker saw them
    assert f"no such file {d / 'env' / 'e.hdr'}" in errors["env"]
    assert "unknown material 'decoymat'" in errors["mat"] and str(d) in errors["mat"]
    assert f"no such file {d / 'c.png'}" in errors["col"]
    assert not errors["ok"]


def test_a_keyframe_files_environment_is_read_from_its_folder(tmp_path, elsewhere):
    from vkparallax.animate import load_keyframes
    from vkparallax.errors import UsageError

    d = tmp_path / "kf"
    _hdr(d / "keys" / "sky.hdr")
    keys = write(
        d / "k.toml",
        '[[keyframes]]\ntime = 0\nenvironment = "keys/sky.hdr"\n'
        '[[keyframes]]\ntime = 1\nenvironment = "studio"\n',
    )
    kf = load_keyframes(keys)
    assert kf.keys[0].values["environment"] == str(d / "keys" / "sky.hdr")
    assert kf.keys[1].values["environment"] == "studio"
    (d / "keys" / "sky.hdr").unlink()  # the decoy in the working directory is not taken
    with pytest.raises(UsageError, match=r"keyframe 1 .*no such file .*kf/keys/sky\.hdr"):
        load_keyframes(keys)


def test_a_clip_resumes_again_when_its_keyframes_environment_changed(tmp_path, elsewhere):
    d = tmp_path / "jobs"
    sky = _hdr(d / "keys" / "sky.hdr")
    write(
        d / "k.toml",
        '[[keyframes]]\ntime = 0\nenvironment = "keys/sky.hdr"\nmode = 3\n'
        "[[keyframes]]\ntime = 1\nmode = 0\n",
    )
    jobs = write(
        d / "jobs.toml",
        '[[animate]]\noutput = "clip/"\nkeyframes = "k.toml"\nframes = 2\nsize = "16x12"\n'
        'shading = "pbr"\n',
    )
    out = tmp_path / "out"
    res = run(jobs, out, workers=1)
    assert res.exit_code == 0, [r.error for r in res.records]
    frames = sorted((out / "clip").glob("*.png"))
    assert len(frames) == 2
    first = frames[0].read_bytes()
    _hdr(sky, 131)
    begun: list = []
    res = run(jobs, out, workers=1, resume=True, on_event=lambda k, **kw: begun.append(kw))
    assert res.exit_code == 0 and _begun(begun), "the clip was skipped"
    assert frames[0].read_bytes() != first


# -- 4. minors of round 4 -----------------------------------------------------------------------
def test_bench_methods_all_is_every_method():
    from vkparallax.cli import bench, build_parser
    from vkparallax.scene import METHODS, SHADINGS

    cfg = bench.build_config(build_parser().parse_args(["bench", "--methods", "all"]))[0]
    assert cfg.methods == list(METHODS)
    cfg = bench.build_config(build_parser().parse_args(["bench", "--shadings", "all"]))[0]
    assert cfg.shadings == list(SHADINGS)


@pytest.mark.parametrize(
    "flag, value, limit",
    [
        ("--light-intensity", "1e300", "between 0 and 1000000"),
        ("--environment-intensity", "2e6", "between 0 and 1000000"),
        ("--ambient", "1e5", "between 0 and 10000"),
        ("--shininess", "1e9", "between 0 and 10000"),
        ("--lod-threshold", "1e9", "between -10000 and 10000"),
        ("--environment-rotation", "1e9", "between -1000000 and 1000000"),
        ("--tiling", "1e9", "<= 10000"),
        ("--eye", "0,0,1e9", "within +-1000000"),
    ],
)
def test_a_value_over_the_limit_is_told_the_limit(flag, value, limit, capsys, tmp_path):
    from vkparallax.cli import main

    assert main(["render", flag, value, "--size", "8x8", "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and limit in err, err
    assert not (tmp_path / "x.png").exists()


def test_numpy_scalars_are_numbers_in_the_api(renderer, materials):
    import warnings

    import numpy as np

    from vkparallax.errors import SceneError
    from vkparallax.scene import Scene

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning from a float16 against 1e6
        s = Scene(
            width=np.int64(16),
            height=np.int32(12),
            fov=np.float32(40.0),
            mode=np.int64(3),
            max_samples=np.uint16(24),
            light_intensity=np.float16(2.0),
            eye=(np.float32(0.0), np.float64(1.2), 2),
        )
    assert (s.width, s.height, s.mode, s.fov) == (16, 12, 3, 40.0)
    assert all(type(v) is int for v in (s.width, s.height, s.mode, s.max_samples))
    assert type(s.fov) is float and all(type(c) is float for c in s.eye)
    assert renderer.render(s, materials["bricks"]).shape == (12, 16, 4)
    for bad in ({"mode": True}, {"width": np.float32(1.5)}, {"fov": np.float32("nan")}):
        with pytest.raises(SceneError):
            Scene(**bad)


def test_a_keyframe_time_may_be_a_numpy_scalar():
    import numpy as np

    from vkparallax.animate import parse_keyframes

    kf = parse_keyframes({"keyframes": [{"time": np.float32(0)}, {"time": np.int64(2)}]})
    assert [k.time for k in kf.keys] == [0.0, 2.0]


def test_render_into_a_read_only_array_is_one_clear_error(renderer, materials):
    import numpy as np

    from vkparallax.errors import VkParallaxError
    from vkparallax.scene import Scene

    out = np.zeros((12, 16, 4), np.uint8)
    out.flags.writeable = False
    with pytest.raises(VkParallaxError, match=r"render\(out=\.\.\.\): the array is read-only"):
        renderer.render(Scene(width=16, height=12), materials["bricks"], out=out)
    with pytest.raises(VkParallaxError, match=r"render\(out=\.\.\.\): expected .* got list"):
        renderer.render(Scene(width=16, height=12), materials["bricks"], out=[])


# -- 5. found under load ------------------------------------------------------------------------
def test_a_failed_clip_removes_the_frames_its_killed_chunk_wrote(tmp_path):
    """A chunk's worker killed after it wrote some frames (the batch busy elsewhere when the
    kill came): when the clip then fails, those frames go too, not only the finished chunks'
    (tests/test_batch_animate.py's clip-fails-alone test found it under two busy loops). A
    frame older than the plan is an earlier run's and stays."""
    from vkparallax.animate.images import frame_name
    from vkparallax.batch.plan import make_folders, plan
    from vkparallax.batch.spec import load

    jobs = load(write(tmp_path / "jobs.toml", '[[animate]]\noutput = "f/"\nframes = 4\n'))
    out = tmp_path / "out"
    p = plan(jobs, out)
    make_folders(out, p, None)
    (clip,) = p.clips
    mine, older = (clip.path / frame_name(k, 4) for k in (2, 3))
    for f in (mine, older):
        f.write_bytes(b"a frame")
    os.utime(older, ns=(clip.started_ns - 10**9, clip.started_ns - 10**9))
    clip.lost.update({2, 3})  # as Scheduler._lost records a dead worker's chunk
    clip.failed = "frames 2-3: worker 0 killed by SIGKILL"
    clip.discard()
    assert not mine.exists() and older.exists()


def test_a_job_failed_when_planned_says_why_on_stderr_also_under_quiet(tmp_path, capsys):
    """A job that fails before any worker sees it (a missing environment file) was only
    counted ("1 failed") -- its reason was in summary.json alone, and under -q nothing at all
    was printed. It is said as a worker's failure is: `failed: JOB: why`, one line."""
    from vkparallax.cli import main

    jobs = write(
        tmp_path / "jobs.toml",
        '[[job]]\noutput = "x.png"\nsize = "8x8"\nshading = "pbr"\nenvironment = "nope.hdr"\n',
    )
    assert main(["batch", str(jobs), "-o", str(tmp_path / "out"), "-q"]) == 1
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("failed: x: bad value --environment nope.hdr")


def test_a_fifo_as_a_jobs_input_is_not_a_regular_file(tmp_path, capsys):
    """A FIFO named as a job's environment was `no such file` (render says `not a regular
    file`); it is refused when planned, never opened, with the words render uses."""
    from vkparallax.cli import main

    os.mkfifo(tmp_path / "sky.hdr")
    jobs = write(
        tmp_path / "jobs.toml",
        '[[job]]\noutput = "x.png"\nsize = "8x8"\nshading = "pbr"\nenvironment = "sky.hdr"\n',
    )
    assert main(["batch", str(jobs), "-o", str(tmp_path / "out"), "-q"]) == 1
    err = capsys.readouterr().err
    assert "bad value --environment sky.hdr: not a regular file" in err, err


def test_an_environment_warning_reaches_the_batch_once(tmp_path, capsys, monkeypatch):
    """An environment with a -0.25 lobe renders with one warning line (`render`, docs/pbr.md)
    -- but in a batch the workers' stderr goes to their logs, so the batch clamped it without
    a word. A job's warnings now travel with its result: said once per batch, not with -q."""
    import numpy as np
    from envfiles import sky, write_exr

    from vkparallax.cli import main

    monkeypatch.setenv("VKPARALLAX_CACHE", str(tmp_path / "cache"))
    img = sky(16)
    img[3:5, 3:6] = -0.25
    write_exr(tmp_path / "lobe.exr", img.astype(np.float32))
    jobs = write(
        tmp_path / "jobs.toml",
        '[defaults]\nsize = "8x8"\nshading = "pbr"\nenvironment = "lobe.exr"\n'
        '[[job]]\noutput = "a.png"\n[[job]]\noutput = "b.png"\nmode = 2\n',
    )
    argv = ["batch", str(jobs), "--workers", "1"]
    assert main([*argv, "-o", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    said = [ln for ln in err.splitlines() if "negative values clamped to 0" in ln]
    assert len(said) == 1 and "(the lowest -0.25)" in said[0], err
    assert main([*argv, "-o", str(tmp_path / "out2"), "-q"]) == 0
    assert capsys.readouterr().err == ""
