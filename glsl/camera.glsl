// Where pixel rays meet the quad's plane y = 0 (SPEC §1), as a homography: for the pixel-space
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
