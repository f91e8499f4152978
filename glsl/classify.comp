#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_KHR_shader_subgroup_arithmetic : require
// The render kernel's dispatch lists, made on the device whenever the view changes (with the
// background fill): the host lists the row segments of SEG_WIDTH pixels that cover the quad
// (render/tiles.py); here each segment gets a category (docs/performance.md §4):
//  - CAT_MAG: every one of its 2x2 quads is magnified (LOD <= 0 for the largest map, so for
//    all three): trilinear filtering is bilinear filtering of level 0 (F_MAG);
//  - band b < MAX_BANDS: every quad's clamp(lod, 0, levels - 1) has floor b: trilinear
//    filtering reads levels b and b + 1 only (F_BAND, two single-level views blended);
//    bands >= 1 only where the three maps have one size (then one LOD serves all three);
//  - CAT_GENERAL: the rest (a segment straddling an integer LOD, ...): mipmapped sampling.
// Three passes: PASS_COUNT gives each segment its category and its rank in it (one atomic
// per category and subgroup), PASS_FINALIZE each category's start in seg[] and group count
// (the indirect dispatch commands), PASS_SCATTER puts each segment at start + rank.
#include "params.glsl"
#include "lod.glsl"
#include "camera.glsl"

layout(local_size_x = CLASSIFY_LOCAL) in;
layout(constant_id = SPEC_PASS) const int PASS = PASS_COUNT;

layout(std430, set = 0, binding = B_CLASSIFY_ALL_SEGMENTS) readonly buffer AllSegments {
    SEGMENTS_HEAD_MEMBERS  // n_all, split, n_bands, levels (abi.glsl)
    ivec2 all_seg[];
};
layout(std430, set = 0, binding = B_CLASSIFY_LISTS) writeonly buffer Lists { ivec2 seg[]; };
// One record per category, REC_STRIDE bytes apart (render.comp binds its own one at an
// offset; the indirect dispatch reads `dispatch`). `count` is zeroed by the host's fill.
struct Record {
    RECORD_MEMBERS  // dispatch, band, start, count, rec_pad (abi.glsl)
    uint unused[REC_STRIDE / 4u - 8u];
};
layout(std430, set = 0, binding = B_CLASSIFY_RECORDS) buffer Records { Record rec[N_CATS]; };
layout(std430, set = 0, binding = B_CLASSIFY_RANKS) buffer Ranks { uint rank[]; };  // category << 27 | rank

const uint NONE = 0xffffffffu;
const uint RANK_BITS = 27u;

// The category of the segment at s, from the LOD of each of its SEG_WIDTH / 2 quads exactly
// as render.comp computes it (camera.glsl quad_differentials, lod.glsl lod_for; a ray that
// misses the plane has P.max_lod), for the largest map size on each axis (its LOD is >= every
// map's). A float difference from render.comp at an integer LOD cannot pick a wrong level:
// render.comp clamps the blend weight to the band (continuous), it never takes floor again.
uint category(ivec2 s, uint mode, uint nb, uint nlev) {
    if (mode == 0u) return CAT_GENERAL;
    vec2 size = max(max(P.color_size, P.orm_size), max(P.normal_size, P.height_size));
    float top = float(nlev) - 1.0;
    bool mag = true, same = true;
    float b0 = 0.0;
    for (int q = 0; q < int(SEG_WIDTH / 2u); ++q) {
        vec2 dx, dy;
        bool ok = quad_differentials(s + ivec2(2 * q, 0), dx, dy);
        float lod = ok ? lod_for(dx, dy, size) : P.max_lod;
        mag = mag && lod <= 0.0;
        float b = floor(min(max(lod, 0.0), top));
        if (q == 0) b0 = b;
        same = same && b == b0 && !isnan(lod);
    }
    // (with lod_threshold < 1 render.comp's LOD fade could start at a magnified pixel, and
    // F_MAG does not compute the LOD: band 0 does)
    if ((mode & 1u) != 0u && mag && P.lod_threshold >= 1.0) return CAT_MAG;
    if ((mode & 2u) != 0u && same && b0 < float(nb)) return uint(b0);
    return CAT_GENERAL;
}

void finalize() {
    uint per_group = RENDER_LOCAL / SEG_WIDTH;
    uint start = 0u;
    for (uint c = 0u; c < N_CATS; ++c) {
        uint n = rec[c].count;
        rec[c].dispatch = uvec4((n + per_group - 1u) / per_group, 1u, 1u, 0u);
        rec[c].band = c < MAX_BANDS ? c : 0u;
        rec[c].start = start;
        start += n;
    }
}

void main() {
    P = params_block.params;  // before any branch: see params.glsl
    uint n = n_all, mode = split, nb = n_bands, nlev = levels;
    if (PASS == PASS_FINALIZE) {
        finalize();
        return;
    }
    uint i = gl_GlobalInvocationID.x;
    bool live = i < n;
    ivec2 s = live ? all_seg[i] : ivec2(0);
    if (PASS == PASS_SCATTER) {
        if (live) {
            uint r = rank[i];
            seg[rec[r >> RANK_BITS].start + (r & ((1u << RANK_BITS) - 1u))] = s;
        }
        return;
    }
    uint cat = live ? category(s, mode, nb, nlev) : NONE;
    // one atomic per category present in the subgroup (lavapipe: 8 lanes, mostly one or two
    // categories): its lanes take consecutive ranks
    uint pending = cat, mine_rank = 0u;
    for (;;) {
        uint c = subgroupMin(pending);
        if (c == NONE) break;
        bool mine = pending == c;
        uvec4 m = subgroupBallot(mine);
        uint base = 0u;
        if (subgroupElect()) base = atomicAdd(rec[c].count, subgroupBallotBitCount(m));
        base = subgroupBroadcastFirst(base);
        if (mine) {
            mine_rank = base + subgroupBallotExclusiveBitCount(m);
            pending = NONE;
        }
    }
    if (live) rank[i] = (cat << RANK_BITS) | mine_rank;
}
