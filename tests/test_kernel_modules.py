"""A closed shape's classification pass is its own small SPIR-V (glsl/shape_classify.comp)
made with the shape kernel's layout, and gives the pass of shape.spv bit for bit; the quad's
classification pipelines are made only when a quad frame records; a module that binds
something the kernel's layout lacks is refused with the names."""

from __future__ import annotations

import numpy as np
import pytest

from vkparallax.errors import VulkanError
from vkparallax.render import Renderer
from vkparallax.render.abi import SPEC_PASS
from vkparallax.scene import resolve
from vkparallax.vk.kernel import ComputeKernel

W, H = 96, 72
SHAPES = ("sphere", "cube", "cylinder", "torus")


def _scene(shape: str, material, **kw) -> object:
    return resolve({"shape": shape, "width": W, "height": H, **kw}, material)


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("eye", [(1.2, 0.8, 2.6), (0.3, 0.2, 1.35)], ids=["far", "near"])
def test_the_classify_module_gives_shape_spv_s_pass(materials, monkeypatch, shape, eye):
    """Both lists (magnified and general) in the near view, pbr and lab shading."""
    m = materials["bricks"]
    shading = "pbr" if eye[2] > 2 else "lab"
    scene = _scene(shape, m, shading=shading, environment="studio", eye=eye)
    with Renderer("auto") as r:
        ours = r.render(scene, m)
        made = {key[0] for key in r.kit.shape_kernel._pipelines}
        assert made == {"shape", "shape_classify"}, made
        assert "classify" not in vars(r.kit), "a shape frame made the quad's pipelines"
        r.render(resolve({"width": W, "height": H}, m), m)  # a quad frame: now they exist
        assert set(r.kit.classify) == {0, 1, 2}
    original = ComputeKernel.pipeline_for

    def whole_module(self, spec, *, spirv=None):  # the pass from shape.spv, as before
        assert spirv in (None, "shape_classify")
        return original(self, spec)

    monkeypatch.setattr(ComputeKernel, "pipeline_for", whole_module)
    with Renderer("auto") as r:
        before = r.render(scene, m)
        assert {key[0] for key in r.kit.shape_kernel._pipelines} == {"shape"}
    np.testing.assert_array_equal(ours, before)


def test_a_module_with_a_binding_the_layout_lacks_is_refused(renderer):
    kernel = renderer.kit.classifier  # classify.spv: the quad's layout has no ShapeRect
    with pytest.raises(VulkanError, match=r"shape_classify\.spv binds .* classify\.spv"):
        kernel.pipeline_for({SPEC_PASS: 0}, spirv="shape_classify")
