"""What each cached stage of a frame depends on: one table of Scene fields, and the named
keys the Renderer's caches are built from.

The parameter block is rewritten whenever the scene differs at all (Renderer.prepare), so a
field that only the shader reads needs nothing here. What the host keeps between frames --
the recorded frame, the quad's row segments, the dispatch lists, the background fill, the
host-drawn background -- is kept under a key made from the stage's declared inputs: a field
named below for a stage is in that stage's key, so a stage is made again whenever one of its
inputs changes. (Besides its key the quad's backdrop is redrawn every frame under
--silhouette: QuadFrame.prepare.)
`FIELD_STAGES` is derived from each field's declaration (scene_fields.py: its `affects`, the
stages below among them), so a new field names its stages where it is declared, once.

Stages:
  frame     the recorded frame (its target size, shape, background colour and film); the
            pipeline variant, material, environment and height scale enter its key as
            values computed from the scene each prepare (FrameKey), so none can be missed
  segments  the quad's row-segment list (tiles.segments: the camera over the tiled quad)
  lists     the dispatch lists the classification makes (quad: classify.comp; shape: the
            shape kernel's classify pass): the camera, the tiling and the LOD threshold
  fill      the fill of the target with the background colour before the dispatch
  backdrop  the background the host draws (--background environment, or transparent)
"""

from __future__ import annotations

from collections import namedtuple
from collections.abc import Callable
from operator import attrgetter
from typing import Any, NamedTuple

from ..scene import FIELD_NAMES, Scene, fields_affecting

STAGES = ("frame", "segments", "lists", "fill", "backdrop")

FIELD_STAGES: dict[str, tuple[str, ...]] = {
    name: tuple(stage for stage in STAGES if name in fields_affecting(stage))
    for name in FIELD_NAMES
}
"""Scene field -> the host stages that read it (empty: the parameter block and the
pipeline variant only, both rebuilt from the whole scene)."""


def inputs_of(stage: str) -> tuple[str, ...]:
    """The Scene fields a stage reads, in Scene order (the declarations': fields_affecting)."""
    if stage not in STAGES:
        raise ValueError(f"unknown stage {stage!r}: expected one of {', '.join(STAGES)}")
    return fields_affecting(stage)


def _inputs_type(stage: str) -> tuple[type, Callable[[Scene], tuple]]:
    fields = inputs_of(stage)
    get = attrgetter(*fields)
    if len(fields) == 1:  # (attrgetter of one name gives the value, not a 1-tuple)
        return namedtuple(f"{stage.capitalize()}Inputs", fields), lambda s: (get(s),)
    return namedtuple(f"{stage.capitalize()}Inputs", fields), get


_INPUTS = {stage: _inputs_type(stage) for stage in STAGES}


def scene_inputs(stage: str, scene: Scene) -> Any:
    """The stage's inputs of `scene` as a named tuple (e.g. `.eye`, `.tiling`)."""
    cls, get = _INPUTS[stage]
    return tuple.__new__(cls, get(scene))


class FrameKey(NamedTuple):
    """What a recorded frame is kept under (Renderer._frames)."""

    scene: Any  # scene_inputs("frame", scene): size, background, shape, film
    material: int  # id() of the Material (kept alive by the GpuMaterial)
    aux: bool
    spec: tuple[int, int]  # (flags, method) of params.specialization
    slot: int
    height_scale: float | None  # environment occlusion's ORM texture is per height scale
    radiance: bool
    passes: bool
    environment: str | None  # Renderer's environment cache key (None: none bound)
    host_background: bool


class TargetKey(NamedTuple):
    """What a target (the buffers of one image size) is kept under (Renderer._targets)."""

    width: int
    height: int
    aux: bool
    slot: int
    radiance: bool = False
    passes: bool = False


class QuadLists(NamedTuple):
    """What the quad's dispatch lists were made for: the scene's `lists` inputs and what
    classify.comp reads of the material and the options."""

    scene: Any  # scene_inputs("lists", scene)
    sizes: tuple[tuple[int, int], ...]
    split: int
    n_bands: int
    levels: int


class Fill(NamedTuple):
    """What a target's buffers were last filled for (Target.filled): the frame kind that
    filled it (None: the quad; a shape frame's serial), its lists, the background colour and
    the host-drawn backdrop's inputs (None: the shader's fill only)."""

    owner: int | None
    lists: Any
    scene: Any = None  # scene_inputs("fill", scene)
    backdrop: Any = None  # scene_inputs("backdrop", scene)
