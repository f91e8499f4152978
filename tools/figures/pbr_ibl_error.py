"""The environment light's measured error against brute force (docs/pbr.md, "Image-based
lighting"): the irradiance polynomial per built-in environment, and the whole environment
term for a dielectric and a metal per roughness, and a white metal's specular term at low
roughness on a detailed 2048x1024 environment against the brute force at that resolution
(vkparallax/environment/accuracy.py; docs/pbr.md "Sharp reflections").

    python -m tools.figures.pbr_ibl_error"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np


def main() -> None:
    from vkparallax.environment import accuracy, irradiance

    print(f"irradiance / pi, polynomial of degree {irradiance.DEGREE} ({irradiance.N_TERMS} terms)")
    for name in ("uniform", "studio", "sky"):
        e = accuracy.irradiance_error(name)
        print(
            f"  {name:8s} median {e['median']:.2%}  max {e['max']:.2%} of the normal's "
            f"brightest channel, max {e['max_of_peak']:.2%} of the brightest irradiance"
        )
    print("environment term, error over the brute force's brightest channel")
    for name in ("studio", "sky"):
        for metal in (0.0, 1.0):
            errs = accuracy.environment_term_errors(name, metal)
            cells = "  ".join(f"r{r:g}: {np.median(v):.1%}/{max(v):.1%}" for r, v in errs.items())
            every = [x for v in errs.values() for x in v]
            print(
                f"  {name:6s} metal {metal:g}: median {np.median(every):.1%} "
                f"max {max(every):.1%} | {cells}"
            )

    from vkparallax.imageio.exr import exr_writer

    img = accuracy.detailed_environment(2048, 1024)
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "detailed.exr")
        exr_writer(np.dstack([img, np.ones(img.shape[:2], np.float32)]), "float")(path)
        print("white metal, specular term, detailed 2048x1024 environment, over the brute force")
        for r, e in accuracy.sharp_errors(path).items():
            print(
                f"  roughness {r:g}: median {np.median(e):.1%}  90th percentile "
                f"{np.percentile(e, 90):.1%}  max {max(e):.1%}"
            )


if __name__ == "__main__":
    main()
