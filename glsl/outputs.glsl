#ifndef VKPARALLAX_OUTPUTS
#define VKPARALLAX_OUTPUTS
#include "abi.glsl"
// What the render and shape kernels write per pixel, indexed y * width + x: the host reads
// these buffers back as they are (no image, no copy). surface.glsl writes a hit, store_miss
// a ray that misses the displaced surface.
layout(std430, set = 0, binding = B_PIXELS) writeonly buffer Pixels { uint pixels[]; };  // RGBA8
// F_AUX: uv, depth below the surface, w > 0 on a hit (the quad: 1 + its height taps)
layout(std430, set = 0, binding = B_AUX) writeonly buffer Aux { vec4 aux[]; };
// F_RADIANCE: the linear radiance (alpha 1 marks a pixel on the surface)
layout(std430, set = 0, binding = B_RADIANCE) writeonly buffer Radiance { vec4 radiance[]; };
// F_PASSES (passes.glsl): two vec4 per pixel
layout(std430, set = 0, binding = B_PASSES) writeonly buffer Passes { vec4 passes[]; };
#endif
