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

layout(constant_id = SPEC_PASS) const int PASS = SHAPE_SHADE;
#include "shape_pixel.glsl"  // Setup, setup_pixel, classify()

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
