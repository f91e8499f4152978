"""Hardening round 4, outputs: a FIFO or character device is written as a stream and stays
what it is, a socket or block device is refused; every name from data stays below -o;
preview's stream, folder and "wrote" rules; a full disk and a full stdout are one line; a
trailing slash, --bit-depth 16 with .exr; compare and the contact sheet read .exr."""

from __future__ import annotations

import io
import os
import signal
import socket
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from batchkit import no_temps, write
from PIL import Image

from vkparallax.cli import main
from vkparallax.errors import UsageError, VkParallaxError
from vkparallax.imageio.exr import exr_writer
from vkparallax.output import NAME_BYTES, Outputs, check_name, made_folder, safe_name

SMALL = ["--size", "32x24"]
TILE = ["--size", "24x24"]
ROOT = Path(__file__).resolve().parents[1]


def _one_line(capsys, rc: int, code: int, *needles: str) -> str:
    err = capsys.readouterr().err
    assert rc == code, (rc, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def _subprocess(*args: str, cwd: Path, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "vkparallax", *args],
        cwd=cwd,
        stderr=subprocess.PIPE,
        timeout=180,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        **kw,
    )


def _reader(path: Path) -> tuple[threading.Thread, list[bytes]]:
    got: list[bytes] = []

    def read() -> None:
        with open(path, "rb") as f:
            got.append(f.read())

    t = threading.Thread(target=read, daemon=True)
    t.start()
    return t, got


# -- 1. outputs never replace a file that is not a regular one ----------------------------------
def test_render_into_a_fifo_streams_the_png_and_the_fifo_stays(tmp_path, capsys):
    fifo = tmp_path / "fifo.png"
    os.mkfifo(fifo)
    t, got = _reader(fifo)
    assert main(["render", "-o", str(fifo), *SMALL]) == 0
    t.join(30)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode), "the FIFO was replaced"
    with Image.open(io.BytesIO(got[0])) as im:
        assert im.size == (32, 24) and im.format == "PNG"
    assert [p.name for p in tmp_path.iterdir()] == ["fifo.png"], "a temp file was left"
    assert f"wrote {fifo}" in capsys.readouterr().err


def test_a_symlink_to_a_fifo_streams_into_the_fifo_and_stays_a_link(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    link = tmp_path / "out.png"
    link.symlink_to(fifo)
    t, got = _reader(fifo)
    assert main(["render", "-o", str(link), *SMALL, "-q"]) == 0
    t.join(30)
    assert link.is_symlink() and stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert got[0].startswith(b"\x89PNG")


@pytest.fixture
def char_null(tmp_path) -> Path:
    """A character device of our own (major 1, minor 3: what /dev/null is), never /dev/null."""
    node = tmp_path / "d" / "null"
    node.parent.mkdir()
    try:
        os.mknod(node, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    except PermissionError:
        pytest.skip("making a device node needs root")
    return node


def test_bench_csv_into_a_character_device_keeps_the_device(tmp_path, char_null, monkeypatch):
    monkeypatch.chdir(tmp_path)
    flags = ["--sizes", "32x24", "--steps", "4", "--repeat", "1", "--warmup", "0"]
    flags += ["--methods", "pom", "--modes", "3", "--views", "default", "--no-progress"]
    flags += ["--no-reference", "--no-quality", "--no-targets", "--no-peer", "-q"]
    assert main(["bench", *flags, "--csv", str(char_null)]) == 0
    st = os.lstat(char_null)
    assert stat.S_ISCHR(st.st_mode) and st.st_rdev == os.makedev(1, 3), "the device was replaced"
    assert sorted(p.name for p in char_null.parent.iterdir()) == ["null"]


def test_a_socket_or_block_device_output_is_refused_before_any_work(tmp_path, capsys):
    sock_path = tmp_path / "s.png"
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(sock_path))
    try:
        rc = main(["render", "-o", str(sock_path), *SMALL])
        _one_line(capsys, rc, 2, "it is a socket", "expected a regular file")
        assert stat.S_ISSOCK(os.lstat(sock_path).st_mode)
    finally:
        s.close()
    blk = tmp_path / "b.png"
    try:
        os.mknod(blk, 0o600 | stat.S_IFBLK, os.makedev(7, 250))
    except PermissionError:
        return
    rc = main(["render", "-o", str(blk), *SMALL])
    _one_line(capsys, rc, 2, "it is a block device")
    assert stat.S_ISBLK(os.lstat(blk).st_mode)


def test_bench_refuses_a_socket_before_measuring_and_writes_nothing(tmp_path, capsys, monkeypatch):
    """`bench --csv s.csv` into a socket ran the whole sweep, printed its table, wrote the
    --out folder's bench.json and bench.png and only then refused the socket."""
    from vkparallax.bench import sweep

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sweep, "run", lambda *a, **k: pytest.fail("it measured"))
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(tmp_path / "s.csv"))
    try:
        for kind in ("--csv", "--json"):
            rc = main(["bench", "--sizes", "32x24", "--no-progress", kind, "s.csv", "--out", "o"])
            assert _one_line(capsys, rc, 2, f"cannot write {kind} s.csv: it is a socket")
            assert not (tmp_path / "o").exists()
    finally:
        s.close()


def test_a_target_that_became_a_socket_before_the_commit_is_not_replaced(tmp_path):
    target = tmp_path / "x.png"
    out = Outputs()
    out.add(target, "--output")
    out.write(target, lambda tmp: Path(tmp).write_bytes(b"data"))
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(target))
    try:
        with pytest.raises(VkParallaxError, match="no longer a regular file"):
            out.commit()
        out.abort()
        assert stat.S_ISSOCK(os.lstat(target).st_mode)
        assert sorted(p.name for p in tmp_path.iterdir()) == ["x.png"]
    finally:
        s.close()


# -- 2. names from data stay below -o ------------------------------------------------------------
@pytest.mark.parametrize(
    "name",
    ["../../x", "/abs/x", "a/b", "a\\b", "..", ".", "a\nb\x00c\x7f", "x" * 300, "é" * 300, ""],
)
def test_safe_name_is_one_plain_component(name):
    s = safe_name(name)
    assert s and "/" not in s and "\\" not in s and s not in (".", "..")
    assert all(ord(c) >= 32 and ord(c) != 127 for c in s)
    assert len(s.encode()) <= NAME_BYTES
    assert safe_name(s) == s  # already safe: unchanged


def test_two_long_names_stay_two_names():
    a, b = "x" * 300 + "a", "x" * 300 + "b"
    assert safe_name(a) != safe_name(b)


@pytest.mark.parametrize("part", ["a\x01.png", "a\nb.png", "x" * 300 + ".png"])
def test_check_name_refuses_control_characters_and_long_names(part):
    with pytest.raises(UsageError):
        check_name(part, "job 1")


@pytest.mark.parametrize(
    "name, file",
    [
        ("../../x", ".._.._x.png"),
        ("/tmp/abs", "_tmp_abs.png"),
        ("a\\\\b", "a_b.png"),
        ("..", "__.png"),
        ("tab\\there", "tab_here.png"),
        ("x" * 300, None),
    ],
)
def test_a_manifest_name_never_writes_outside_the_output_folder(tmp_path, name, file, capsys):
    lib = tmp_path / "lib"
    (lib / "m").mkdir(parents=True)
    from vkparallax.imageio.write import write_image

    write_image(lib / "m" / "h.png", np.full((16, 16), 128, np.uint8))
    (lib / "m" / "material.toml").write_text(f'height = "h.png"\nname = "{name}"\n')
    (lib / "other").mkdir()
    write_image(lib / "other" / "h.png", np.full((16, 16), 64, np.uint8))
    (lib / "other" / "material.toml").write_text('height = "h.png"\n')
    out = tmp_path / "a" / "b" / "thumbs"
    before = {p for p in tmp_path.rglob("*")}
    assert main(["preview", str(lib), "-o", str(out), *TILE]) == 0, capsys.readouterr().err
    made = {p for p in tmp_path.rglob("*")} - before
    files = {p for p in made if p.is_file()}
    assert all(p.parent == out for p in files), files
    names = sorted(p.name for p in files)
    assert len(names) == 2 and "other.png" in names
    mine = next(n for n in names if n != "other.png")
    if file is not None:
        assert mine == file
    else:
        assert len(mine.encode()) <= NAME_BYTES + 4


def test_two_materials_with_one_safe_name_are_one_line(tmp_path, capsys):
    from vkparallax.imageio.write import write_image

    lib = tmp_path / "lib"
    for d, name in (("m1", "a/b"), ("m2", "a_b")):
        (lib / d).mkdir(parents=True)
        write_image(lib / d / "h.png", np.full((16, 16), 128, np.uint8))
        (lib / d / "material.toml").write_text(f'height = "h.png"\nname = "{name}"\n')
    rc = main(["preview", str(lib), "-o", str(tmp_path / "out"), *TILE])
    _one_line(capsys, rc, 2, "both make")
    assert not (tmp_path / "out").exists()


def test_batch_template_fields_from_data_stay_below_the_output_folder(tmp_path):
    from vkparallax.batch import load_jobs

    lib = tmp_path / "lib"
    (lib / "we\x01ird").mkdir(parents=True)
    jobs = write(
        tmp_path / "jobs.toml",
        '[[product]]\nmaterials = ["bricks"]\nviews = [{name = "../../up", eye = [0, 0.4, 2]},'
        ' {name = "/abs/v", eye = [0, 1, 2]}]\n',
    )
    outs = [j.output for j in load_jobs(jobs).jobs]
    assert outs and all(".." not in Path(o).parts and not o.startswith("/") for o in outs)
    assert all("/" not in o for o in outs), outs


@pytest.mark.parametrize(
    "body, needle",
    [
        ('[[job]]\noutput = "a\\u0001.png"\n', "control character"),
        ('[[job]]\nname = "a\\nb"\n', "control character"),
        (f'[[job]]\noutput = "{"x" * 300}.png"\n', "bytes"),
    ],
)
def test_batch_job_names_with_control_characters_or_too_long_are_one_line(tmp_path, body, needle):
    from vkparallax.batch import load_jobs

    jobs = write(tmp_path / "jobs.toml", body)
    with pytest.raises(UsageError, match=needle):
        load_jobs(jobs)


# -- 3. preview's streams, folders and "wrote" ---------------------------------------------------
def test_preview_says_wrote_on_stderr_and_q_silences_it(tmp_path, capsys):
    out = tmp_path / "t.png"
    assert main(["preview", "bricks", "-o", str(out), *TILE]) == 0
    cap = capsys.readouterr()
    assert cap.out == "" and f"wrote {out}" in cap.err
    assert main(["preview", "bricks", "-o", str(out), *TILE, "-q"]) == 0
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err == ""


def test_preview_says_wrote_only_after_the_commit(tmp_path, capsys, monkeypatch):
    def fail(self):
        raise VkParallaxError("cannot write: simulated")

    monkeypatch.setattr(Outputs, "commit", fail)
    out = tmp_path / "thumbs"
    rc = main(["preview", "bricks", "cobbles", "-o", str(out), *TILE])
    line = _one_line(capsys, rc, 1, "simulated")
    assert "wrote" not in line
    assert not out.exists()


def test_preview_to_stdout_streams_one_thumbnail_and_makes_no_folder(tmp_path):
    r = _subprocess("preview", "bricks", "-o", "-", *TILE, cwd=tmp_path, stdout=subprocess.PIPE)
    assert r.returncode == 0, r.stderr
    with Image.open(io.BytesIO(r.stdout)) as im:
        assert im.format == "PNG" and im.size == (3 * 24, 24)
    assert list(tmp_path.iterdir()) == []


def test_preview_to_stdout_with_two_materials_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc = main(["preview", "bricks", "cobbles", "-o", "-", *TILE])
    _one_line(capsys, rc, 2, "writes one", "expected a folder")
    assert list(tmp_path.iterdir()) == []


def test_preview_of_two_materials_into_an_image_name_is_one_line(tmp_path, capsys):
    rc = main(["preview", "bricks", "cobbles", "-o", str(tmp_path / "x.png"), *TILE])
    _one_line(capsys, rc, 2, "2 materials", "expected a folder")
    assert list(tmp_path.iterdir()) == []


def test_preview_into_name_slash_is_a_folder(tmp_path, capsys):
    out = tmp_path / "x.png"
    assert main(["preview", "bricks", "-o", f"{out}/", *TILE, "-q"]) == 0
    assert out.is_dir() and [p.name for p in out.iterdir()] == ["bricks.png"]


def test_an_interrupted_preview_leaves_no_folder_it_made(tmp_path, capsys, monkeypatch):
    from vkparallax.render import Renderer

    calls = []

    def stop(self, *a, **k):
        calls.append(1)
        raise KeyboardInterrupt

    monkeypatch.setattr(Renderer, "render", stop)
    keep = tmp_path / "kept"
    keep.mkdir()
    out = keep / "new" / "thumbs"
    rc = main(["preview", "bricks", "cobbles", "-o", str(out), *TILE])
    assert rc == 130 and calls
    assert keep.is_dir() and list(keep.iterdir()) == [], "an empty folder was left"


def test_a_sigterm_during_preview_leaves_no_folder_it_made(tmp_path):
    out = tmp_path / "new" / "thumbs"
    p = subprocess.Popen(
        [sys.executable, "-m", "vkparallax", "preview", "bricks", "cobbles", "noise", "-o",
         str(out), "--size", "192x192"],
        cwd=tmp_path,
        stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    t0 = time.monotonic()
    while not out.exists() and p.poll() is None and time.monotonic() - t0 < 120:
        time.sleep(0.01)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 143, err
    assert list(tmp_path.iterdir()) == [], "the folder preview made was left"


def test_a_stop_held_during_the_mkdir_still_removes_the_folders(tmp_path, monkeypatch):
    """The signal that arrives while made_folder's mkdir holds signals is raised as the hold
    ends; that once happened outside the cleanup, leaving `new/` (a flaky CI run of the preview
    test above found it). Here the signal arrives during the mkdir every time."""
    from pathlib import Path as P

    from vkparallax import signals

    signals.install()
    real = P.mkdir

    def mkdir_then_stop(self, *a, **k):
        real(self, *a, **k)
        os.kill(os.getpid(), signal.SIGTERM)  # (held: raised when the hold ends)

    monkeypatch.setattr(P, "mkdir", mkdir_then_stop)
    with pytest.raises(signals.Stopped), made_folder(tmp_path / "new" / "thumbs"):
        raise AssertionError("not reached: the stop comes before the body")
    assert list(tmp_path.iterdir()) == []


def test_made_folder_keeps_a_folder_that_got_files(tmp_path):
    out = tmp_path / "a" / "b"
    with pytest.raises(KeyboardInterrupt), made_folder(out):
        (tmp_path / "a" / "other").write_text("x")
        raise KeyboardInterrupt
    assert not out.exists() and (tmp_path / "a" / "other").is_file()


# -- 4. a full disk, a full stdout ---------------------------------------------------------------
def test_render_to_a_full_stdout_is_one_line(tmp_path):
    with open("/dev/full", "wb") as full:
        r = _subprocess("render", "-o", "-", *SMALL, cwd=tmp_path, stdout=full)
    err = r.stderr.decode()
    assert r.returncode == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "no space left" in lines[0] and "internal" not in err, err
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def tiny_disk(tmp_path):
    """A 16 KiB tmpfs (root only), unmounted afterwards."""
    d = tmp_path / "disk"
    d.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(d)],
                       capture_output=True)  # fmt: skip
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {r.stderr.decode().strip()}")
    try:
        yield d
    finally:
        subprocess.run(["umount", str(d)], check=True)


def test_an_exr_on_a_full_disk_is_one_line_and_leaves_nothing(tiny_disk, capsys):
    pytest.importorskip("OpenEXR")
    rc = main(["render", "-o", str(tiny_disk / "x.exr"), "--size", "256x256"])
    _one_line(capsys, rc, 1, "cannot write", "no space left on the device")
    assert list(tiny_disk.iterdir()) == []


def test_an_exr_the_library_cannot_write_otherwise_stays_an_error(tmp_path):
    pytest.importorskip("OpenEXR")
    from vkparallax.output import atomic_write

    def broken(tmp):
        raise RuntimeError("a bug, not the disk")

    with pytest.raises(RuntimeError, match="a bug"):
        atomic_write(tmp_path / "x.exr", broken)
    assert list(tmp_path.iterdir()) == []


# -- 5. trailing slash, --bit-depth 16 with .exr, .exr in compare and the contact sheet ----------
@pytest.mark.parametrize(
    "argv",
    [
        ["render", *SMALL, "-o", "{d}/x.png/"],
        ["render", *SMALL, "-o", "{d}/x.png", "--depth-out", "{d}/d.npy/"],
        ["compare", "a.png", "b.png", "--diff", "{d}/x.png/"],
        ["bench", "--csv", "{d}/x.csv/"],
    ],
)
def test_a_file_output_ending_in_slash_is_one_line(tmp_path, capsys, argv):
    rc = main([a.format(d=tmp_path) for a in argv])
    _one_line(capsys, rc, 2, "ends in /")
    assert list(tmp_path.iterdir()) == []


def test_bit_depth_16_with_exr_is_one_line(tmp_path, capsys):
    rc = main(["render", *SMALL, "-o", str(tmp_path / "x.exr"), "--bit-depth", "16"])
    _one_line(capsys, rc, 2, "--bit-depth 16", "--exr-type")
    assert list(tmp_path.iterdir()) == []


def test_compare_reads_the_exr_files_render_writes(tmp_path, capsys):
    pytest.importorskip("OpenEXR")
    a, b = tmp_path / "a.exr", tmp_path / "b.exr"
    assert main(["render", *SMALL, "-o", str(a), "-q"]) == 0
    assert main(["render", *SMALL, "-o", str(b), "--mode", "0", "-q"]) == 0
    assert main(["compare", str(a), str(a), "--fail-under-psnr", "99"]) == 0
    assert "PSNR       inf dB" in capsys.readouterr().out
    assert main(["compare", str(a), str(b), "--fail-under-psnr", "99"]) == 1
    assert "PSNR" in capsys.readouterr().out
    bad = tmp_path / "bad.exr"
    bad.write_bytes(b"not an exr")
    _one_line(capsys, main(["compare", str(bad), str(a)]), 1, "cannot read", "OpenEXR")


def test_the_contact_sheet_shows_an_exr_job(tmp_path):
    pytest.importorskip("OpenEXR")
    from vkparallax.batch.sheet import _MISSING, contact_sheet

    radiance = np.zeros((24, 32, 4), np.float32)
    radiance[..., 1] = 0.5
    radiance[..., 3] = 1.0
    exr = tmp_path / "x.exr"
    exr_writer(radiance, "float")(exr)
    sheet = contact_sheet([("x", exr)], thumb=64)
    cell = sheet[20:36, 24:48]  # (the 32x24 image, not enlarged, centred in 64x48)
    assert not (cell == np.array(_MISSING, np.uint8)).all(-1).any(), "drawn as failed"
    assert cell[..., 1].min() > 150 and cell[..., 0].max() < 10  # sRGB of 0.5 is 188


def test_a_product_contact_sheet_is_near_square_by_default(tmp_path):
    from batchkit import run

    jobs = write(
        tmp_path / "jobs.toml",
        '[[product]]\nmaterials = ["bricks"]\nmodes = [0, 1, 2, 3]\nsizes = ["16x12"]\n'
        "max_samples = 8\n",
    )
    sheet = tmp_path / "out" / "sheet.png"
    res = run(jobs, tmp_path / "out", workers=1, contact_sheet=sheet)
    assert res.exit_code == 0
    with Image.open(sheet) as im:
        cols = im.width // (192 + 2 * 6)
    assert cols == 2, "4 jobs: 2 x 2, not one row of 4"
    no_temps(tmp_path / "out")


def test_dev_stdout_is_written_as_the_stream_it_names(tmp_path):
    """/dev/stdout resolves to /proc/self/fd/1 and then to "pipe:[N]", which is no path: the
    link itself is opened (it used to try a temp file beside "pipe:[N]")."""
    code = (
        "from pathlib import Path; from vkparallax.output import atomic_write; "
        "atomic_write(Path('/dev/stdout'), lambda t: Path(t).write_text('a,b\\n1,2\\n'))"
    )
    r = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        capture_output=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout == b"a,b\n1,2\n"
    assert list(tmp_path.iterdir()) == []
