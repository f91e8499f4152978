"""Golden images: every mode of every built-in material, small, with tolerances (lavapipe's
filtering is deterministic, so differences mean the shader or the textures changed).
Regenerate deliberately with VKPARALLAX_UPDATE_GOLDENS=1 and look at the diff images."""

from __future__ import annotations

import pytest
from imagecheck import check_golden

from vkparallax.scene import Scene
from vkparallax.textures import builtin_names


@pytest.mark.parametrize("mode", [0, 1, 2, 3])
@pytest.mark.parametrize("name", builtin_names())
def test_golden(renderer, materials, name, mode):
    m = materials[name]
    scene = Scene(width=160, height=120, mode=mode, **m.defaults)
    # 0.5% of pixels may differ by more than 8/255 (filtering across driver versions).
    check_golden(
        renderer.render(scene, m), f"{name}-mode{mode}", max_share=0.005, threshold=8, min_psnr=38.0
    )


def test_golden_grazing(renderer, materials):
    scene = Scene(width=200, height=100, eye=(0.0, 0.25, 2.0), target=(0.0, 0.0, -0.5))
    check_golden(
        renderer.render(scene, materials["bricks"]),
        "bricks-grazing",
        max_share=0.005,
        threshold=8,
        min_psnr=38.0,
    )
