"""The constants the compute shaders and Python share, defined once, here.

`make shaders` writes them into glsl/abi.glsl (`python -m vkparallax.render.abi`) before
compiling, and a test fails when the committed header differs from `glsl_header()`. The
uniform blocks are numpy dtypes (params.py, fields.py) whose offsets a test checks against
the SPIR-V; descriptors are bound by their reflected names (vk/kernel.py)."""

from __future__ import annotations

import sys

from ..environment.irradiance import DEGREE as ENV_DEGREE
from ..environment.irradiance import N_TERMS as ENV_TERMS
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

FLAGS = {k: v for k, v in globals().items() if k.startswith("F_")}
"""Feature bits of the render kernel's FLAGS specialization constant."""

SPEC_IDS = {k: v for k, v in globals().items() if k.startswith("SPEC_")}
"""Specialization constant ids of glsl/render.comp (and glsl/shape.comp)."""

METHOD_IDS = {name: i for i, name in enumerate(METHODS)}
"""--method name -> the render kernel's METHOD specialization constant."""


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
    lines.append("#endif")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.stdout.write(glsl_header())
