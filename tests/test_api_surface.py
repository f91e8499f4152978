"""The declared library surface: what `import vkparallax` offers, and that it stays cheap."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import vkparallax

ROOT = Path(__file__).resolve().parents[1]


def test_dir_lists_every_public_name():
    names = dir(vkparallax)
    assert set(vkparallax.__all__) <= set(names)
    assert "Renderer" in names


def test_every_public_name_resolves():
    for name in vkparallax.__all__:
        assert getattr(vkparallax, name) is not None, name


def test_unknown_attribute_is_an_attribute_error():
    try:
        vkparallax.NoSuchThing  # noqa: B018
    except AttributeError as e:
        assert "NoSuchThing" in str(e)
    else:
        raise AssertionError("vkparallax.NoSuchThing did not raise")


def test_import_stays_free_of_the_vulkan_binding():
    code = "import sys, vkparallax; dir(vkparallax); print('vulkan' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout.strip() == "False"


def test_py_typed_is_shipped():
    assert (ROOT / "vkparallax" / "py.typed").is_file()
    assert '"vkparallax" = ["py.typed"]' in (ROOT / "pyproject.toml").read_text()


def _api_tables() -> dict[str, set[str]]:
    """{module: the names docs/api.md's tables give it}: the top-level table for
    `vkparallax`, the second table's rows for the subpackages."""
    import re

    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    part = text.split("## The public names", 1)[1].split("\n## ", 1)[0]
    out: dict[str, set[str]] = {"vkparallax": set()}
    for line in part.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 2 or not cells[0].startswith("`"):
            continue
        first = re.findall(r"`([^`]+)`", cells[0])
        if first[0].startswith("vkparallax."):
            # the names of a row: backticked words before any parenthesis's inner text
            names = re.findall(r"`([A-Za-z_][\w]*)`", re.sub(r"\([^)]*\)", "", cells[1]))
            out[first[0]] = set(names)
        else:
            out["vkparallax"] |= set(first)
    return out


def test_docs_api_names_every_public_name_and_only_those():
    import importlib

    tables = _api_tables()
    assert tables["vkparallax"] == set(vkparallax.__all__)
    assert len(tables) >= 7
    for module, names in tables.items():
        mod = importlib.import_module(module)
        declared = getattr(mod, "__all__", None)
        if declared is not None:
            assert names == set(declared), f"docs/api.md vs {module}.__all__"
        else:
            missing = [n for n in names if not hasattr(mod, n)]
            assert not missing, f"docs/api.md names what {module} lacks: {missing}"
