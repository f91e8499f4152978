"""`vkparallax materials`: the materials `--material` accepts, with what each shows."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from .. import status
from ..errors import UsageError
from ..textures import Material, list_materials
from ..textures.sets import PATH_ENV, user_materials

NAME = "materials"
HELP = "list the built-in and user materials (--material NAME), with their default height scale"
OUTPUT = "Output: the table (or --json) goes to stdout; nothing goes to stderr unless an error."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--path",
        type=Path,
        action="append",
        default=[],
        metavar="DIR",
        help=f"also list the material folders/manifests in DIR (repeatable; "
        f"${PATH_ENV} is searched too)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON list instead of a table")
    p.add_argument(
        "--inspect",
        type=Path,
        default=None,
        metavar="DIR",
        help="say what each file of a material folder is taken as (base colour, normal GL/DX, "
        "displacement, roughness, metal, AO, packed ARM/ORM, glTF metallicRoughness), what "
        "is missing and every file ignored and why; a library root: every folder below it, "
        "one line each (with --json: one JSON list)",
    )


def _size(m: Material) -> str:
    w, h = m.map_sizes()["height"]
    return f"{w}x{h}"


def run(args: argparse.Namespace) -> int:
    if args.inspect is not None:
        return _inspect(args.inspect, args.json)
    entries = list_materials(args.path)
    _say_skipped(args.path)
    if args.json:
        rows: list[dict[str, Any]] = []  # JSON values
        for i, (name, m) in enumerate(entries):
            if isinstance(m, Exception):
                rows.append({"name": name, "error": str(m)})
            else:
                rows.append(
                    {
                        "name": name,
                        "default": i == 0,
                        "description": m.description,
                        "height_scale": m.height_scale,
                        "height_bits": m.height_bits,
                        "size": _size(m),
                        "tiles": m.tiles,
                        "defaults": m.defaults,
                    }
                )
        print(json.dumps(rows, indent=2, default=str))
        return 0
    width = max(len(n) for n, _ in entries)
    print(f"{'NAME':<{width}}  {'HEIGHT':>6}  {'SIZE':>9}  DESCRIPTION")
    for i, (name, m) in enumerate(entries):
        if isinstance(m, Exception):
            print(f"{name:<{width}}  {'-':>6}  {'-':>9}  (cannot load: {m})")
            continue
        tag = " (default)" if i == 0 else ""
        print(f"{name:<{width}}  {m.height_scale:>6.3g}  {_size(m):>9}  {m.description}{tag}")
    return 0


def _say_skipped(roots: list[Path]) -> None:
    """One stderr line per --path DIR with folders that are not materials."""

    for root in roots:
        skipped: list[Path] = []
        user_materials([root], skipped)
        if skipped:
            n = len(skipped)
            status.status(
                f"--path {root}: skipped {n} folder{'s' if n > 1 else ''} that "
                f"{'are' if n > 1 else 'is'} not a material (vkparallax materials --inspect "
                f"{root} says why)"
            )


def _inspect(folder: Path, as_json: bool) -> int:
    """Print what each file of `folder` is taken as, or one line per folder below a library
    root (textures/catalog.py); exit 2 when a single folder is not a material."""
    from ..imageio.read import FORMATS
    from ..textures import catalog

    if not folder.is_dir():
        raise UsageError(f"bad value --inspect {folder}: not a folder")
    kinds = (*FORMATS, ".toml", ".json")
    single = any(p.is_file() and p.suffix.lower() in kinds for p in folder.iterdir())
    entries = [catalog.entry(folder)] if single else catalog.below(folder)
    if as_json:
        print(json.dumps([e.as_json() for e in entries], indent=2))
    else:
        print("\n".join(catalog.lines(entries, detail=single)))
    if single and not entries[0].material:
        e = entries[0]
        if e.inspection is not None:
            from ..textures.library import check

            check(e.inspection)  # the loader's own error (one line, exit 2)
        raise UsageError(f"bad material folder {folder}: {e.why}")
    return 0
