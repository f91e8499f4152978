"""`vkparallax batch JOBS -o OUTDIR`: many renders (a jobs file: a list of render jobs, a
product of materials x views x modes x methods x sizes, animate jobs split into chunks of
frames, preview jobs' material thumbnails) over local worker processes or Ray actors. This
module only parses the flags and calls vkparallax.batch (docs/batch.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import status
from ..errors import UsageError
from .common import add_device_arguments, positive_int

NAME = "batch"
HELP = (
    "render a jobs file (renders, products of materials x views x modes x methods, clips, "
    "material thumbnails) on all cores or Ray"
)
OUTPUT = (
    "Output: the jobs' files, the summary JSON/CSV and the contact sheet, nothing on stdout; "
    "progress, the summary line and 'wrote FILE' go to stderr (-q: none, no progress bar)."
)


def _count(text: str) -> int:
    v = int(text) if text.strip().lstrip("-").isdigit() else -1
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer >= 0")
    return v


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "jobs", type=Path, nargs="?", metavar="JOBS", help="jobs file: .toml, .json or .csv"
    )
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        required=True,
        metavar="OUTDIR",
        help="output folder (made if missing): the outputs, summary.json and summary.csv",
    )
    p.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        metavar="N",
        help="worker processes (default: one per core on lavapipe, as memory allows, one per "
        "GPU on GPUs); "
        "each gets LP_NUM_THREADS = cores / N unless LP_NUM_THREADS is set",
    )
    p.add_argument(
        "--ray",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="run the workers as Ray actors: on the cluster at ADDRESS, or (no ADDRESS) on "
        "RAY_ADDRESS / the cluster `ray start` made here / a new local one; 'local' always "
        "starts a local one (pip install 'vkparallax[cluster]')",
    )
    p.add_argument(
        "--ship-inputs",
        action="store_true",
        help="for workers that share no file system with this machine: send input files as "
        "bytes and get the outputs back as bytes (written here)",
    )
    p.add_argument(
        "--retries",
        type=_count,
        default=2,
        metavar="N",
        help="times a job lost with its worker (killed, device lost) is retried elsewhere",
    )
    p.add_argument("--fail-fast", action="store_true", help="stop at the first failed job (exit 1)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="skip jobs whose output exists and was made with the same parameters",
    )
    p.add_argument(
        "--frames-per-chunk",
        type=positive_int,
        default=None,
        metavar="N",
        help="animate jobs: most frames of one work item (default 30, fewer for a short clip "
        "so that it spreads over every worker)",
    )
    p.add_argument(
        "--template",
        default=None,
        metavar="NAME",
        help="output names of product jobs (default: the file's template, else "
        "{material}_{view}_m{mode}_{method}.png)",
    )
    p.add_argument(
        "--contact-sheet",
        type=Path,
        default=None,
        metavar="FILE",
        help="also write a labelled grid of every output's thumbnail",
    )
    p.add_argument(
        "--sheet-columns",
        type=positive_int,
        default=None,
        metavar="N",
        help="columns of the contact sheet (default: near-square, ceil(sqrt(jobs)))",
    )
    p.add_argument(
        "--thumb-size",
        type=positive_int,
        default=192,
        metavar="PX",
        help="thumbnail width on the contact sheet",
    )
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the progress bar with per-worker status (default: when stderr is a terminal)",
    )
    add_device_arguments(p)


def run(args: argparse.Namespace) -> int:
    from ..batch import Options, load_jobs, run_batch
    from ..batch.summary import counts

    if args.jobs is None:  # `batch --ray jobs.toml`: argparse gave the file to --ray
        if args.ray and Path(args.ray).suffix.lower() in (".toml", ".json", ".csv"):
            args.jobs, args.ray = Path(args.ray), ""
        else:
            raise UsageError("vkparallax batch: the following arguments are required: JOBS")
    jobs = load_jobs(args.jobs, template=args.template)
    opts = Options(
        outdir=args.output,
        workers=args.workers,
        ray=args.ray,
        device=args.device,
        validate=args.validate,
        retries=args.retries,
        fail_fast=args.fail_fast,
        resume=args.resume,
        ship_inputs=args.ship_inputs,
        contact_sheet=args.contact_sheet,
        sheet_columns=args.sheet_columns,
        thumb=args.thumb_size,
        progress=False if args.quiet else args.progress,
        frames_per_chunk=args.frames_per_chunk,
    )
    result = run_batch(jobs, opts)
    c = counts(result.records)
    ex = result.info
    how = f"{ex.executor}, {ex.workers} worker(s)"
    if ex.workers and ex.threads:
        how += f" x {ex.threads} thread(s)"
    parts = ", ".join(f"{v} {k}" for k, v in sorted(c.items()))
    state = "interrupted: " if result.interrupted else ""
    say = status.status
    say(f"{state}{len(result.records)} jobs: {parts} in {result.seconds:.1f} s ({how})")
    say(f"wrote {result.summary} and {result.summary.with_suffix('.csv')}")
    if opts.contact_sheet is not None and not result.interrupted:
        say(f"wrote {opts.contact_sheet}")
    return result.exit_code
