"""Break the shader on purpose and show that the checks notice (the mutation check).

For each mutant: copy glsl/, apply one textual change, compile it to SPIR-V in a temporary
folder, then run the Vulkan-vs-reference tests and the property tests against it
(VKPARALLAX_SPIRV_DIR) and print how many failed, with the first failure's numbers.

    .venv/bin/python -m tools.checks.mutants            # all mutants
    .venv/bin/python -m tools.checks.mutants flip-parallax
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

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
        "march_plane.glsl",
        r"return \(float\(k - 1\) \+ w\) \* r\.step;",
        "return float(k) * r.step;",
        "POM without the final linear intersection",
    ),
}
TESTS = ["tests/test_reference_vulkan.py", "tests/test_properties.py"]

# The numbers behind the checks, for one scene: Vulkan pom vs reference pom (the same
# algorithm), and Vulkan pom at 256 samples vs the exact hit (the method's own error).
MEASURE = """
import sys
from vkparallax.reference import hit_metrics, image_metrics, render
from vkparallax.render import Renderer
from vkparallax.scene import Scene
from vkparallax.textures import load_material
m = load_material("bricks")
s = Scene(width=400, height=300, eye=(0.0, 0.6, 2.2))
with Renderer() as r:
    filtering = "unorm8" if "llvmpipe" in r.device_name.lower() else "exact"
    vk = r.render_hits(s, m)
    fine = s.replace(min_samples=256, max_samples=256)
    vk_fine = r.render_hits(fine, m)
ref = render(s, m, method="pom", filtering=filtering)
exact = render(s, m, method="exact", filtering=filtering)
im = image_metrics(vk.image, ref.image)
hm = hit_metrics(vk_fine, exact, m)
print(f"vs reference pom: PSNR {im.psnr:.1f} dB, {im.share_over:.2%} of pixels off by > 8; "
      f"pom@256 vs exact hit: uv error {hm.uv_err_mean:.2f} texels mean, "
      f"wrong layer {hm.wrong_layer_share:.2%}")
"""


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
    """(tests passed, tests failed, the measured numbers) for one mutant."""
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
        m = subprocess.run(
            [sys.executable, "-c", MEASURE], cwd=ROOT, env=env, capture_output=True, text=True
        )
    numbers = m.stdout.strip() or m.stderr.strip().splitlines()[-1]
    failed = [ln for ln in r.stdout.splitlines() if ln.startswith("FAILED")]
    m = re.search(r"(\d+) passed", r.stdout)
    passed = int(m.group(1)) if m else 0
    return passed, len(failed), numbers


def main() -> None:
    names = sys.argv[1:] or list(MUTANTS)
    for name in names:
        passed, failed, numbers = run(name)
        print(f"{name:24s} passed {passed:3d}  failed {failed:3d}  ({MUTANTS[name][3]})")
        print(f"    {numbers}")


if __name__ == "__main__":
    main()
