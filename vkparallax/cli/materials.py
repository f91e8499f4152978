"""`vkparallax materials`: the materials `--material` accepts, with what each shows."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..textures import Material, list_materials
from ..textures.sets import PATH_ENV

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


def _size(m: Material) -> str:
    w, h = m.map_sizes()["height"]
    return f"{w}x{h}"


def run(args: argparse.Namespace) -> int:
    entries = list_materials(args.path)
    if args.json:
        rows = []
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
