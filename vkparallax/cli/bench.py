"""`vkparallax bench`: frame time vs step size / sample count, per mode, method, size,
material and view, with the quality of each point against the exact hit, the OpenGL peer
and the numpy reference side by side, and the performance targets. See docs/bench.md."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, cast

from .. import status, textures
from ..errors import UsageError
from ..flags import passes_arg
from ..output import check_writable, file_arg
from ..scene import METHODS, SHADINGS, check_field, field_flags
from ..shapes import SHAPES
from .common import add_device_arguments, add_scene_arguments, given_scene, material_from_args

if TYPE_CHECKING:
    from ..bench.config import SweepConfig

NAME = "bench"
HELP = "benchmark frame time vs step size (and vs quality), with the GL and numpy baselines"
OUTPUT = (
    "Output: the table, the summaries and the targets go to stdout (pipe them); the point "
    "count, the target size, notes, the progress bar and 'wrote FILE' go to stderr (-q: none). "
    "The targets run with the preset sweeps, or when --targets, --target-size or --check is "
    "given: a sweep narrowed with --sizes/--size does not also time the target size unasked. "
    "Exit code: 0; with --check, 1 when any target is MISS (each named on stderr)."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("sweep (lists are comma-separated; default: the full sweep)")
    g.add_argument(
        "--quick",
        action="store_true",
        help="small sizes, few steps, few repeats: under two minutes on 2 cores",
    )
    g.add_argument(
        "--sizes",
        metavar="WxH,...",
        help="image sizes (default 640x480,1280x720,1920x1080; --quick 160x120,320x240,640x480)",
    )
    g.add_argument(
        "--steps",
        metavar="N,...",
        help="sample counts N (step 1/N), or step sizes 1/N (default 4,8,...,256; --quick 4..64)",
    )
    g.add_argument(
        "--step-mode",
        choices=("fixed", "max"),
        default=None,
        help="fixed: step 1/N for every pixel; max: N is --max-samples (view-angle count)",
    )
    g.add_argument("--modes", metavar="M,...", help="modes 0-3 (default 0,1,2,3; --quick 2,3)")
    g.add_argument(
        "--methods", metavar="NAME,...|all", help="marching methods (default: all; --quick pom)"
    )
    g.add_argument(
        "--shapes",
        metavar="NAME,...|all",
        help="shapes of spec §6 (quad, sphere, cube, cylinder, torus; default: --shape, else "
        "quad); a closed shape is measured in its preview camera (view 'preview')",
    )
    g.add_argument(
        "--shadings",
        metavar="lab,pbr|all",
        help="shading models to measure side by side (default: --shading, else lab): what "
        "pbr costs against lab",
    )
    g.add_argument(
        "--materials",
        metavar="NAME,...|all",
        help="built-in or user materials (default: --material, else the first built-in)",
    )
    g.add_argument(
        "--views",
        metavar="NAME,...|all",
        help="camera presets: default (the --eye/--target/--fov camera), down, grazing "
        "(default: all)",
    )
    g = p.add_argument_group("measuring")
    g.add_argument(
        "--repeat", type=int, metavar="N", help="timed frames per point (default 10; --quick 5)"
    )
    g.add_argument("--warmup", type=int, metavar="N", help="untimed frames first (default 2)")
    g.add_argument(
        "--reference-repeat",
        type=int,
        metavar="N",
        help="timed frames of the numpy reference per point (default 1)",
    )
    g.add_argument("--no-peer", action="store_true", help="skip the moderngl fragment-shader peer")
    g.add_argument(
        "--reference",
        choices=("all", "targets", "off"),
        default="all",
        help="time the numpy reference at every point, only for the targets, or never",
    )
    g.add_argument(
        "--no-reference",
        dest="reference",
        action="store_const",
        const="off",
        help="same as --reference off",
    )
    g.add_argument("--no-quality", action="store_true", help="skip the error vs the exact hit")
    g.add_argument(
        "--targets",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="measure the performance targets (default: with the preset sweeps; not when "
        "--sizes or --size narrows the sweep, unless --target-size or --check asks)",
    )
    g.add_argument(
        "--check",
        action="store_true",
        help="exit 1 when any performance target is MISS (implies --targets)",
    )
    g.add_argument(
        "--quality-max-pixels",
        type=int,
        default=640 * 480,
        metavar="N",
        help="measure quality on a same-aspect image of at most N pixels (0: full size)",
    )
    g.add_argument(
        "--threads",
        metavar="N,...",
        help="LP_NUM_THREADS values of the lavapipe thread-scaling target (default 1, 2, 4, "
        "... up to the usable CPUs; 'off' skips it)",
    )
    g.add_argument(
        "--race",
        action="store_true",
        help="also run the quality-matched race: the least time to each error level, "
        "vkparallax vs the GL peer (docs/bench.md)",
    )
    g.add_argument(
        "--ceiling",
        action="store_true",
        help="also measure the march's taps/s against a tap-only microbenchmark",
    )
    g.add_argument(
        "--costs",
        action="store_true",
        help="also measure what the shapes and pbr cost: each shape against the quad per "
        "surface pixel (and the sphere with a new view every frame), pbr with an environment "
        "against lab shading",
    )
    g.add_argument(
        "--costs-steady",
        action="store_true",
        help="--costs, and each closed shape against the quad with a scene's second frame in "
        "a row timed (no background fill, no new dispatch lists; reported)",
    )
    g.add_argument(
        "--costs-methods",
        metavar="NAME,...|all",
        help="--costs, and per closed shape each method's frame time and depth error against "
        "the exact march (reported)",
    )
    g.add_argument(
        "--costs-steps",
        metavar="N,...",
        help="--costs, and pbr against lab at each fixed pom step 1/N, by the per-frame "
        "pairs' GPU-time ratio (reported)",
    )
    g.add_argument(
        "--passes",
        type=passes_arg,
        default=(),
        metavar="LIST",
        help="also measure what render passes cost (albedo, normal, depth, ao, occlusion or "
        "all): at the target size, the frame with the pass buffer against without (as "
        "--depth-out renders), and with LIST written as PNGs, interleaved; reported "
        "(default: none)",
    )
    g.add_argument(
        "--target-size",
        default=None,
        metavar="WxH",
        help=f"image size of the pom-vs-bump, peer and reference targets (default: "
        f"{TARGET_SIZE}; given: the targets run)",
    )
    g = p.add_argument_group("output")
    g.add_argument(
        "--out",
        type=Path,
        default=Path("bench-out"),
        metavar="DIR",
        help="folder for the files not named below (created if missing)",
    )
    g.add_argument("--csv", type=file_arg, metavar="FILE", help="CSV, one row per point")
    g.add_argument("--json", type=file_arg, metavar="FILE", help="JSON with machine and parameters")
    g.add_argument("--plot", type=file_arg, metavar="FILE.png", help="frame time and quality plot")
    g.add_argument("--no-progress", action="store_true", help="no progress bar (-q too)")
    add_device_arguments(p)
    add_scene_arguments(p)


TARGET_SIZE = "1920x1080"


def targets_wanted(args: argparse.Namespace) -> bool:
    """Whether the targets run: --targets/--no-targets as given; else --check, --target-size,
    --race, --ceiling, --costs (or a --costs-* option) or --passes ask for them; else they run
    unless --sizes/--size narrowed the sweep."""
    asked = (
        ("--race", args.race),
        ("--ceiling", args.ceiling),
        ("--costs", args.costs),
        ("--costs-steady", args.costs_steady),
        ("--costs-methods", args.costs_methods),
        ("--costs-steps", args.costs_steps),
        ("--passes", args.passes),
    )
    extra = [f for f, on in asked if on]
    if args.targets is not None:
        if args.check and not args.targets:
            raise UsageError("--check judges the targets: expected no --no-targets")
        if extra and not args.targets:
            raise UsageError(f"{extra[0]} is a target: expected no --no-targets")
        return args.targets
    if args.check or args.target_size is not None or extra:
        return True
    return not (args.sizes or args.size is not None)


def _positive(v: int | None, flag: str, default: int, minimum: int = 1) -> int:
    if v is None:
        return default
    if v < minimum:
        raise UsageError(f"bad value {flag} {v}: expected an integer >= {minimum}")
    return v


def build_config(args: argparse.Namespace) -> tuple:
    """(SweepConfig, {name: Material}) from the flags: plural sweep flags first, then a
    singular scene flag the user gave (--size, --mode, --method, --material, --step-size,
    --max-samples; --eye/--target/--fov: the 'default' view only) as a one-value list, then
    the preset (--quick or full). A given flag counts even when it equals its default."""
    from ..bench.config import (
        FULL,
        QUICK,
        VIEWS,
        SweepConfig,
        parse_list,
        parse_mode,
        parse_size,
        parse_steps,
    )

    given = given_scene(args)
    pre = QUICK if args.quick else FULL
    if args.sizes:
        sizes = parse_list(args.sizes, "--sizes", parse_size)
    elif args.size is not None:
        sizes = [tuple(args.size)]
    else:
        sizes = list(pre["sizes"])
    step_mode = args.step_mode
    if args.steps:
        steps = parse_list(args.steps, "--steps", parse_steps)
    elif args.step_size is not None:
        s = cast(float, check_field("step_size", args.step_size))  # checked: a float
        steps, step_mode = [math.ceil(1 / s - 1e-4)], step_mode or "fixed"
    elif args.max_samples is not None:
        n = cast(int, check_field("max_samples", args.max_samples))  # checked: an int
        steps, step_mode = [n], step_mode or "max"
    else:
        steps = list(pre["steps"])
    step_mode = step_mode or "fixed"
    if args.modes:
        modes = parse_list(args.modes, "--modes", parse_mode)
    elif args.mode is not None:
        modes = [args.mode]
    else:
        modes = list(pre["modes"])
    if args.methods:
        methods = (
            list(METHODS)
            if args.methods.strip() == "all"  # as --shapes/--materials/--views all
            else parse_list(args.methods, "--methods", str)
        )
    elif args.method is not None:
        methods = [args.method]
    else:
        methods = list(pre.get("methods", METHODS))
    for m in methods:
        if m not in METHODS:
            raise UsageError(f"bad value --methods {m!r}: expected one of " + ", ".join(METHODS))

    if args.shapes:
        shapes = (
            list(SHAPES)
            if args.shapes.strip() == "all"
            else parse_list(args.shapes, "--shapes", str)
        )
    else:
        shapes = [args.shape or "quad"]
    for sh in shapes:
        if sh not in SHAPES:
            raise UsageError(f"bad value --shapes {sh!r}: expected some of " + ", ".join(SHAPES))

    if args.shadings:
        shadings = (
            list(SHADINGS)
            if args.shadings.strip() == "all"
            else parse_list(args.shadings, "--shadings", str)
        )
    else:
        shadings = [args.shading or "lab"]
    for sh in shadings:
        if sh not in SHADINGS:
            raise UsageError(f"bad value --shadings {sh!r}: expected some of lab, pbr")
    if args.views:
        views = (
            list(VIEWS) if args.views.strip() == "all" else parse_list(args.views, "--views", str)
        )
    elif any(k in given for k in ("eye", "target", "fov")):
        views = ["default"]  # the camera the user gave
    else:
        views = list(pre["views"])
    for v in views:
        if v not in VIEWS:
            raise UsageError(f"bad value --views {v!r}: expected some of " + ", ".join(VIEWS))
    files = [args.color, args.normal, args.height]
    if any(f is not None for f in files):
        if args.materials or args.material:
            raise UsageError("give either --materials/--material or --color/--normal/--height")

        mat = material_from_args(args)
        mats = {mat.name or "files": mat}
    else:
        if args.materials:
            names = (
                textures.builtin_names()
                if args.materials.strip() == "all"
                else parse_list(args.materials, "--materials", str)
            )
        else:
            names = [args.material or textures.builtin_names()[0]]
        mats = {n: textures.load_material(n) for n in names}
    if args.quality_max_pixels < 0:
        raise UsageError(f"bad value --quality-max-pixels {args.quality_max_pixels}: expected >= 0")
    if args.threads is None:
        from ..bench.config import default_threads

        threads = default_threads()
    elif args.threads.strip() in ("", "0", "off"):
        threads = []
    else:
        threads = parse_list(args.threads, "--threads", int)
        if any(n < 1 or n > 1024 for n in threads):
            raise UsageError(f"bad value --threads {args.threads}: expected counts 1..1024")
    costs_methods: list[str] = []
    if args.costs_methods:
        costs_methods = (
            list(METHODS)
            if args.costs_methods.strip() == "all"
            else parse_list(args.costs_methods, "--costs-methods", str)
        )
        for m in costs_methods:
            if m not in METHODS:
                raise UsageError(
                    f"bad value --costs-methods {m!r}: expected some of " + ", ".join(METHODS)
                )
    costs_steps = (
        parse_list(args.costs_steps, "--costs-steps", parse_steps) if args.costs_steps else []
    )
    costs = bool(args.costs or args.costs_steady or costs_methods or costs_steps)
    cfg = SweepConfig(
        sizes=sizes,
        steps=steps,
        modes=modes,
        methods=methods,
        materials=list(mats),
        views=views,
        shapes=shapes,
        step_mode=step_mode,
        repeat=_positive(args.repeat, "--repeat", pre["repeat"]),
        warmup=_positive(args.warmup, "--warmup", pre["warmup"], 0),
        reference_repeat=_positive(
            args.reference_repeat, "--reference-repeat", pre["reference_repeat"]
        ),
        device=args.device,
        peer=not args.no_peer,
        reference=args.reference != "off",
        reference_points=args.reference == "all",
        quality=not args.no_quality,
        quality_max_pixels=args.quality_max_pixels,
        targets=targets_wanted(args),
        quick=args.quick,
        threads=threads,
        shadings=shadings,
        race=args.race,
        ceiling=args.ceiling,
        costs=costs,
        costs_steady=args.costs_steady,
        costs_methods=costs_methods,
        costs_steps=costs_steps,
        passes=list(args.passes),
    )
    return cfg, mats


def output_paths(args: argparse.Namespace) -> dict[str, Path]:
    """csv/json/plot paths (given, or in --out), checked before anything is measured. The
    --out folder is made only when the files are written, so a run that fails first leaves
    no empty folder behind."""
    out = {
        "csv": args.csv or args.out / "bench.csv",
        "json": args.json or args.out / "bench.json",
        "plot": args.plot or args.out / "bench.png",
    }
    if out["plot"].suffix.lower() != ".png":
        raise UsageError(f"bad value --plot {out['plot']}: expected a .png file name")
    if not (args.csv and args.json and args.plot):
        if args.out.exists() and not args.out.is_dir():
            raise UsageError(f"bad value --out {args.out}: it is a file, expected a folder")
        parent = args.out.parent if str(args.out.parent) else Path(".")
        if not args.out.exists() and not parent.is_dir():
            raise UsageError(f"bad value --out {args.out}: folder {parent} does not exist")
    seen: dict[Path, str] = {}
    for kind, path in out.items():
        parent = path.parent if str(path.parent) else Path(".")
        if parent != args.out and not parent.is_dir():
            raise UsageError(f"cannot write --{kind} {path}: folder {parent} does not exist")
        if path.is_dir():
            raise UsageError(f"bad value --{kind} {path}: it is a folder, expected a file name")
        if parent.is_dir():  # a socket or block device there: refused now, not after the sweep
            check_writable(path, f"--{kind}")
        key = path.resolve()
        if key in seen:
            raise UsageError(f"bad value --{kind} {path}: the same file as --{seen[key]}")
        seen[key] = kind
    return out


def canonical_command(cfg: SweepConfig, given: dict) -> str:
    """A command line that repeats this sweep exactly (every list spelled out, and every
    scene flag the user gave)."""

    c = cfg
    parts = [
        "vkparallax bench",
        "--sizes " + ",".join(f"{w}x{h}" for w, h in c.sizes),
        "--steps " + ",".join(str(n) for n in c.steps),
        f"--step-mode {c.step_mode}",
        "--modes " + ",".join(str(m) for m in c.modes),
        "--methods " + ",".join(c.methods),
        "--shadings " + ",".join(c.shadings),
        "--materials " + ",".join(c.materials),
        "--views " + ",".join(c.views),
        "--shapes " + ",".join(c.shapes),
        f"--repeat {c.repeat} --warmup {c.warmup} --reference-repeat {c.reference_repeat}",
        f"--device {c.device}",
    ]
    switches = {
        "--no-peer": c.peer,
        "--no-reference": c.reference,
        "--reference targets": not c.reference or c.reference_points,
        "--no-quality": c.quality,
        "--no-targets": c.targets,
        "--race": not c.race,
        "--ceiling": not c.ceiling,
        "--costs": not c.costs,
    }
    parts += [flag for flag, on in switches.items() if not on]
    if c.costs_steady:
        parts.append("--costs-steady")
    if c.costs_methods:
        parts.append("--costs-methods " + ",".join(c.costs_methods))
    if c.costs_steps:
        parts.append("--costs-steps " + ",".join(str(n) for n in c.costs_steps))
    if c.passes:
        parts.append("--passes " + ",".join(c.passes))
    if c.quality_max_pixels != 640 * 480:
        parts.append(f"--quality-max-pixels {c.quality_max_pixels}")
    swept = {"width", "height", "mode", "method", "step_size", "max_samples", "shading", "shape"}
    # Every scene flag the user gave, also one equal to a default (it may override a
    # material's default).
    for k, v in given.items():
        if k not in swept:
            parts += field_flags(k, v)
    return " ".join(parts)


def run(args: argparse.Namespace) -> int:
    from ..bench import files, plot, report, sweep
    from ..bench.config import expand, parse_size

    cfg, mats = build_config(args)
    try:
        target_size = parse_size(args.target_size or TARGET_SIZE)
    except ValueError as e:
        raise UsageError(f"bad value --target-size {args.target_size!r}: {e}") from None
    paths = output_paths(args)
    given = given_scene(args)

    tmat = mats.get(textures.builtin_names()[0]) or textures.load_material(
        textures.builtin_names()[0]
    )
    command = canonical_command(cfg, given)
    progress = False if args.no_progress or status.quiet() else None

    from tqdm import tqdm

    def show(line: str) -> None:
        tqdm.write(line, file=sys.stdout)

    status.status(f"vkparallax bench: {len(expand(cfg))} points on --device {cfg.device}")
    if cfg.targets:
        tw, th = target_size
        status.status(f"vkparallax bench: the targets are measured at {tw}x{th} (--target-size)")
    print(report.header())
    res = sweep.run(
        cfg,
        given,
        mats,
        target_material=tmat,
        target_size=target_size,
        validate=args.validate,
        on_row=lambda r, rs: show(report.row(r, rs)),
        progress=progress,
        command=command,
    )
    print()
    dev = res.device
    print(
        f"device: {dev.get('name')} ({dev.get('driver_info') or dev.get('driver_version')}), "
        f"{res.machine.get('threads')} threads, CPU {res.machine.get('cpu')}"
    )
    m = res.machine
    if m.get("git_commit") or m.get("render_spv_sha256"):
        dirty = " + uncommitted changes" if m.get("git_dirty") else ""
        print(f"code: commit {m.get('git_commit')}{dirty}, render.spv {m.get('render_spv_sha256')}")
    print(report.legend())
    halving = report.halving_summary(res.results)
    if halving:
        print("\nwhat each halving of the step size costs and buys:")
        print("\n".join(halving))
    print("\nbaselines (same points, same run):")
    print("\n".join(report.baseline_summary(res.results)))
    if res.targets:
        print("\ntargets:")
        print("\n".join(report.targets_table(res.targets)))
    for w in res.warnings:
        status.status(f"note: {w}")
    if res.interrupted:
        print(
            f"interrupted: {len(res.results)} of {len(res.points)} points measured", file=sys.stderr
        )
    if not (args.csv and args.json and args.plot):
        args.out.mkdir(exist_ok=True)
    files.write_csv(paths["csv"], res.results)
    files.write_json(paths["json"], res.document())
    why = plot.write_plot(paths["plot"], res.results, title=f"{dev.get('name')} - {command[:140]}")
    written = [paths["csv"], paths["json"]] + ([] if why else [paths["plot"]])
    skipped = f" (plot skipped: {why})" if why else ""
    status.status("wrote " + ", ".join(str(p) for p in written) + skipped)
    if res.interrupted:
        return res.exit_code
    if args.check:
        missed = [t for t in res.targets if t.verdict == "MISS"]
        for t in missed:
            print(f"bench --check: MISS {t.name}: {t.goal} ({t.measured})", file=sys.stderr)
        return 1 if missed else 0
    return 0
