"""The materials a client may pick, and the `vkparallax render` command line of what a
client sees.

A client chooses by *name* among the built-ins and the one material given on the server's
command line (`--material NAME|PATH` or `--color/--normal/--height`); it never names a path.
The scene of material i is `resolve(given, material i)`, what `render` draws with the same
flags (present.app's `Materials` does the loading and the merge, as for `view`).

The command line is built so that running it writes exactly the frame shown: the material's
own flags, `scene.command_flags` against what `render` would take from that material alone,
and `--grid` with the cell size for the 2x2 grid. A material made from `--height` alone has
its normals derived at the height scale; `render` derives them at its `--height-scale`, so
for such a material the served frame uses normals derived at the scene's height scale too
(rebuilt when it changes, the last few kept) and the command always says `--height-scale`."""

from __future__ import annotations

import shlex
from collections import OrderedDict
from collections.abc import Callable
from typing import TYPE_CHECKING

from ..present.app import Materials
from ..scene import Scene, command_flags, field_flags, height_scale_of, resolve
from ..textures import builtin_names

if TYPE_CHECKING:
    from ..textures.material import Material

DERIVED_KEPT = 3
"""Rebuilt derived-normal materials kept (one per height scale, most recent)."""


class Catalog:
    """names[i] is what the page lists; flags[i] the `render` flags that load material i;
    `derive(height_scale)` rebuilds the user material whose normals come from its height map
    (None when there is none)."""

    def __init__(
        self,
        names: list[str],
        start: int,
        first: Material,
        given: dict,
        flags: list[list[str]],
        *,
        derive: Callable[[float], Material] | None = None,
    ) -> None:
        if len(flags) != len(names):
            raise ValueError("Catalog: one flag list per material")
        self.materials = Materials(names, start, first, given)
        self.names, self.start, self.flags = list(names), start, [list(f) for f in flags]
        self.given = dict(given)
        self._derive = derive
        self._derived: OrderedDict[float, Material] = OrderedDict()
        self.user = start if names[start] not in _builtins() else None
        self._bases: dict[tuple[int, str | None], Scene] = {}

    def preload(self) -> None:
        """Load every material now (the server does this before it listens, so that no
        client's key press waits for a procedural set to be generated)."""
        for i in range(len(self.names)):
            self.base_scene(i)

    def index(self, name: str) -> int | None:
        """The index of a listed material name, else None (paths are never looked up)."""
        return self.names.index(name) if name in self.names else None

    def base_scene(self, i: int, shape: str | None = None) -> Scene:
        """What `render` would draw with the server's flags and material i (and --shape
        `shape` when given)."""
        s = self._bases.get((i, shape))
        if s is None:
            s = self._bases[(i, shape)] = self.materials.base_scene(i, shape)
        return s

    def material(self, i: int, scene: Scene) -> Material:
        """The Material that frame `scene` of material i is rendered with."""
        m = self.materials[i]
        if i != self.user or self._derive is None:
            return m
        hs = height_scale_of(scene, m)
        if hs == m.height_scale:
            return m
        d = self._derived.get(hs)
        if d is None:
            d = self._derived[hs] = self._derive(hs)
            while len(self._derived) > DERIVED_KEPT:
                self._derived.popitem(last=False)
        self._derived.move_to_end(hs)
        return d

    def command(
        self,
        i: int,
        scenes: list[Scene],
        grid: bool,
        output: str = "out.png",
        *,
        shown: str = "image",
    ) -> str:
        """`vkparallax render ...` writing exactly the frame of `scenes` (one, or the grid's
        four cells) of material i; with `shown` a render pass, `--passes NAME`: that pass is
        the file beside the output (out.NAME.png)."""
        m = self.materials[i]
        scene = scenes[0]
        base = resolve({}, m)
        if grid:
            scene = scene.replace(mode=base.mode)  # --grid draws every mode
        flags = command_flags(scene, base)
        if i == self.user and self._derive is not None and "--height-scale" not in flags:
            flags += field_flags("height_scale", height_scale_of(scene, m))
        words = ["vkparallax", "render", *self.flags[i], *flags]
        if grid:
            words.append("--grid")
        if shown != "image":
            words += ["--passes", shown]
        return shlex.join([*words, "-o", output])


def _builtins() -> list[str]:
    return builtin_names()
