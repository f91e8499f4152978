"""The repository carries its own contract: every "spec §N" cited in a shipped file (code,
shaders, docs, help texts, tools, README) names a heading of docs/spec.md, and nothing shipped
points at a contract or a path outside the repository, or at an issue number."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "docs" / "spec.md"
SHIPPED = ["vkparallax", "glsl", "docs", "tools", "README.md", "BENCHMARKS.md"]

_HEADING = re.compile(r"^(?:## (\d+)\.|### (\d+\.\d+)) \S", re.M)
# "spec §3", "spec §3.2", "spec §1-3", "spec §1–4", "spec §1, §4", "spec §2 and §7"
_CITATION = re.compile(r"\bspec (§\d+(?:\.\d+)?(?:\s*(?:[-–,]|and)\s*§?\d+(?:\.\d+)?)*)", re.I)
_FORBIDDEN = {
    "an outside contract (SPEC)": re.compile(r"\bSPEC\b"),
    "a path outside the repository": re.compile(r"\.\./shared|/work/"),
    "an issue number": re.compile(r"(?<![\w#&])#\d{1,2}\b|\bissues?\s+#?\d+\b", re.I),
    "an issue the reader cannot see": re.compile(r"\bthe issue\b", re.I),
    "notes outside the repository (docs/vulkan.md has the facts)": re.compile(
        r"VULKAN_NOTES|\bVulkan notes\b", re.I
    ),
}


def _shipped_texts() -> list[tuple[str, str]]:
    out = []
    for name in SHIPPED:
        top = ROOT / name
        for path in sorted([top] if top.is_file() else top.rglob("*")):
            if not path.is_file() or "__pycache__" in path.parts:
                continue
            data = path.read_bytes()
            if b"\0" in data:
                continue
            try:
                out.append((str(path.relative_to(ROOT)), data.decode("utf-8")))
            except UnicodeDecodeError:
                continue
    return out


def spec_sections() -> set[str]:
    """The section numbers docs/spec.md has headings for ('3', '3.2', ...)."""
    return {a or b for a, b in _HEADING.findall(SPEC.read_text(encoding="utf-8"))}


def cited_sections(text: str) -> list[str]:
    """Every section a text cites as spec §..., ranges expanded ('§1-3' -> 1, 2, 3)."""
    out: list[str] = []
    for group in _CITATION.findall(text):
        for part in re.split(r"\s*(?:,|and)\s*", group):
            nums = re.findall(r"\d+(?:\.\d+)?", part)
            if len(nums) == 2 and re.search(r"[-–]", part) and "." not in "".join(nums):
                out += [str(k) for k in range(int(nums[0]), int(nums[1]) + 1)]
            else:
                out += nums
    return out


def test_spec_has_the_seven_sections():
    assert {str(k) for k in range(1, 8)} <= spec_sections()


def test_citation_parser():
    text = "spec §1-3 and SPEC... spec §3.2, §4; see spec §2 and §7 (spec §1–4)"
    assert cited_sections(text) == ["1", "2", "3", "3.2", "4", "2", "7", "1", "2", "3", "4"]


def test_every_spec_citation_names_a_section():
    sections = spec_sections()
    bad = [
        f"{name}: spec §{n}"
        for name, text in _shipped_texts()
        for n in cited_sections(text)
        if n not in sections
    ]
    assert not bad, "citations of sections docs/spec.md does not have:\n" + "\n".join(bad)


def test_the_code_cites_the_spec():
    cites = sum(len(cited_sections(text)) for _, text in _shipped_texts())
    assert cites >= 50


@pytest.mark.parametrize("what", sorted(_FORBIDDEN))
def test_nothing_shipped_points_outside(what):
    pattern = _FORBIDDEN[what]
    bad = [
        f"{name}:{text.count(chr(10), 0, m.start()) + 1}: {m.group(0)}"
        for name, text in _shipped_texts()
        for m in pattern.finditer(text)
    ]
    assert not bad, f"shipped files cite {what}:\n" + "\n".join(bad)
