"""Batch rendering (`vkparallax batch`): many renders -- a material library's previews, a
parameter sweep -- from a jobs file, over local worker processes or Ray actors, with the same
bytes out of every executor.

    from vkparallax.batch import Options, load_jobs, run_batch
    result = run_batch(load_jobs("library.toml"), Options(outdir=Path("previews")))

The stages, in order (vkparallax.batch.run runs them):
- plan: spec (jobs files, output names), product (products), jobflags (a job's flags), prepare
  (a render job -> WorkItem), clips (an animate job -> Clip and its chunks), plan (every job
  planned, --resume, the folders);
- schedule: schedule (dispatch by material, retries, clips' joins), join (a video's frames
  encoded in order), progress;
- execute: executor (the Executor protocol), choose (which executor, how many workers),
  local + proc (local processes), cluster (Ray actors), worker (the renderer every executor
  runs);
- record: summary (summary.json/csv, the --resume journal), sheet (contact sheet).
items holds the values they pass each other (items, results, events, states). docs/batch.md."""

from __future__ import annotations

from pathlib import Path

from .run import BatchResult, Options, run_batch
from .spec import Job, JobsFile, load

__all__ = ["BatchResult", "Job", "JobsFile", "Options", "load_jobs", "run_batch"]


def load_jobs(path: str | Path, template: str | None = None) -> JobsFile:
    """The jobs of a .toml/.json/.csv jobs file (UsageError for a bad file)."""
    return load(path, template)
