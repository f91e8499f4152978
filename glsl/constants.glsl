#ifndef VKPARALLAX_CONSTANTS
#define VKPARALLAX_CONSTANTS
// The shaders' own constants that more than one file, or the numpy reference, uses: one
// definition each. (Those the host shares are generated into abi.glsl.)
const float PI = 3.14159265358979;
// pbr.glsl: the GGX alpha's floor (environment/dfg.py's ALPHA_MIN) and the DFG table's side
// (environment/dfg.py's DFG_SIZE; tests/test_pbr_shading.py checks)
const float ALPHA_MIN = 0.002;
const float DFG_N = 32.0;
// march.glsl's secant refinement: |h - r| (height units) at which a secant point is the hit
// (vkparallax/reference/secant.py's SECANT_EPS)
const float SECANT_EPS = 1.0 / 1024.0;
// march_shadow.glsl: the excess over the light ray a hard shadow needs (one 8-bit height
// step: no self-shadow acne)
const float SHADOW_BIAS = 1.0 / 255.0;
#endif
