"""Helpers shared by the batch tests (local processes and Ray): a jobs file with every kind
of job (a grid, a depth output, a product), running it, and comparing what came out."""

from __future__ import annotations

import json
from pathlib import Path

from conftest import validation_on

from vkparallax.batch import Options, load_jobs, run_batch

TIMING = ("gpu_ms", "wall_ms", "job_ms", "worker")

JOBS = """
[defaults]
size = "64x48"
[[job]]
output = "grid.png"
material = "shapes"
grid = true
[[job]]
output = "depth/cone.png"
material = "shapes"
method = "cone"
eye = [0, 0.35, 2]
depth_out = "depth/cone-depth.npy"
[[product]]
materials = ["bricks", "cobbles"]
views = ["default", "grazing"]
modes = [2, 3]
max_samples = 24
"""


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def run(jobs_path: Path, outdir: Path, **kw) -> object:
    kw.setdefault("validate", validation_on())
    kw.setdefault("progress", False)
    return run_batch(load_jobs(jobs_path), Options(outdir=outdir, **kw))


def files(outdir: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(outdir)): p.read_bytes()
        for p in sorted(outdir.rglob("*"))
        if p.is_file() and not p.name.startswith("summary.")
    }


def jobs_of(summary: Path) -> list[dict]:
    data = json.loads(summary.read_text())
    return [{k: v for k, v in j.items() if k not in TIMING} for j in data["jobs"]]


def no_temps(outdir: Path) -> None:
    left = [p.name for p in outdir.rglob(".*") if p.is_file()]
    assert not left, f"temp files left: {left}"
