// Camera ray of pixel (i, j) and its intersection with the quad's plane y = 0 (SPEC §1).
vec3 pixel_dir(vec2 ij) {
    vec2 ndc = vec2((2.0 * (ij.x + 0.5) / float(P.width) - 1.0) * P.aspect,
                    1.0 - 2.0 * (ij.y + 0.5) / float(P.height)) * P.tan_half_fov;
    return normalize(P.cam_forward + ndc.x * P.cam_right + ndc.y * P.cam_up);
}

// Texture coordinates where the ray meets y = 0; false if it does not go down to it.
bool plane_uv(vec3 dir, out vec2 uv, out vec3 p) {
    if (P.eye.y <= 0.0 || dir.y >= -1e-6) return false;
    float s = -P.eye.y / dir.y;
    p = P.eye + s * dir;
    uv = (p.xz + 1.0) * 0.5 * P.tiling;
    return true;
}
