#version 450
#extension GL_GOOGLE_include_directive : require
// vkparallax: the classification pass of a closed shape (spec §6) on its own: the code of
// glsl/shape.comp's SHAPE_CLASSIFY pass (glsl/shape_pixel.glsl) without the shading, the
// march and the maps. Its pipeline is made with the shape kernel's layout (a subset of its
// bindings) and the same specialization constants. Why a module of its own: lavapipe
// translates the whole SPIR-V to NIR and optimises it at every vkCreateComputePipelines,
// before the constants remove the dead code -- shape.spv's classification variant cost as
// much as a shading one (150-180 ms on 2 cores, warm caches), this module's a few
// milliseconds (docs/performance.md §7).

#define PARAMS_STRUCT ShapeParams
#include "params.glsl"
#include "shape_pixel.glsl"

layout(local_size_x = 64) in;

void main() {
    P = params_block.params;  // before any branch: see params.glsl
    classify();
}
