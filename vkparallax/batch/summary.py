"""What a batch did, per job: summary.json and summary.csv in the output folder, and the
journal behind `--resume`.

The journal (.batch-journal.jsonl) gets one line per finished job as it finishes, flushed at
once, so even a batch killed with SIGKILL leaves a record of what it finished; summary.json
and summary.csv are written at the end (also after Ctrl-C), together and atomically, and then
the journal goes. `--resume` reads both: a job is skipped when its output exists and its
recorded parameters (items.WorkItem.params: flags, material, input files' sizes and
times, version) are the job's."""

from __future__ import annotations

import csv
import errno
import io
import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..errors import UsageError
from ..output import Outputs
from .items import DONE, Status

SUMMARY_JSON = "summary.json"
SUMMARY_CSV = "summary.csv"
JOURNAL = ".batch-journal.jsonl"
CSV_FIELDS = (
    "job",
    "status",
    "output",
    "gpu_ms",
    "wall_ms",
    "job_ms",
    "attempts",
    "worker",
    "error",
    "retried",
)


@dataclass
class Record:
    """One job's line. status: ok, failed, skipped (--resume: already done), not run
    (interrupted, or --fail-fast stopped the batch). gpu_ms / wall_ms: the render's GPU
    (timestamp queries) and host frame time; job_ms: the whole job in the worker (material
    load, render, encode, write; for an animate job each is summed over its frames and
    chunks). retried: why earlier attempts were lost."""

    index: int
    job: str
    output: str
    status: Status = Status.NOT_RUN
    gpu_ms: float | None = None
    wall_ms: float | None = None
    job_ms: float | None = None
    attempts: int = 0
    worker: str = ""
    error: str = ""
    retried: list[str] = field(default_factory=list)
    params: str = ""
    flags: list[str] = field(default_factory=list)
    command: str = "render"
    frames: int | None = None
    """An animate job: the clip's frame count."""
    frames_done: list[list[int]] | None = None
    """An animate job into a frames folder: the frames in place, as [start, stop) runs (what
    --resume keeps of an unfinished one)."""

    def row(self) -> dict:
        d = {k: getattr(self, k) for k in CSV_FIELDS}
        for k in ("gpu_ms", "wall_ms", "job_ms"):
            d[k] = "" if d[k] is None else f"{d[k]:.3f}"
        d["retried"] = "; ".join(self.retried)
        return d


class Journal:
    """Append-only record of finished jobs (one JSON line each, flushed). Kept (`--resume`),
    a file whose last line a kill cut short gets a newline first, so the next record is a
    line of its own rather than the torn line's tail."""

    def __init__(self, outdir: Path, *, keep: bool) -> None:
        self.path = outdir / JOURNAL
        torn = keep and _ends_torn(self.path)
        mode = os.O_WRONLY | os.O_CREAT | os.O_NOFOLLOW | (os.O_APPEND if keep else os.O_TRUNC)
        try:
            fd = os.open(self.path, mode, 0o666)
        except OSError as e:
            if e.errno == errno.ELOOP:  # a link planted in -o: batch writes only inside it
                raise UsageError(
                    f"bad output folder {outdir}: {JOURNAL} is a link, and batch follows no "
                    "link out of -o (remove it)"
                ) from None
            raise UsageError(f"cannot write {self.path}: {e.strerror or e}") from None
        self._f = open(fd, "a" if keep else "w", encoding="utf-8")  # noqa: SIM115
        if torn:
            self._f.write("\n")
            self._f.flush()

    def add(self, rec: Record, status: Status | None = None) -> None:
        """A finished job (or, with status "partial", a clip's chunk: its frames so far)."""
        if self._f.closed:  # after a batch-level error: the journal is closed and kept
            return
        line: dict[str, str | list[list[int]]] = {
            "output": rec.output,
            "status": status or rec.status,
            "params": rec.params,
        }
        if rec.frames_done is not None:
            line["frames_done"] = rec.frames_done
        self._f.write(json.dumps(line))
        self._f.write("\n")
        self._f.flush()

    def close(self, *, remove: bool) -> None:
        self._f.close()
        if remove:
            self.path.unlink(missing_ok=True)


def _ends_torn(path: Path) -> bool:
    """The file exists, is not empty and does not end in a newline."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() == 0:
                return False
            f.seek(-1, os.SEEK_END)
            return f.read(1) != b"\n"
    except OSError:
        return False


@dataclass
class Previous:
    """What earlier runs into a folder recorded (summary.json, then the journal of a run that
    did not get to write it; later records win). `status`: output -> (status, params);
    `frames`: output -> (params, frames_done) of frames folders; `skipped`: journal lines
    that could not be read (cut short by a kill, not UTF-8, not a JSON object)."""

    status: dict[str, tuple[str, str]] = field(default_factory=dict)
    frames: dict[str, tuple[str, list]] = field(default_factory=dict)
    skipped: int = 0


def _summary_records(outdir: Path) -> list[dict]:
    try:
        data = json.loads((outdir / SUMMARY_JSON).read_bytes().decode("utf-8"))
        jobs = data.get("jobs", []) if isinstance(data, dict) else []
        return [j for j in jobs if isinstance(j, dict)] if isinstance(jobs, list) else []
    except (OSError, ValueError):  # missing, unreadable, not UTF-8, not JSON
        return []


def _journal_records(outdir: Path) -> tuple[list[dict], int]:
    """The journal's records and the count of lines skipped: each line is decoded on its
    own, so one bad line costs only itself."""
    path = outdir / JOURNAL
    if path.is_symlink():  # not read through: Journal refuses it before anything runs
        return [], 0
    try:
        raw = path.read_bytes()
    except OSError:
        return [], 0
    out, bad = [], 0
    for line in raw.split(b"\n"):
        if not line.strip():
            continue
        try:
            j = json.loads(line.decode("utf-8"))
        except (ValueError, RecursionError):  # torn, not UTF-8, not JSON, nested too deep
            bad += 1
            continue
        if isinstance(j, dict):
            out.append(j)
        else:
            bad += 1
    return out, bad


def previous(outdir: Path) -> Previous:
    """The records earlier runs into `outdir` left (a missing or unreadable file, or a bad
    line of the journal, is skipped)."""
    journal, bad = _journal_records(outdir)
    prev = Previous(skipped=bad)
    for j in [*_summary_records(outdir), *journal]:
        output, status, params = j.get("output"), j.get("status"), j.get("params", "")
        if not isinstance(output, str) or not isinstance(params, str):
            continue
        if isinstance(status, str):
            prev.status[output] = (status, params)
        if isinstance(j.get("frames_done"), list):
            prev.frames[output] = (params, j["frames_done"])
    return prev


def is_current(prev: dict[str, tuple[str, str]], output: str, params: str, paths: list) -> bool:
    """The job's output exists and was made from these parameters."""
    status, recorded = prev.get(output, ("", ""))
    return status in DONE and recorded == params and all(os.path.isfile(p) for p in paths)


def counts(records: list[Record]) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in records:
        out[str(r.status)] = out.get(str(r.status), 0) + 1
    return out


def write(outdir: Path, meta: dict, records: list[Record]) -> tuple[Path, Path]:
    """summary.json and summary.csv, committed together."""
    jpath, cpath = outdir / SUMMARY_JSON, outdir / SUMMARY_CSV
    data = {**meta, "counts": counts(records), "jobs": [asdict(r) for r in records]}
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    w.writeheader()
    for r in records:
        w.writerow(r.row())
    with Outputs() as out:
        out.add(jpath, "summary")
        out.add(cpath, "summary")
        out.write(jpath, lambda tmp: Path(tmp).write_text(json.dumps(data, indent=1) + "\n"))
        out.write(cpath, lambda tmp: Path(tmp).write_text(buf.getvalue()))
    return jpath, cpath
