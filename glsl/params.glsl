// The parameter block shared with Python (vkparallax/params.py mirrors it: PARAMS_DTYPE).
// std140; a test checks every member offset against the SPIR-V reflection.
layout(std140, set = 0, binding = 0) uniform Params {
    vec3 eye;           float tan_half_fov;
    vec3 cam_forward;   float aspect;
    vec3 cam_right;     float height_scale;   // UV units
    vec3 cam_up;        float tiling;
    vec3 light;         float ambient;        // light: tangent space, normalised
    vec3 background;    float diffuse;
    vec2 color_size;    vec2 normal_size;
    vec2 height_size;   float specular_strength; float shininess;
    float step_size;    float lod_threshold;  float shadow_softening; float max_lod;
    int width;          int height;           int flags;          int method;
    int min_samples;    int max_samples;      int refine_steps;   int pad0;
} P;

// flags bits
const int F_BUMP = 1;
const int F_PARALLAX = 2;
const int F_SPECULAR = 4;
const int F_PHONG = 8;
const int F_FIXED_STEP = 16;
const int F_AUX = 32;          // write hit uv/depth to the aux image
const int F_SHADOW_HARD = 64;
const int F_SHADOW_SOFT = 128;
const int F_SILHOUETTE = 256;
const int F_SAMPLES_FOOTPRINT = 512;

bool has(int f) { return (P.flags & f) != 0; }
