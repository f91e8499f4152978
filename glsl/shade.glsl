#ifndef VKPARALLAX_SHADE
#define VKPARALLAX_SHADE
#include "params.glsl"
// Ambient + diffuse + specular of spec §2, in tangent space. `vis` is the light's visibility
// from the self-shadowing march (1 without --shadows): it darkens diffuse and specular only.
vec3 shade(vec3 albedo, vec3 ns, vec3 l, vec3 e, float vis) {
    float nl = dot(ns, l);
    vec3 c = albedo * (P.ambient + vis * P.diffuse * max(0.0, nl));
    if (has(F_SPECULAR) && nl > 0.0) {
        float s;
        if (has(F_PHONG)) {
            s = max(0.0, dot(reflect(-l, ns), e));
        } else {
            s = max(0.0, dot(ns, normalize(l + e)));
        }
        c += vec3(vis * P.specular_strength * pow(s, P.shininess));
    }
    return c;
}
#endif
