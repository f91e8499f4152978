"""The scene's directional light under `--sun auto` (spec §7.4, docs/pbr.md "Light from the
HDRI"): the sun that sun.py takes out of the environment (kept with its prefiltered stack by
load.py) turned into the world's frame and given to the scene both renderers shade. Apart
from sun.py so that the extraction needs nothing of the loading and caching."""

from __future__ import annotations

import math

from .. import status
from ..scene import Scene
from .load import environment_stack


def world_direction(scene: Scene, d: tuple[float, float, float]) -> tuple[float, float, float]:
    """A direction in the environment's frame turned into the world's: the inverse of the
    lookup's --environment-rotation (r = (c x + s z, y, -s x + c z))."""
    a = math.radians(scene.environment_rotation)
    c, s = math.cos(a), math.sin(a)
    return (c * d[0] - s * d[2], d[1], s * d[0] + c * d[2])


def uses_sun(scene: Scene) -> bool:
    """Whether the scene's environment is prefiltered without its sun (`--sun auto` under
    pbr with an environment)."""
    return scene.sun == "auto" and scene.shading_model.lights_with_environment(scene)


_TOLD: set[str] = set()


def lit(scene: Scene) -> Scene:
    """The scene both renderers shade: under `--sun auto` its light is the environment's
    sun (direction turned by --environment-rotation, irradiance times
    --environment-intensity, colour its irradiance over its luminance); an environment
    without one (said once on stderr) leaves no directional light. Any other scene is
    returned as it is."""
    if not uses_sun(scene):
        return scene
    stack = environment_stack(scene.environment, sun=True)
    assert stack is not None  # uses_sun: an environment is named
    sun = stack.sun
    if sun is None:
        if scene.environment not in _TOLD:
            _TOLD.add(scene.environment)
            status.warning(
                f"vkparallax: --sun auto: {scene.environment} has no compact bright region "
                "(no sun): no directional light"
            )
        return scene.replace(light_intensity=0.0)
    e = sun.intensity
    colour = tuple(min(c / e, 1e6) for c in sun.irradiance)
    return scene.replace(
        light=world_direction(scene, sun.direction),
        light_intensity=min(e * scene.environment_intensity, 1e6),
        light_color=colour,
    )
