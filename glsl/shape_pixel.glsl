#ifndef VKPARALLAX_SHAPE_PIXEL
#define VKPARALLAX_SHAPE_PIXEL
// What both passes of a closed shape compute for a pixel -- its ray, where it meets the base
// shape, the frame and the LOD there -- and the classification pass itself (spec §6).
// Included by glsl/shape.comp (the shading pass) and glsl/shape_classify.comp (the
// classification alone: a module a tenth the size, so a driver that translates the whole
// SPIR-V at each pipeline creation -- lavapipe -- creates its pipeline in milliseconds).
#ifndef PARAMS_STRUCT
#define PARAMS_STRUCT ShapeParams
#endif
#include "params.glsl"
#include "lod.glsl"
#include "shape_geom.glsl"

// The classification covers the row segments of 8 pixels whose rays can meet the shape's
// bounding sphere (the host's vkparallax.shapes.screen_rect): `per_row` segments from
// rect_origin.xy on each of `rows` rows, one invocation each (rect_groups: its indirect
// dispatch); the host filled the rest of the image with the background.
layout(std430, set = 0, binding = B_SHAPE_RECT) readonly buffer ShapeRect {
    SHAPE_RECT_MEMBERS  // rect_groups, rect_origin (abi.glsl)
};
// SHAPE_CLASSIFY sorts the segments that show the shape into two lists, as
// glsl/classify.comp does the quad's: those whose every pixel is magnified (LOD <= 0
// for every map: F_MAG samples the level-0 views, inlined code on lavapipe, the same texels
// as trilinear filtering) and the others; each list is then shaded by its own indirect
// dispatch (SHAPE_SHADE), 8 segments a work group. seg_dispatch[c] is list c's indirect
// command (the host writes (0, 1, 1, 0)) with its segment count in w, its segments at
// segs[c * max_segs ...]. One invocation classifies a whole segment (its 8 pixels in turn)
// and appends it with an atomic: no shared memory and no barrier (a barrier makes llvmpipe
// run the work group's subgroups as coroutines: 8x8 tiles classified with shared flags and
// two barriers cost 18 ms of a 100 ms 1080p sphere frame, this pass 2-3 ms).
// Two classification schemes, on purpose: the quad's (glsl/classify.comp: LOD bands, the
// magnified and the general list, three passes over the host's segment list, with the
// plane's homography) and this one (magnified or general). A shape pixel's LOD needs its ray
// traced into the shape and the frame there (setup_pixel, this kernel's code), and the shell
// march taps the height at level 0 whatever the LOD (shape_march.glsl: height_march), so
// bands could only move the colour, normal and ORM taps; they were not tried on shapes.
layout(std430, set = 0, binding = B_SHAPE_TILES) buffer ShapeTiles {
    SHAPE_TILES_HEAD_MEMBERS  // seg_dispatch[2] (abi.glsl)
    ivec2 segs[];
};

vec3 pixel_dir(vec2 xy) {
    return normalize(P.ray_dx * xy.x + P.ray_dy * xy.y + P.ray_d0);
}

// The uv steps to the next pixel right and down at the base-shape point p (normal N, frame
// T, B, metric w): the neighbouring pixels' rays meet the tangent plane at p (ray
// differentials), the offsets are taken along T and B in uv units of the shape's mapping.
bool shape_differentials(vec2 xy, vec3 p, vec3 T, vec3 B, vec3 N, vec2 w,
                         out vec2 dx, out vec2 dy) {
    // (the neighbours' directions unnormalised: where a ray meets a plane does not
    // depend on its direction's length)
    vec3 rx = P.ray_dx * (xy.x + 1.0) + P.ray_dy * xy.y + P.ray_d0;
    vec3 ry = P.ray_dx * xy.x + P.ray_dy * (xy.y + 1.0) + P.ray_d0;
    float pn = dot(p - P.eye, N), ax = dot(rx, N), ay = dot(ry, N);
    dx = vec2(0.0); dy = vec2(0.0);
    if (ax >= 0.0 || ay >= 0.0) return false;
    vec3 px = P.eye + rx * (pn / ax) - p, py = P.eye + ry * (pn / ay) - p;
    dx = vec2(dot(px, T), dot(px, B)) / w;
    dy = vec2(dot(py, T), dot(py, B)) / w;
    return true;
}

// What both passes compute for a pixel: its ray, where it meets the base shape (t0, t1),
// the frame there and the LOD of the height map from the ray differentials.
struct Setup {
    vec3 ro, rd;
    float t0, t1, lod_h;
    bool hit, ok;
    vec2 dx, dy;
};

// The squared footprint of a pixel in texels of a map of `size`: lod_for's argument.
float footprint2(vec2 dx, vec2 dy, vec2 size) {
    vec2 a = dx * size, b = dy * size;
    return max(dot(a, a), dot(b, b));
}

// `lod`: with the differentials and the height map's LOD; without (a magnified segment in
// the shading pass: classify() saw every LOD <= 0 and the LOD fade 0 there, so the maps'
// LODs are unread) lod_h is one that gives the fade 0.
Setup setup_pixel(ivec2 pix, bool exit, bool lod) {
    Setup s;
    vec2 xy = vec2(pix) + 0.5;
    s.ro = P.eye;
    s.rd = pixel_dir(xy);
    s.t1 = 0.0;
    if (exit) {
        s.hit = shape_interval(s.ro, s.rd, 0.0, 0.0, s.t0, s.t1);
    } else {  // (classification needs only the entry: the torus traces one surface less)
        s.hit = shape_enter(s.ro, s.rd, 0.0, 0.0, 1e30, s.t0);
    }
    s.ok = false;
    s.dx = vec2(0.0); s.dy = vec2(0.0);
    if (s.hit && lod) {
        vec3 p0 = s.ro + s.t0 * s.rd;
        int r0 = shape_region(p0);
        vec3 T, B, N;
        shape_frame(p0, r0, T, B, N);
        s.ok = shape_differentials(xy, p0, T, B, N, shape_metric(p0, r0), s.dx, s.dy);
    }
    s.lod_h = !lod ? min(-1.0, P.lod_threshold - 1.0)
        : s.ok ? lod_for(s.dx, s.dy, P.height_size) : P.max_lod;
    return s;
}

int max_segs() {
    return ((P.width + 7) / 8) * P.height;
}

void classify() {
    int k = int(gl_GlobalInvocationID.x), per_row = rect_origin.z;
    if (k >= per_row * rect_origin.w) return;
    ivec2 seg = rect_origin.xy + ivec2((k % per_row) * 8, k / per_row);
    bool shown = false, general = false;
    // magnified: every map's footprint within one texel (LOD <= 0) and the height map's LOD
    // at most lod_threshold - 1 (no LOD fade), compared squared
    float fade_free = min(1.0, exp2(2.0 * (P.lod_threshold - 1.0)));
    for (int i = 0; i < 8; ++i) {
        ivec2 pix = seg + ivec2(i, 0);
        Setup s = setup_pixel(pix, false, true);
        if (s.hit && pix.x < P.width && pix.y < P.height) {
            shown = true;
            // (lod_for > 0 for some map: a footprint over one texel, compared squared)
            float fh = footprint2(s.dx, s.dy, P.height_size);
            float m = max(footprint2(s.dx, s.dy, P.color_size),
                          footprint2(s.dx, s.dy, P.normal_size));
            if (has(F_PBR)) m = max(m, footprint2(s.dx, s.dy, P.orm_size));
            if (!s.ok || m > 1.0 || fh > fade_free) general = true;
        }
    }
    if (!shown) return;
    // (F_ONE_LIST: RenderOptions.split_magnified off, one list shaded by the general path)
    uint c = general || (P.flags & F_ONE_LIST) != 0 ? 1u : 0u;
    uint n = atomicAdd(seg_dispatch[c].w, 1u);
    if (n % 8u == 0u) atomicAdd(seg_dispatch[c].x, 1u);  // a new work group of 8 segments
    segs[int(c) * max_segs() + int(n)] = seg;
}

#endif
