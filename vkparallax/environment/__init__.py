"""Image-based light for `--shading pbr` (spec §7): equirectangular environments (built-in
procedural ones, Radiance .hdr and OpenEXR files), prefiltered once per environment into the
stack of maps the shader and the numpy reference both sample, and the split-sum DFG table.
docs/pbr.md describes the choices and their measured error."""

from . import load
from .dfg import DFG_SIZE, dfg_table
from .load import environment_stack, load_environment
from .prefilter import ENV_H, ENV_LEVELS, ENV_W, EnvStack, direction_uv, uv_direction

__all__ = [
    "DFG_SIZE",
    "ENV_H",
    "ENV_LEVELS",
    "ENV_W",
    "EnvStack",
    "dfg_table",
    "direction_uv",
    "environment_stack",
    "load",
    "load_environment",
    "uv_direction",
]
