"""Jobs files: TOML, JSON or CSV lists of render jobs, and products that expand into jobs.

TOML (JSON has the same keys)::

    template = "{material}_{view}_m{mode}_{method}.png"   # products' default output names
    [defaults]                  # render flags for every job of the file
    size = "640x480"
    [[job]]                     # one render: any render flags plus an output name
    output = "bricks-bump.png"  # inside the batch's -o folder (or name = "x" -> x.png)
    material = "bricks"
    mode = 2
    eye = [0, 0.3, 2]
    flags = "--no-specular"     # raw flags, read after the keys
    [[animate]]                 # a clip: any animate flags plus an output name
    output = "orbit.mp4"        # .mp4/.webm/.gif/.webp/.png/.apng, or a folder "frames/"
    preset = "orbit"
    frames = 90
    [[preview]]                 # `vkparallax preview`'s thumbnail of each material
    materials = ["bricks", "lib/"]   # as a product's, and a folder of materials is each one
    output = "thumbs/{material}_preview.png"   # the default is {material}_preview.png
    [[product]]                 # every combination, in this order (the last varies fastest)
    materials = ["bricks", "lib/*/", "stone.toml"]   # built-ins, folders, manifests, globs
    views = ["default", "down", "grazing", {name = "low", eye = [0, 0.4, 2]}]
    modes = [0, 1, 2, 3]
    methods = ["pom", "cone"]
    sizes = ["320x240"]
    output = "{material}/{view}_m{mode}_{method}.png"   # this product's template
    max_samples = 48            # and any render flags, for each of its jobs

CSV: a header of flag names (plus output, name, flags, command), one job per row; an empty
cell is a flag not given; a `command` cell `animate` makes the row a clip, `preview` a
thumbnail (else a render). Relative paths in a file are read from the file's folder (as in
material manifests). What goes wrong in the file's structure (an unknown key, a bad axis
value, a template field that does not exist, two jobs with one output, an `output` or
`depth_out` outside the -o folder: one rule for both) is a usage error before anything runs;
a job whose own flags or scene values are bad fails alone (vkparallax.batch.prepare)."""

from __future__ import annotations

import csv
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from ..errors import InputError, UsageError
from ..output import check_name, safe_name
from .jobflags import COMMANDS, JobError, parse, shared_flags, table_argv
from .product import AXES, _materials, expand, material_label

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, as the tomli package
    import tomli as tomllib

TEMPLATE = "{material}_{view}_m{mode}_{method}.png"
"""Default output name of a product's jobs."""
TEMPLATE_FIELDS = ("material", "view", "mode", "method", "size", "width", "height", "index")
RESERVED = ("summary.json", "summary.csv", ".batch-journal.jsonl")
"""Names in the output folder that batch writes itself."""
_TOP_KEYS = ("template", "defaults", "job", "jobs", "product", "products", "animate", "preview")
PREVIEW_TEMPLATE = "{material}_preview.png"
"""Default output name of a [[preview]] table's thumbnails."""


@dataclass
class Job:
    """One job of the batch. `argv` is its `vkparallax render` flags (or, with `command`
    "animate", its `vkparallax animate` flags), without -o, paths relative to `base`;
    `output` a relative path inside the output folder (a clip's frames folder ends in '/');
    `error` is set when the job's own keys are bad (it is recorded as failed, never runs)."""

    index: int
    name: str
    output: str
    argv: tuple[str, ...]
    base: Path
    labels: dict[str, str] = field(default_factory=dict)
    error: str | None = None
    command: str = "render"
    named: bool = False  # `name` given in the file (else derived from the output)


@dataclass
class JobsFile:
    """The jobs of a file, in order, and a column count for the contact sheet (a product's
    modes x methods x sizes, else None)."""

    path: Path
    jobs: list[Job]
    columns: int | None = None


# -- reading ---------------------------------------------------------------------------------
def _read(path: Path) -> dict | list:
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json", ".csv"):
        raise UsageError(f"bad jobs file {path}: expected a .toml, .json or .csv file")
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise UsageError(f"cannot read jobs file {path}: no such file") from None
    except UnicodeDecodeError as e:  # its content is bad, as invalid TOML is: a usage error
        raise UsageError(
            f"bad jobs file {path}: not UTF-8 text (byte {e.start}: {e.reason})"
        ) from None
    except OSError as e:
        raise InputError(f"cannot read jobs file {path}: {e.strerror or e}") from None
    try:
        if suffix == ".json":
            data = json.loads(text)
        elif suffix == ".csv":
            return _csv_rows(text, path)
        else:
            data = tomllib.loads(text)
    except ValueError as e:
        kind = "JSON" if suffix == ".json" else "TOML"
        msg = " ".join(str(e).split())
        raise UsageError(f"bad jobs file {path}: not valid {kind} ({msg})") from None
    if not isinstance(data, dict):
        raise UsageError(f"bad jobs file {path}: expected a table with job / product entries")
    return data


def _csv_rows(text: str, path: Path) -> list[dict]:
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise UsageError(f"bad jobs file {path}: no header row")
    reader = csv.reader(lines)
    header = [h.strip() for h in next(reader)]
    if len(set(header)) != len(header) or "" in header:
        raise UsageError(f"bad jobs file {path}: the header has empty or repeated columns")
    rows = []
    for n, row in enumerate(reader, start=2):
        if len(row) > len(header):
            raise UsageError(f"bad jobs file {path}: row {n} has more cells than the header")
        rows.append({h: c.strip() for h, c in zip(header, row, strict=False)})
    return rows


def _tables(data: dict, keys: tuple[str, ...], path: Path) -> list[dict]:
    present = [k for k in keys if k in data]
    if len(present) > 1:
        raise UsageError(f"bad jobs file {path}: both {present[0]} and {present[1]} given")
    if not present:
        return []
    v = data[present[0]]
    items = [v] if isinstance(v, dict) else v
    if not isinstance(items, list) or not all(isinstance(t, dict) for t in items):
        raise UsageError(f"bad jobs file {path}: {present[0]} must be a list of tables")
    return items


# -- output names ---------------------------------------------------------------------------
def output_name(text: object, where: str, *, image: bool = True) -> str:
    """A job's output as a clean relative path inside the output folder (UsageError if it is
    absolute, leaves the folder, has no image extension or is one of batch's own files)."""
    from ..imageio.write import image_format, is_hdr

    if not isinstance(text, str) or not text.strip():
        raise UsageError(f"bad output in {where}: expected a file name such as x.png")
    p = PurePosixPath(text.strip().replace("\\", "/"))
    if p.is_absolute() or ".." in p.parts:
        raise UsageError(f"bad output {text!r} in {where}: expected a name inside the -o folder")
    for part in p.parts:
        check_name(part, where)  # (no control characters, no over-long names)
    name = str(p)
    if name in RESERVED:
        raise UsageError(f"bad output {text!r} in {where}: batch writes {name} itself")
    if image and not is_hdr(Path(name)):  # (.exr: linear radiance, spec §7)
        image_format(Path(name), f"output of {where}")
    return name


def clip_output(text: object, where: str) -> str:
    """An animate job's output: a video or animated image name, or a frames folder (a name
    ending in '/' or without extension), returned with its '/' (UsageError otherwise)."""
    from ..animate.writers import kind_of

    name = output_name(text, where, image=False)
    folder = str(text).strip().replace("\\", "/").endswith("/") or not PurePosixPath(name).suffix
    if folder:
        if name in (".", ""):
            raise UsageError(f"bad output {text!r} in {where}: expected a folder inside -o")
        return name + "/"
    try:
        kind_of(name)
    except UsageError:
        raise UsageError(
            f"bad output {text!r} in {where}: expected .mp4, .webm, .gif, .webp, .png/.apng, "
            "or a folder (a name ending in / or without extension) for numbered PNGs"
        ) from None
    return name


def fill(template: str, labels: dict[str, str], where: str) -> str:
    """A template with the job's labels ({material}, {view}, ...) filled in, each one safe
    (`output.safe_name`: a label from data never adds a folder, `..` or a control character)."""

    try:
        return template.format_map({k: safe_name(v) for k, v in labels.items()})
    except KeyError as e:
        raise UsageError(
            f"bad template {template!r} in {where}: unknown field {{{e.args[0]}}} (expected "
            + ", ".join("{" + f + "}" for f in TEMPLATE_FIELDS)
            + ")"
        ) from None
    except (ValueError, IndexError) as e:
        raise UsageError(f"bad template {template!r} in {where}: {e}") from None


# -- the whole file --------------------------------------------------------------------------
def load(path: Path | str, template: str | None = None) -> JobsFile:
    """Every job of a jobs file, checked for structure (UsageError) and expanded."""
    path = Path(path)
    data = _read(path)
    base = path.resolve().parent
    if isinstance(data, list):  # CSV rows
        tables, products, defaults, default_template = data, [], [], template or TEMPLATE
        previews = []
    else:
        unknown = set(data) - set(_TOP_KEYS)
        if unknown:
            raise UsageError(
                f"bad jobs file {path}: unknown key {sorted(unknown)[0]!r} (expected "
                + ", ".join(_TOP_KEYS)
                + ")"
            )
        if not isinstance(data.get("defaults", {}), dict):
            raise UsageError(f"bad jobs file {path}: defaults must be a table of render flags")
        try:
            defaults = table_argv(data.get("defaults", {}))
            parse(defaults)
        except JobError as e:
            raise UsageError(f"bad defaults in jobs file {path}: {e}") from None
        default_template = template or data.get("template") or TEMPLATE
        if not isinstance(default_template, str):
            raise UsageError(f"bad jobs file {path}: template must be a string")
        tables = _tables(data, ("job", "jobs"), path)
        tables += [{**t, _COMMAND: "animate"} for t in _tables(data, ("animate",), path)]
        products = _tables(data, ("product", "products"), path)
        previews = _tables(data, ("preview",), path)
    jobs: list[Job] = []
    for n, t in enumerate(tables, start=1):
        if isinstance(data, list) and _command(t, f"row {n + 1} of {path}", True) == "preview":
            jobs += _previews(t, f"row {n + 1} of {path}", defaults, base, len(jobs), csv_file=True)
            continue
        job = _explicit(t, n, defaults, base, path, csv_file=isinstance(data, list))
        job.index = len(jobs) + 1  # (n, unless a preview row made several jobs before it)
        job.labels["index"] = str(job.index)
        jobs.append(job)
    columns = None
    for n, prod in enumerate(products, start=1):
        where = f"product {n} of {path}"
        for axis in AXES:
            if isinstance(prod.get(axis[:-1]), list):
                raise UsageError(
                    f"bad key {axis[:-1]!r} in {where}: a list of values is the axis {axis}"
                )
        try:
            expanded, cols = expand(prod, defaults, base, where)
        except JobError as e:
            raise UsageError(f"bad flags in {where}: {e}") from None
        columns = cols if len(products) == 1 and not tables else None
        tmpl = prod.get("output", default_template)
        if not isinstance(tmpl, str):
            raise UsageError(f"bad output in {where}: expected a template string")
        for labels, argv in expanded:
            index = len(jobs) + 1
            w, h = labels["size"].split("x")
            labels = {**labels, "width": w, "height": h, "index": str(index)}
            out = output_name(fill(tmpl, labels, where), where)
            try:
                depth_output(argv, where)
            except JobError as e:
                raise UsageError(f"bad flags in {where}: {e}") from None
            jobs.append(Job(index, stem(out), out, tuple(argv), base, labels))
    for n, t in enumerate(previews, start=1):
        jobs += _previews(t, f"preview {n} of {path}", defaults, base, len(jobs))
    if not jobs:
        raise UsageError(f"jobs file {path} has no jobs (expected job or product entries)")
    _keep_extensions(jobs)
    _check_unique(jobs, path)
    return JobsFile(path, jobs, columns)


_COMMAND = object()
"""The key under which an [[animate]] table is marked as one (no file can spell it)."""


def _previews(
    t: dict, where: str, defaults: list[str], base: Path, first: int, csv_file: bool = False
) -> list[Job]:
    """A [[preview]] table's (or a CSV preview row's) jobs: one thumbnail per material
    (built-ins, material folders, manifests, globs, and the materials inside a folder that is
    not one itself), named by its `output` template, else NAME.png, else PREVIEW_TEMPLATE."""
    from ..preview import TILE, expand_materials

    items = t.get("materials") or t.get("material")
    if items in (None, "", []):
        raise UsageError(f"{where} has no materials (names, folders, manifests or globs)")
    name = t.get("name")
    if name is not None and (not isinstance(name, str) or not name.strip()):
        raise UsageError(f"bad name in {where}: expected a non-empty string")
    tmpl = t.get("output") or (f"{name.strip()}.png" if name else PREVIEW_TEMPLATE)
    if not isinstance(tmpl, str):
        raise UsageError(f"bad output in {where}: expected a template string")
    skip = frozenset(
        {"materials", "material", "output", "name", *(["command"] if csv_file else [])}
    )
    try:
        own = table_argv(t, skip=skip, command="preview")
        a = parse(shared_flags(defaults, "preview") + own, "preview")
    except JobError as e:
        raise UsageError(f"bad flags in {where}: {e}") from None
    w, h = a.size or (TILE, TILE)
    mats = []
    for m, label in _materials(items if isinstance(items, list) else [items], base, where):
        inside = expand_materials([m]) if Path(m).is_absolute() else [m]
        mats += [(m, label)] if inside == [m] else [(i, material_label(i)) for i in inside]
    jobs: list[Job] = []
    for m, label in mats:
        index = first + len(jobs) + 1
        labels = {"material": label, "size": f"{w}x{h}", "width": str(w), "height": str(h)}
        labels["index"] = str(index)
        out = output_name(fill(tmpl, labels, where), where)
        argv = (*shared_flags(defaults, "preview"), *own, "--material", m)
        jobs.append(Job(index, stem(out), out, argv, base, labels, command="preview"))
    return jobs


def _command(t: dict, where: str, csv_file: bool) -> str:
    if t.get(_COMMAND):
        return "animate"
    if not csv_file:
        return "render"
    c = (t.get("command") or "render").strip().lower()
    if c not in COMMANDS:
        raise UsageError(f"bad command {c!r} in {where}: expected render, animate or preview")
    return c


def _explicit(t: dict, n: int, defaults: list[str], base: Path, path: Path, csv_file: bool) -> Job:
    command = _command(t, f"row {n + 1} of {path}" if csv_file else f"job {n} of {path}", csv_file)
    kind = "job" if command == "render" else "animate job"
    where = f"row {n + 1} of {path}" if csv_file else f"{kind} {n} of {path}"
    name = t.get("name")
    if name is not None and (not isinstance(name, str) or not name.strip()):
        raise UsageError(f"bad name in {where}: expected a non-empty string")
    if command == "animate":
        if t.get("output") in (None, ""):
            raise UsageError(f"{where} has no output (a clip such as orbit.mp4, or frames/)")
        out = clip_output(t["output"], where)
        job_name = name.strip() if name else stem(out)
    else:
        if t.get("output") in (None, ""):
            if not name:
                raise UsageError(f"{where} has neither output nor name")
            out = output_name(f"{name.strip()}.png", where)
        else:
            out = output_name(t["output"], where)
        job_name = name.strip() if name else stem(out)
    error = None
    argv: list[str] = shared_flags(defaults, command)
    skip = frozenset({"output", "name", *(["command"] if csv_file else [])})
    try:  # (the _COMMAND mark is no flag either)
        own = {k: v for k, v in t.items() if k is not _COMMAND}
        argv += table_argv(own, skip=skip, command=command)
        if command == "render":
            depth_output(argv, where)
    except JobError as e:
        error = str(e)
    return Job(n, job_name, out, tuple(argv), base, {"index": str(n)}, error, command, bool(name))


def stem(output: str) -> str:
    """A job's name when the file gives none: its output without the extension (a frames
    folder without its '/'); `load` keeps the extension where two outputs share a stem."""
    return str(PurePosixPath(output.rstrip("/")).with_suffix(""))


def depth_output(argv: list[str] | tuple[str, ...], where: str) -> str | None:
    """A render job's --depth-out as a clean name inside the -o folder, checked by the rule
    of `output` (UsageError: where a job writes is the file's structure); JobError when the
    job's flags do not parse (that job fails alone)."""
    depth = parse(argv).depth_out
    if depth is None:
        return None
    try:
        return output_name(str(depth), where, image=False)
    except UsageError as e:
        raise UsageError(str(e).replace("bad output", "bad value --depth-out", 1)) from None


def _keep_extensions(jobs: list[Job]) -> None:
    """Names are per file: jobs whose outputs share a stem (clip.mp4 and clip.gif) are named
    by their whole output, extension and all, rather than clashing as one name."""
    stems: dict[str, int] = {}
    for j in jobs:
        if not j.named:
            stems[j.name] = stems.get(j.name, 0) + 1
    for j in jobs:
        if not j.named and stems[j.name] > 1:
            j.name = j.output.rstrip("/")


def _check_unique(jobs: list[Job], path: Path) -> None:
    outputs: dict[str, Job] = {}
    names: dict[str, Job] = {}
    folders = [j for j in jobs if j.output.endswith("/")]
    for j in jobs:
        for f in folders:
            if f is not j and (j.output + "/").startswith(f.output):
                raise UsageError(
                    f"output {j.output} of job {j.index} ({j.name}) in {path} is inside the "
                    f"frames folder {f.output} of job {f.index} ({f.name})"
                )
        other = outputs.get(j.output)
        if other is not None:
            raise UsageError(
                f"duplicate output {j.output} in {path}: jobs {other.index} ({other.name}) and "
                f"{j.index} ({j.name}) (give each job its own output, e.g. add {{size}} or "
                "{index} to the template)"
            )
        outputs[j.output] = j
        other = names.get(j.name)
        if other is not None:
            raise UsageError(
                f"duplicate job name {j.name!r} in {path}: jobs {other.index} and {j.index}"
            )
        names[j.name] = j
