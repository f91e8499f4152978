"""The machinery of the Scene's schema: a field is declared once, in the Scene class
(scene_fields.py), as `name: type = declare(default, rule, group, affects, flag)`, and
everything else is derived from those declarations by `Schema`: the field names and
defaults, the validation rules (`RULES`, `check_field`), the command-line flags
(`SCENE_FLAGS` and their help and default text, flags.py), the grouped read-only views
(`scene.camera`, ...) and, per render stage, the fields it depends on (`fields_affecting`),
from which the renderer's cache keys are built. docs/scene.md says how to add a field."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from .errors import SceneError
from .scene_rules import Invalid, Rule

STAGES: dict[str, str] = {
    "frame": "the recorded frame: its target size, shape, background colour and film (the "
    "pipeline variant, material, environment and height scale enter its key as values "
    "computed from the scene each prepare: render/stages.py FrameKey)",
    "segments": "the quad's row-segment list (render/tiles.py: the camera over the tiled quad)",
    "lists": "the quad's dispatch lists (classify.comp): the camera, the tiling, the LOD threshold",
    "fill": "the fill of the target with the background colour before the dispatch",
    "backdrop": "the background the host draws (--background environment, or transparent)",
    "pipeline": "the kernel variant: the specialization constants (flag bits, method)",
    "params": "the per-frame parameter block (render/params.py: pack)",
}
"""Render stage -> what it makes; a field's `affects` names the stages whose result can
change when the field does (a cache of that stage is keyed by those fields: `stage_key`)."""

GROUPS: dict[str, str] = {
    "camera": "the sensor: where the camera is and what it sees",
    "surface": "the surface: its shape, texture repeats and depth, the mode",
    "march": "the integrator: how rays are marched into the height field and to the light",
    "lab": "the lab shading model of spec §2 (ambient, diffuse, specular)",
    "pbr": "the physically based shading model of spec §7 (metallic-roughness BRDF)",
    "lighting": "the lights: the directional light and the environment",
    "film": "the image: its size, background, exposure and tone curve",
}
"""Field group -> its concern, as Mitsuba separates sensor, shape, integrator, BSDF,
emitter and film. (The lights' group is not `environment`: that is a field.)"""


@dataclass(frozen=True)
class Flag:
    """A field's command-line flag: its --help text, section and position (`rank`: SCENE_FLAGS
    sorts by it), its argparse type, metavar, choices or --x/--no-x switch. `name` is the
    flag's own (`size`, which sets width and height: `sets`); `default_text` replaces the
    default shown in --help where the declared default is not what a user gets."""

    help: str
    section: str
    rank: int
    type: Callable[[str], object] | None = None
    metavar: str | None = None
    choices: tuple | None = None
    boolean: bool = False
    name: str | None = None
    default_text: str | None = None
    sets: Callable[[object], dict[str, object]] | None = None


@dataclass(frozen=True)
class FieldSpec:
    """What a field declares besides its type and default: its rule, group, the stages it
    affects, its flag (None: set through another field's flag, `flag_name`)."""

    rule: Rule
    group: str
    affects: tuple[str, ...]
    flag: Flag | None = None
    flag_name: str | None = None


_META = "vkparallax.scene_schema"


def declare(
    default: object,
    rule: Rule,
    group: str,
    affects: tuple[str, ...],
    flag: Flag | None = None,
    *,
    flag_name: str | None = None,
) -> Any:
    """One Scene field's declaration (the dataclass field carrying its FieldSpec)."""
    if group not in GROUPS:
        raise ValueError(f"unknown field group {group!r} (GROUPS: {', '.join(GROUPS)})")
    unknown = [s for s in affects if s not in STAGES]
    if unknown:
        raise ValueError(f"unknown render stage {unknown[0]!r} (STAGES: {', '.join(STAGES)})")
    spec = FieldSpec(rule, group, tuple(affects), flag, flag_name)
    return dataclasses.field(default=default, metadata={_META: spec})


class Schema:
    """Everything derived from a dataclass whose fields were made by `declare`."""

    def __init__(self, cls: type) -> None:
        fields = dataclasses.fields(cls)
        self.specs: dict[str, FieldSpec] = {f.name: f.metadata[_META] for f in fields}
        self.defaults: dict[str, object] = {f.name: f.default for f in fields}
        self.names = tuple(self.specs)

    def flag_of(self, name: str) -> str:
        """The flag that sets field `name` (`--size` for width and height)."""
        s = self.specs[name]
        if s.flag_name:
            return s.flag_name
        return "--" + ((s.flag and s.flag.name) or name).replace("_", "-")

    def check(self, name: str, value: object) -> object:
        """The normalised value of field `name`, or SceneError naming it and its flag."""
        spec = self.specs.get(name)
        if spec is None:
            raise SceneError(f"unknown scene field {name!r}")
        try:
            return spec.rule(value)
        except Invalid as e:
            raise self.bad(name, e.value, e.expected) from None

    def bad(self, name: str, value: object, expected: str) -> SceneError:
        return SceneError(f"bad value {name} {value!r} ({self.flag_of(name)}): expected {expected}")

    def rules(self) -> dict[str, Callable[[str, object], object]]:
        """Field -> check(name, value) (the normalised value, or SceneError)."""
        return {name: self.check for name in self.names}

    def fields_affecting(self, stage: str) -> tuple[str, ...]:
        """The fields whose change changes what render stage `stage` makes, in field order."""
        if stage not in STAGES:
            raise KeyError(f"unknown render stage {stage!r} (STAGES: {', '.join(STAGES)})")
        return tuple(n for n, s in self.specs.items() if stage in s.affects)

    def fields_of(self, group: str) -> tuple[str, ...]:
        """The fields of group `group`, in field order."""
        if group not in GROUPS:
            raise KeyError(f"unknown field group {group!r} (GROUPS: {', '.join(GROUPS)})")
        return tuple(n for n, s in self.specs.items() if s.group == group)

    def flags(self) -> list[tuple[str, Flag]]:
        """(field, flag) of every field with a flag, in --help order (by rank)."""
        out = [(n, s.flag) for n, s in self.specs.items() if s.flag is not None]
        return sorted(out, key=lambda nf: nf[1].rank)


class GroupView(Mapping[str, object]):
    """A read-only view of one group's fields of a Scene (`scene.camera.fov`, `dict(view)`):
    the same values, nothing copied; changing a field is `scene.replace(...)`."""

    __slots__ = ("_group", "_names", "_scene")
    _group: str
    _names: tuple[str, ...]
    _scene: object

    def __init__(self, scene: object, group: str, names: tuple[str, ...]) -> None:
        object.__setattr__(self, "_scene", scene)
        object.__setattr__(self, "_group", group)
        object.__setattr__(self, "_names", names)

    def __getattr__(self, name: str) -> object:
        if name in self._names:
            return getattr(self._scene, name)
        raise AttributeError(
            f"the {self._group} view has no field {name!r} (its fields: {', '.join(self._names)})"
        )

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"the {self._group} view is read-only: use scene.replace({name}=...)")

    def __getitem__(self, name: str) -> object:
        if name not in self._names:
            raise KeyError(name)
        return getattr(self._scene, name)

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def __repr__(self) -> str:
        inner = ", ".join(f"{n}={getattr(self._scene, n)!r}" for n in self._names)
        return f"{self._group}({inner})"
