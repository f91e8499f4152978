"""tools/figures/startup.py runs the other tree through PYTHONPATH without dropping the
entries already there (a device machine's packages may come that way), with its shaders."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from tools.figures.startup import whole, with_tree


def test_the_tree_goes_first_and_the_rest_is_kept():
    env = with_tree({"PYTHONPATH": "/tmp/site", "X": "1"}, "/tmp/before")
    assert env["PYTHONPATH"] == f"/tmp/before{os.pathsep}/tmp/site" and env["X"] == "1"
    assert with_tree({}, "/tmp/before")["PYTHONPATH"] == "/tmp/before"
    assert with_tree({"PYTHONPATH": "/a"}, None) == {"PYTHONPATH": "/a"}


def test_a_tree_runs_its_own_shaders(tmp_path):
    (tmp_path / "spirv").mkdir()
    assert with_tree({}, str(tmp_path))["VKPARALLAX_SPIRV_DIR"] == str(tmp_path / "spirv")


def test_a_whole_process_sees_both(tmp_path, monkeypatch):
    site = tmp_path / "site"
    site.mkdir()
    (site / "probe_site.py").write_text("")
    tree = tmp_path / "tree"
    tree.mkdir()
    (tree / "probe_tree.py").write_text("")
    monkeypatch.setenv("PYTHONPATH", str(site))
    cmd = [sys.executable, "-c", "import probe_site, probe_tree"]
    assert whole(cmd, cold=False, pythonpath=str(tree)) > 0  # (check=True: raises if not)


def test_a_tree_s_process_gets_its_cache_folder_when_warm(tmp_path):
    probe = "import os, sys; sys.exit(os.environ.get('VKPARALLAX_CACHE') != sys.argv[1])"
    cache = str(tmp_path / "c")
    assert whole([sys.executable, "-c", probe, cache], cold=False, cache=cache) > 0
    with pytest.raises(subprocess.CalledProcessError):  # cold: a fresh folder of its own
        whole([sys.executable, "-c", probe, cache], cold=True, cache=cache)
