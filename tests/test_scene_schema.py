"""The Scene's schema (scene_fields.py, scene_schema.py): each field declared once, and what
is derived from the declarations -- the flags, the group views, the render stages' inputs --
holds; the shading model is asked, never compared by name."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
from test_flags import OTHER

from vkparallax.environment import environment_stack
from vkparallax.environment.background import host_background
from vkparallax.environment.light import lit, uses_sun
from vkparallax.flags import SCENE_FLAGS
from vkparallax.render.abi import F_ENV_OCCLUSION, F_HOST_BACKGROUND, F_PBR, F_TONE_ACES, FLAGS
from vkparallax.render.params import PARAMS_DTYPE, flags, pack, pack_shape, specialization
from vkparallax.scene import DEFAULTS, RULES, Scene, fields_affecting, height_scale_of, stage_key
from vkparallax.scene_fields import SCHEMA
from vkparallax.scene_rules import boolean
from vkparallax.scene_schema import GROUPS, STAGES, declare
from vkparallax.shading_model import LAB, MODELS, PBR
from vkparallax.textures import builtin_names, load_material

PACKAGE = Path(__file__).resolve().parent.parent / "vkparallax"


def test_every_field_is_declared_once_and_reaches_a_flag():
    names = [f.name for f in dataclasses.fields(Scene)]
    assert list(DEFAULTS) == names == list(RULES) == list(SCHEMA.names)
    set_by_flags = set()
    for f in SCENE_FLAGS:
        set_by_flags |= set(f.fields({"size": (2, 3)}.get(f.field, 1)))
    assert set_by_flags | {"background_environment", "transparent"} == set(names)
    ranks = [SCHEMA.specs[n].flag.rank for n in names if SCHEMA.specs[n].flag]
    assert len(set(ranks)) == len(ranks), "two flags with one --help position"


def test_the_flags_keep_their_order_and_what_they_set():
    assert [f.field for f in SCENE_FLAGS][:7] == [
        "size", "shape", "eye", "target", "fov", "light", "background",
    ]  # fmt: skip
    by = {f.field: f for f in SCENE_FLAGS}
    assert by["size"].fields((4, 3)) == {"width": 4, "height": 3}
    assert by["background"].fields("none") == {"transparent": True}
    assert by["background"].fields("environment") == {"background_environment": True}
    assert by["background"].fields((0.1, 0.2, 0.3)) == {"background": (0.1, 0.2, 0.3)}
    assert by["size"].default_text() == "800x600"
    assert by["silhouette"].default_text().endswith("tiles = false), else off")
    assert SCHEMA.flag_of("height") == SCHEMA.flag_of("width") == "--size"
    assert SCHEMA.flag_of("transparent") == "--background"


def test_every_field_has_one_group_and_a_read_only_view():
    s = Scene(fov=30.0, sun="auto")
    seen: list[str] = []
    for g in GROUPS:
        view = s.view(g)
        assert dict(view) == {n: getattr(s, n) for n in SCHEMA.fields_of(g)}
        seen += list(view)
    assert sorted(seen) == sorted(DEFAULTS)
    assert s.camera.fov == 30.0 and s.lighting.sun == "auto" and s.film["width"] == 800
    assert repr(s.camera) == "camera(eye=(0.0, 1.2, 2.2), target=(0.0, 0.0, 0.0), fov=30.0)"
    with pytest.raises(AttributeError, match="read-only"):
        s.camera.fov = 10.0
    with pytest.raises(AttributeError, match="no field 'sun'"):
        _ = s.camera.sun
    with pytest.raises(KeyError):
        s.view("sensor")


def test_a_declaration_names_known_stages_and_groups():
    with pytest.raises(ValueError, match="unknown render stage 'lits'"):
        declare(False, boolean, "film", ("lits",))
    with pytest.raises(ValueError, match="unknown field group 'sensor'"):
        declare(False, boolean, "sensor", ("params",))
    with pytest.raises(KeyError):
        fields_affecting("lits")
    for stage in STAGES:
        assert fields_affecting(stage), stage


def test_stage_keys_are_the_declared_fields_values():
    a, b = Scene(), Scene(exposure=2.0)
    assert "exposure" in fields_affecting("backdrop")
    assert "exposure" not in fields_affecting("lists")
    assert stage_key(a, "lists") == stage_key(b, "lists")
    assert stage_key(a, "backdrop") != stage_key(b, "backdrop")
    assert fields_affecting("lists") == ("eye", "target", "fov", "tiling", "lod_threshold")


def test_the_renderers_stage_table_is_the_declarations():
    """render/stages.py keeps no table of its own: each stage's inputs are the fields that
    name it in their declaration (scene_fields.py)."""
    from vkparallax.render.stages import FIELD_STAGES, inputs_of
    from vkparallax.render.stages import STAGES as RENDER_STAGES

    assert set(RENDER_STAGES) <= set(STAGES)
    for stage in RENDER_STAGES:
        assert inputs_of(stage) == fields_affecting(stage)
    assert FIELD_STAGES["tonemap"] == ("backdrop",) and FIELD_STAGES["mode"] == ()


_MATERIAL = load_material(builtin_names()[0])
_SIZES = {k: (64, 64) for k in ("color", "normal", "height", "orm")}


def _block(scene: Scene) -> bytes:
    """The parameter block the renderer writes for `scene` (as Renderer.prepare packs it)."""
    out = np.zeros((), PARAMS_DTYPE)
    env = None
    if scene.shading_model.lights_with_environment(scene):
        env = environment_stack(scene.environment, sun=uses_sun(scene))
    shaded = lit(scene)
    hs = height_scale_of(scene, _MATERIAL)
    pack(out, shaded, height_scale=hs, sizes=_SIZES, max_lod=16.0, material=_MATERIAL, env=env)
    if scene.shape != "quad":
        pack_shape(out, shaded)
    if host_background(scene):
        out["flags"] |= F_HOST_BACKGROUND
    return out.tobytes()


def _changed(base: Scene, name: str) -> Scene:
    if name in ("width", "height"):
        return base.replace(**{name: 333})
    if name in ("background_environment", "transparent"):
        return base.replace(**{name: True})
    if name == "min_samples":
        return base.replace(min_samples=4)
    if name == "metallic":  # (OTHER's 1.0 is the factor a material with a metal map has)
        return base.replace(metallic=0.5)
    if name == "shape":
        return base.replace(shape="sphere", tiling=1.0)
    return base.replace(**{name: OTHER[name]})


@pytest.mark.parametrize("name", list(DEFAULTS))
def test_the_params_stage_reads_exactly_its_declared_fields(name):
    """A field declared to affect the parameter block changes it; any other leaves it alone
    (so a cache of the packed block keyed by fields_affecting("params") is never stale)."""
    base = Scene(shading="pbr", environment="studio", tiling=1.0)
    if name == "shading":
        base = Scene(environment="studio")
    before, after = _block(base), _block(_changed(base, name))
    assert (before != after) == (name in fields_affecting("params")), name


@pytest.mark.parametrize("name", list(DEFAULTS))
def test_the_pipeline_stage_reads_exactly_its_declared_fields(name):
    """The kernel variant (its specialization constants, and the shape's kernel) changes
    with exactly the fields declared to affect `pipeline`."""
    base = Scene(shading="pbr", environment="studio", tiling=1.0)
    if name == "shading":
        base = Scene(environment="studio")
    changed = _changed(base, name)
    if name == "environment":
        changed = base.replace(environment="none")  # (one environment or another: one variant)
    variant = (specialization(base), base.shape) != (specialization(changed), changed.shape)
    assert variant == (name in fields_affecting("pipeline")), name


def test_the_shading_model_owns_its_bits():
    lab, pbr = Scene(), Scene(shading="pbr", tonemap="aces")
    assert lab.shading_model is LAB and pbr.shading_model is PBR and tuple(MODELS) == ("lab", "pbr")
    assert LAB.shader_flags(lab, FLAGS) == 0 and flags(lab) & F_PBR == 0
    bits = PBR.shader_flags(pbr, FLAGS)
    assert bits == F_PBR | F_TONE_ACES | F_ENV_OCCLUSION and flags(pbr) & bits == bits
    none = pbr.replace(environment="none")
    assert not PBR.lights_with_environment(none) and not PBR.occludes_environment(none)
    c = np.array([[0.2, 0.5, 1.5]])
    assert LAB.display8(lab, c).tolist() == [[51, 128, 255]]
    assert PBR.display8(pbr, c).tolist() != LAB.display8(lab, c).tolist()


def test_no_module_compares_the_shading_name():
    """The shading model is asked (scene.shading_model), never compared by its name."""
    pattern = re.compile(r"""[!=]= *["']pbr["']|["']pbr["'] *[!=]=|["']pbr["'] in """)
    hits = [
        f"{p.relative_to(PACKAGE)}:{i}"
        for p in PACKAGE.rglob("*.py")
        if p.name != "shading_model.py"
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if pattern.search(line)
    ]
    assert hits == []
