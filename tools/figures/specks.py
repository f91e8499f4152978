"""Count the specks of every method on every closed shape (docs/shapes.md, "Specks"):
isolated pixels of the Vulkan render that differ strongly from both the numpy reference's
exact hit and their 8 neighbours (reference.metrics.speck_mask), and the lone hits
(a hit pixel no neighbour of which is hit: reference.metrics.lone_hits), under the preview
camera and one looking down at the +y pole (tests/test_shapes_specks.py holds the lone
hits at 300x300).

    python -m tools.figures.specks [--size 600] [--material cobbles] [--cache /tmp/specks]
        [--methods pom,exact] [--shapes sphere,torus] [--cameras preview,pole] [--dump DIR]

The reference (about 40 s a shape and camera at 600x600 on one core) is kept in --cache as
.npz, keyed by shape, camera, size and material. --dump writes [vulkan | reference] PNGs
with each speck ringed in red."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def main() -> None:
    from vkparallax.scene import METHODS
    from vkparallax.shapes import CLOSED, pole_camera

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=600)
    p.add_argument("--material", default="cobbles")
    p.add_argument("--cache", default="/tmp/vkparallax-specks")
    p.add_argument("--methods", default=",".join(METHODS))
    p.add_argument("--shapes", default=",".join(CLOSED))
    p.add_argument("--cameras", default="preview,pole")
    p.add_argument("--dump")
    a = p.parse_args()

    from PIL import Image

    from vkparallax import reference
    from vkparallax.reference.metrics import lone_hits, speck_mask
    from vkparallax.render import Renderer
    from vkparallax.scene import resolve
    from vkparallax.textures import load_material

    m = load_material(a.material)
    cache = Path(a.cache)
    cache.mkdir(parents=True, exist_ok=True)
    methods = a.methods.split(",")
    total = 0
    with Renderer() as r:
        print(
            f"device {r.device_name}, {a.material}, {a.size}x{a.size}, mode 3: "
            "specks (lone hits where the reference misses)"
        )
        print("shape camera | " + " | ".join(methods))
        for shape in a.shapes.split(","):
            for cam in a.cameras.split(","):
                given = {"shape": shape, "width": a.size, "height": a.size, "mode": 3}
                if cam == "pole":
                    given |= pole_camera(shape)
                scene = resolve(given, m)
                f = cache / f"{shape}-{cam}-{a.size}-{a.material}.npz"
                if not f.exists():
                    ref = reference.render(scene, m, method="exact", progress=False)
                    np.savez(f, image=ref.image, mask=ref.mask)
                want = np.load(f)
                cells = []
                for method in methods:
                    got = r.render_hits(scene.replace(method=method), m)
                    s = speck_mask(got.image, want["image"])
                    alone = int((lone_hits(got.mask) & ~want["mask"]).sum())
                    cells.append(f"{int(s.sum())} ({alone})")
                    total += int(s.sum())
                    if a.dump and s.any():
                        img = got.image[..., :3].copy()
                        for y, x in np.argwhere(s):
                            img[max(y - 3, 0) : y + 4, x] = (255, 0, 0)
                            img[y, max(x - 3, 0) : x + 4] = (255, 0, 0)
                        both = np.concatenate([img, want["image"][..., :3]], 1)
                        Path(a.dump).mkdir(parents=True, exist_ok=True)
                        Image.fromarray(both).save(Path(a.dump) / f"{shape}-{cam}-{method}.png")
                print(f"{shape} {cam} | " + " | ".join(cells), flush=True)
    print(f"total {total}")


if __name__ == "__main__":
    main()
