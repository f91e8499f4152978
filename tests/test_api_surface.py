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
