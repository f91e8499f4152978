#version 450
#extension GL_GOOGLE_include_directive : require
// vkparallax: the closed preview shapes of spec §6, one invocation per pixel of the row
// segments (8 pixels) that show the shape. Each pixel's world ray is
// intersected analytically with the shape and, with parallax, marched in the shell between
// the shape and its inset (shape_march.glsl), so the outline is the displaced one: a ray that
// crosses the shell without entering the displaced solid shows the background. Shares the
// marching methods (march.glsl), the texture sampling and the surface stage (surface.glsl:
// LODs, maps, lab or pbr shading, the stores; the environment is looked up through the hit
// region's world frame) with glsl/render.comp; its parameter block is ShapeParams (the camera's ray rows, the world light: vkparallax/render/params.py:
// pack_shape). The pixels the shape does not cover keep the background the host filled the
// buffers with.

#define PARAMS_STRUCT ShapeParams
#include "params.glsl"
#include "sampling.glsl"
#include "shape_geom.glsl"  // SHAPE, the shape's intersection, mapping and frames
#include "shape_march.glsl"
#include "surface.glsl"

layout(local_size_x = 64) in;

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
layout(constant_id = SPEC_PASS) const int PASS = SHAPE_SHADE;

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

// The LOD the LOD fade (spec §3.10) goes by on a shape: the height map's, with the
// footprint's anisotropy limited to 16 (the sphere's u step grows as 1 / the distance to
// the axis, so at the poles the major axis alone faded isolated pixels to the undisplaced
// shape, drawn outside the displaced outline: the pole specks), and 0 where a neighbour's ray
// misses the tangent plane (the outline, whose footprint is unknown: it faded there too). A
// pixel of a magnified segment (`lod` false) keeps its lod_h (the fade 0: classify()).
float fade_lod(Setup s, bool lod) {
    if (!lod) return s.lod_h;
    if (!s.ok) return 0.0;
    vec2 a = s.dx * P.height_size, b = s.dy * P.height_size;
    float p = dot(a, a), q = dot(b, b);
    return 0.5 * log2(max(max(p, q) * (1.0 / 256.0), min(p, q)));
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
    uint c = general ? 1u : 0u;
    uint n = atomicAdd(seg_dispatch[c].w, 1u);
    if (n % 8u == 0u) atomicAdd(seg_dispatch[c].x, 1u);  // a new work group of 8 segments
    segs[int(c) * max_segs() + int(n)] = seg;
}

// The method's hit in the shell segment that starts where the ray enters the base shape at
// ta and ends where it meets the inset or leaves the base shape again (tb_base), or -1.
float shell_segment(vec3 ro, vec3 rd, float ta, float tb_base, float lod_h) {
    float i0;
    bool floor_hit = shape_enter(ro, rd, D_WORLD, ta, tb_base, i0);
    float tb = floor_hit ? i0 : tb_base;
    vec3 pa = ro + ta * rd;
    vec3 Ta, Ba, Na;
    shape_frame(pa, shape_region(pa), Ta, Ba, Na);
    float texels = (tb - ta) * max(P.height_size.x, P.height_size.y) / repeat_length();
    int n = sample_count(dot(-rd, Na), texels, lod_h);
    return shell_march(ro, rd, ta, tb, floor_hit, n, lod_h);
}

void main() {
    P = params_block.params;  // before any branch: see params.glsl
    if (PASS == SHAPE_CLASSIFY) {
        classify();
        return;
    }
    int list = has(F_MAG) ? 0 : 1;
    uint lane = gl_LocalInvocationIndex, k = gl_WorkGroupID.x * 8u + lane / 8u;
    if (k >= seg_dispatch[list].w) return;  // (the last group's missing segments)
    ivec2 pix = segs[list * max_segs() + int(k)] + ivec2(int(lane % 8u), 0);
    if (pix.x >= P.width || pix.y >= P.height) return;
    uint idx = uint(pix.y * P.width + pix.x);
    float R = repeat_length();
    D_WORLD = max(P.height_scale * R, 1e-7);
    INV_D = 1.0 / D_WORLD;
    // (a magnified segment needs no LOD unless its sample count comes from the footprint)
    bool need_lod = !has(F_MAG) || has(F_SAMPLES_FOOTPRINT);
    Setup su = setup_pixel(pix, true, need_lod);
    vec3 ro = su.ro, rd = su.rd;
    float t0 = su.t0, t1 = su.t1;
    bool hit = su.hit, ok = su.ok;
    vec2 dx = su.dx, dy = su.dy;
    float t = t0;
    vec3 T, B, N;
    float lod_h = su.lod_h;
    float vis = 1.0;
    if (hit && has(F_PARALLAX)) {
        // A rim ray (one that leaves the base shape before the inset) fades by LOD 0, as
        // fade_lod's outline: its footprint on the tangent plane is no measure there, and
        // faded whole it stood alone outside the displaced outline (specks above the
        // cylinder's cap; tools/specks.py). Tested only in the fade band.
        float lod_f = fade_lod(su, need_lod), t_in;
        if (lod_f > max(P.lod_threshold - 1.0, 0.0) && !shape_enter(ro, rd, D_WORLD, t0, t1, t_in)) {
            lod_f = min(lod_f, 0.0);
        }
        float fade = clamp(lod_f - P.lod_threshold + 1.0, 0.0, 1.0);
        if (fade < 1.0) {
            // the shell segments: one on a convex shape, up to two on the torus (the second
            // sought a floor step past the first one's exit, where the distance is 0). Only
            // the torus has the loop: around a convex shape's one segment it cost a sixth of
            // a 1080p sphere frame on llvmpipe (docs/performance.md §6)
            float tm = -1.0;
            if (SHAPE == SHAPE_TORUS) {
                float ta = t0, tb_base = t1;
                for (int s = 0; s < 2 && tm < 0.0; ++s) {
                    if (s > 0 && !shape_interval(ro, rd, 0.0, tb_base + SDF_FLOOR, ta, tb_base)) break;
                    tm = shell_segment(ro, rd, ta, tb_base, lod_h);
                }
            } else {
                tm = shell_segment(ro, rd, t0, t1, lod_h);
            }
            if (tm < 0.0) {
                hit = false;
            } else {
                t = mix(tm, t0, fade);
            }
        }
        if (hit && (has(F_SHADOW_HARD) || has(F_SHADOW_SOFT))) {
            vec3 ph = ro + t * rd;
            vec3 Th, Bh, Nh;
            shape_frame(ph, shape_region(ph), Th, Bh, Nh);
            int nl = fade < 1.0 ? sample_count(dot(P.light_world, Nh), 0.0, lod_h) : 0;
            float v = nl > 0 ? shape_shadow(ph, P.light_world, Nh, nl, lod_h, has(F_SHADOW_SOFT)) : 1.0;
            vis = mix(v, 1.0, fade);
        }
    }
    // A miss off the base shape keeps what the fill wrote: the background (the --background
    // colour, or with --background environment the one the host drew), aux 0, radiance alpha
    // 0. One through the shell is written as a miss here: a frame that reuses the fill and
    // the lists (the same view, renderer.py: prepare) may have hit it before, with another
    // height scale, light or sample count.
    if (!hit) {
        if (su.hit) store_miss(idx);
        return;
    }
    vec3 p = ro + t * rd;
    int region = shape_region(p);
    shape_frame(p, region, T, B, N);
    SurfaceHit h;
    h.uv = shape_uv(p, region);
    h.tbn = mat3(T, B, N);
    h.e = vec3(dot(-rd, T), dot(-rd, B), dot(-rd, N));
    h.l = vec3(dot(P.light_world, T), dot(P.light_world, B), dot(P.light_world, N));
    h.vis = vis;
    h.lod_h = lod_h;
    h.ok = ok;
    h.dx = dx; h.dy = dy;
    h.aux = vec4(h.uv, has(F_PARALLAX) ? shape_depth(p) / R : 0.0, 1.0);
    shade_surface(idx, h);
}
