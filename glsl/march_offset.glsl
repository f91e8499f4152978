// Parallax mapping with offset limiting (Welsh 2004): one height tap at the plane point.
// Plain parallax would shift uv by offset_max * (1 - h0), which explodes as 1/ez at grazing
// angles; offset limiting drops the 1/ez, i.e. takes the eye ray's point at depth fraction
// f = ez * (1 - h0). Returns f (depth = f * height_scale); uv0 + f * offset_max is on the ray.
float march_offset(vec2 uv0, float ez, float lod) {
    return (1.0 - height_at(uv0, lod)) * ez;
}
