"""The typed surface: both renderers implement `backends.Backend` (structurally, checked on
signatures so a drift in either fails here), and no public signature names a private type."""

from __future__ import annotations

import inspect
import typing

import numpy as np
import pytest

from vkparallax import Scene, reference, textures
from vkparallax.backends import (
    Backend,
    BackendT,
    image_of,
    open_backend,
    render_scenes,
)
from vkparallax.hits import Hits
from vkparallax.reference import ReferenceRenderer
from vkparallax.render import FrameTiming, PreparedFrame, Renderer, RenderOptions
from vkparallax.textures import Material, TextureData
from vkparallax.vk.resources import Image


def _protocol_members(proto: type) -> dict[str, object]:
    skip = {"__init__", "__subclasshook__", "__class_getitem__", "__init_subclass__"}
    return {
        k: v
        for k, v in vars(proto).items()
        if (isinstance(v, property) or inspect.isfunction(v))
        and (not k.startswith("_") or (k.startswith("__") and k not in skip))
    }


def conformance_errors(cls: type, proto: type = Backend) -> list[str]:
    """How `cls` differs from `proto`: missing members, other parameters (names, kinds,
    defaults) or other resolved annotations. A return of the protocol's self TypeVar must be
    the class itself."""
    errors = []
    for name, want in _protocol_members(proto).items():
        have = inspect.getattr_static(cls, name, None)
        if have is None:
            errors.append(f"{cls.__name__}.{name} is missing")
            continue
        if isinstance(want, property):
            if not isinstance(have, property):
                errors.append(f"{cls.__name__}.{name} is not a property")
                continue
            want, have = want.fget, have.fget
        elif not inspect.isfunction(have):
            errors.append(f"{cls.__name__}.{name} is not a method")
            continue
        ws, hs = inspect.signature(want), inspect.signature(have)
        shape = [(p.name, p.kind, p.default) for p in list(ws.parameters.values())[1:]]
        got = [(p.name, p.kind, p.default) for p in list(hs.parameters.values())[1:]]
        if shape != got:
            errors.append(f"{cls.__name__}.{name}{hs} differs from {proto.__name__}{ws}")
            continue
        wh, hh = typing.get_type_hints(want), typing.get_type_hints(have)
        for arg, hint in wh.items():
            if hint is BackendT:
                hint = cls
            if arg == "self":
                continue
            if hh.get(arg) != hint:
                errors.append(f"{cls.__name__}.{name}: {arg} is {hh.get(arg)}, not {hint}")
    return errors


@pytest.mark.parametrize("cls", [Renderer, ReferenceRenderer])
def test_both_renderers_implement_the_backend_protocol(cls):
    assert conformance_errors(cls) == []


def test_the_conformance_check_sees_a_drift():
    class Drifted(ReferenceRenderer):
        def render(self, scene: Scene, material: Material, *, into=None):  # noqa: ANN201
            return super().render(scene, material)

        def render_hits(  # type: ignore[override]
            self, scene: Scene, material: Material, *, radiance: bool = False, passes: bool = False
        ) -> int:
            return 0

    errors = conformance_errors(Drifted)
    assert any("render(" in e for e in errors), errors
    assert any("render_hits: return" in e for e in errors), errors


def test_instances_are_backends(renderer):
    with ReferenceRenderer() as ref:
        assert isinstance(ref, Backend)
        assert ref.device_name
    assert isinstance(renderer, Backend)
    assert not isinstance(object(), Backend)


def test_open_backend_gives_either_renderer():
    with open_backend("reference") as r:
        assert isinstance(r, ReferenceRenderer)


def test_reference_renderer_renders_like_reference_render():
    mat = textures.load_material("bricks")
    scene = Scene(width=24, height=16)
    want = reference.render(scene, mat).image
    with ReferenceRenderer() as r:
        buf = np.zeros_like(want)
        assert r.render(scene, mat, out=buf) is buf
        assert (buf == want).all()
        assert (r.render(scene, mat) == want).all()
        assert (r.render_hits(scene, mat).image == want).all()
    [img] = render_scenes([scene], mat, backend="reference")
    assert (image_of(img) == want).all()


# -- no private type in a public signature -------------------------------------------------
PUBLIC_CLASSES = [
    Renderer,
    PreparedFrame,
    FrameTiming,
    RenderOptions,
    ReferenceRenderer,
    Scene,
    Material,
    TextureData,
    Hits,
    reference.HitMetrics,
    reference.ImageMetrics,
]
PUBLIC_FUNCTIONS = [
    *(
        getattr(reference, n)
        for n in reference.__all__
        if inspect.isfunction(getattr(reference, n))
    ),
    *(getattr(textures, n) for n in textures.__all__ if inspect.isfunction(getattr(textures, n))),
    open_backend,
    render_scenes,
    image_of,
]
MADE_BY_THE_LIBRARY = {PreparedFrame}
"""Classes users get from a call, never construct: their __init__ is not public."""


def _names_in(hint: object) -> list[str]:
    out = []
    name = getattr(hint, "__name__", None) or getattr(hint, "_name", None)
    # cffi's cdata class is `_cffi_backend._CDataBase`, published as `ffi.CData`
    # (vkparallax.vk.handles): the binding's own, public under another name
    if isinstance(name, str) and getattr(hint, "__module__", None) != "_cffi_backend":
        out.append(name)
    if isinstance(hint, typing.TypeVar):
        out.append(hint.__name__)
    for arg in typing.get_args(hint):
        out += _names_in(arg)
    return out


def _callables(cls: type) -> list[tuple[str, object]]:
    out = []
    for name, v in vars(cls).items():
        if name.startswith("_") and not (name == "__init__" and cls not in MADE_BY_THE_LIBRARY):
            continue
        if isinstance(v, property):
            out += [(f"{name}.fget", v.fget), (f"{name}.fset", v.fset)]
        elif isinstance(v, (classmethod, staticmethod)):
            out.append((name, v.__func__))
        elif inspect.isfunction(v):
            out.append((name, v))
    return [(n, f) for n, f in out if f is not None]


def private_types_in_public_signatures(
    classes: list[type] = PUBLIC_CLASSES, functions: list = PUBLIC_FUNCTIONS
) -> list[str]:
    found = []
    items = [(f"{c.__name__}.{n}", f) for c in classes for n, f in _callables(c)]
    items += [(f.__qualname__, f) for f in functions]
    for where, fn in items:
        for arg, hint in typing.get_type_hints(fn).items():
            bad = [n for n in _names_in(hint) if n.startswith("_")]
            if bad:
                found.append(f"{where}: {arg} is {hint}")
    return found


def test_no_private_type_in_a_public_signature():
    assert private_types_in_public_signatures() == []


class _Inner:
    pass


class Leaky:
    def parts(self, x: int) -> list[_Inner]:
        return []


def leaky(x: _Inner | None = None) -> int:
    return 0


def test_the_scan_sees_a_private_type():
    found = private_types_in_public_signatures([Leaky], [leaky])
    assert found == [
        f"Leaky.parts: return is list[{__name__}._Inner]",
        f"leaky: x is {__name__}._Inner | None",
    ]


def test_prepared_frame_exposes_what_presenters_use(renderer):
    mat = textures.load_material("bricks")
    frame = renderer.prepare(Scene(width=16, height=8), mat)
    assert isinstance(frame, PreparedFrame)
    assert (frame.width, frame.height, frame.slot_index) == (16, 8, 0)
    assert frame.image is frame.image
    assert isinstance(frame.fill, bool)
    assert isinstance(frame.image, Image)


def test_reference_renderer_refuses_a_wrong_out_array():
    from vkparallax.errors import UsageError

    with pytest.raises(UsageError, match="C-contiguous"):
        ReferenceRenderer().render(
            Scene(width=8, height=4),
            textures.load_material("bricks"),
            out=np.zeros((4, 8, 3), np.uint8),
        )


def test_median_of_a_series_with_nothing_measured_says_so():
    from vkparallax.bench.measure import Stats, median

    assert median(Stats.of([3.0, 1.0, 2.0])) == 2.0
    with pytest.raises(ValueError, match="no finite time"):
        median(Stats.of([None, float("nan")]))
