"""`vkparallax --version` answers as argparse's version action did (stdout, exit 0) without
building every command's parser: it imports neither numpy nor a command's module."""

from __future__ import annotations

import subprocess
import sys

import vkparallax


def test_version_is_quick_and_the_same_answer():
    code = (
        "import sys; from vkparallax.cli import main; rc = main(['--version']); "
        "heavy = [m for m in sys.modules if m == 'numpy' or m.startswith('vkparallax.cli.')]; "
        "print(rc, sorted(heavy))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout == f"vkparallax {vkparallax.__version__}\n0 []\n"
    r = subprocess.run(
        [sys.executable, "-m", "vkparallax", "--version"], capture_output=True, text=True
    )
    assert (r.returncode, r.stdout, r.stderr) == (0, f"vkparallax {vkparallax.__version__}\n", "")
