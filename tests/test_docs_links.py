"""The docs point at what exists: every link of README.md, BENCHMARKS.md and docs/*.md to a
file of the repository names one that is there, and every `#anchor` (in the same file or in
another) names a heading of that file as GitHub spells it."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = [ROOT / "README.md", ROOT / "BENCHMARKS.md", *sorted((ROOT / "docs").glob("*.md"))]

_FENCE = re.compile(r"^(```|~~~).*?^\1\s*$", re.M | re.S)
_HEADING = re.compile(r"^#{1,6}[ \t]+(.+?)[ \t#]*$", re.M)
_LINK = re.compile(r"\]\(([^)\s]+)\)")


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: markup and punctuation dropped (hyphens, underscores,
    letters and digits of any script kept), lower case, each space a hyphen."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link: its text
    text = re.sub(r"<[^>]+>", "", text)
    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """Every anchor a markdown file's headings give (a repeated one gets -1, -2, ...)."""
    seen: dict[str, int] = {}
    out = set()
    for h in _HEADING.findall(_FENCE.sub("", path.read_text(encoding="utf-8"))):
        s = slug(h)
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else f"{s}-{n}")
    return out


def links(path: Path) -> list[tuple[int, str]]:
    """(line, target) of every link outside code blocks that is not a URL."""
    text = path.read_text(encoding="utf-8")
    blank = _FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    return [
        (blank.count("\n", 0, m.start()) + 1, m.group(1))
        for m in _LINK.finditer(blank)
        if not re.match(r"[a-z][a-z0-9+.-]*:", m.group(1))
    ]


def test_slugs_as_github_spells_them():
    assert slug("7.7 Render passes (`--passes LIST`)") == "77-render-passes---passes-list"
    assert slug("What the new work costs (0.3)") == "what-the-new-work-costs-03"
    assert slug("Step size: what each halving costs and buys") == (
        "step-size-what-each-halving-costs-and-buys"
    )
    assert slug("vs the OpenGL peer") == "vs-the-opengl-peer"


def test_the_checker_finds_a_broken_anchor(tmp_path):
    page = tmp_path / "p.md"
    text = "# Title\n\n## A b\n\nsee [x](#a-b), [y](#nope)\n\n```\n## not a heading\n```\n"
    page.write_text(text)
    assert anchors(page) == {"title", "a-b"}
    assert [t for _, t in links(page)] == ["#a-b", "#nope"]


@pytest.mark.parametrize("page", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_link_and_anchor_resolves(page):
    bad = []
    for line, target in links(page):
        file, _, anchor = target.partition("#")
        dest = (page.parent / file).resolve() if file else page
        if not dest.exists():
            bad.append(f"{line}: {target}: no file {file}")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            bad.append(f"{line}: {target}: no heading '#{anchor}' in {dest.name}")
    assert not bad, f"{page.name}:\n" + "\n".join(bad)
