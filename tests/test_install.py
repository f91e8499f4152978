"""The core install (no extras) renders and benches, and every command that needs an extra
says in one line which one to install (exit 1). The optional modules are hidden from a child
Python by an import hook, as if `pip install vkparallax` had been run without extras."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from vkparallax.extras import EXTRAS, ExtraMissing, hint, require

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
CORE = {"vulkan", "numpy", "pillow", "fpng", "tifffile", "glfw", "tqdm", "tomli"}
# (fpng: imageio/encode.py; tifffile: imageio/tiff.py, TIFF maps at 16 bits and float)

_HIDE = """
import sys
HIDDEN = {hidden!r}
class Hide:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in HIDDEN:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None
sys.meta_path.insert(0, Hide())
for name in list(sys.modules):
    if name.split(".")[0] in HIDDEN:
        del sys.modules[name]
from vkparallax.cli import main
sys.exit(main(sys.argv[1:]))
"""
HIDDEN = sorted(set(EXTRAS) | {"selenium"})


def core_only(tmp_path: Path, *argv: str) -> subprocess.CompletedProcess:
    """`vkparallax ARGV` in a child Python that cannot import any optional module."""
    code = _HIDE.format(hidden=HIDDEN)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "LP_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-c", code, *argv],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
    )


def _name(requirement: str) -> str:
    return requirement.split(";")[0].split("[")[0].split(">")[0].split("=")[0].strip().lower()


def test_core_dependencies_are_the_design_cards():
    assert {_name(r) for r in PYPROJECT["project"]["dependencies"]} == CORE


def test_every_optional_module_is_in_its_extra():
    extras = PYPROJECT["project"]["optional-dependencies"]
    for module, extra in EXTRAS.items():
        if module == "Imath":  # OpenEXR's own companion module, installed by it
            continue
        assert module.lower() in {_name(r) for r in extras[extra]}, (module, extra)
    dev = " ".join(extras["dev"])
    assert all(e in dev for e in extras if e != "dev")


def test_every_package_is_listed():
    """Each folder of the package with Python files or package data is in `packages`, so
    the wheel has it and the build does not warn."""
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    found = {
        ".".join(d.relative_to(ROOT).parts)
        for d in (ROOT / "vkparallax").rglob("*")
        if d.is_dir() and d.name != "__pycache__" and any(f.is_file() for f in d.iterdir())
    } | {"vkparallax"}
    assert found <= listed, found - listed


def test_demo_installs_the_core_only():
    out = subprocess.run(
        ["make", "-n", "-B", "demo", "VENV=/nonexistent-venv"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    installs = [line for line in out.splitlines() if "pip install" in line and "-e" in line]
    assert installs == ["/nonexistent-venv/bin/python -m pip install -q -e ."]
    test = subprocess.run(
        ["make", "-n", "-B", "test", "VENV=/nonexistent-venv"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "pip install -q -e '.[dev]'" in test


def test_require(monkeypatch):
    assert require("json", "x").loads("1") == 1
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ModuleNotFoundError
    with pytest.raises(ExtraMissing) as e:
        require("ray", "vkparallax batch --ray")
    assert (
        str(e.value)
        == hint("ray", "vkparallax batch --ray")
        == ("vkparallax batch --ray needs the 'cluster' extra: pip install 'vkparallax[cluster]'")
    )
    assert isinstance(e.value, ImportError) and e.value.exit_code == 1


def test_require_names_the_extra_of_a_missing_module(monkeypatch):
    monkeypatch.setitem(sys.modules, "moderngl", None)
    with pytest.raises(ExtraMissing, match=r"^the GL peer needs the 'bench' extra: pip install"):
        require("moderngl", "the GL peer")


def test_core_install_renders(tmp_path):
    r = core_only(tmp_path, "render", "--size", "64x48", "-o", "a.png")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "a.png").stat().st_size > 0


def test_core_install_benches(tmp_path):
    argv = ["bench", "--sizes", "32x24", "--steps", "8", "--modes", "3", "--methods", "pom"]
    argv += ["--materials", "bricks", "--views", "default", "--repeat", "1", "--warmup", "0"]
    argv += ["--no-reference", "--no-quality", "--no-targets", "--no-progress", "--out", "b"]
    r = core_only(tmp_path, *argv, "--no-peer")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "b" / "bench.csv").exists()
    # With the peer asked for (the default) it is skipped with the hint, the bench still runs.
    r = core_only(tmp_path, *argv)
    assert r.returncode == 0, r.stderr
    said = r.stdout + r.stderr
    assert "the GL peer needs the 'bench' extra: pip install 'vkparallax[bench]'" in said
    assert "the plot needs the 'bench' extra" in said


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (["serve", "--port", "0"], "vkparallax serve needs the 'serve' extra"),
        (
            ["animate", "--frames", "2", "--size", "32x24", "-o", "a.mp4"],
            "video output (.mp4, .webm, .gif, .webp) needs the 'video' extra",
        ),
        (
            ["batch", "jobs.toml", "-o", "out", "--ray"],
            "vkparallax batch --ray needs the 'cluster' extra",
        ),
    ],
    ids=["serve", "animate-mp4", "batch-ray"],
)
def test_a_missing_extra_is_one_line(tmp_path, argv, line):
    (tmp_path / "jobs.toml").write_text('[[job]]\noutput = "a.png"\nsize = "16x16"\n')
    r = core_only(tmp_path, *argv)
    assert r.returncode == 1, r.stderr
    assert r.stderr.count("\n") == 1 and line in r.stderr, r.stderr
    extra = line.split("'")[1]
    assert r.stderr.rstrip().endswith(f"pip install 'vkparallax[{extra}]'")
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "a.mp4").exists() and not (tmp_path / "out").exists()
