"""The shading models of `--shading` as objects: each one answers what a render under it
does, so no module compares the name `"pbr"` (it is read here only).

- `lab`: the ambient/diffuse/specular model of spec §2; its colour is the display value
  (clamped to 0..1); no environment, no ORM map.
- `pbr`: the glTF 2.0 metallic-roughness BRDF of spec §7 (glsl/pbr.glsl, reference/pbr.py)
  under `--light` and `--environment`: linear radiance through the display transform
  (exposure, tone curve, sRGB encoding); its colour map is sRGB-encoded (decoded before
  shading); it samples the ORM map and is lit by the environment.

What a model owns: its flag bits in the shader (`shader_flags`, the packing hook
render/params.py calls; the bits' values are render/abi.py's, where every shader constant
is defined), the reference's choice of shading (`physical`), and the display transform
(`display`, `display8`), the colour decoding (`decode`). A new model is one more
`ShadingModel` in MODELS and its branch in each of those."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .tonemap import display as tone_display
from .tonemap import shader_srgb_decode, srgb_decode


class Scene(Protocol):
    """What a shading model reads of a scene (vkparallax.scene.Scene has it). A protocol, not
    the class: the Scene's declarations import this module, so it may not import them."""

    @property
    def shading(self) -> str: ...
    @property
    def environment(self) -> str: ...
    @property
    def environment_occlusion(self) -> str: ...
    @property
    def tonemap(self) -> str: ...
    @property
    def exposure(self) -> float: ...


@dataclass(frozen=True)
class ShadingModel:
    """One value of `--shading`; `physical`: linear radiance under lights and the
    environment, shown through the display transform (pbr), else a display colour (lab)."""

    name: str
    physical: bool

    def __str__(self) -> str:
        return self.name

    def lights_with_environment(self, scene: Scene) -> bool:
        """Whether the environment lights the surface (pbr with an environment other than
        `none`): its texture is uploaded, the background may show it, `--sun auto` applies."""
        return self.physical and scene.environment != "none"

    def occludes_environment(self, scene: Scene) -> bool:
        """Whether the height field occludes the environment (spec §7, docs/pbr.md)."""
        return self.lights_with_environment(scene) and scene.environment_occlusion == "on"

    def samples_orm(self) -> bool:
        """Whether a render samples the material's ORM (occlusion, roughness, metal) map."""
        return self.physical

    def shader_flags(self, scene: Scene, bits: Mapping[str, int]) -> int:
        """The shader's flag bits this model sets for `scene`, by name in `bits` (render/
        abi.py's FLAGS, where every shader constant has its value; render/params.py's
        `flags` ORs them in): pbr's bit F_PBR, its tone curve and its environment
        occlusion; none for lab. (The values are passed in, not imported: this module sits
        below the renderer, and importing vkparallax.render loads all of it.)"""
        if not self.physical:
            return 0
        f = bits["F_PBR"]
        tone = {"aces": "F_TONE_ACES", "neutral": "F_TONE_NEUTRAL"}.get(scene.tonemap)
        if tone:
            f |= bits[tone]
        if self.occludes_environment(scene):
            f |= bits["F_ENV_OCCLUSION"]
        return f

    def display(self, rgb: np.ndarray, scene: Scene, *, shader: bool = False) -> np.ndarray:
        """(..., 3) shaded colour -> display values in 0..1: pbr's display transform
        (exposure, tone curve, sRGB; `shader`: the shader's sRGB fit), lab's clamp."""
        if self.physical:
            return tone_display(rgb, scene.exposure, scene.tonemap, shader=shader)
        return np.clip(rgb, 0.0, 1.0)

    def display8(self, scene: Scene, rgb: np.ndarray) -> np.ndarray:
        """(N, 3) uint8 as the shader stores a pixel: the display value x255 rounded half up
        (pbr through the shader's display transform)."""
        shown = self.display(rgb, scene, shader=True) if self.physical else rgb
        return np.floor(np.clip(shown, 0, 1) * 255.0 + 0.5).astype(np.uint8)

    def decode(self, colour: np.ndarray, *, shader: bool = False) -> np.ndarray:
        """A display colour (a colour texel, `--background`) as the shading takes it: pbr's
        sRGB decoding (`shader`: the shader's curve), lab's the colour itself."""
        if not self.physical:
            return np.asarray(colour) if shader else np.asarray(colour, np.float64)
        return shader_srgb_decode(colour) if shader else srgb_decode(colour)


LAB = ShadingModel("lab", physical=False)
PBR = ShadingModel("pbr", physical=True)
MODELS: dict[str, ShadingModel] = {m.name: m for m in (LAB, PBR)}
"""`--shading` value -> its model, in the flag's order."""
SHADINGS = tuple(MODELS)


def model_of(scene: Scene) -> ShadingModel:
    """The shading model of `scene` (also `scene.shading_model`)."""
    return MODELS[scene.shading]


def named(name: object) -> ShadingModel | None:
    """The model called `name`, or None for anything else (an unchecked value)."""
    return MODELS.get(name) if isinstance(name, str) else None
