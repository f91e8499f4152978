"""A Job (flags from a file) becomes a WorkItem (what a worker needs, nothing it must guess):
the job's flags parsed with `render`'s table, relative paths made absolute, the scene fields
the job gave (merged in the worker by `scene.resolve`, exactly as `render` merges them, once
the material is loaded), the material's arguments, the input files it reads, and a digest of
all of it for `--resume`. A job whose flags are bad raises JobError and fails alone."""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, as the tomli package
    import tomli as tomllib

import difflib

from .. import __version__
from ..errors import UsageError, one_line
from ..flags import given_scene
from ..imageio.write import is_hdr, needs_radiance
from ..passes import pass_paths
from ..scene import FILE_FIELDS, check_field, files_from, names_file
from ..textures import builtin_names
from ..textures.sets import MANIFEST_NAMES, user_materials
from .items import MaterialSpec, WorkItem
from .jobflags import JobError, parse
from .spec import Job, depth_output


def absolute(p: Path | str, base: Path) -> str:
    """A path of a jobs file, read from the file's folder, made absolute."""
    p = Path(p)
    return str((p if p.is_absolute() else base / p).resolve())


def _material_path(name: str, base: Path) -> str:
    """A --material value as workers should see it: built-in names and named user materials
    ($VKPARALLAX_MATERIAL_PATH) resolved to what they are, paths made absolute."""

    if name in builtin_names():
        return name
    p = Path(name)
    cand = p if p.is_absolute() else base / p
    if cand.exists():
        return str(cand.resolve())
    user = user_materials()
    if name in user:
        return str(Path(user[name]).resolve())
    # unknown: said here, never looked up by the worker (from its working directory)

    names = [*builtin_names(), *user]
    close = difflib.get_close_matches(name, names, n=1, cutoff=0.6)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise JobError(
        f"unknown material {name!r}{hint}: expected one of {', '.join(names)}, or a material "
        f"folder or manifest (a path in a jobs file is read from the file's folder {base})"
    )


def _manifest_files(manifest: Path) -> list[Path]:
    """Every file a manifest names: each string value anywhere in it (the maps, a
    [defaults] environment, keys a later version adds) that is a file beside it or an
    absolute one (best effort: a bad manifest is the worker's to report; shipping it alone
    is enough for that)."""
    try:
        text = manifest.read_bytes().decode("utf-8")
        if manifest.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            data = tomllib.loads(text)
    except Exception:
        return []
    names: list[str] = []

    def strings(v: object) -> None:
        if isinstance(v, str):
            names.append(v)
        elif isinstance(v, dict):
            for x in v.values():
                strings(x)
        elif isinstance(v, list):
            for x in v:
                strings(x)

    strings(data)
    out = []
    for n in names:
        if not n or "\0" in n or len(n) > 4096:
            continue
        p = manifest.parent / n
        try:
            if p.is_file():
                out.append(p)
        except (OSError, ValueError):
            pass
    return out


def input_files(material: MaterialSpec) -> list[str]:
    """Every file loading this material reads: the --color/--normal/--height files, a
    manifest and the files it names, or a material folder's files."""

    texture_files = (material.color, material.normal, material.height)
    files: list[Path] = [Path(f) for f in texture_files if f]
    m = material.material
    if m and os.path.isabs(m):
        p = Path(m)
        if p.is_dir():
            files += sorted(f for f in p.iterdir() if f.is_file())
            for name in MANIFEST_NAMES:
                if (p / name).is_file():
                    files += _manifest_files(p / name)
        elif p.is_file():
            files += [p, *_manifest_files(p)]
    seen: dict[str, None] = {}
    for f in files:
        seen.setdefault(str(Path(f).resolve()), None)
    return list(seen)


_HASHES: dict[tuple, str] = {}
"""Content digests of input files this process read, by (path, size, mtime, ctime, inode):
a product's hundred jobs on one material read its files once."""


def _fingerprint(path: str) -> list:
    """[path, sha256 of its content] (None: unreadable). The content, not the size and
    time: a file replaced by another of the same size and time is a change (the ctime in
    the memo's key moves with every write, and cannot be set back)."""
    try:
        st = os.stat(path)
        key = (path, st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino)
        if key not in _HASHES:
            h = hashlib.sha256()
            with open(path, "rb") as f:
                for block in iter(lambda: f.read(1 << 20), b""):
                    h.update(block)
            _HASHES[key] = h.hexdigest()
        return [path, _HASHES[key]]
    except OSError:
        return [path, None]


def _text(v: str | Path | None) -> str | None:
    """A material flag's value (a name or a path) as text, as `plain` writes it."""
    return None if v is None else str(v)


def plain(v: object) -> object:
    """A flag value as JSON (paths as text, tuples as lists)."""
    if isinstance(v, Path):
        return str(v)
    if isinstance(v, tuple):
        return [plain(c) for c in v]
    return v


def scene_and_material(
    args: argparse.Namespace, base: Path
) -> tuple[dict[str, object], MaterialSpec, list[str]]:
    """A job's parsed flags -> (the scene fields it gave, each checked by the Scene's rule;
    its material arguments, paths made absolute; the input files loading it reads). Shared
    by render and animate jobs."""
    if args.material is not None:
        args.material = _material_path(args.material, base)
    for k in ("color", "normal", "height"):
        if getattr(args, k) is not None:
            setattr(args, k, absolute(getattr(args, k), base))
    given = given_scene(args)
    for name, value in given.items():
        try:
            check_field(name, value)  # the Scene's own rule: a bad value fails here, early
        except UsageError as e:
            raise JobError(one_line(e)) from None  # this job fails alone (fov = 0)
    shown = dict(given)
    given = files_from(given, base)  # (never from the working directory)
    for k in FILE_FIELDS:
        if k in given:
            setattr(args, k, given[k])  # what animate's timeline reads
    scene_inputs = [str(given[k]) for k in FILE_FIELDS if names_file(k, given.get(k))]
    for k in FILE_FIELDS:
        if names_file(k, given.get(k)):
            _must_exist(Path(str(given[k])), f"--{k.replace('_', '-')} {shown[k]}", base)
    for k in ("color", "normal", "height"):
        if getattr(args, k) is not None:
            _must_exist(Path(getattr(args, k)), f"--{k} {getattr(args, k)}", base)
    material = MaterialSpec(
        material=_text(args.material),
        color=_text(args.color),
        normal=_text(args.normal),
        height=_text(args.height),
        normal_convention=args.normal_convention,
        invert_height=bool(args.invert_height),
        height_scale=args.height_scale,  # shapes normals derived from --height
    )
    return given, material, input_files(material) + scene_inputs


def _must_exist(path: Path, flag: str, base: Path) -> None:
    """JobError unless `path` (already absolute, read from `base`) is a file: a job's every
    input is checked when the batch is planned, before any work starts."""
    try:
        ok = path.is_file()
    except (OSError, ValueError):
        ok = False
    if not ok:
        what = "not a regular file" if os.path.exists(path) else "no such file"
        raise JobError(
            f"bad value {flag}: {what} {path} (a path in a jobs file is read from the "
            f"file's folder {base})"
        )


def output_path(outdir: Path, name: str) -> str:
    """The absolute path of output `name` (clean, inside -o: spec.output_name), JobError if
    a link already in the -o folder would take it out of the folder: batch follows no link
    out of it."""
    root = outdir.resolve()
    path = (outdir / name).resolve()
    if path == root or root in path.parents:
        return str(path)
    here = outdir
    for part in Path(name).parts:
        here = here / part
        if here.is_symlink():
            break
    raise JobError(
        f"bad output {name}: {here} is a link out of the -o folder (to {path}); batch "
        "follows no link out of it"
    )


def digest(record: dict) -> str:
    """The --resume parameter digest of a job's record (version added)."""
    data = {"version": __version__, **record}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def fingerprints(inputs: list[str] | tuple[str, ...]) -> list:
    return [_fingerprint(p) for p in inputs]


def prepare(job: Job, outdir: Path) -> WorkItem:
    """The WorkItem of one job (JobError when its flags are bad)."""
    if job.error:
        raise JobError(job.error)
    args = parse(job.argv, job.command)
    given, material, inputs = scene_and_material(args, job.base)
    outputs = [output_path(outdir, job.output)]
    if job.command == "preview":
        _preview_given(args, given, job.output)
    if needs_radiance(Path(job.output), args.bit_depth):
        if args.grid:
            raise JobError(
                f"--grid writes an 8-bit labelled image: expected no --grid with {job.output}"
            )
        if (
            args.bit_depth == 16
            and not is_hdr(Path(job.output))
            and Path(job.output).suffix.lower() != ".png"
        ):
            raise JobError(f"bad value --bit-depth 16 for {job.output}: expected a .png")
    depth = depth_output(job.argv, f"job {job.name}")
    if depth is not None:
        if args.grid:
            raise JobError("--depth-out writes one render's depth: expected no --grid")
        if Path(depth).suffix.lower() not in (".png", ".npy"):
            raise JobError(f"bad value --depth-out {depth}: expected a .png or .npy file name")
        outputs.append(output_path(outdir, depth))
    passes: tuple[str, ...] = getattr(args, "passes", ())
    if passes and args.grid:
        raise JobError(
            "bad value --passes with --grid: passes are one render's; expected no --grid"
        )
    beside = [str(p) for p in pass_paths(Path(job.output), passes).values()]
    outputs += [output_path(outdir, p) for p in beside]
    record = {
        "given": {k: plain(v) for k, v in sorted(given.items())},
        "material": material.record(),
        "grid": args.grid,
        "backend": args.backend,
        "outputs": [job.output, *([str(args.depth_out)] if args.depth_out else []), *beside],
        "inputs": fingerprints(inputs),
    }
    if passes:  # (older jobs keep their digests)
        record["passes"] = list(passes)
    if args.bit_depth != 8 or args.exr_type != "half":  # (older jobs keep their digests)
        record |= {"bit_depth": args.bit_depth, "exr_type": args.exr_type}
    if args.png_level != "fast" or args.quality is not None:  # (likewise)
        record |= {"png_level": args.png_level, "quality": args.quality}
    if job.command == "preview":
        record["command"] = "preview"
    return WorkItem(
        job=job.index,
        name=job.name,
        outputs=tuple(outputs),
        given=given,
        material=material,
        grid=bool(args.grid),
        backend=args.backend,
        depth=args.depth_out is not None,
        bit_depth=args.bit_depth,
        exr_type=args.exr_type,
        png_level=args.png_level,
        quality=args.quality,
        inputs=tuple(inputs),
        params=digest(record),
        preview=job.command == "preview",
        passes=passes,
    )


def _preview_given(args: argparse.Namespace, given: dict[str, object], output: str) -> None:
    """A preview job's flags checked as `vkparallax preview` checks them (JobError), and its
    tile size defaulted as there."""
    from ..preview import FIXED, TILE

    for k in FIXED:
        if k in given:
            flag = "--" + k.replace("_", "-")
            raise JobError(f"{flag} cannot apply to preview: each tile has its own")
    for bad, flag in (
        (args.grid, "--grid"),
        (args.depth_out is not None, "--depth-out"),
        (args.backend != "vulkan", f"--backend {args.backend}"),
        (args.bit_depth != 8, f"--bit-depth {args.bit_depth}"),
    ):
        if bad:
            raise JobError(f"{flag} cannot apply to preview: it writes one 8-bit labelled row")
    if needs_radiance(Path(output), args.bit_depth):
        raise JobError(f"bad output {output}: a preview is an 8-bit labelled image, not radiance")
    given.setdefault("width", TILE)
    given.setdefault("height", TILE)
