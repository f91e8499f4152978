#ifndef VKPARALLAX_PARAMS
#define VKPARALLAX_PARAMS
// The parameter block the host writes, a struct of abi.glsl generated from a numpy dtype
// (vkparallax/render/abi.py: `Params` for the quad's kernels, `ShapeParams` for glsl/shape.comp,
// which defines PARAMS_STRUCT before including this file); a test checks every member offset
// against the SPIR-V.
#include "abi.glsl"
#ifndef PARAMS_STRUCT
#define PARAMS_STRUCT Params
#endif
// A readonly STORAGE buffer, not a uniform buffer, on purpose: Mesa 22.3's lavapipe inlines
// uniform-buffer values that branch conditions depend on, recompiles the shader at every
// submit and never frees it (native memory +110-420 KB per frame, +1-115 ms per frame;
// docs/performance.md, "The leak"). It never inlines storage-buffer loads. main() copies the
// block into `P` before any branch: llvmpipe loads a storage buffer with one scalar load only
// outside control flow (inside, one lane at a time).
layout(std140, set = 0, binding = B_PARAMS_BLOCK) readonly buffer ParamsBlock { PARAMS_STRUCT params; } params_block;
PARAMS_STRUCT P;  // = params_block.params, copied first thing in main()

// Feature switches are specialization constants, not uniforms: lavapipe executes both sides
// of every branch under a lane mask, so only code removed at pipeline creation is free.
// (Measured at 1920x1080 on llvmpipe: mode 0 with uniform flags 178 CPU-ms per frame, with
// the same flags as constants 102.) `P.flags` carries the same bits for reference only.
layout(constant_id = SPEC_FLAGS) const int FLAGS = 0;
layout(constant_id = SPEC_METHOD) const int METHOD = 0;

bool has(int f) { return (FLAGS & f) != 0; }
#endif
