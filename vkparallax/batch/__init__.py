"""Batch rendering (`vkparallax batch`): many renders -- a material library's previews, a
parameter sweep -- from a jobs file, over local worker processes or Ray actors, with the same
bytes out of every executor.

    from vkparallax.batch import Options, load_jobs, run_batch
    result = run_batch(load_jobs("library.toml"), Options(outdir=Path("previews")))

Modules: spec (jobs files, output templates), product (products), jobflags (a job's render flags),
prepare (job -> WorkItem), worker (the renderer every executor runs), proc + local (local
processes), cluster (Ray actors), schedule (dispatch, retries), summary (summary.json/csv,
the --resume journal), sheet (contact sheet), progress, run (run_batch). docs/batch.md."""

from __future__ import annotations

from pathlib import Path

from .run import BatchResult, Options, run_batch
from .spec import Job, JobsFile, load

__all__ = ["BatchResult", "Job", "JobsFile", "Options", "load_jobs", "run_batch"]


def load_jobs(path: str | Path, template: str | None = None) -> JobsFile:
    """The jobs of a .toml/.json/.csv jobs file (UsageError for a bad file)."""
    return load(path, template)
