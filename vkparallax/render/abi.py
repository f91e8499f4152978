"""The constants the compute shaders and Python share, defined once, here.

`make shaders` writes them into glsl/abi.glsl (`python -m vkparallax.render.abi`) before
compiling, and a test fails when the committed header differs from `glsl_header()`. The
parameter blocks of the render and shape kernels are numpy dtypes here too (PARAMS_DTYPE,
SHAPE_PARAMS_DTYPE): the header declares their GLSL structs from them, and a test checks
every member's offset against the SPIR-V; descriptors are bound by their reflected names
(vk/kernel.py)."""

from __future__ import annotations

import re
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..environment.irradiance import DEGREE as ENV_DEGREE
from ..environment.irradiance import N_TERMS as ENV_TERMS
from ..environment.layout import ENV_LEVELS
from ..scene import METHODS
from ..shapes import SHAPE_IDS

F_BUMP = 1
F_PARALLAX = 2
F_SPECULAR = 4
F_PHONG = 8
F_FIXED_STEP = 16
F_AUX = 32  # write hit uv/depth to the aux image
F_SHADOW_HARD = 64
F_SHADOW_SOFT = 128
F_SILHOUETTE = 256
F_SAMPLES_FOOTPRINT = 512
F_PBR = 16384  # --shading pbr: glsl/pbr.glsl's BRDF, the display transform in the shader
F_TONE_ACES = 262144  # pbr --tonemap aces (a constant: lavapipe runs every branch)
F_TONE_NEUTRAL = 524288  # pbr --tonemap neutral
F_ENV_OCCLUSION = 2097152  # pbr with an environment: the relief occludes it (occlusion.glsl)
# set by the renderer from the material's ORM map (shading.constant_terms):
F_DIELECTRIC = 8388608  # pbr: metallic is 0 at every texel: the metal terms are constants
F_NO_MIRROR = 16777216  # pbr: every lobe is at or above layer 1: the mirror layer is never tapped
# set by the renderer, not the scene:
F_MAG = 1024  # every pixel of the dispatch is magnified: sample the level-0 views
F_SHARED_LOD = 2048  # colour, normal and height maps have one size: one LOD for all three
F_BAND = 4096  # every quad's LOD is in one band [b, b + 1): blend two single-level views
F_HEIGHT16 = 8192  # the height map is R16 (F_BAND blends it in float, not in 8 bits)
F_RADIANCE = 32768  # also write the linear radiance (float RGBA) of every pixel on the quad
F_ORM16 = 65536  # the ORM map is RGBA16 (F_BAND blends it in float, not in 8 bits)
F_COLOR16 = 131072  # the colour map is RGBA16 (a 16-bit file; F_BAND blends it in float)
F_PASSES = 4194304  # --passes: also write albedo, normal, AO, occlusion (glsl/passes.glsl)
F_HOST_BACKGROUND = 1048576  # in P.flags only, never a constant: the host drew the background
F_ONE_LIST = 33554432  # in P.flags only: a shape lists its magnified segments with the others

SPEC_FLAGS = 0
SPEC_METHOD = 1
SPEC_PASS = 2  # glsl/classify.comp: PASS_COUNT, PASS_FINALIZE, PASS_SCATTER
SPEC_LOCAL = 3  # glsl/render.comp: work-group size, RENDER_LOCAL / PIXELS
SPEC_PIXELS = 4  # glsl/render.comp: pixels per invocation (1 or 2)
SPEC_LEVEL0 = 5  # glsl/ceiling.comp: tap the level-0 view (1) or the mip chain (0)
SPEC_SHAPE = 6  # glsl/shape.comp: the closed shape (SHAPE_IDS)

SEG_WIDTH = 8
"""Pixels per row segment of the render kernel's dispatch list (render/tiles.py: segments):
lavapipe's subgroup width (8 lanes of 32 bits, AVX2), so one segment is one SIMD vector."""

RENDER_LOCAL = 128
"""glsl/render.comp's pixels per work group: RENDER_LOCAL / SEG_WIDTH row segments (16; 8
were 2-5% slower in mode 2 on lavapipe, 32 no faster)."""

CLASSIFY_LOCAL = 64
"""glsl/classify.comp's work-group size."""

PASS_COUNT, PASS_FINALIZE, PASS_SCATTER = 0, 1, 2
"""glsl/classify.comp's passes: category and rank per segment, then each category's start
and group count, then the segments into their category's list."""

SHAPE_CLASSIFY, SHAPE_SHADE = 0, 1
"""glsl/shape.comp's passes (its SPEC_PASS): the tiles into the magnified and the general
list, then each list shaded."""

MAX_BANDS = 16
"""LOD bands at most (a 16384-texel map has 15 levels): band b holds the row segments whose
every 2x2 quad has clamp(lod, 0, levels - 1) in [b, b + 1) (glsl/classify.comp)."""

CAT_MAG = MAX_BANDS
"""The category of the segments whose every quad is magnified (LOD <= 0: F_MAG)."""

CAT_GENERAL = MAX_BANDS + 1
"""The category of every other segment (the mipmapped, trilinear path)."""

N_CATS = MAX_BANDS + 2
"""Dispatch lists made by glsl/classify.comp: the bands, CAT_MAG, CAT_GENERAL."""

REC_STRIDE = 256
"""Bytes per category record (indirect command, band, start, count) in the records buffer:
the largest minStorageBufferOffsetAlignment Vulkan allows, so each dispatch can bind its own
record at an offset."""

CONE_LOCAL = 8
"""glsl/cone.comp's work-group side (local_size_x = local_size_y); glsl/horizon.comp's too."""

_V3F = ("<f4", (3,))
_V2F = ("<f4", (2,))
_PARAMS = [
    ("eye", _V3F, ""), ("height_scale", "<f4", "in uv units"),
    ("hom_u", _V3F, "the homography rows (camera.glsl)"), ("tiling", "<f4", ""),
    ("hom_v", _V3F, ""), ("ambient", "<f4", ""),
    ("hom_w", _V3F, ""), ("diffuse", "<f4", ""),
    ("light", _V3F, "to the light: tangent space, unit"), ("specular_strength", "<f4", ""),
    ("background", _V3F, ""), ("shininess", "<f4", ""),
    ("color_size", _V2F, ""), ("normal_size", _V2F, ""),
    ("height_size", _V2F, ""), ("step_size", "<f4", ""), ("lod_threshold", "<f4", ""),
    ("shadow_softening", "<f4", ""), ("max_lod", "<f4", ""), ("width", "<i4", ""),
    ("height", "<i4", ""),
    ("min_samples", "<i4", ""), ("max_samples", "<i4", ""), ("refine_steps", "<i4", ""),
    ("flags", "<i4", "the FLAGS bits, for reference, and F_HOST_BACKGROUND"),
    ("mip_levels", "<i4", "max-mip levels of the height cells (exact)"),
    ("pad0", "<i4", ""), ("pad1", "<i4", ""), ("pad2", "<i4", ""),
    # --shading pbr (glsl/pbr.glsl)
    ("light_intensity", "<f4", "the light's irradiance"), ("roughness", "<f4", "factor"),
    ("metallic", "<f4", "factor"), ("exposure_scale", "<f4", "2^EV"),
    ("env_intensity", "<f4", ""), ("env_cos", "<f4", "the environment's rotation"),
    ("env_sin", "<f4", ""), ("env_levels", "<f4", "specular layers"),
    ("orm_size", _V2F, ""), ("pad4", "<i4", ""),
    ("env_step", "<f4", "the step between rough layers in x (not textureSize: a query per "
     "pixel costs lavapipe ~15 %)"),
    ("env_irr", ("<f4", (ENV_TERMS, 4)), "irradiance / pi as a polynomial in the world "
     "normal (environment/irradiance.py's TERMS, the rotation folded in; rgb)"),
    ("env_mirror", ("<f4", (4,)), "layer 0's coordinate of octahedral p: zw + p xy "
     "(environment/prefilter.py's Layout)"),
    ("env_rough", ("<f4", (4,)), "layer 1's (layer k: moved by (k - 1) env_step in x)"),
    ("light_color", _V3F, "a factor on light_intensity (--light-color, --sun auto)"),
    ("pad3", "<f4", ""),
]  # fmt: skip
_SHAPE_NAMES = {
    "hom_u": ("ray_dx", "the camera's ray rows: dir = ray_dx x + ray_dy y + ray_d0"),
    "hom_v": ("ray_dy", ""),
    "hom_w": ("ray_d0", ""),
    "light": ("light_world", "to the light: world space, unit (turned into each hit's frame)"),
}
_SHAPE_PARAMS = [
    (_SHAPE_NAMES.get(n, (n, d))[0], k, _SHAPE_NAMES.get(n, (n, d))[1]) for n, k, d in _PARAMS
]

PARAMS_DTYPE = np.dtype([(n, k) for n, k, _ in _PARAMS], align=False)
"""The render kernel's (and glsl/classify.comp's) parameter block `Params`, member by
member (std140, tightly packed here; render/params.py: pack)."""

SHAPE_PARAMS_DTYPE = np.dtype([(n, k) for n, k, _ in _SHAPE_PARAMS], align=False)
"""glsl/shape.comp's `ShapeParams`: the render kernel's layout, with the camera's ray rows
where the quad has its homography and the world light where it has the tangent-space one
(render/params.py: pack_shape)."""

PARAMS_BINDING = "ParamsBlock"
"""The reflected name of the storage buffer holding the parameter block (glsl/params.glsl)."""

_CONE_PARAMS = [
    ("size", ("<i4", (2,)), "height map (= cell grid) size"),
    ("levels", "<i4", "max-mip levels, level 0 = the cells"),
    ("ring", "<i4", "nodes on each side examined per level"),
    ("cone_max", "<f4", "widest stored cone"),
    ("safety", "<f4", "relative narrowing against float rounding"),
    ("global_top", "<f4", ""),
    ("pad", "<f4", ""),
]
CONE_DTYPE = np.dtype([(n, k) for n, k, _ in _CONE_PARAMS])
"""glsl/cone.comp's `ConeParams` uniform block (std140; render/fields.py writes it)."""

_HORIZON_PARAMS = [
    ("size", ("<i4", (2,)), "height map size"),
    ("steps", "<i4", "distances per azimuth"),
    ("first", "<f4", "the first distance (uv)"),
    ("growth", "<f4", "each next one is this times farther"),
    ("pad0", "<f4", ""),
    ("pad1", "<f4", ""),
    ("pad2", "<f4", ""),
]
HORIZON_DTYPE = np.dtype([(n, k) for n, k, _ in _HORIZON_PARAMS])
"""glsl/horizon.comp's `HorizonParams` uniform block (std140; render/fields.py writes it)."""

_CEILING_PARAMS = [
    ("size", ("<i4", (2,)), "the grid (the march's image size)"),
    ("texels", _V2F, "height map size"),
    ("taps", "<i4", "dependent taps per invocation"),
    ("pad0", "<i4", ""),
    ("lod", "<f4", ""),
    ("pad", "<f4", ""),
]
CEILING_DTYPE = np.dtype([(n, k) for n, k, _ in _CEILING_PARAMS])
"""glsl/ceiling.comp's `CeilingParams` uniform block (std140; bench/ceiling.py writes it)."""

_RECORD = [
    ("dispatch", ("<u4", (4,)), "VkDispatchIndirectCommand (x, 1, 1) + pad"),
    ("band", "<u4", "the category's band (its LOD floor), for render.comp's blend weight"),
    ("start", "<u4", "its first entry in the dispatch lists"),
    ("count", "<u4", "its entries (zeroed by the host's fill)"),
    ("rec_pad", "<u4", ""),
]
RECORD_DTYPE = np.dtype([(n, k) for n, k, _ in _RECORD])
"""A category's record of glsl/classify.comp (written on the device; REC_STRIDE bytes apart in
the records buffer, whose every record render.comp binds as its `Band`; the host zeroes the
counts and dispatches through `dispatch`)."""

_SEGMENTS_HEAD = [
    ("n_all", "<u4", "row segments listed"),
    ("split", "<u4", "bit 0: CAT_MAG allowed, bit 1: bands allowed (else all CAT_GENERAL)"),
    ("n_bands", "<u4", "bands in use (levels of the maps where they have one size, else 1)"),
    ("levels", "<u4", "mip levels of the largest map"),
]
SEGMENTS_HEAD_DTYPE = np.dtype([(n, k) for n, k, _ in _SEGMENTS_HEAD])
"""The head of glsl/classify.comp's AllSegments buffer, before the (x, y) of each row segment
(render/tiles.py lists them)."""

_SHAPE_RECT = [
    ("rect_groups", ("<u4", (4,)), "the classification's indirect dispatch"),
    ("rect_origin", ("<i4", (4,)), "its first pixel (x, y), segments per row, rows"),
]
SHAPE_RECT_DTYPE = np.dtype([(n, k) for n, k, _ in _SHAPE_RECT])
"""glsl/shape.comp's ShapeRect buffer (the host writes it from shapes.screen_rect)."""

_SHAPE_TILES_HEAD = [
    ("seg_dispatch", ("<u4", (2, 4)), "each list's indirect command, its segment count in w"),
]
SHAPE_TILES_HEAD_DTYPE = np.dtype([(n, k) for n, k, _ in _SHAPE_TILES_HEAD])
"""The head of glsl/shape.comp's ShapeTiles buffer (the host writes (0, 1, 1, 0) to each
command), before the segments of the two lists."""

_CELL = [
    ("corners_top", "<u4", "h00 | h10 << 16: 16-bit UNORM corners (h10 = texel (i+1, j))"),
    ("corners_bottom", "<u4", "h01 | h11 << 16"),
    ("cone", "<f4", "the cone ratio (glsl/cone.comp writes it; 0 until then)"),
    ("top", "<f4", "the cell's maximum height: the largest corner"),
]
CELL_DTYPE = np.dtype([(n, k) for n, k, _ in _CELL])
"""One cell of the height field (render/fields.py: cell_arrays writes them; glsl/cell_words.glsl
reads them): a `uvec4` in the kernels, each member one component, named by abi.glsl's CELL_*
macros (`c.CELL_TOP` is `c.w`)."""


_GLSL_TYPES = {("<f4", ()): "float", ("<i4", ()): "int", ("<u4", ()): "uint",
               ("<f4", (2,)): "vec2", ("<f4", (3,)): "vec3", ("<f4", (4,)): "vec4",
               ("<i4", (2,)): "ivec2", ("<i4", (4,)): "ivec4", ("<u4", (4,)): "uvec4"}  # fmt: skip
_STD140_ALIGN = {"float": 4, "int": 4, "uint": 4, "vec2": 8, "ivec2": 8, "vec3": 16, "vec4": 16,
                 "ivec4": 16, "uvec4": 16}  # fmt: skip


def glsl_members(
    name: str, members: Sequence[tuple[str, Any, str]], dtype: np.dtype
) -> list[tuple[str, str]]:
    """(declaration, comment) of each member of `dtype` (members: (name, type, comment)) in
    std140; ValueError where a tightly packed offset is not the std140 one."""
    out = []
    for m, _, doc in members:
        fields = dtype.fields
        assert fields is not None  # a structured dtype
        sub, offset = fields[m][0], fields[m][1]
        base, shape = sub.base.str, sub.shape
        count = ""
        if len(shape) == 2:  # an array of vectors: vec4 name[N]
            count, shape = f"[{shape[0]}]", shape[1:]
        glsl = _GLSL_TYPES[(base, shape)]
        align = 16 if count else _STD140_ALIGN[glsl]
        if offset % align:
            raise ValueError(f"{name}.{m}: offset {offset} is not std140 ({align})")
        out.append((f"{glsl} {m}{count};", doc))
    return out


def glsl_struct(name: str, members: Sequence[tuple[str, Any, str]], dtype: np.dtype) -> list[str]:
    """The std140 GLSL struct of `dtype`, one member a line."""
    lines = [f"struct {name} {{"]
    for decl, doc in glsl_members(name, members, dtype):
        lines.append(f"    {decl}  // {doc}" if doc else f"    {decl}")
    lines.append("};")
    return lines


def glsl_block_members(
    macro: str, members: Sequence[tuple[str, Any, str]], dtype: np.dtype
) -> list[str]:
    """A uniform block's members as the macro `macro` (the kernel writes `uniform Name {
    MACRO } C;`, so the block keeps its reflected name), its members listed in a comment."""
    decls = glsl_members(macro, members, dtype)
    lines = [f"// {macro}:"] + [f"//   {d}  {doc}".rstrip() for d, doc in decls]
    lines.append(f"#define {macro} " + " ".join(d for d, _ in decls))
    return lines


SURFACE_BINDINGS = {
    name: i
    for i, name in enumerate(
        ["ParamsBlock", "color_map", "normal_map", "height_map", "Pixels", "Aux", "Lists",
         "HeightCells", "MaxMip", "color_lo", "normal_lo", "height_lo", "Band", "color_hi",
         "normal_hi", "height_hi", "env_map", "dfg_lut", "orm_map", "Radiance", "orm_lo",
         "orm_hi", "ShapeRect", "ShapeTiles", "Passes"]
    )
}  # fmt: skip
"""Descriptor bindings (set 0) of glsl/render.comp and glsl/shape.comp, by the reflected
name the host binds them by (vk/kernel.py: write_set): one numbering, so the includes both
kernels share declare each resource once (glsl/classify.comp's ParamsBlock is this one too)."""

KERNEL_BINDINGS = {
    "CLASSIFY_": {"AllSegments": 4, "Lists": 5, "Records": 6, "Ranks": 7},
    "CONE_": {"ConeParams": 0, "HeightCells": 1, "MaxMip": 2},
    "HORIZON_": {"HorizonParams": 0, "HeightCells": 1, "Horizons": 2},
    "CEILING_": {"CeilingParams": 0, "height_map": 1, "height_level0": 2, "Sink": 3},
}
"""The other kernels' own bindings, under their macro prefix (glsl/classify.comp, cone.comp,
horizon.comp, ceiling.comp)."""


def binding_macro(prefix: str, name: str) -> str:
    """The GLSL macro of a binding: B_ + prefix + the name in upper snake case (without the
    prefix repeated: ConeParams under CONE_ is B_CONE_PARAMS)."""
    snake = re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", name).upper()
    return "B_" + prefix + (snake[len(prefix) :] if snake.startswith(prefix) else snake)


FLAGS = {k: v for k, v in globals().items() if k.startswith("F_")}
"""Feature bits of the render kernel's FLAGS specialization constant."""

SPEC_IDS = {k: v for k, v in globals().items() if k.startswith("SPEC_")}
"""Specialization constant ids of glsl/render.comp (and glsl/shape.comp)."""

METHOD_IDS = {name: i for i, name in enumerate(METHODS)}
"""--method name -> the render kernel's METHOD specialization constant."""


def glsl_vector_words(
    prefix: str, members: Sequence[tuple[str, Any, str]], dtype: np.dtype
) -> list[str]:
    """`#define PREFIX_MEMBER x` for a 16-byte record of four 4-byte words that the kernels
    read as one uvec4 (one vector load), each with its comment; ValueError otherwise."""
    if dtype.itemsize != 16 or len(members) != 4:
        raise ValueError(f"{prefix}: expected four 4-byte words, got {dtype}")
    out = [f"// {prefix} words (a uvec4; vkparallax/render/abi.py)"]
    for (m, _, doc), comp in zip(members, "xyzw", strict=True):
        fields = dtype.fields
        assert fields is not None  # a structured dtype
        if fields[m][0].itemsize != 4:
            raise ValueError(f"{prefix}.{m}: expected a 4-byte word")
        out.append(f"#define {prefix}_{m.upper()} {comp}  // {doc}")
    return out


def glsl_header() -> str:
    """The text of glsl/abi.glsl."""
    lines = [
        "// Generated from vkparallax/render/abi.py by `make shaders`: do not edit.",
        "// Feature bits (FLAGS), method ids (METHOD), specialization constant ids.",
        "#ifndef VKPARALLAX_ABI",
        "#define VKPARALLAX_ABI",
    ]
    lines += [f"#define {k} {v}" for k, v in FLAGS.items()]
    lines += [f"#define M_{name.upper()} {i}" for name, i in METHOD_IDS.items()]
    lines += [f"#define {k} {v}" for k, v in SPEC_IDS.items()]
    lines += [f"#define SHAPE_{name.upper()} {i}" for name, i in SHAPE_IDS.items()]
    lines.append(f"#define SEG_WIDTH {SEG_WIDTH}u")
    lines.append(f"#define RENDER_LOCAL {RENDER_LOCAL}u")
    lines.append(f"#define CLASSIFY_LOCAL {CLASSIFY_LOCAL}")
    lines.append(f"#define PASS_COUNT {PASS_COUNT}")
    lines.append(f"#define PASS_FINALIZE {PASS_FINALIZE}")
    lines.append(f"#define PASS_SCATTER {PASS_SCATTER}")
    lines.append(f"#define SHAPE_CLASSIFY {SHAPE_CLASSIFY}")
    lines.append(f"#define SHAPE_SHADE {SHAPE_SHADE}")
    lines.append(f"#define MAX_BANDS {MAX_BANDS}u")
    lines.append(f"#define CAT_MAG {CAT_MAG}u")
    lines.append(f"#define CAT_GENERAL {CAT_GENERAL}u")
    lines.append(f"#define N_CATS {N_CATS}u")
    lines.append(f"#define REC_STRIDE {REC_STRIDE}u")
    lines.append(f"#define CONE_LOCAL {CONE_LOCAL}")
    lines.append(f"#define ENV_DEGREE {ENV_DEGREE}")  # environment/irradiance.py
    lines.append(f"#define ENV_TERMS {ENV_TERMS}")
    lines.append(f"#define ENV_LEVELS {ENV_LEVELS}")  # environment: specular layers (P.env_levels)
    lines.append("// The parameter blocks (PARAMS_DTYPE, SHAPE_PARAMS_DTYPE; glsl/params.glsl)")
    lines += glsl_struct("Params", _PARAMS, PARAMS_DTYPE)
    lines += glsl_struct("ShapeParams", _SHAPE_PARAMS, SHAPE_PARAMS_DTYPE)
    lines.append("// Descriptor bindings (set 0) by the names the host binds them by")
    lines += [f"#define {binding_macro('', n)} {b}" for n, b in SURFACE_BINDINGS.items()]
    for prefix, table in KERNEL_BINDINGS.items():
        lines += [f"#define {binding_macro(prefix, n)} {b}" for n, b in table.items()]
    lines.append(
        "// The buffers the host and the kernels share (their heads: runtime arrays follow)"
    )
    lines += glsl_block_members("RECORD_MEMBERS", _RECORD, RECORD_DTYPE)
    lines += glsl_block_members("SEGMENTS_HEAD_MEMBERS", _SEGMENTS_HEAD, SEGMENTS_HEAD_DTYPE)
    lines += glsl_block_members("SHAPE_RECT_MEMBERS", _SHAPE_RECT, SHAPE_RECT_DTYPE)
    lines += glsl_block_members(
        "SHAPE_TILES_HEAD_MEMBERS", _SHAPE_TILES_HEAD, SHAPE_TILES_HEAD_DTYPE
    )
    lines += glsl_vector_words("CELL", _CELL, CELL_DTYPE)
    lines.append("// The uniform blocks of the map kernels and the tap ceiling")
    lines += glsl_block_members("CONE_PARAMS_MEMBERS", _CONE_PARAMS, CONE_DTYPE)
    lines += glsl_block_members("HORIZON_PARAMS_MEMBERS", _HORIZON_PARAMS, HORIZON_DTYPE)
    lines += glsl_block_members("CEILING_PARAMS_MEMBERS", _CEILING_PARAMS, CEILING_DTYPE)
    lines.append("#endif")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.stdout.write(glsl_header())
