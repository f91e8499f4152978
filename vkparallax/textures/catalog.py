"""`vkparallax materials --inspect DIR`: what a material folder's files are taken as, or, for
a library root, every folder below it -- a material (one line) or why it is not one.

Nothing is decoded: file names (textures/naming.py), image headers and manifests only. A
manifest folder is a material (its keys are checked, its files must exist); a map whose
header cannot be read is listed as such (a render would stop there), never as fine.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import VkParallaxError
from ..imageio.read import probe
from .library import Inspection, check, describe, inspect_folder
from .manifest import MANIFEST_NAMES, manifest_defaults, map_files, read_manifest


@dataclass
class Entry:
    """One folder: a material or not, why, its maps and the files not used."""

    folder: Path
    material: bool
    why: str  # what it is (a material: its maps) or why it is not one
    kind: str  # "manifest", "names" or "none"
    maps: dict[str, str] = field(default_factory=dict)
    ignored: dict[str, str] = field(default_factory=dict)  # file name -> why
    unreadable: dict[str, str] = field(default_factory=dict)  # file name -> the error
    inspection: Inspection | None = None

    def as_json(self) -> dict:
        return {
            "folder": str(self.folder),
            "material": self.material,
            "kind": self.kind,
            "why": self.why,
            "maps": self.maps,
            "ignored": self.ignored,
            "unreadable": self.unreadable,
            "missing": self.inspection.missing() if self.inspection else [],
            "notes": self.inspection.notes if self.inspection else [],
        }


def _unreadable(files: dict[str, Path]) -> dict[str, str]:
    """Map file -> why its header cannot be read (read_image's own message)."""
    from ..imageio.read import read_image

    out = {}
    for role, p in files.items():
        if probe(p) is None:
            try:
                read_image(p, f"{role} map")
                out[p.name] = "its header cannot be read"
            except VkParallaxError as e:
                out[p.name] = str(e)
    return out


def entry(folder: Path) -> Entry:
    """Inspect one folder (module docstring)."""
    for name in MANIFEST_NAMES:
        path = folder / name
        if path.is_file():
            where = f"material manifest {path}"
            try:
                data = read_manifest(path)
                files = map_files(path, data, where)
                manifest_defaults(data.get("defaults", {}), where, folder)
            except VkParallaxError as e:
                return Entry(folder, False, str(e), "manifest")
            bad = _unreadable(files)
            maps = {r: p.name for r, p in files.items()}
            others = {p.name for p in files.values()} | {name}
            ignored = {
                p.name: "not named in the manifest"
                for p in sorted(folder.iterdir())
                if p.is_file() and p.name not in others
            }
            ok = not bad
            why = f"manifest {name}: " + ", ".join(maps) if ok else "a map cannot be read"
            return Entry(folder, ok, why, "manifest", maps, ignored, bad)
    try:
        ins = inspect_folder(folder)
    except VkParallaxError as e:
        return Entry(folder, False, str(e), "none")
    maps = {r: p.name for r, p in ins.roles.items()}
    ignored = {p.name: why for p, why in ins.skipped.items()}
    try:
        check(ins)
    except VkParallaxError as e:
        text = str(e)
        why = text.split(": ", 1)[1] if text.startswith(("bad ", "cannot ")) else text
        return Entry(folder, False, why.split(f"{folder}: ", 1)[-1], "none", maps, ignored,
                     inspection=ins)  # fmt: skip
    bad = _unreadable(dict(ins.roles))
    why = "by file names: " + ", ".join(maps) if not bad else "a map cannot be read"
    return Entry(folder, not bad, why, "names", maps, ignored, bad, ins)


def below(root: Path) -> list[Entry]:
    """Every folder at or below `root` that holds files (hidden folders left out)."""
    out = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        if filenames:
            out.append(entry(Path(dirpath)))
    return out


def lines(entries: list[Entry], detail: bool) -> list[str]:
    """The text of --inspect: one folder in detail, or one line per folder of a root (each
    followed by the files it ignored, indented)."""
    if detail:
        e = entries[0]
        if e.inspection is not None and e.kind != "manifest":
            out = describe(e.inspection)
        else:
            out = [f"{e.folder}:", f"  {'material' if e.material else 'not a material'}: {e.why}"]
            out += [f"  {n}  (ignored: {w})" for n, w in e.ignored.items()]
        out += [f"  cannot be read: {n}: {w}" for n, w in e.unreadable.items()]
        return out
    out = []
    for e in entries:
        out.append(f"{e.folder}: {'material' if e.material else 'not a material'} ({e.why})")
        out += [f"    ignored {n}: {w}" for n, w in e.ignored.items()]
        out += [f"    cannot be read {n}: {w}" for n, w in e.unreadable.items()]
    n = sum(e.material for e in entries)
    out.append(f"{n} material{'s' if n != 1 else ''}, {len(entries) - n} other folder(s)")
    return out
