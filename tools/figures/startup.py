"""Where a CLI render's first frame goes: each step of
`render --shape sphere --shading pbr --environment studio --size 480x360` timed in one
process -- the imports, the Vulkan instance and device, the kernels (pipelines), the material,
the scene, the first frame (the environment's stack, the variant's pipelines and their JIT), a
second frame, the PNG and closing -- then the same command as whole processes.

    python -m tools.figures.startup [--device auto] [--runs 5] [--against TREE] [-- RENDER FLAGS...]

`--against TREE` (another checkout, e.g. `git worktree add /tmp/before main`): the whole
processes of both, interleaved (this tree, then TREE through PYTHONPATH, `--runs` times each
after one warm-up of each), their medians side by side; the in-process steps of both first.

Run it twice for warm caches: the pipeline cache (vk/pipeline_cache.py), Mesa's shader cache,
the materials, horizons, occlusion textures and environment stacks all live under the cache
folder (VKPARALLAX_CACHE, else $XDG_CACHE_HOME/vkparallax); `--cold` points VKPARALLAX_CACHE
and MESA_SHADER_CACHE_DIR at a fresh folder for every measured process. Each tree's bytecode
is written first (as an installation has it), whatever PYTHONDONTWRITEBYTECODE says.
"""

from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from unittest import mock

FLAGS = ["--shape", "sphere", "--shading", "pbr", "--environment", "studio", "--size", "480x360"]


def steps(device: str, flags: list[str]) -> list[tuple[str, float]]:
    out: list[tuple[str, float]] = []
    t = time.perf_counter()

    def mark(name: str) -> None:
        nonlocal t
        now = time.perf_counter()
        out.append((name, (now - t) * 1e3))
        t = now

    import numpy  # noqa: F401
    from PIL import Image  # noqa: F401

    mark("import numpy, Pillow")
    from vkparallax.cli import main  # noqa: F401
    from vkparallax.render import Renderer
    from vkparallax.render import renderer as rmod
    from vkparallax.vk import kernel

    mark("import vkparallax.cli")
    from vkparallax.cli.common import material_from_args
    from vkparallax.cli.render import add_arguments
    from vkparallax.flags import ArgumentParser, given_scene
    from vkparallax.imageio.encode import png8
    from vkparallax.scene import resolve

    p = ArgumentParser()
    add_arguments(p)
    args = p.parse_args([*flags, "-o", "x.png"])
    mark("parse flags")
    ctx_class = rmod.Context
    ctx_ms = [0.0]

    def timed_context(*a: object, **kw: object) -> object:
        t0 = time.perf_counter()
        c = ctx_class(*a, **kw)
        ctx_ms[0] = (time.perf_counter() - t0) * 1e3
        return c

    with mock.patch.object(rmod, "Context", timed_context):
        r = Renderer(device)
    now = time.perf_counter()
    total = (now - t) * 1e3
    out.append(("Vulkan instance + device", ctx_ms[0]))
    out.append(("kernels (pipelines)", total - ctx_ms[0]))
    t = now
    material = material_from_args(args)
    mark("material")
    scene = resolve(given_scene(args), material)
    mark("scene")
    if scene.shading == "pbr" and scene.environment != "none":
        from vkparallax.environment import dfg_table, environment_stack

        environment_stack(scene.environment)
        mark("environment stack (environment/load.py)")
        dfg_table()
        mark("split-sum table")
    made: list[tuple[str, float]] = []  # the first frame's pipelines, each timed
    pipeline_for = kernel.ComputeKernel.pipeline_for

    def timed_pipeline(k: kernel.ComputeKernel, spec: dict, **kw: object) -> object:
        name = str(kw.get("spirv") or k.name)
        new = (name, *sorted(spec.items())) not in k._pipelines
        t0 = time.perf_counter()
        pipe = pipeline_for(k, spec, **kw)
        if new:
            made.append((f"{name} {spec}", (time.perf_counter() - t0) * 1e3))
        return pipe

    with mock.patch.object(kernel.ComputeKernel, "pipeline_for", timed_pipeline):
        img = r.render(scene, material)
    now = time.perf_counter()
    total = (now - t) * 1e3
    for name, ms in made:
        out.append((f"  first frame: pipeline {name}", ms))
    out.append(
        (
            "first frame: the rest (uploads, ORM, dispatch, JIT from cache)",
            total - sum(ms for _, ms in made),
        )
    )
    t = now
    img = r.render(scene, material)
    mark("second frame")
    png8(img)
    mark("PNG (encode.png8, fast)")
    r.close()
    mark("close")
    return out


def with_tree(env: dict[str, str], tree: str | None) -> dict[str, str]:
    """`env` with `tree` first on PYTHONPATH, the entries already there kept after it (a
    device machine's packages may come through PYTHONPATH, e.g. /tmp/site), and the tree's
    own spirv/ as VKPARALLAX_SPIRV_DIR (else the package's shaders would come from the
    installed checkout's)."""
    if not tree:
        return dict(env)
    rest = env.get("PYTHONPATH", "")
    out = dict(env, PYTHONPATH=tree + (os.pathsep + rest if rest else ""))
    if (Path(tree) / "spirv").is_dir():
        out["VKPARALLAX_SPIRV_DIR"] = str(Path(tree) / "spirv")
    return out


def compiled(tree: str) -> None:
    """Write the bytecode of `tree`'s package (whatever PYTHONDONTWRITEBYTECODE says), as an
    installation has it: warm caches include Python's own."""
    import compileall

    compileall.compile_dir(str(Path(tree) / "vkparallax"), quiet=1)


def whole(
    cmd: list[str], cold: bool, pythonpath: str | None = None, cache: str | None = None
) -> float:
    """Wall seconds of one run of `cmd` in a scratch folder (with empty caches when cold),
    with `pythonpath` (a tree) put before the PYTHONPATH entries there are and `cache` as
    its VKPARALLAX_CACHE (when warm)."""
    env = with_tree(dict(os.environ), pythonpath)
    if cache and not cold:
        env["VKPARALLAX_CACHE"] = cache
    with tempfile.TemporaryDirectory() as d:
        if cold:
            env |= {"VKPARALLAX_CACHE": d, "MESA_SHADER_CACHE_DIR": d}
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, env=env, cwd=d)
        return time.perf_counter() - t0


def main() -> None:
    argv = sys.argv[1:]
    extra = argv[argv.index("--") + 1 :] if "--" in argv else []
    argv = argv[: argv.index("--")] if "--" in argv else argv
    device = argv[argv.index("--device") + 1] if "--device" in argv else "auto"
    runs = int(argv[argv.index("--runs") + 1]) if "--runs" in argv else 5
    cold = "--cold" in argv
    against = argv[argv.index("--against") + 1] if "--against" in argv else None
    flags = extra or FLAGS
    if "--in-process" in argv:
        for name, ms in steps(device, flags):
            print(f"  {name:64s} {ms:8.1f} ms")
        return
    # here, not at the top: the in-process steps time vkparallax's imports from nothing
    from vkparallax.bench.system import machine_line

    print(machine_line(), flush=True)
    here = str(Path(__file__).resolve().parents[2])
    trees = [here] + ([str(Path(against).resolve())] if against else [])
    for tree in trees:  # an installed package has its bytecode (pip writes it); a checkout
        compiled(tree)  # run with PYTHONDONTWRITEBYTECODE=1 would compile ~80 modules a run
    # Two trees get a cache folder each: a built-in material's key hashes the sources that
    # build it, and a tree's entry replaces another key's, so in one folder two trees of
    # different sources would rebuild the material every run (Mesa's shader cache, keyed by
    # the shader itself, stays shared).
    caches = {t: tempfile.mkdtemp(prefix="vkp-startup-") for t in trees} if against else {}
    cmd = [sys.executable, "-m", "vkparallax", "render", *flags, "--device", device, "-q"]
    cmd += ["-o", "x.png"]
    try:
        _compare(trees, caches, cmd, device, flags, cold, runs, against)
    finally:
        for d in caches.values():
            shutil.rmtree(d, ignore_errors=True)


def _compare(
    trees: list[str],
    caches: dict[str, str],
    cmd: list[str],
    device: str,
    flags: list[str],
    cold: bool,
    runs: int,
    against: str | None,
) -> None:
    from vkparallax.bench.harness import Case, finite, interleaved

    here = trees[0]
    for tree in trees:  # the in-process steps in a fresh process (nothing imported yet)
        print(f"{tree}:", flush=True)
        env = with_tree(dict(os.environ), tree)
        if tree in caches:
            whole(cmd, cold, tree, caches[tree])  # (its cache folder warm first)
            env["VKPARALLAX_CACHE"] = caches[tree]
        inner = [sys.executable, __file__, "--in-process", "--device", device, "--", *flags]
        subprocess.run(inner, env=env)

    def process(tree: str) -> Case:
        return lambda: {"wall_s": whole(cmd, cold, tree, caches.get(tree))}

    if against:
        # one warm-up round, then `runs` rounds of each tree's process in turn
        rounds = interleaved({t: process(t) for t in trees}, 1, runs)
        for t in trees:
            ts = finite(rounds.values(t, "wall_s"))
            print(
                f"{t}: whole process ({'cold' if cold else 'warm'} caches): median "
                f"{statistics.median(ts):.3f} s, min {min(ts):.3f} s, max {max(ts):.3f} s of {runs}"
            )
        print(f"command: {' '.join(cmd[1:])}")
        return
    ts = finite(interleaved({here: process(here)}, 0, runs).values(here, "wall_s"))
    print(
        f"whole process ({'cold' if cold else 'warm'} caches): median {statistics.median(ts):.3f}"
        f" s, min {min(ts):.3f} s of {runs}: {' '.join(cmd[1:])}"
    )


if __name__ == "__main__":
    main()
