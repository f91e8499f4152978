"""Flags shared by every subcommand that draws a scene (render, view, bench, animate, batch,
serve). The scene flag table and its argparse types live in the low module vkparallax.flags
(batch job files parse their `render` flags with it too, outside the CLI); this module
re-exports them and adds the device flags, which only commands that open a device take."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from .. import textures
from ..flags import (
    NEGATIVE,
    SCENE_FLAGS,
    ArgumentParser,
    SceneFlag,
    add_render_options,
    add_scene_arguments,
    color3,
    finite_float,
    given_scene,
    integer,
    material_from_args,
    number_in,
    positive_int,
    size,
    vec3,
)
from ..vk.context import validation_requested

if TYPE_CHECKING:
    from ..textures.material import Material

__all__ = [
    "NEGATIVE",
    "SCENE_FLAGS",
    "ArgumentParser",
    "SceneFlag",
    "add_device_arguments",
    "add_render_options",
    "add_scene_arguments",
    "color3",
    "finite_float",
    "given_scene",
    "integer",
    "material_choices",
    "material_from_args",
    "number_in",
    "positive_int",
    "size",
    "vec3",
]


def add_device_arguments(p: argparse.ArgumentParser) -> None:
    """--device and --validate, for subcommands that open a Vulkan device."""
    p.add_argument(
        "--device",
        default="auto",
        metavar="auto|cpu|gpu|INDEX",
        help="Vulkan device: auto prefers discrete > integrated > CPU",
    )
    p.add_argument(
        "--validate",
        action="store_true",
        default=validation_requested(),
        help="enable the Khronos validation layer (also VKPARALLAX_VALIDATE=1)",
    )


def material_choices(args: argparse.Namespace) -> tuple[list[str], int, Material]:
    """The materials a key can choose (view's Q/W/E..., serve's picker): the built-ins, then
    the material given by flags when it is not one of them; the index to start at and that
    material, loaded. (names, start, first)"""

    names = list(textures.builtin_names())
    first = material_from_args(args)
    files = (args.color, args.normal, args.height)
    if args.material in names:
        start = names.index(args.material)
    elif args.material is None and all(f is None for f in files):
        start = 0
    else:
        names.append(getattr(first, "name", None) or "user")
        start = len(names) - 1
    return names, start, first
