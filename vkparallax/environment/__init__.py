"""Image-based light for `--shading pbr` (spec §7): equirectangular environments (built-in
procedural ones, Radiance .hdr and OpenEXR files), prefiltered once per environment into the
stack of maps the shader and the numpy reference both sample, and the split-sum DFG table.
docs/pbr.md describes the choices and their measured error."""

from . import load
from .dfg import DFG_SIZE, dfg_table
from .load import environment_stack, load_environment
from .prefilter import (
    ENV_B,
    ENV_LEVELS,
    ENV_N,
    EnvStack,
    direction_octa,
    direction_uv,
    octa_direction,
    uv_direction,
)

__all__ = [
    "DFG_SIZE",
    "ENV_B",
    "ENV_LEVELS",
    "ENV_N",
    "EnvStack",
    "dfg_table",
    "direction_octa",
    "direction_uv",
    "environment_stack",
    "load",
    "load_environment",
    "octa_direction",
    "uv_direction",
]
