// Generated from vkparallax/render/abi.py by `make shaders`: do not edit.
// Feature bits (FLAGS), method ids (METHOD), specialization constant ids.
#ifndef VKPARALLAX_ABI
#define VKPARALLAX_ABI
#define F_BUMP 1
#define F_PARALLAX 2
#define F_SPECULAR 4
#define F_PHONG 8
#define F_FIXED_STEP 16
#define F_AUX 32
#define F_SHADOW_HARD 64
#define F_SHADOW_SOFT 128
#define F_SILHOUETTE 256
#define F_SAMPLES_FOOTPRINT 512
#define F_PBR 16384
#define F_TONE_ACES 262144
#define F_TONE_NEUTRAL 524288
#define F_ENV_OCCLUSION 2097152
#define F_DIELECTRIC 8388608
#define F_NO_MIRROR 16777216
#define F_MAG 1024
#define F_SHARED_LOD 2048
#define F_BAND 4096
#define F_HEIGHT16 8192
#define F_RADIANCE 32768
#define F_ORM16 65536
#define F_COLOR16 131072
#define F_PASSES 4194304
#define F_HOST_BACKGROUND 1048576
#define F_ONE_LIST 33554432
#define M_POM 0
#define M_OFFSET 1
#define M_STEEP 2
#define M_RELIEF 3
#define M_SECANT 4
#define M_CONE 5
#define M_EXACT 6
#define SPEC_FLAGS 0
#define SPEC_METHOD 1
#define SPEC_PASS 2
#define SPEC_LOCAL 3
#define SPEC_PIXELS 4
#define SPEC_LEVEL0 5
#define SPEC_SHAPE 6
#define SHAPE_QUAD 0
#define SHAPE_SPHERE 1
#define SHAPE_CUBE 2
#define SHAPE_CYLINDER 3
#define SHAPE_TORUS 4
#define SEG_WIDTH 8u
#define RENDER_LOCAL 128u
#define CLASSIFY_LOCAL 64
#define PASS_COUNT 0
#define PASS_FINALIZE 1
#define PASS_SCATTER 2
#define SHAPE_CLASSIFY 0
#define SHAPE_SHADE 1
#define MAX_BANDS 16u
#define CAT_MAG 16u
#define CAT_GENERAL 17u
#define N_CATS 18u
#define REC_STRIDE 256u
#define CONE_LOCAL 8
#define ENV_DEGREE 2
#define ENV_TERMS 9
#define ENV_LEVELS 6
// The parameter blocks (PARAMS_DTYPE, SHAPE_PARAMS_DTYPE; glsl/params.glsl)
struct Params {
    vec3 eye;
    float height_scale;  // in uv units
    vec3 hom_u;  // the homography rows (camera.glsl)
    float tiling;
    vec3 hom_v;
    float ambient;
    vec3 hom_w;
    float diffuse;
    vec3 light;  // to the light: tangent space, unit
    float specular_strength;
    vec3 background;
    float shininess;
    vec2 color_size;
    vec2 normal_size;
    vec2 height_size;
    float step_size;
    float lod_threshold;
    float shadow_softening;
    float max_lod;
    int width;
    int height;
    int min_samples;
    int max_samples;
    int refine_steps;
    int flags;  // the FLAGS bits, for reference, and F_HOST_BACKGROUND
    int mip_levels;  // max-mip levels of the height cells (exact)
    int pad0;
    int pad1;
    int pad2;
    float light_intensity;  // the light's irradiance
    float roughness;  // factor
    float metallic;  // factor
    float exposure_scale;  // 2^EV
    float env_intensity;
    float env_cos;  // the environment's rotation
    float env_sin;
    float env_levels;  // specular layers
    vec2 orm_size;
    int pad4;
    float env_step;  // the step between rough layers in x (not textureSize: a query per pixel costs lavapipe ~15 %)
    vec4 env_irr[9];  // irradiance / pi as a polynomial in the world normal (environment/irradiance.py's TERMS, the rotation folded in; rgb)
    vec4 env_mirror;  // layer 0's coordinate of octahedral p: zw + p xy (environment/prefilter.py's Layout)
    vec4 env_rough;  // layer 1's (layer k: moved by (k - 1) env_step in x)
    vec3 light_color;  // a factor on light_intensity (--light-color, --sun auto)
    float pad3;
};
struct ShapeParams {
    vec3 eye;
    float height_scale;  // in uv units
    vec3 ray_dx;  // the camera's ray rows: dir = ray_dx x + ray_dy y + ray_d0
    float tiling;
    vec3 ray_dy;
    float ambient;
    vec3 ray_d0;
    float diffuse;
    vec3 light_world;  // to the light: world space, unit (turned into each hit's frame)
    float specular_strength;
    vec3 background;
    float shininess;
    vec2 color_size;
    vec2 normal_size;
    vec2 height_size;
    float step_size;
    float lod_threshold;
    float shadow_softening;
    float max_lod;
    int width;
    int height;
    int min_samples;
    int max_samples;
    int refine_steps;
    int flags;  // the FLAGS bits, for reference, and F_HOST_BACKGROUND
    int mip_levels;  // max-mip levels of the height cells (exact)
    int pad0;
    int pad1;
    int pad2;
    float light_intensity;  // the light's irradiance
    float roughness;  // factor
    float metallic;  // factor
    float exposure_scale;  // 2^EV
    float env_intensity;
    float env_cos;  // the environment's rotation
    float env_sin;
    float env_levels;  // specular layers
    vec2 orm_size;
    int pad4;
    float env_step;  // the step between rough layers in x (not textureSize: a query per pixel costs lavapipe ~15 %)
    vec4 env_irr[9];  // irradiance / pi as a polynomial in the world normal (environment/irradiance.py's TERMS, the rotation folded in; rgb)
    vec4 env_mirror;  // layer 0's coordinate of octahedral p: zw + p xy (environment/prefilter.py's Layout)
    vec4 env_rough;  // layer 1's (layer k: moved by (k - 1) env_step in x)
    vec3 light_color;  // a factor on light_intensity (--light-color, --sun auto)
    float pad3;
};
// Descriptor bindings (set 0) by the names the host binds them by
#define B_PARAMS_BLOCK 0
#define B_COLOR_MAP 1
#define B_NORMAL_MAP 2
#define B_HEIGHT_MAP 3
#define B_PIXELS 4
#define B_AUX 5
#define B_LISTS 6
#define B_HEIGHT_CELLS 7
#define B_MAX_MIP 8
#define B_COLOR_LO 9
#define B_NORMAL_LO 10
#define B_HEIGHT_LO 11
#define B_BAND 12
#define B_COLOR_HI 13
#define B_NORMAL_HI 14
#define B_HEIGHT_HI 15
#define B_ENV_MAP 16
#define B_DFG_LUT 17
#define B_ORM_MAP 18
#define B_RADIANCE 19
#define B_ORM_LO 20
#define B_ORM_HI 21
#define B_SHAPE_RECT 22
#define B_SHAPE_TILES 23
#define B_PASSES 24
#define B_CLASSIFY_ALL_SEGMENTS 4
#define B_CLASSIFY_LISTS 5
#define B_CLASSIFY_RECORDS 6
#define B_CLASSIFY_RANKS 7
#define B_CONE_PARAMS 0
#define B_CONE_HEIGHT_CELLS 1
#define B_CONE_MAX_MIP 2
#define B_HORIZON_PARAMS 0
#define B_HORIZON_HEIGHT_CELLS 1
#define B_HORIZON_HORIZONS 2
#define B_CEILING_PARAMS 0
#define B_CEILING_HEIGHT_MAP 1
#define B_CEILING_HEIGHT_LEVEL0 2
#define B_CEILING_SINK 3
// The buffers the host and the kernels share (their heads: runtime arrays follow)
// RECORD_MEMBERS:
//   uvec4 dispatch;  VkDispatchIndirectCommand (x, 1, 1) + pad
//   uint band;  the category's band (its LOD floor), for render.comp's blend weight
//   uint start;  its first entry in the dispatch lists
//   uint count;  its entries (zeroed by the host's fill)
//   uint rec_pad;
#define RECORD_MEMBERS uvec4 dispatch; uint band; uint start; uint count; uint rec_pad;
// SEGMENTS_HEAD_MEMBERS:
//   uint n_all;  row segments listed
//   uint split;  bit 0: CAT_MAG allowed, bit 1: bands allowed (else all CAT_GENERAL)
//   uint n_bands;  bands in use (levels of the maps where they have one size, else 1)
//   uint levels;  mip levels of the largest map
#define SEGMENTS_HEAD_MEMBERS uint n_all; uint split; uint n_bands; uint levels;
// SHAPE_RECT_MEMBERS:
//   uvec4 rect_groups;  the classification's indirect dispatch
//   ivec4 rect_origin;  its first pixel (x, y), segments per row, rows
#define SHAPE_RECT_MEMBERS uvec4 rect_groups; ivec4 rect_origin;
// SHAPE_TILES_HEAD_MEMBERS:
//   uvec4 seg_dispatch[2];  each list's indirect command, its segment count in w
#define SHAPE_TILES_HEAD_MEMBERS uvec4 seg_dispatch[2];
// CELL words (a uvec4; vkparallax/render/abi.py)
#define CELL_CORNERS_TOP x  // h00 | h10 << 16: 16-bit UNORM corners (h10 = texel (i+1, j))
#define CELL_CORNERS_BOTTOM y  // h01 | h11 << 16
#define CELL_CONE z  // the cone ratio (glsl/cone.comp writes it; 0 until then)
#define CELL_TOP w  // the cell's maximum height: the largest corner
// The uniform blocks of the map kernels and the tap ceiling
// CONE_PARAMS_MEMBERS:
//   ivec2 size;  height map (= cell grid) size
//   int levels;  max-mip levels, level 0 = the cells
//   int ring;  nodes on each side examined per level
//   float cone_max;  widest stored cone
//   float safety;  relative narrowing against float rounding
//   float global_top;
//   float pad;
#define CONE_PARAMS_MEMBERS ivec2 size; int levels; int ring; float cone_max; float safety; float global_top; float pad;
// HORIZON_PARAMS_MEMBERS:
//   ivec2 size;  height map size
//   int steps;  distances per azimuth
//   float first;  the first distance (uv)
//   float growth;  each next one is this times farther
//   float pad0;
//   float pad1;
//   float pad2;
#define HORIZON_PARAMS_MEMBERS ivec2 size; int steps; float first; float growth; float pad0; float pad1; float pad2;
// CEILING_PARAMS_MEMBERS:
//   ivec2 size;  the grid (the march's image size)
//   vec2 texels;  height map size
//   int taps;  dependent taps per invocation
//   int pad0;
//   float lod;
//   float pad;
#define CEILING_PARAMS_MEMBERS ivec2 size; vec2 texels; int taps; int pad0; float lod; float pad;
#endif
