"""The README's map of the repository cannot drift: its layout table names every module and
package of vkparallax/ and nothing that is not there, and its tools table names every script
of tools/ and nothing else; each tool runs as a module of the checkout (no `sys.path` edits)
and says what it is for in its docstring."""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")
PACKAGE = ROOT / "vkparallax"
TOOLS = ROOT / "tools"


def section(title: str) -> str:
    """The text of the README's `## title` section."""
    m = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", README, re.M | re.S)
    assert m, f"README has no '## {title}' section"
    return m.group(1)


def table_rows(text: str) -> dict[str, str]:
    """{first cell: second cell} of a markdown table's rows (the header and rule left out)."""
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and len(cells) >= 2 and not set(cells[0]) <= set("-: "):
            rows[cells[0]] = cells[1]
    return rows


def layout() -> dict[str, str]:
    """{path named in the layout table: its description}; a cell naming two paths
    (`glsl/`, `spirv/`) gives a row for each."""
    out = {}
    for first, what in table_rows(section("Layout")).items():
        for path in re.findall(r"`([^`]+)`", first):
            out[path] = what
    return out


def modules() -> list[str]:
    """Every module and package directly in vkparallax/, as the layout table spells them
    (`vkparallax/x.py`, `vkparallax/pkg/`); __init__/__main__ are the package itself."""
    out = []
    for p in sorted(PACKAGE.iterdir()):
        if p.is_dir() and (p / "__init__.py").exists():
            out.append(f"vkparallax/{p.name}/")
        elif p.suffix == ".py" and not p.name.startswith("__"):
            out.append(f"vkparallax/{p.name}")
    return out


def test_the_layout_table_names_every_module_and_package():
    named = layout()
    missing = [m for m in modules() if m not in named]
    assert not missing, "README's layout table does not name: " + ", ".join(missing)


def test_the_layout_table_names_only_what_exists():
    rows = layout()
    gone = [p for p in rows if p.rstrip("/") != "vkparallax" and not (ROOT / p).exists()]
    # a package's row may name its modules (`renderer.py`): each must be in that package
    for path, what in rows.items():
        if path.startswith("vkparallax/") and path.endswith("/"):
            for name in re.findall(r"`([\w/]+\.py)`", what):
                if not (ROOT / path / name).exists():
                    gone.append(f"{path}{name}")
    assert not gone, "README's layout table names what is not there: " + ", ".join(gone)


def tool_files() -> list[str]:
    return sorted(
        str(p.relative_to(ROOT))
        for p in TOOLS.rglob("*")
        if p.suffix in (".py", ".sh") and p.name != "__init__.py" and "__pycache__" not in p.parts
    )


def test_the_tools_table_lists_every_tool_once_with_what_it_is_for():
    rows = table_rows(section("Tools"))
    listed = {re.sub(r"`", "", k): v for k, v in rows.items() if k.startswith("`tools/")}
    assert sorted(listed) == tool_files()
    assert all(len(what) >= 20 for what in listed.values()), listed


def test_tools_sit_in_figures_or_checks():
    assert all(t.startswith(("tools/figures/", "tools/checks/")) for t in tool_files())


def _edits_sys_path(tree: ast.AST) -> bool:
    for node in ast.walk(tree):
        call = isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
        target = node.func.value if call else None
        if isinstance(node, (ast.Assign, ast.AugAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(ast.unparse(t).startswith("sys.path") for t in targets):
                return True
        if target is not None and ast.unparse(target) == "sys.path":
            return True
    return False


@pytest.mark.parametrize(
    "tool", [t for t in tool_files() if t.endswith(".py")], ids=lambda t: Path(t).stem
)
def test_a_tool_runs_as_a_module_and_says_what_it_is_for(tool):
    tree = ast.parse((ROOT / tool).read_text(encoding="utf-8"))
    assert not _edits_sys_path(tree), f"{tool} edits sys.path: run it as python -m"
    doc = ast.get_docstring(tree)
    assert doc and len(doc) >= 40, f"{tool}: no docstring saying what it is for"
    assert not re.search(r"python3? (\S*/)?tools/", doc), f"{tool}: its usage runs a path, not -m"


def test_the_sys_path_check_finds_an_edit():
    assert _edits_sys_path(ast.parse("import sys\nsys.path.insert(0, 'x')"))
    assert _edits_sys_path(ast.parse("import sys\nsys.path = ['x']"))
    assert not _edits_sys_path(ast.parse("import sys\nprint(sys.path)"))
