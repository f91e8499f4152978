"""The one table of map file names (docs/textures.md, "Material folders"; spec §7.3).

A file's stem is split into words at `_`, `-`, `.` and spaces, lower-cased; each word is
looked up in `NAMES`; the last word that names a map wins (`brick_diff_1k` -> diff). Some
entries are matched only as the file's suffix (`suffix`: the last word, after dropping
resolution and number words like `2k`, `4096`, `v2`), because one letter means a map only
there (`rock_n.png` is a normal map, `n_rock.png` is not). Long words are matched inside a
word too (`loose`: the older folder rule, `bricks_colormap.dds`). A word followed by `gl` /
`opengl` or `dx` / `directx` says the normal convention (`nor_gl`, `Normal_DirectX`).

When several files claim one map, the lowest `rank` wins (`basecolor` 0 over `albedo` 1 over
`diffuse` 2; a roughness map 0 over a gloss map 1; a separate roughness/metal/AO map over
the same channel of a packed one); at equal rank, the file with more bits (16-bit, TIFF
float or EXR) wins; identical files (same bytes) are one file. A tie that is none of these
(a 1K and a 2K colour map) is an error.
"""

from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Name:
    word: str
    role: str
    rank: int = 0
    suffix: bool = False  # matched only as the last word of the stem
    loose: bool = False  # matched inside a longer word too
    source: str = ""  # who names maps so (documentation)


# role: color, normal, height, roughness, gloss, metallic, occlusion, arm (packed R AO,
# G roughness, B metal), metallic_roughness (glTF: G roughness, B metal), specular,
# cavity, opacity, emissive.
NAMES: tuple[Name, ...] = (
    Name("basecolor", "color", 0, loose=True, source="glTF, Substance"),
    Name("basecolour", "color", 0, loose=True, source="Substance (UK)"),
    Name("color", "color", 0, loose=True, source="ambientCG"),
    Name("colour", "color", 0, loose=True, source=""),
    Name("albedo", "color", 1, loose=True, source="Megascans"),
    Name("diffuse", "color", 2, loose=True, source="game engines"),
    Name("diff", "color", 2, source="Poly Haven, game engines"),
    Name("col", "color", 2, source="game engines"),
    Name("cc", "color", 2, source="game engines"),
    Name("d", "color", 2, suffix=True, source="game engines"),
    Name("normal", "normal", 0, loose=True, source="all"),
    Name("normalgl", "normal_gl", 0, source="ambientCG"),
    Name("normaldx", "normal_dx", 0, source="ambientCG"),
    Name("nor", "normal", 0, source="Poly Haven"),
    Name("nrm", "normal", 0, loose=True, source="game engines"),
    Name("nm", "normal", 0, source="game engines"),
    Name("n", "normal", 0, suffix=True, source="game engines"),
    Name("height", "height", 0, loose=True, source="Substance"),
    Name("displacement", "height", 0, source="ambientCG, Megascans"),
    Name("disp", "height", 0, loose=True, source="Poly Haven, game engines"),
    Name("hm", "height", 0, source="game engines"),
    Name("hgt", "height", 0, source=""),
    Name("h", "height", 0, suffix=True, source="game engines"),
    Name("bump", "height", 1, loose=True, source="Megascans"),
    Name("roughness", "roughness", 0, source="all"),
    Name("rough", "roughness", 0, source="Poly Haven, game engines"),
    Name("gloss", "gloss", 1, source="Megascans, game engines"),
    Name("glossiness", "gloss", 1, source="spec-gloss exporters"),
    Name("metallic", "metallic", 0, source="Substance, glTF"),
    Name("metalness", "metallic", 0, source="ambientCG"),
    Name("metal", "metallic", 0, source="Poly Haven, game engines"),
    Name("ambientocclusion", "occlusion", 0, source="ambientCG, Substance"),
    Name("occlusion", "occlusion", 0, source="glTF"),
    Name("ao", "occlusion", 0, source="Poly Haven, Megascans, Substance Mixed_AO"),
    Name("arm", "arm", 1, source="Poly Haven"),
    Name("orm", "arm", 1, source="Substance, Unreal"),
    Name("occlusionroughnessmetallic", "arm", 1, source="Substance"),
    Name("metallicroughness", "metallic_roughness", 1, source="glTF"),
    Name("specular", "specular", 0, source="Megascans"),
    Name("spec", "specular", 0, source="game engines"),
    Name("sc", "specular", 0, source="game engines"),
    Name("s", "specular", 0, suffix=True, source="game engines"),
    Name("cavity", "cavity", 0, source="Megascans"),
    Name("opacity", "opacity", 0, source="Substance, Megascans"),
    Name("alpha", "opacity", 0, source=""),
    Name("emissive", "emissive", 0, source="Substance, glTF"),
    Name("emission", "emissive", 0, source=""),
)

PACKED = {
    "arm": ("occlusion", "roughness", "metallic"),
    "metallic_roughness": (None, "roughness", "metallic"),
}
"""A packed map's channels R, G, B -> the map each gives (None: unused)."""

GIVES = {
    "normal_gl": ("normal",),
    "normal_dx": ("normal",),
    "gloss": ("roughness",),
    "arm": ("occlusion", "roughness", "metallic"),
    "metallic_roughness": ("roughness", "metallic"),
}
"""A role -> the maps of spec §7.3 it gives (a role not here gives itself)."""

UNUSED = {
    "specular": "specular (spec-gloss) map: not used (no metal map is made from it; "
    "--metallic applies)",
    "cavity": "cavity map: not used (the AO map, and the height field's own occlusion, are)",
    "opacity": "opacity map: not used (the renderer has no transparency term)",
    "emissive": "emissive map: not used (the renderer has no emission term)",
}
"""Roles recognised but not rendered, and why (listed by `materials --inspect`)."""

_BY_WORD = {n.word: n for n in NAMES}
_LOOSE = sorted((n for n in NAMES if n.loose), key=lambda n: -len(n.word))
_FILLER = re.compile(r"^(\d+k|\d+|v\d+|[1-9]\d*x\d+|png|jpg|exr|tif|tiff|16bit|8bit|lod\d*)$")
_CONVENTIONS = {"gl": "gl", "opengl": "gl", "ogl": "gl", "dx": "dx", "directx": "dx"}


@dataclass(frozen=True)
class Match:
    role: str
    rank: int
    word: str


def words(stem: str) -> list[str]:
    return [w for w in re.split(r"[_\-. ]+", stem.lower()) if w]


def match(stem: str) -> Match | None:
    """The map a file stem names (module docstring), or None."""
    ws = words(stem)
    last = len(ws) - 1
    while last > 0 and _FILLER.match(ws[last]):
        last -= 1
    found: Match | None = None
    for i, w in enumerate(ws):
        n = _BY_WORD.get(w)
        if n is not None and n.suffix and i != last:
            n = None
        if n is None and len(w) > 4:
            n = next((x for x in _LOOSE if x.word in w), None)
        if n is None:
            continue
        role = n.role
        nxt = ws[i + 1] if i + 1 < len(ws) else ""
        if role == "normal" and nxt in _CONVENTIONS:
            role = f"normal_{_CONVENTIONS[nxt]}"
        found = Match(role, n.rank, n.word)
    return found


def table_rows() -> list[tuple[str, str, int, str]]:
    """(word, role, rank, where) of every entry, for the docs (tests/ checks they agree)."""
    return [(n.word, n.role, n.rank, n.source) for n in NAMES]
