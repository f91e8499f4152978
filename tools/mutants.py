"""Break the shader on purpose and show that the checks notice (issue 3's "done when").

For each mutant: copy glsl/, apply one textual change, compile it to SPIR-V in a temporary
folder, then run the Vulkan-vs-reference tests and the property tests against it
(VKPARALLAX_SPIRV_DIR) and print how many failed, with the first failure's numbers.

    .venv/bin/python tools/mutants.py            # all mutants
    .venv/bin/python tools/mutants.py flip-parallax
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# name -> (file in glsl/, regex, replacement, what it breaks)
MUTANTS = {
    "none": (None, None, None, "the shader as committed (the control)"),
    "flip-parallax": (
        "render.comp",
        r"-e\.xy / e\.z",
        "e.xy / e.z",
        "parallax offset in the wrong direction",
    ),
    "swap-tangent-bitangent": (
        "render.comp",
        r"vec3\(ew\.x, ew\.z, ew\.y\)",
        "vec3(ew.z, ew.x, ew.y)",
        "T and B swapped in the eye vector",
    ),
    "mip-plus-one": (
        "sampling.glsl",
        r"return 0\.5 \* log2\(max\(dot\(a, a\), dot\(b, b\)\)\);",
        "return 0.5 * log2(max(dot(a, a), dot(b, b))) + 1.0;",
        "every texture one mip level too blurry",
    ),
    "no-refinement": (
        "march_pom.glsl",
        r"float t = d2 / \(d2 \+ \(h - r\)\);",
        "float t = 1.0;",
        "POM without the final linear intersection",
    ),
}
TESTS = ["tests/test_reference_vulkan.py", "tests/test_properties.py"]


def build(mutant: str, out: Path) -> None:
    src = out / "glsl"
    shutil.copytree(ROOT / "glsl", src)
    fname, pattern, repl, _ = MUTANTS[mutant]
    if fname:
        f = src / fname
        text = f.read_text()
        new, n = re.subn(pattern, repl, text)
        if n == 0:
            raise SystemExit(f"mutant {mutant}: pattern not found in glsl/{fname}")
        f.write_text(new)
    spv = out / "spirv"
    spv.mkdir()
    for comp in sorted(src.glob("*.comp")):
        subprocess.run(
            [
                "glslangValidator",
                "-V",
                "--target-env",
                "vulkan1.1",
                f"-I{src}",
                "-o",
                str(spv / (comp.stem + ".spv")),
                str(comp),
            ],
            check=True,
            capture_output=True,
        )


def run(mutant: str) -> tuple[int, int, str]:
    with tempfile.TemporaryDirectory() as tmp:
        build(mutant, Path(tmp))
        env = dict(os.environ, VKPARALLAX_SPIRV_DIR=str(Path(tmp) / "spirv"))
        r = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rf", *TESTS],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
        )
    failed = [ln for ln in r.stdout.splitlines() if ln.startswith("FAILED")]
    m = re.search(r"(\d+) passed", r.stdout)
    passed = int(m.group(1)) if m else 0
    return passed, len(failed), failed[0][7:300] if failed else ""


def main() -> None:
    names = sys.argv[1:] or list(MUTANTS)
    for name in names:
        passed, failed, first = run(name)
        print(f"{name:24s} passed {passed:3d}  failed {failed:3d}  ({MUTANTS[name][3]})")
        if first:
            print(f"    first failure: {first}")


if __name__ == "__main__":
    main()
