#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_ballot : require
// The render kernel's two dispatch lists, made on the device whenever the view changes (with
// the background fill): the host lists the row segments of SEG_WIDTH pixels that cover the
// quad (render/tiles.py); here each invocation takes one and puts it on the F_MAG list when
// every one of its pixels is magnified for all three maps (render.comp's LOD <= 0), else on
// the other list. The F_MAG list grows from the front of
// seg[], the other from the back; counts in the header, group counts written by the
// FINALIZE variant into the indirect commands (docs/performance.md §"magnified segments").
#include "params.glsl"
#include "lod.glsl"
#include "camera.glsl"

layout(local_size_x = CLASSIFY_LOCAL) in;
layout(constant_id = SPEC_FINALIZE) const int FINALIZE = 0;  // 1: write the group counts

layout(std430, set = 0, binding = 4) readonly buffer AllSegments {
    uint n_all;
    uint split;  // 0: everything on the second list (no F_MAG dispatch)
    uint all_pad0, all_pad1;
    ivec2 all_seg[];
};
layout(std430, set = 0, binding = 5) buffer Lists {
    uint n_mag;
    uint n_rest;
    uint total;
    uint lists_pad;
    ivec2 seg[];
};
layout(std430, set = 0, binding = 6) writeonly buffer Indirect { uvec4 dispatch[2]; };

// The LOD is tested at the segment's two ends and middle, for the largest map size on each
// axis (its LOD is >= every map's), with a margin: along a row the LOD changes smoothly and
// slowly (a few % of a level over 8 pixels), so the margin covers the pixels between.
const float MAG_MARGIN = 0.05;  // log2 units

bool magnified(ivec2 s) {
    vec2 size = max(P.color_size, max(P.normal_size, P.height_size));
    bool mag = true;
    for (int k = 0; k < 3; ++k) {  // first, middle and last pixel's quads
        vec2 dx, dy;
        bool ok = quad_differentials(s + ivec2(k * int(SEG_WIDTH - 1u) / 2, 0), dx, dy);
        mag = mag && ok && lod_for(dx, dy, size) <= -MAG_MARGIN;
    }
    return mag;
}

void main() {
    P = params_block.params;  // before any branch: see params.glsl
    if (FINALIZE != 0) {
        uint per_group = RENDER_LOCAL / SEG_WIDTH;
        dispatch[0] = uvec4((n_mag + per_group - 1u) / per_group, 1u, 1u, 0u);
        dispatch[1] = uvec4((n_rest + per_group - 1u) / per_group, 1u, 1u, 0u);
        total = n_all;
        return;
    }
    uint i = gl_GlobalInvocationID.x;
    bool live = i < n_all;
    ivec2 s = live ? all_seg[i] : ivec2(0);
    // (with lod_threshold < 1 render.comp's LOD fade could start at a magnified pixel)
    bool mag = live && split != 0u && P.lod_threshold >= 1.0 && magnified(s);
    // one atomic per subgroup and list: lanes take consecutive slots
    uvec4 bm = subgroupBallot(mag), br = subgroupBallot(live && !mag);
    uint base_m = 0u, base_r = 0u;
    if (subgroupElect()) {
        base_m = atomicAdd(n_mag, subgroupBallotBitCount(bm));
        base_r = atomicAdd(n_rest, subgroupBallotBitCount(br));
    }
    base_m = subgroupBroadcastFirst(base_m);
    base_r = subgroupBroadcastFirst(base_r);
    if (mag) {
        seg[base_m + subgroupBallotExclusiveBitCount(bm)] = s;
    } else if (live) {
        seg[n_all - 1u - (base_r + subgroupBallotExclusiveBitCount(br))] = s;
    }
}
