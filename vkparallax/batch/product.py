"""Products: every combination of a product's axes as jobs, in a fixed order (materials x
views x shapes x modes x methods x sizes, the last fastest), each with the labels its output
template is filled with. Axis values are checked here, so a bad one stops the batch before
it starts (vkparallax.batch.spec); the views are the benchmark's camera presets
(vkparallax.bench.config.VIEWS), not a second table."""

from __future__ import annotations

import glob
import os
from pathlib import Path

from ..bench.config import VIEWS
from ..errors import UsageError
from ..flags import size as parse_size
from ..scene import DEFAULTS, METHODS, MODES
from ..shapes import SHAPES
from ..textures import builtin_names
from .jobflags import JobError, parse, table_argv, value_argv

AXES = ("materials", "views", "shapes", "modes", "methods", "sizes")
VIEW_KEYS = ("name", "eye", "target", "fov")
_GLOB = set("*?[")


def _list(product: dict, axis: str, where: str) -> list | None:
    v = product.get(axis)
    if v is None:
        return None
    items = v if isinstance(v, list) else [v]
    if not items:
        raise UsageError(f"bad {axis} in {where}: an empty list")
    return items


def material_label(key: str) -> str:
    """{material} of a built-in name, a folder (its name) or a manifest (its stem, or its
    folder's name for material.toml/json)."""
    p = Path(key)
    if p.suffix.lower() in (".toml", ".json"):
        return p.parent.name if p.stem == "material" else p.stem
    return p.name or key


def _materials(items: list, base: Path, where: str) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    for m in items:
        if not isinstance(m, str) or not m.strip():
            raise UsageError(f"bad materials entry {m!r} in {where}: expected a name or a path")
        m = m.strip()
        if m in builtin_names():
            out.append((m, m))
        elif _GLOB & set(m):
            pattern = os.path.join(str(base), m)  # keeps a trailing / (folders only)
            found = sorted(
                Path(p)
                for p in glob.glob(pattern)
                if Path(p).is_dir() or Path(p).suffix.lower() in (".toml", ".json")
            )
            if not found:
                raise UsageError(f"materials glob {m!r} in {where} matches no folder or manifest")
            out += [(str(p.resolve()), material_label(str(p))) for p in found]
        else:
            p = Path(m) if Path(m).is_absolute() else base / m
            out.append((str(p.resolve()) if p.exists() else m, material_label(m)))
    return out


def _views(items: list, where: str) -> list[tuple[str, dict]]:
    out = []
    for v in items:
        if isinstance(v, str):
            if v not in VIEWS:
                raise UsageError(
                    f"unknown view {v!r} in {where}: expected {', '.join(VIEWS)} or a table "
                    "{name, eye, target, fov}"
                )
            out.append((v, dict(VIEWS[v])))
        elif isinstance(v, dict):
            bad = set(v) - set(VIEW_KEYS)
            if bad or not isinstance(v.get("name"), str):
                raise UsageError(
                    f"bad view {v!r} in {where}: expected a table with a name and any of eye, "
                    "target, fov"
                )
            out.append((v["name"], {k: x for k, x in v.items() if k != "name"}))
        else:
            raise UsageError(f"bad view {v!r} in {where}: expected a name or a table")
    return out


def _check_axis(axis: str, values: list, where: str) -> list:
    out = []
    for v in values:
        if axis == "modes" and (isinstance(v, bool) or v not in MODES):
            raise UsageError(f"bad modes entry {v!r} in {where}: expected 0, 1, 2 or 3")
        if axis == "shapes" and v not in SHAPES:
            raise UsageError(
                f"bad shapes entry {v!r} in {where}: expected one of {', '.join(SHAPES)}"
            )
        if axis == "methods" and v not in METHODS:
            raise UsageError(
                f"bad methods entry {v!r} in {where}: expected one of {', '.join(METHODS)}"
            )
        if axis == "sizes":
            text = "x".join(str(c) for c in v) if isinstance(v, list) else str(v)
            try:
                w, h = parse_size(text)
            except Exception as e:
                raise UsageError(f"bad sizes entry {v!r} in {where}: {e}") from None
            v = f"{w}x{h}"
        out.append(v)
    return out


def _base_labels(argv: list[str], where: str) -> dict[str, str]:
    """Labels of what a product does not vary: the value its flags give, else the spec's."""
    try:
        a = parse(argv)
    except JobError as e:
        raise UsageError(f"bad flags in {where}: {e}") from None
    files = [f for f in (a.color, a.normal, a.height) if f is not None]
    size = a.size or (DEFAULTS["width"], DEFAULTS["height"])
    return {
        "material": Path(files[0]).stem if files else material_label(a.material or "default"),
        "view": "default",
        "shape": str(a.shape or DEFAULTS["shape"]),
        "mode": str(a.mode if a.mode is not None else DEFAULTS["mode"]),
        "method": str(a.method or DEFAULTS["method"]),
        "size": f"{size[0]}x{size[1]}",
    }


def expand(product: dict, defaults: list[str], base: Path, where: str) -> tuple[list, int]:
    """A product's jobs: (labels, argv) for every combination, the last axis fastest."""
    own = table_argv(product, skip=frozenset({*AXES, "output"}))
    argv0 = defaults + own
    labels0 = _base_labels(argv0, where)
    materials = _list(product, "materials", where)
    mats = _materials(materials, base, where) if materials else [(None, labels0["material"])]
    views = _list(product, "views", where)
    cams = _views(views, where) if views else [("default", {})]
    axes = {
        a: _check_axis(a, _list(product, a, where) or [None], where)
        for a in ("shapes", "modes", "methods", "sizes")
        if _list(product, a, where)
    }
    combos: list[dict[str, str | int | float]] = [{}]  # axis -> its checked value
    for axis in ("shapes", "modes", "methods", "sizes"):
        if axis in axes:
            combos = [{**c, axis: v} for c in combos for v in axes[axis]]
    out = []
    for mat, mlabel in mats:
        for vname, cam in cams:
            for c in combos:
                argv = list(argv0)
                if mat is not None:
                    argv += ["--material", mat]
                for k, x in cam.items():
                    argv += value_argv(k, x)
                labels = {**labels0, "material": mlabel, "view": vname}
                for axis, key in (
                    ("shapes", "shape"),
                    ("modes", "mode"),
                    ("methods", "method"),
                    ("sizes", "size"),
                ):
                    if axis in c:
                        argv += ["--" + key, str(c[axis])]
                        labels[key] = str(c[axis])
                out.append((labels, argv))
    return out, max(1, len(combos))
