#ifndef VKPARALLAX_CAMERA
#define VKPARALLAX_CAMERA
#include "params.glsl"
// Where pixel rays meet the quad's plane y = 0 (spec §1), as a homography: for the pixel-space
// point (x, y) (pixel centre = (i + 0.5, j + 0.5)), q = (hom_u, hom_v, hom_w) . (x, y, 1) and
// uv = q.xy / q.z, where q.z is proportional to -dir.y (> 0: the ray goes down to the plane).
// The host builds the rows from the camera (vkparallax/camera.py: homography). Cheaper than
// normalising and intersecting three rays per pixel for the centre and its ray differentials.
vec3 plane_q(vec2 xy) {
    vec3 p = vec3(xy, 1.0);
    return vec3(dot(P.hom_u, p), dot(P.hom_v, p), dot(P.hom_w, p));
}

// Texture coordinates where the ray through pixel-space point xy meets y = 0; false if it
// does not go down to the plane.
bool plane_uv(vec2 xy, out vec2 uv) {
    vec3 q = plane_q(xy);
    uv = q.xy / q.z;
    return q.z > 0.0;
}

// World point on the plane for texture coordinates uv (inverse of u = (x + 1) / 2 * tiling).
vec3 plane_point(vec2 uv) {
    vec2 xz = uv * (2.0 / P.tiling) - 1.0;
    return vec3(xz.x, 0.0, xz.y);
}

// The texture-coordinate steps to the next pixel right and down, per 2x2 pixel quad (pixels
// (2i, 2j) .. (2i+1, 2j+1)) as a GPU's derivatives are: those of the quad's first pixel, for
// all four (vkparallax/reference/geometry.py does the same). False where a ray does not go
// down to the plane (the LOD is then the maximum).
bool quad_differentials(ivec2 pix, out vec2 dx, out vec2 dy) {
    vec2 xy = vec2(pix & ~1) + 0.5;
    vec2 uvq, uvx, uvy;
    bool ok = plane_uv(xy, uvq);
    ok = plane_uv(xy + vec2(1.0, 0.0), uvx) && ok;
    ok = plane_uv(xy + vec2(0.0, 1.0), uvy) && ok;
    dx = uvx - uvq;
    dy = uvy - uvq;
    return ok;
}
#endif
