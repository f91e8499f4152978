"""The environment-occlusion model's visibility against the brute force (docs/pbr.md,
"Environment occlusion"): at random texel centres of a height map, |V_model - V_brute| with
V_model from the horizons (the numpy twin of glsl/horizon.comp, rounded to half floats as
the device stores them) and V_brute from reference/occlusion.py's 256-direction march.

    python -m tools.figures.occlusion_error [--points 300] [--materials bricks,cobbles]

Prints one line per (height map, height scale): the brute force's minimum and mean V, the
median and largest error, and the mean signed error."""

from __future__ import annotations

import argparse

import numpy as np


def egg_crate(n: int = 64, k: int = 4) -> np.ndarray:
    """tests/test_pbr_occlusion.py's deep height map: k x k cups a repeat, amplitude 0.5."""
    c = np.cos(2 * np.pi * k * (np.arange(n) + 0.5) / n)
    return (0.5 + 0.25 * (c[None, :] + c[:, None])).astype(np.float32)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--points", type=int, default=300)
    p.add_argument("--materials", default="bricks,cobbles")
    a = p.parse_args()

    from vkparallax.reference import occlusion as oc
    from vkparallax.reference.synthetic import make_material
    from vkparallax.textures import load_material
    from vkparallax.textures.occlusion import visibility

    rng = np.random.default_rng(1)

    def report(name: str, m: object, depths: tuple[float, ...]) -> None:
        h = oc.height_texels(m)
        hh, ww = h.shape
        ij = np.stack([rng.integers(0, ww, a.points), rng.integers(0, hh, a.points)], -1)
        slopes = oc.horizon_slopes(h, ij).astype(np.float16).astype(np.float32)
        for d in depths:
            brute = oc.brute_visibility(h, d, (ij + 0.5) / (ww, hh))
            err = visibility(slopes, d) - brute
            print(
                f"{name} {ww}x{hh} D {d:g}: brute V min {brute.min():.3f} mean "
                f"{brute.mean():.3f}; |model - brute| median {np.median(abs(err)) * 100:.2f} % "
                f"max {abs(err).max() * 100:.2f} %, mean {err.mean() * 100:+.2f} %",
                flush=True,
            )

    report("egg-crate", make_material(egg_crate()), (0.05, 0.1, 0.2))
    for name in a.materials.split(","):
        m = load_material(name)
        report(name, m, (m.height_scale, 2 * m.height_scale))


if __name__ == "__main__":
    main()
